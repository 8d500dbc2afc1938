"""``fdi info LOG...``: what a flight log holds and how it is read by default."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from flightdata import Flight

__all__ = ["HELP", "EXAMPLE", "add_arguments", "run", "describe"]

HELP = "Show format, channels (units, rates), duration, airborne segments and default y/u."
EXAMPLE = """\
fdi info ../shared/data/crazypad/normal/E8_log00.bin
fdi info ../shared/data/ardupilot-quad-props/hover/*.bin --json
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
        ``default_y``, ``default_u``, and the reader's ``meta`` extras.
    """
    from flightdata import FlightDataError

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
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Describe each log; raises :class:`FlightDataError` on the first unreadable one.

    Parameters
    ----------
    args : argparse.Namespace
        ``logs``, ``json``, ``preset``.

    Returns
    -------
    int
        0.
    """
    from flightdata import read_log
    from flightdata.logs._readers import sniff_format

    out = [describe(read_log(p, preset=args.preset), sniff_format(p)) for p in args.logs]
    if args.json:
        print(json.dumps(out, indent=2, default=str))
    else:
        print("\n\n".join(_text(d) for d in out))
    return 0
