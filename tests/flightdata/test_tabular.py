"""CSV and Parquet written by the toolkit, then edited: every damage is a FlightDataError
naming the file and the column, row or metadata key (issue 15, item 1)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from flightdata import FDIWarning, Flight, FlightDataError, read_log, write_csv, write_parquet


@pytest.fixture
def flight():
    t = 5.0 + 0.01 * np.arange(20)
    rng = np.random.default_rng(3)
    return Flight(
        t, rng.normal(size=(20, 2)), rng.uniform(1000, 2000, (20, 2)),
        y_names=["p", "q"], u_names=["m1", "m2"], y_units=["rad/s"] * 2, u_units=["us"] * 2,
        label="healthy", meta={"name": "edited"},
    )  # fmt: skip


def _csv_lines(flight, tmp_path):
    path = write_csv(flight, tmp_path / "f.csv")
    return path, path.read_bytes().split(b"\n")


def _edit_cell(lines, row, col, text):
    """row 1 is the first data row (line 3 of the file: metadata, header, data)."""
    cells = lines[1 + row].split(b",")
    cells[col] = text
    lines[1 + row] = b",".join(cells)


@pytest.mark.parametrize(
    ("row", "col", "text", "match"),
    [
        (3, 2, b"abc", r"column 'q' holds 'abc' in data row 3 \(line 5\), which is not a number"),
        (1, 0, b"12:00:01", r"column 't' holds '12:00:01' in data row 1 .*not a clock time"),
        (7, 1, b"1\x002", r"column 'p' holds '1\\x002' in data row 7 \(line 9\)"),
        (2, 3, b'"[1, 2]"', r"column 'm1' holds '\[1, 2\]' in data row 2"),
        (20, 4, b"True", r"column 'm2' holds 'True' in data row 20 \(line 22\)"),
    ],
)
def test_edited_csv_cell_names_file_column_row_and_line(flight, tmp_path, row, col, text, match):
    path, lines = _csv_lines(flight, tmp_path)
    _edit_cell(lines, row, col, text)
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(FlightDataError, match=rf"CSV file '.*f\.csv': {match}"):
        read_log(path)


@pytest.mark.parametrize(
    ("description", "match"),
    [
        (b'{"schema":1,"y_names":7}', r"key 'y_names' must be a list of channel names.*got 7"),
        (b"{not json", r"is not valid JSON \(Expecting property name"),
        (b'{"schema":1,"y_names":["p"],"label":"\xe9"}', r"UTF-8 text \(byte 37 of it is 0xe9"),
        (b"[]", r"must be a JSON object, got list"),
        (b'{"schema":2,"y_names":["p"]}', r"key 'schema' must be 1 .*got 2"),
        (b'{"schema":1,"y_names":["p","q"],"u_names":["m1"],"y_units":"rad/s"}',
         r"key 'y_units' must be a list of 2 unit strings"),
        (b'{"schema":1,"y_names":["p","q"],"fs":-1}', r"key 'fs' must be a positive sample"),
        (b'{"schema":1,"y_names":["p","q"],"meta":[1]}', r"key 'meta' must be a JSON object"),
        (b'{"schema":1,"y_names":["p","q"],"label":5}', r"key 'label' must be a string"),
        (b'{"schema":1,"y_names":["p","t"]}', r"key 'y_names' must be channel names distinct"),
        (b'{"schema":1,"y_names":["nope"]}', r"has no column\(s\) \['nope'\], which its "),
    ],
)  # fmt: skip
def test_damaged_csv_metadata_names_the_key(flight, tmp_path, description, match):
    path, lines = _csv_lines(flight, tmp_path)
    lines[0] = b"# fdi.flight " + description
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(FlightDataError, match=rf"CSV file '.*f\.csv'.*{match}") as info:
        read_log(path)
    assert "read_log(path, y=[...], u=[...])" in str(info.value)  # what to do


def test_damaged_metadata_with_named_columns_warns_and_reads(flight, tmp_path):
    path, lines = _csv_lines(flight, tmp_path)
    lines[0] = b"# fdi.flight {not json"
    path.write_bytes(b"\n".join(lines))
    with pytest.warns(FDIWarning, match="not valid JSON.*its meta is not used"):
        f = read_log(path, y=["p", "q"], u=["m1"])
    np.testing.assert_array_equal(f.y, flight.y)
    np.testing.assert_array_equal(f.u, flight.u[:, :1])


def test_csv_not_utf8_gives_the_line(flight, tmp_path):
    path, lines = _csv_lines(flight, tmp_path)
    _edit_cell(lines, 4, 1, b"0.5\xff")
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(FlightDataError, match=r"f\.csv' is not UTF-8 text: byte 0xff on line 6"):
        read_log(path)


def test_csv_timestamps_out_of_order_name_the_file(flight, tmp_path):
    path, lines = _csv_lines(flight, tmp_path)
    lines[4], lines[5] = lines[5], lines[4]
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(FlightDataError, match=r"CSV file '.*f\.csv': t .*strictly increasing"):
        read_log(path)


def test_csv_header_edited_names_the_missing_column(flight, tmp_path):
    path, lines = _csv_lines(flight, tmp_path)
    lines[1] = lines[1].replace(b"m2", b"m9")
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(FlightDataError, match=r"has no column\(s\) \['m2'\].*\['m1', 'm9'"):
        read_log(path)


# ----------------------------------------------------------------------------- Parquet
def _rewrite(path, table):
    pq.write_table(table, path)
    return path


@pytest.mark.parametrize(
    ("column", "make", "match"),
    [
        ("q", lambda x: pa.array([str(v) for v in x]), r"column 'q' holds string values"),
        ("m1", lambda x: pa.array([[v, 1.0] for v in x]), r"column 'm1' holds list<.*> values"),
        ("t", lambda x: pa.array((x * 1e6).astype("datetime64[us]")),
         r"column 't' holds timestamp\[us\] values, not numbers \(the time column"),
        ("p", lambda x: pa.array(x > 0), r"column 'p' holds bool values"),
    ],
)  # fmt: skip
def test_parquet_column_of_another_type_names_column_and_type(flight, tmp_path, column, make,
                                                              match):  # fmt: skip
    path = write_parquet(flight, tmp_path / "f.parquet")
    table = pq.read_table(path)
    i = table.column_names.index(column)
    table = table.set_column(i, column, make(table.column(i).to_numpy()))
    _rewrite(path, table)
    with pytest.raises(FlightDataError, match=rf"Parquet file '.*f\.parquet': {match}"):
        read_log(path)


@pytest.mark.parametrize(
    ("description", "match"),
    [
        (b'{"schema":1,"y_names":7}', r"key 'y_names' must be a list of channel names"),
        (b"{not json", r"is not valid JSON"),
        (b'\xff\xfe{"schema":1}', r"is not UTF-8 text \(byte 0 of it is 0xff\)"),
    ],
)
def test_damaged_parquet_metadata_names_the_key(flight, tmp_path, description, match):
    path = write_parquet(flight, tmp_path / "f.parquet")
    table = pq.read_table(path)
    meta = dict(table.schema.metadata)
    meta[b"fdi.flight"] = description
    _rewrite(path, table.replace_schema_metadata(meta))
    with pytest.raises(FlightDataError, match=rf"Parquet file '.*f\.parquet'.*{match}"):
        read_log(path)


def test_parquet_pandas_metadata_damaged_is_not_needed(flight, tmp_path):
    """pyarrow's own 'pandas' schema entry is ignored: a damaged one does not matter."""
    path = write_parquet(flight, tmp_path / "f.parquet")
    table = pq.read_table(path)
    meta = dict(table.schema.metadata)
    meta[b"pandas"] = b"\xff{broken"
    _rewrite(path, table.replace_schema_metadata(meta))
    f = read_log(path)
    np.testing.assert_array_equal(f.y, flight.y)
    assert f.meta == flight.meta and f.y_units == flight.y_units


def test_round_trip_still_exact_with_events(tmp_path):
    """The checks keep the exact round trip, events included (Flight.events)."""
    t = np.arange(10) * 0.1
    events = [{"time": 0.3, "kind": "message", "name": "info", "text": "hello"}]
    f = Flight(t, np.ones((10, 1)), None, y_names=["p"], label="x", meta={"k": [1]}, events=events)
    for writer, name in ((write_csv, "f.csv"), (write_parquet, "f.parquet")):
        g = read_log(writer(f, tmp_path / name))
        assert g.meta == f.meta and g.label == "x" and g.events.equals(f.events)
    desc = json.loads((tmp_path / "f.csv").read_text().splitlines()[0][len("# fdi.flight ") :])
    assert desc["schema"] == 1


def test_csv_without_metadata_unchanged(tmp_path):
    """A foreign CSV: only the checks on cells apply."""
    p = tmp_path / "foreign.csv"
    p.write_text("time,gx,m\n0.0,0.1,1000\n0.1,0.2,oops\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(FlightDataError, match=r"column 'm' holds 'oops' in data row 2 "):
            read_log(p, y=["gx"], u=["m"], time="time")
