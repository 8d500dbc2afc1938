"""The ``logs`` entries of a dataset: globs (with ``${NAME:-default}`` environment
variables), labels (given, or from the file name), sessions, aircraft and the names the
report shows (never absolute paths)."""

from __future__ import annotations

import datetime as _dt
import glob as _glob
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flightdata import ConfigError, label_from_filename

from ._checks import _check_keys, _choice, _table
from .specs import LogSpec
from .splits import MARKS

__all__ = ["LABEL_RULES", "LOG_KEYS", "expand_vars", "log_specs"]

#: Keys of one log entry.
LOG_KEYS = ("aircraft", "glob", "label", "session", "split")
#: How files get their labels: the entry's ``label``, or the file name's motor.
LABEL_RULES = ("filename", "given")
_GLOB_CHARS = set("*?[")


def _session(raw: Any, key: str) -> str | None:
    """A log group's session: a non-empty string or a TOML date/date-time (as ISO text)."""
    if raw is None:
        return None
    if isinstance(raw, _dt.date | _dt.datetime | _dt.time):
        return raw.isoformat()
    if not isinstance(raw, str) or not raw.strip():
        raise ConfigError(
            f"configuration key {key!r} must be a non-empty string or a date naming the "
            f'session the logs were flown in (e.g. "2022-03-09"), got {raw!r}'
        )
    return raw.strip()


def _file_label(path: str, given: Any, labels: str, key: str) -> str:
    """A log's label: the entry's; with ``labels = "filename"`` and no entry label, the one
    the file name states (``m3.bin`` -> ``rotor3``)."""
    if given is not None and (not given or not isinstance(given, str)):
        raise ConfigError(
            f"configuration key '{key}.label' must be a non-empty string, got {given!r}"
        )
    if given:
        return given
    found = label_from_filename(path) if labels == "filename" else None
    if found is None:
        why = (
            f"the file name {Path(path).name!r} names no motor (m3.bin, m1m2.bin), so "
            "labels = 'filename' cannot label it"
            if labels == "filename"
            else "every log entry needs a glob and a label (or set labels = 'filename')"
        )
        raise ConfigError(f"configuration key '{key}.label' is missing; {why}")
    return found


_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?::-([^}]*))?\}")


def expand_vars(pattern: str, key: str) -> str:
    """Replace ``${NAME}`` / ``${NAME:-default}`` in a glob by the environment variable.

    Raises
    ------
    ConfigError
        When ``NAME`` is unset (or empty) and has no default.

    Examples
    --------
    >>> expand_vars("${FDI_NO_SUCH_VAR:-../data}/*.bin", "logs[0].glob")
    '../data/*.bin'
    """

    def one(m: re.Match[str]) -> str:
        value = os.environ.get(m.group(1), "")
        if value:
            return value
        if m.group(2) is not None:
            return m.group(2)
        raise ConfigError(
            f"configuration key {key!r} uses the environment variable {m.group(1)} "
            f"({pattern!r}), which is not set; set it (e.g. export {m.group(1)}=/path) or "
            "give a default as ${" + m.group(1) + ":-folder}"
        )

    return _VAR.sub(one, pattern)


def log_specs(
    raw: Any, key: str, base: Path, split: str, labels: str = "given"
) -> tuple[LogSpec, ...]:
    if not isinstance(raw, list | tuple) or not raw:
        raise ConfigError(
            f"configuration key {key!r} must be a non-empty list of "
            "{ glob = ..., label = ... } tables for source = 'logs'"
        )
    specs = []
    for i, item in enumerate(raw):
        ikey = f"{key}[{i}]"
        item = _table(item, ikey)
        _check_keys(item, LOG_KEYS, ikey)
        for need in ("glob", "label") if labels == "given" else ("glob",):
            if not item.get(need) or not isinstance(item[need], str):
                raise ConfigError(
                    f"configuration key '{ikey}.{need}' is missing or not a string; every "
                    "log entry needs a glob and a label"
                )
        pattern = expand_vars(item["glob"], f"{ikey}.glob")
        full = Path(pattern).expanduser()
        if not full.is_absolute():
            full = base / full
        if _GLOB_CHARS & set(pattern):
            paths = sorted(p for p in _glob.glob(str(full), recursive=True) if Path(p).is_file())
            if not paths:
                where = base if not Path(pattern).expanduser().is_absolute() else full.parent
                raise ConfigError(
                    f"configuration key '{ikey}.glob' = {pattern!r} matches no file, "
                    f"resolved against the folder {str(where)!r} (relative globs start at "
                    "the configuration's folder); check the pattern"
                )
        else:
            if not full.is_file():
                raise ConfigError(
                    f"configuration key '{ikey}.glob' names the file {pattern!r}, which does "
                    "not exist (relative paths start at the configuration's folder); "
                    "check the path"
                )
            paths = [str(full)]
        lsplit = item.get("split")
        if split == "assigned":
            lsplit = _choice(lsplit, MARKS, f"{ikey}.split")
        elif lsplit is not None:
            _choice(lsplit, MARKS, f"{ikey}.split")
        session = _session(item.get("session"), f"{ikey}.session")
        aircraft = item.get("aircraft")
        if aircraft is not None and (not isinstance(aircraft, str) or not aircraft.strip()):
            raise ConfigError(
                f"configuration key '{ikey}.aircraft' must be a non-empty string naming the "
                f'airframe the logs were flown on (e.g. "cf21_E8"), got {aircraft!r}'
            )
        given = item.get("label")
        per_file = tuple(_file_label(p, given, labels, ikey) for p in paths)
        label = str(given) if given else per_file[0]
        specs.append(
            LogSpec(
                ikey, pattern, label, lsplit, tuple(paths), (), "", session, per_file, aircraft
            )
        )
    everything = [p for s in specs for p in s.paths]
    return tuple(
        LogSpec(
            s.key,
            s.glob,
            s.label,
            s.split,
            s.paths,
            tuple(_shown(p, base, everything) for p in s.paths),
            _shown(s.glob, base, everything) if Path(s.glob).is_absolute() else s.glob,
            s.session,
            s.labels,
            s.aircraft,
        )
        for s in specs
    )


def _shown(path: str, base: Path, everything: Sequence[str]) -> str:
    """How a file is named in reports: relative to the configuration folder when it lies
    inside it, else relative to the parent of the dataset's common folder (never an
    absolute path)."""
    p = Path(os.path.abspath(path))
    try:
        return p.relative_to(base.resolve()).as_posix()
    except ValueError:
        pass
    common = Path(os.path.commonpath([os.path.dirname(os.path.abspath(q)) for q in everything]))
    try:
        return p.relative_to(common.parent).as_posix()
    except ValueError:
        return p.name
