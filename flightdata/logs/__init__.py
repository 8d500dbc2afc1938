"""flightdata.logs: readers and writers of flight logs.

One module per format: ArduPilot DataFlash ``.bin`` (:mod:`._dataflash`), PX4 ULog
``.ulg`` (:mod:`._ulog`), Crazyflie uSD binary logs (:mod:`._crazyflie`), and the
toolkit's own CSV/Parquet (:mod:`._tabular`). :func:`read_log` picks the format from the
file's content (:mod:`._readers`).
"""

from ._readers import FORMATS, PRESETS, read_log, sniff_format, unique_names
from ._tabular import read_csv, read_parquet, write_csv, write_parquet

__all__ = [
    "FORMATS",
    "PRESETS",
    "read_csv",
    "read_log",
    "read_parquet",
    "sniff_format",
    "unique_names",
    "write_csv",
    "write_parquet",
]
