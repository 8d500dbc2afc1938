"""UTC time of a log's first GPS fix, from GPS week and milliseconds of week.

GPS time counts from 1980-01-06 00:00:00 UTC without leap seconds; UTC = GPS time minus
the GPS-UTC offset in force (IERS Bulletin C: 15 s from 2009-01-01, 16 s from 2012-07-01,
17 s from 2015-07-01, 18 s from 2017-01-01 to date).
"""

from __future__ import annotations

import datetime as dt
from typing import Any

import numpy as np

__all__ = ["gps_to_utc", "first_fix_utc"]

_GPS_EPOCH = dt.datetime(1980, 1, 6, tzinfo=dt.timezone.utc)

#: (UTC date the offset took effect, GPS - UTC in s), newest first.
_LEAP = (
    (dt.datetime(2017, 1, 1, tzinfo=dt.timezone.utc), 18),
    (dt.datetime(2015, 7, 1, tzinfo=dt.timezone.utc), 17),
    (dt.datetime(2012, 7, 1, tzinfo=dt.timezone.utc), 16),
    (dt.datetime(2009, 1, 1, tzinfo=dt.timezone.utc), 15),
)

#: ArduPilot GPS.Status of a 3D fix (0 no GPS, 1 no fix, 2 2D, 3 3D, >3 DGPS/RTK).
_FIX_3D = 3


def gps_to_utc(week: int, ms: int) -> dt.datetime:
    """UTC of GPS ``week`` and ``ms`` milliseconds into it.

    Parameters
    ----------
    week : int
        GPS week number (not rolled over at 1024).
    ms : int
        Milliseconds since the start of the week (Sunday 00:00 GPS time).

    Returns
    -------
    datetime.datetime
        Timezone-aware UTC. Choice: before 2009 the 2009 offset (15 s) is used.
    """
    gps = _GPS_EPOCH + dt.timedelta(weeks=int(week), milliseconds=int(ms))
    offset = next((s for start, s in _LEAP if gps - dt.timedelta(seconds=s) >= start), 15)
    return gps - dt.timedelta(seconds=offset)


def first_fix_utc(records: Any) -> str | None:
    """ISO UTC time (``2022-03-14T09:19:12Z``) of the first GPS record with a 3D fix.

    Parameters
    ----------
    records : numpy structured array
        ArduPilot ``GPS`` messages with fields ``Status``, ``GWk`` and ``GMS``.

    Returns
    -------
    str or None
        Whole seconds (truncated); None when no record has a 3D fix and a week > 0.
    """
    names = records.dtype.names or ()
    if not all(c in names for c in ("Status", "GWk", "GMS")):
        return None
    ok = np.flatnonzero((records["Status"] >= _FIX_3D) & (records["GWk"] > 0))
    if ok.size == 0:
        return None
    first = records[ok[0]]
    utc = gps_to_utc(int(first["GWk"]), int(first["GMS"]))
    return utc.replace(microsecond=0, tzinfo=None).isoformat() + "Z"
