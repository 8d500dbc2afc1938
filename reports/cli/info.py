"""``fdi info LOG...``: what a flight log holds and how it is read by default."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from flightdata import Flight

__all__ = ["HELP", "EXAMPLE", "add_arguments", "add_time_range", "run", "describe", "time_range"]

HELP = (
    "Show format, channels (units, rates), duration, airborne segments, default y/u and "
    "the log's events."
)
EXAMPLE = """\
fdi info ../shared/data/crazypad/normal/E8_log00.bin
fdi info ../shared/data/ardupilot-quad-props/hover/*.bin --json
fdi info ../shared/data/ardupilot-sitl-motor/hexa-plus/m3.bin --start 70 --end 80
fdi info flight.bin --preset ardupilot-imu"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``info`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("logs", nargs="+", metavar="LOG", help="flight log file(s), any format")
    parser.add_argument(
        "--json", action="store_true", help="print one JSON list, one object per log"
    )
    parser.add_argument(
        "--preset", default=None, help="reader preset, e.g. ardupilot-imu (see read_log)"
    )
    add_time_range(parser, what="describe")


def add_time_range(parser: argparse.ArgumentParser, *, what: str = "use") -> None:
    """Add ``--start`` / ``--end`` (seconds on the log clock) to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A command that reads logs.
    what : str, default="use"
        The verb in the help text ("use", "describe", "monitor").
    """
    parser.add_argument(
        "--start",
        type=float,
        metavar="S",
        help=f"{what} only samples at or after S seconds on the log clock (the times fdi "
        "info and the events show); replaces the airborne trimming",
    )
    parser.add_argument(
        "--end",
        type=float,
        metavar="S",
        help=f"{what} only samples at or before S seconds on the log clock",
    )


def time_range(args: argparse.Namespace) -> tuple[float | None, float | None] | None:
    """``(start_s, end_s)`` when ``--start`` or ``--end`` was given, else None."""
    start, end = getattr(args, "start", None), getattr(args, "end", None)
    return None if start is None and end is None else (start, end)


def _num(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def describe(flight: Flight, file_format: str | None = None) -> dict[str, Any]:
    """A JSON-ready description of a flight as read from its log.

    Parameters
    ----------
    flight : Flight
        A flight from :func:`flightdata.read_log`.
    file_format : str, optional
        The log's format as detected from its content; default ``meta["format"]``.

    Returns
    -------
    dict
        ``file``, ``format``, ``samples``, ``t_first_s``, ``duration_s``, ``fs_hz`` (1 /
        median sample interval), ``mean_rate_hz`` ((N - 1) / duration), ``channels``
        (name, role, unit, rate in Hz),
        ``airborne`` (segments ``[start_s, end_s]`` found from the motor channels without
        trimming, or ``None`` when there are none, with ``airborne_note`` saying why),
        ``default_y``, ``default_u``, the reader's ``meta`` extras, ``time_range_s`` (the
        ``--start``/``--end`` slice, or None) and ``events`` (the rows of
        :attr:`Flight.events` within the flight's span: ``time`` s, ``kind``, ``name``,
        ``text``, ``value``, ``previous``; NaN as None).
    """
    from flightdata import FlightDataError
    from flightdata._events import events_to_records

    rates = flight.meta.get("rates_hz", {})
    chans = [
        {"name": n, "role": role, "unit": unit, "rate_hz": _num(round(rates.get(n, flight.fs), 3))}
        for role, names, units in (
            ("y", flight.y_names, flight.y_units),
            ("u", flight.u_names, flight.u_units),
        )
        for n, unit in zip(names, units)
    ]
    try:
        segs = flight.airborne_segments(trim_s=(0.0, 0.0))
        airborne = [[round(a, 3), round(b, 3)] for a, b in (s.meta["airborne"] for s in segs)]
        note = ""
    except FlightDataError as exc:
        airborne, note = None, str(exc)
    keys = ("firmware", "frame", "version", "crc_ok", "truncated_at_byte", "ever_airborne",
            "airborne_threshold", "motor_channels", "rc_range", "sys_name", "ver_hw")  # fmt: skip
    return {
        "file": flight.meta.get("source", flight.name),
        "format": file_format or flight.meta.get("format", ""),
        "samples": flight.n_samples,
        "t_first_s": round(float(flight.t[0]), 6),
        "duration_s": round(flight.duration_s, 3),
        "fs_hz": round(flight.fs, 3),
        "mean_rate_hz": round((flight.n_samples - 1) / flight.duration_s, 3)
        if flight.duration_s > 0
        else None,
        "channels": chans,
        "airborne": airborne,
        "airborne_note": note,
        "default_y": list(flight.meta.get("y_default", flight.y_names)),
        "default_u": list(flight.meta.get("u_default", flight.u_names)),
        "extra": {k: flight.meta[k] for k in keys if k in flight.meta},
        "time_range_s": flight.meta.get("time_range_s"),
        "events": events_to_records(flight.events_between()),
    }


def _text(d: dict[str, Any]) -> str:
    lines = [
        f"{d['file']}",
        f"  format     {d['format']}",
        f"  samples    {d['samples']}  ({d['fs_hz']:.2f} Hz from the median interval, "
        f"{d['mean_rate_hz'] or 0:.2f} Hz mean)",
        f"  time       {d['t_first_s']:.3f} s .. {d['t_first_s'] + d['duration_s']:.3f} s "
        f"(duration {d['duration_s']:.2f} s)",
        "  channels",
    ]
    width = max(len(c["name"]) for c in d["channels"])
    for c in d["channels"]:
        rate = "?" if c["rate_hz"] is None else f"{c['rate_hz']:.2f} Hz"
        unit = c["unit"] or "-"
        lines.append(f"    {c['role']}  {c['name']:<{width}}  {unit:<8} {rate}")
    if d["airborne"]:
        segs = ", ".join(f"{a:.3f}..{b:.3f} s ({b - a:.1f} s)" for a, b in d["airborne"])
        lines.append(f"  airborne   {segs}")
    else:
        lines.append(f"  airborne   none ({d['airborne_note']})")
    lines.append(f"  default y  {', '.join(d['default_y'])}")
    lines.append(f"  default u  {', '.join(d['default_u']) or '-'}")
    for k, v in d["extra"].items():
        lines.append(f"  {k:<18} {v}")
    events = d["events"]
    if d["time_range_s"]:
        a, b = d["time_range_s"]
        lines.append(f"  range      {a:.3f}..{b:.3f} s (--start/--end)")
    lines.append(
        f"  events     {len(events) or 'none'}" + (" (time s, kind, name, text)" * bool(events))
    )
    kw = max((len(e["kind"]) for e in events), default=0)
    nw = max((len(e["name"]) for e in events), default=0)
    for e in events:
        text = e["text"] if e["text"] != e["name"] else ""
        lines.append(
            f"    {e['time']:10.3f}  {e['kind']:<{kw}}  {e['name']:<{nw}}  {text}".rstrip()
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Describe each log; raises :class:`FlightDataError` on the first unreadable one.

    Parameters
    ----------
    args : argparse.Namespace
        ``logs``, ``json``, ``preset``, ``start``, ``end``.

    Returns
    -------
    int
        0.
    """
    from flightdata import read_log, unique_names
    from flightdata.logs._readers import sniff_format

    rng = time_range(args)
    names = unique_names(args.logs)
    out = []
    for p, name in zip(args.logs, names):
        f = read_log(p, preset=args.preset, name=name)
        out.append(describe(f if rng is None else f.between(*rng), sniff_format(p)))
    if args.json:
        print(json.dumps(out, indent=2, default=str))
    else:
        print("\n\n".join(_text(d) for d in out))
    return 0
