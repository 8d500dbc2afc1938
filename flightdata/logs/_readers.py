"""``read_log``: one entry point for every flight-log format, chosen from the file's content.

==============  ==========================  ==============================================
format          recognised by               default y / u
==============  ==========================  ==============================================
``dataflash``   bytes ``A3 95`` (ArduPilot)  ``RATE.R/P/Y`` (deg/s) / ``RCOU.C1..Cn`` (us)
``ulog``        ``ULog\\x01\\x12\\x35`` (PX4)  ``vehicle_angular_velocity.xyz`` / motors
``crazyflie``   ``BC`` + version 1 or 2      ``controller.r_*`` (rad/s) / ``cmd_*``
``parquet``     ``PAR1``                     as stored by :func:`write_parquet`
``csv``         printable text              as stored by :func:`write_csv`
==============  ==========================  ==============================================

The file suffix is never used: a ``.bin`` may be an ArduPilot or a Crazyflie log.
"""

from __future__ import annotations

import codecs
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .._errors import FlightDataError
from .._flight import Flight
from .._limits import check_limits
from ._crazyflie import USD_MAGIC, read_crazyflie
from ._dataflash import DATAFLASH_MAGIC, read_dataflash
from ._files import read_bytes, unreadable
from ._tabular import read_csv, read_parquet
from ._ulog import ULOG_MAGIC, read_ulog

__all__ = ["read_log", "sniff_format", "unique_names", "PRESETS", "FORMATS"]

#: Formats :func:`read_log` recognises.
FORMATS = ("crazyflie", "csv", "dataflash", "parquet", "ulog")

#: Named presets: the format they apply to and the y/u/options they set.
PRESETS: dict[str, dict[str, Any]] = {
    "ardupilot": {"format": "dataflash"},
    "ardupilot-imu": {"format": "dataflash", "y": "imu"},
    "crazyflie": {"format": "crazyflie"},
    "crazyflie-attitude": {
        "format": "crazyflie",
        "y": ["controller.roll", "controller.pitch", "controller.yaw"],
    },
    "px4": {"format": "ulog"},
    "px4-sensor-gyro": {
        "format": "ulog",
        "y": [
            "sensor_combined.gyro_rad[0]",
            "sensor_combined.gyro_rad[1]",
            "sensor_combined.gyro_rad[2]",
        ],
    },  # fmt: skip
}

_SNIFF_BYTES = 64


def sniff_format(path: str | Path, head: bytes | None = None) -> str:
    """The format of a log from its first bytes (see the module table).

    Parameters
    ----------
    path : str or Path
        The file.
    head : bytes, optional
        Its first bytes, when already read.

    Returns
    -------
    str
        One of :data:`FORMATS`.

    Raises
    ------
    FlightDataError
        Missing, unreadable (permission, a folder) or empty file, or content of no known
        format (the message shows the first bytes seen).
    """
    path = Path(path)
    if head is None:
        try:
            with open(path, "rb") as fh:
                head = fh.read(_SNIFF_BYTES)
        except OSError as exc:
            raise unreadable(path, exc) from None
    if not head:
        raise FlightDataError(f"flight log {str(path)!r} is empty (0 bytes); nothing to read")
    if head.startswith(DATAFLASH_MAGIC):
        return "dataflash"
    if head.startswith(ULOG_MAGIC[:4]) and head[4:7] == ULOG_MAGIC[4:7]:
        return "ulog"
    if head[0] == USD_MAGIC and len(head) >= 3 and int.from_bytes(head[1:3], "little") in (1, 2):
        return "crazyflie"
    if head.startswith(b"PAR1"):
        return "parquet"
    if head.removeprefix(b"\xef\xbb\xbf").startswith(b"# fdi.flight "):
        return "csv"  # written by write_csv; its description may be damaged (read_csv says)
    try:
        # incremental decoder: a multi-byte character cut by the sniff window is fine
        text = codecs.getincrementaldecoder("utf-8")().decode(head, final=False)
    except UnicodeDecodeError:
        text = None
    if text is not None:
        text = text.removeprefix("\ufeff")  # byte-order mark written by spreadsheets
        if text and all(c.isprintable() or c in "\r\n\t" for c in text):
            return "csv"
    raise FlightDataError(
        f"flight log {str(path)!r} has no known format: its first bytes are "
        f"{head[:16].hex(' ')}; expected ArduPilot DataFlash (a3 95), PX4 ULog "
        "('ULog' 01 12 35), Crazyflie uSD (bc 01|02 00), Parquet ('PAR1') or CSV text"
    )


def unique_names(paths: Sequence[str | Path]) -> list[str]:
    """Flight names for several logs that stay unique across folders.

    Parameters
    ----------
    paths : sequence of str or Path
        The logs, e.g. every ``*.bin`` under a folder.

    Returns
    -------
    list of str
        One name per path, in order: the file stems when they are unique (``"good_1"``),
        else, for every path alike, the shortest trailing part of the paths, with the
        suffix, that makes them unique (``"hexa-plus/m1.bin"``, ``"quad-plus/m1.bin"``,
        ``"quad-plus/m1m2.bin"``). Pass them to :func:`read_log` as ``name=``.
    """
    stems = [Path(p).stem for p in paths]
    if len(set(stems)) == len(stems):
        return stems
    parts = [Path(os.path.abspath(p)).parts for p in paths]
    for k in range(2, max(len(pp) for pp in parts) + 1):
        names = ["/".join(pp[-k:]) for pp in parts]
        if len(set(names)) == len(names):
            return names
    return ["/".join(pp) for pp in parts]  # the same file given twice


def read_log(
    path: str | Path,
    label: str | None = None,
    preset: str | None = None,
    y: Sequence[str] | Mapping[str, str] | str | None = None,
    u: Sequence[str] | Mapping[str, str] | None = None,
    *,
    name: str | None = None,
    name_root: str | Path | None = None,
    **options: Any,
) -> Flight:
    """Read a flight log of any supported format into a :class:`Flight`.

    Parameters
    ----------
    path : str or Path
        The log. Its format is detected from the content (:func:`sniff_format`).
    label : str, optional
        Health class of the flight (``"healthy"`` or a fault label), sets ``Flight.label``.
    preset : str, optional
        A name from :data:`PRESETS` (e.g. ``"ardupilot-imu"``); it must match the detected
        format. Explicit ``y``/``u`` override the preset's.
    y, u : sequence of str, optional
        Output and input channels, named as the format does (``"RATE.R"``,
        ``"controller.r_roll"``, ``"vehicle_angular_velocity.xyz[0]"``, CSV column
        names; for CSV/Parquet a dict renames columns). Default: the format's default
        mapping (module table).
    name : str, optional
        The flight's name (``meta["name"]``, :attr:`Flight.name`); e.g. one of
        :func:`unique_names`.
    name_root : str or Path, optional
        Name the flight by its path relative to this folder, with the suffix
        (``"hexa-plus/m1.bin"`` under ``ardupilot-sitl-motor``), so names stay unique
        across folders. Default (neither given): the file stem, ``"m1"``.
    **options
        Passed to the format's reader: ``pairing`` (DataFlash), ``strict`` (Crazyflie),
        ``time``, ``time_unit``, ``y_units``, ``u_units``, ``sep`` (CSV/Parquet).

    Returns
    -------
    Flight
        ``y`` and ``u`` on one time base ``t`` (s on the log's clock); ``meta`` holds
        ``source``, ``name`` (file stem unless ``name``/``name_root``), ``format``,
        ``rates_hz``, ``y_default``, ``u_default`` and the reader's airborne settings;
        :attr:`Flight.events` the log's own events.

    Raises
    ------
    FlightDataError
        Missing or unreadable file (permission denied, a folder), unknown format, empty,
        truncated or corrupt file, a value that is not a number or not finite (the message
        names the channel and sample), unknown channel (the message lists the available
        ones), unknown preset or option. Every failure while reading is one of these.

    Warns
    -----
    PhysicalRangeWarning
        Once per channel holding values beyond the physical limits of its unit (a body
        rate beyond 2000 deg/s, a PWM beyond 3000 us, ...; the table is in
        :mod:`flightdata._limits`), with the channel, the first sample index and its value.
        The samples are kept.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np
    >>> from flightdata import Flight, read_log, write_csv
    >>> t = np.arange(0, 1, 0.01)
    >>> f = Flight(t, np.sin(t)[:, None], np.ones((100, 1)), y_names=["p"], u_names=["m1"])
    >>> path = write_csv(f, pathlib.Path(tempfile.mkdtemp()) / "flight.csv")
    >>> g = read_log(path, label="healthy")
    >>> g.label, g.y_names, g.u_names, bool((g.y == f.y).all())
    ('healthy', ['p'], ['m1'], True)
    >>> read_log(path, y={"p": "roll_rate"}).y_names  # a foreign-CSV style column mapping
    ['roll_rate']
    """
    path = Path(path)
    if name is not None and name_root is not None:
        raise FlightDataError("read_log takes name or name_root, not both")
    if name_root is not None:
        try:
            name = Path(os.path.abspath(path)).relative_to(os.path.abspath(name_root)).as_posix()
        except ValueError:
            raise FlightDataError(
                f"parameter 'name_root' of read_log: {str(path)!r} is not inside "
                f"{str(name_root)!r}; pass the folder that holds the logs"
            ) from None
    flight = _read(path, label, preset, y, u, options)
    if name is not None:
        flight.meta["name"] = str(name)
    check_limits(flight)
    return flight


def _read(
    path: Path,
    label: str | None,
    preset: str | None,
    y: Any,
    u: Any,
    options: dict[str, Any],
) -> Flight:
    fmt = sniff_format(path)
    if preset is not None:
        if preset not in PRESETS:
            raise FlightDataError(
                f"parameter 'preset' of read_log must be one of {sorted(PRESETS)}, got {preset!r}"
            )
        p = PRESETS[preset]
        if p["format"] != fmt:
            raise FlightDataError(
                f"preset {preset!r} is for {p['format']} logs, but {str(path)!r} is a {fmt} "
                "file; drop the preset or pick one of "
                f"{sorted(k for k, v in PRESETS.items() if v['format'] == fmt)}"
            )
        y = p.get("y") if y is None else y
        u = p.get("u") if u is None else u
    allowed = {
        "dataflash": {"pairing"},
        "crazyflie": {"strict"},
        "ulog": set(),
        "csv": {"time", "time_unit", "y_units", "u_units", "sep"},
        "parquet": {"time", "time_unit", "y_units", "u_units"},
    }[fmt]
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise FlightDataError(
            f"read_log got option(s) {unknown} that {fmt} logs do not take; the {fmt} reader "
            f"takes {sorted(allowed)}"
        )
    data = read_bytes(path) if fmt in ("dataflash", "crazyflie", "ulog") else None
    reader = {
        "dataflash": read_dataflash,
        "crazyflie": read_crazyflie,
        "ulog": read_ulog,
        "parquet": read_parquet,
        "csv": read_csv,
    }[fmt]
    if data is not None:
        options["data"] = data
    try:
        return reader(path, y=y, u=u, label=label, **options)
    except OSError as exc:  # the readers that reopen the file by name
        raise unreadable(path, exc) from None
