"""Fuzzing read_log: mutated real logs give a valid Flight or an FDIError, nothing else.

Every format is fuzzed from real logs of ``../shared/data`` cut to a small prefix (so one
read takes milliseconds): byte flips, truncation, insertion, deletion and overwrites, plus
cell, line and ``fdi.flight`` metadata edits for the toolkit's CSV, and column-type and
metadata edits for its Parquet. The property compared is the contract of
:func:`flightdata.read_log`: it returns a :class:`Flight` whose ``t`` strictly increases
and whose ``y``/``u`` are finite, or raises an :class:`FDIError` subclass, within
``TIME_LIMIT_S`` (a hang fails the example). Hypothesis runs derandomized with no example
database, so CI sees the same mutants every run.

When ``../shared/data`` is absent, CSV and Parquet fall back to a synthetic flight written
by the toolkit's writers and Crazyflie to a log built by the small encoder below; the
DataFlash and ULog parts skip.
"""

from __future__ import annotations

import json
import signal
import struct
import warnings
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flightdata import FDIError, Flight, read_log, write_csv, write_parquet

#: Mutants per format (the CSV count is the issue's 500).
EXAMPLES = {"dataflash": 300, "ulog": 300, "crazyflie": 300, "csv": 500, "parquet": 300}
#: Wall-clock limit of one read; reads of these small files take a few milliseconds.
TIME_LIMIT_S = 10.0
#: Prefix of each binary real log that is mutated (bytes).
PREFIX_BYTES = 160_000
#: Records of a Crazyflie log kept (the file is re-closed with a correct CRC).
CRAZYFLIE_RECORDS = 400
#: Rows of the flights written to CSV/Parquet.
TABLE_ROWS = 300

_SETTINGS = dict(
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# ----------------------------------------------------------------------------- the property
class Hang(BaseException):
    """A read exceeded TIME_LIMIT_S (a BaseException, so no reader can swallow it)."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`Hang` in the main thread after ``seconds`` of wall time."""

    def _alarm(signum: int, frame: Any) -> None:
        raise Hang(f"read_log took longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def check_flight(f: Any) -> None:
    """What read_log promises about a Flight it returns."""
    assert isinstance(f, Flight), type(f)
    N = f.n_samples
    assert N >= 1 and f.t.shape == (N,)
    assert f.y.shape == (N, len(f.y_names)) and f.u.shape == (N, len(f.u_names))
    assert np.isfinite(f.t).all() and np.all(np.diff(f.t) > 0)
    assert np.isfinite(f.y).all() and np.isfinite(f.u).all()
    assert np.isfinite(f.fs) and f.fs > 0


def read_outcome(path: Path) -> str:
    """``"flight"`` or ``"error"`` (an FDIError); any other exception propagates."""
    with time_limit(TIME_LIMIT_S), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            f = read_log(path)
        except FDIError:
            return "error"
    check_flight(f)
    return "flight"


# ----------------------------------------------------------------------------- mutations
_POS = st.one_of(st.integers(0, 4095), st.integers(0, 2**31 - 1))  # half in the header
_BYTES = st.one_of(
    st.binary(min_size=1, max_size=16),
    st.sampled_from([b"\x00", b"\xff", b"\x7f", b"\x80", b"\xa3\x95", b"\xbc", b"\n", b","]),
)
BYTE_OPS = st.one_of(
    st.tuples(st.just("flip"), _POS, st.integers(1, 255)),
    st.tuples(st.just("truncate"), _POS),
    st.tuples(st.just("insert"), _POS, _BYTES),
    st.tuples(st.just("delete"), _POS, st.integers(1, 64)),
    st.tuples(st.just("overwrite"), _POS, _BYTES),
)


def apply_byte_ops(data: bytes, ops: list[tuple]) -> bytes:
    """Apply byte-level mutations in order (positions are taken modulo the length)."""
    b = bytearray(data)
    for op in ops:
        if not b:
            break
        i = op[1] % len(b)
        if op[0] == "flip":
            b[i] ^= op[2]
        elif op[0] == "truncate":
            del b[i:]
        elif op[0] == "insert":
            b[i:i] = op[2]
        elif op[0] == "delete":
            del b[i : i + op[2]]
        else:
            b[i : i + len(op[2])] = op[2]
    return bytes(b)


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=4), c, max_size=3),
    max_leaves=6,
)
_DESC_KEYS = ["schema", "y_names", "u_names", "y_units", "u_units", "label", "fs", "meta",
              "events"]  # fmt: skip
#: Whole replacements of the fdi.flight description (the issue's cases and relatives).
_BAD_DESCRIPTIONS = [
    b'{"schema":1,"y_names":7}',
    b"{not json",
    b'\xff\xfe{"schema":1}',
    b'{"schema":1,"label":"\xe9"}',
    b"[]",
    b"null",
    b"{}",
    b'{"schema":2}',
    b'{"schema":1,"y_names":["nope"],"u_names":[]}',
    b'{"schema":1,"fs":-1}',
    b'{"schema":1,"meta":[1]}',
    b'{"schema":1,"y_names":["p"],"events":[{"time":"x"}]}',
]
META_OPS = st.one_of(
    st.tuples(st.just("meta"), st.sampled_from(_BAD_DESCRIPTIONS)),
    st.tuples(st.just("meta_key"), st.sampled_from(_DESC_KEYS), _JSON),
    st.tuples(st.just("meta_drop"), st.sampled_from(_DESC_KEYS)),
)


def edit_description(raw: bytes, op: tuple) -> bytes:
    """The fdi.flight JSON after one metadata edit."""
    if op[0] == "meta":
        return op[1]
    try:
        desc = json.loads(raw)
    except ValueError:  # an earlier edit broke the JSON
        return raw
    if not isinstance(desc, dict):
        return raw
    if op[0] == "meta_key":
        desc[op[1]] = op[2]
    else:
        desc.pop(op[1], None)
    return json.dumps(desc).encode()


_CELLS = st.one_of(
    st.sampled_from(
        ["abc", "12:00:01", "\x00", "1\x002", "[1, 2]", "", "nan", "inf", "-inf", "1e400",
         "1.26e37", "0x10", '"', "True", "NaT", "2024-01-01T00:00:00", "3.5.6", " 7 ",
         "\u0661\u0662", "1,5", "#"]
    ),
    st.text(max_size=6),
)  # fmt: skip
CSV_OPS = st.one_of(
    st.tuples(st.just("cell"), st.integers(0, 2**16), st.integers(0, 63), _CELLS),
    st.tuples(st.just("dupline"), st.integers(0, 2**16)),
    st.tuples(st.just("delline"), st.integers(0, 2**16)),
    st.tuples(st.just("swaplines"), st.integers(0, 2**16), st.integers(0, 2**16)),
    META_OPS,
)


def apply_csv_ops(data: bytes, ops: list[tuple]) -> bytes:
    """Line, cell and metadata edits on a CSV written by :func:`write_csv`.

    Line 0 is the ``# fdi.flight {...}`` comment, line 1 the header (row 0 of the edits).
    """
    lines = data.split(b"\n")
    prefix = b"# fdi.flight "
    for op in ops:
        rows = len(lines) - 1  # header + data lines
        if rows < 1:
            break
        if op[0].startswith("meta"):
            if lines[0].startswith(prefix):
                lines[0] = prefix + edit_description(lines[0][len(prefix) :], op)
            continue
        r = 1 + op[1] % rows
        if op[0] == "cell":
            cells = lines[r].split(b",")
            cells[op[2] % len(cells)] = op[3].encode("utf-8", "surrogatepass")
            lines[r] = b",".join(cells)
        elif op[0] == "dupline":
            lines.insert(r, lines[r])
        elif op[0] == "delline":
            del lines[r]
        else:
            s = 1 + op[2] % rows
            lines[r], lines[s] = lines[s], lines[r]
    return b"\n".join(lines)


_COLUMN_KINDS = ["str", "textcell", "list", "int", "bool", "null", "timestamp", "dict"]
PARQUET_OPS = st.one_of(
    st.tuples(st.just("column"), st.integers(0, 63), st.sampled_from(_COLUMN_KINDS)),
    st.tuples(st.just("drop"), st.integers(0, 63)),
    st.tuples(st.just("rename"), st.integers(0, 63), st.text(max_size=4)),
    META_OPS,
)


def _column_of_kind(x: np.ndarray, kind: str) -> Any:
    """A float column ``x`` turned into a column of another type (or one bad cell)."""
    import pyarrow as pa

    n = len(x)
    if kind == "str":
        return pa.array([str(float(v)) for v in x])
    if kind == "textcell":
        return pa.array(["abc" if k == n // 2 else str(float(v)) for k, v in enumerate(x)])
    if kind == "list":
        return pa.array([[float(v), 1.0] for v in x])
    if kind == "int":
        return pa.array(np.round(x).astype(np.int64))
    if kind == "bool":
        return pa.array(x > np.median(x))
    if kind == "null":
        return pa.array([None if k == n // 2 else float(v) for k, v in enumerate(x)])
    if kind == "timestamp":
        return pa.array((x * 1e6).astype("datetime64[us]"))
    return pa.array([{"a": float(v)} for v in x])


def apply_parquet_ops(data: bytes, ops: list[tuple]) -> bytes:
    """Column and metadata edits on a Parquet file written by :func:`write_parquet`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(pa.BufferReader(data))
    original = {c: table.column(c).to_numpy() for c in table.column_names}
    key = b"fdi.flight"
    for op in ops:
        if op[0].startswith("meta"):
            meta = dict(table.schema.metadata or {})
            if key in meta:
                meta[key] = edit_description(meta[key], op)
                table = table.replace_schema_metadata(meta)
            continue
        if table.num_columns == 0:
            break
        i = op[1] % table.num_columns
        name = table.column_names[i]
        if op[0] == "drop":
            table = table.remove_column(i)
            continue
        if op[0] == "rename":
            names = list(table.column_names)
            names[i] = op[2]
            table = table.rename_columns(names)
            continue
        if name not in original:  # renamed: no float column to edit
            continue
        table = table.set_column(i, name, _column_of_kind(original[name], op[2]))
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


_N_OPS = st.integers(1, 4)


@st.composite
def binary_mutants(draw: Any, bases: list[bytes]) -> bytes:
    """A real log prefix after 1-4 byte mutations."""
    base = draw(st.sampled_from(bases))
    return apply_byte_ops(base, draw(st.lists(BYTE_OPS, min_size=1, max_size=4)))


@st.composite
def csv_mutants(draw: Any, bases: list[bytes]) -> bytes:
    """A toolkit CSV after 0-3 cell/line/metadata edits and 0-2 byte mutations (>= 1 in all)."""
    base = draw(st.sampled_from(bases))
    ops = draw(st.lists(CSV_OPS, min_size=0, max_size=3))
    byte_ops = draw(st.lists(BYTE_OPS, min_size=0 if ops else 1, max_size=2))
    return apply_byte_ops(apply_csv_ops(base, ops), byte_ops)


@st.composite
def parquet_mutants(draw: Any, bases: list[bytes]) -> bytes:
    """A toolkit Parquet file after 0-3 column/metadata edits and 0-2 byte mutations."""
    base = draw(st.sampled_from(bases))
    ops = draw(st.lists(PARQUET_OPS, min_size=0, max_size=3))
    byte_ops = draw(st.lists(BYTE_OPS, min_size=0 if ops else 1, max_size=2))
    return apply_byte_ops(apply_parquet_ops(base, ops) if ops else base, byte_ops)


# ----------------------------------------------------------------------------- base logs
def encode_crazyflie(n: int = 300, seed: int = 0) -> bytes:
    """A version-2 Crazyflie uSD log with one fixedFrequency event (README section 2)."""
    names = ["controller.r_roll", "controller.r_pitch", "controller.r_yaw",
             "controller.cmd_roll", "controller.cmd_pitch", "controller.cmd_yaw",
             "controller.cmd_thrust"]  # fmt: skip
    out = bytearray(b"\xbc") + struct.pack("<HH", 2, 1) + struct.pack("<H", 0xFFFF)
    out += b"fixedFrequency\x00" + struct.pack("<H", len(names) + 1)
    out += b"".join(f"{v}(f)".encode() + b"\x00" for v in names) + b"controller.ctr_yaw(h)\x00"
    rng = np.random.default_rng(seed)
    for k in range(n):
        vals = [*rng.normal(0, 0.5, 3), *rng.normal(0, 3000, 3), 36000.0 if k > 50 else 0.0]
        out += struct.pack("<HQ", 0xFFFF, 9_700_000 + 9_900 * k)
        out += struct.pack("<7fh", *vals, int(vals[5]))
    return bytes(out) + struct.pack("<I", zlib.crc32(bytes(out)))


def _shorten_crazyflie(buf: bytes, n_records: int) -> bytes:
    """The header and first records of a real uSD log, closed with a correct CRC-32."""
    from flightdata.logs._crazyflie import decode_usd

    log = decode_usd(buf, source="base")
    size = log.events[0].record_dtype(log.version).itemsize
    used = [e for e in log.events if len(log.data[e.name]["timestamp"])]
    assert all(e.record_dtype(log.version).itemsize == size for e in used)
    body = buf[: log.header_bytes + n_records * size]
    return body + struct.pack("<I", zlib.crc32(body))


def _synthetic_flight(seed: int = 0) -> Flight:
    rng = np.random.default_rng(seed)
    t = 2.0 + np.cumsum(rng.uniform(0.0095, 0.0105, TABLE_ROWS))
    return Flight(
        t, rng.normal(0, 0.3, (TABLE_ROWS, 3)), rng.uniform(1100, 1900, (TABLE_ROWS, 4)),
        y_names=["p", "q", "r"], u_names=["m1", "m2", "m3", "m4"],
        y_units=["rad/s"] * 3, u_units=["us"] * 4, label="healthy",
        meta={"name": "synthetic", "motor_channels": ["m1", "m2", "m3", "m4"]},
    )  # fmt: skip


@pytest.fixture(scope="module")
def real(request: pytest.FixtureRequest) -> Path | None:
    """../shared/data, or None when absent (the fallbacks run instead)."""
    try:
        return request.getfixturevalue("shared_data")
    except pytest.skip.Exception:
        return None


def _need(real: Path | None, fmt: str) -> Path:
    if real is None:
        pytest.skip(f"no real {fmt} logs (../shared/data absent) and no synthetic fallback")
    return real


@pytest.fixture(scope="module")
def tables(real: Path | None, tmp_path_factory: pytest.TempPathFactory) -> dict[str, list]:
    """Flights written by write_csv / write_parquet: from real logs, else synthetic."""
    if real is None:
        flights = [_synthetic_flight(0)]
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cf = read_log(real / "crazypad" / "normal" / "E8_log00.bin", label="healthy")
            df = read_log(real / "ardupilot-quad-props" / "hover" / "cut20mm_1.bin", label="cut")
        flights = [cf._take(slice(0, TABLE_ROWS)), df._take(slice(0, TABLE_ROWS))]
    d = tmp_path_factory.mktemp("tables")
    out: dict[str, list] = {"csv": [], "parquet": []}
    for k, f in enumerate(flights):
        out["csv"].append(write_csv(f, d / f"{k}.csv").read_bytes())
        out["parquet"].append(write_parquet(f, d / f"{k}.parquet").read_bytes())
    return out


def _bases(real: Path, paths: list[str]) -> list[bytes]:
    return [(real / p).read_bytes()[:PREFIX_BYTES] for p in paths]


@pytest.fixture(scope="module")
def mutant_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("mutants")


def _property(mutants: st.SearchStrategy, path: Path, n: int) -> None:
    @settings(max_examples=n, **_SETTINGS)
    @given(data=mutants)
    def prop(data: bytes) -> None:
        path.write_bytes(data)
        read_outcome(path)

    prop()


# ----------------------------------------------------------------------------- the tests
@pytest.mark.realdata
def test_fuzz_dataflash(real, mutant_dir):
    r = _need(real, "DataFlash")
    bases = _bases(r, ["ardupilot-quad-props/hover/good_1.bin",
                       "ardupilot-sitl-motor/hexa-plus/m3.bin"])  # fmt: skip
    assert all(read_outcome(_put(mutant_dir / "base.bin", b)) == "flight" for b in bases)
    _property(binary_mutants(bases), mutant_dir / "m.bin", EXAMPLES["dataflash"])


@pytest.mark.realdata
def test_fuzz_ulog(real, mutant_dir):
    r = _need(real, "ULog")
    bases = _bases(r, ["px4/vtol_excerpt.ulg", "px4/bench_quad_2016.ulg"])
    assert all(read_outcome(_put(mutant_dir / "base.ulg", b)) == "flight" for b in bases)
    _property(binary_mutants(bases), mutant_dir / "m.ulg", EXAMPLES["ulog"])


def test_fuzz_crazyflie(real, mutant_dir):
    if real is None:
        bases = [encode_crazyflie(300)]
    else:
        bases = [
            _shorten_crazyflie((real / p).read_bytes(), CRAZYFLIE_RECORDS)
            for p in ("crazypad/normal/E9_log00.bin", "crazypad/cut_m3_3mm/E8_log00.bin")
        ]
    assert all(read_outcome(_put(mutant_dir / "base.bin", b)) == "flight" for b in bases)
    _property(binary_mutants(bases), mutant_dir / "m.bin", EXAMPLES["crazyflie"])


def test_fuzz_csv(tables, mutant_dir):
    bases = tables["csv"]
    assert all(read_outcome(_put(mutant_dir / "base.csv", b)) == "flight" for b in bases)
    _property(csv_mutants(bases), mutant_dir / "m.csv", EXAMPLES["csv"])


def test_fuzz_parquet(tables, mutant_dir):
    bases = tables["parquet"]
    assert all(read_outcome(_put(mutant_dir / "base.parquet", b)) == "flight" for b in bases)
    _property(parquet_mutants(bases), mutant_dir / "m.parquet", EXAMPLES["parquet"])


def _put(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path
