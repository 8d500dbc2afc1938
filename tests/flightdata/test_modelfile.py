"""The one model-file format: layout, whole-file integrity, references, no pickle, specs."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from _modelfile_helpers import edit_json, plant_pickle, read_doc

from flightdata import ModelFileError
from flightdata._modelfile import (
    SCHEMAS,
    Int,
    Labels,
    Names,
    Real,
    Str,
    canonical_json,
    read_model,
    seal,
    write_model,
)

SCHEMA = "multirotor-fdi/tsnn"
BODY = {"order": 2, "rate": 200.0, "names": ["p", "q"], "nested": {"a": 1, "b": [1, 2]}}


@pytest.fixture
def saved(tmp_path):
    arrays = {"W": np.arange(6.0).reshape(2, 3), "h": np.array([1.0, np.nan])}
    return write_model(tmp_path / "m.json", SCHEMA, BODY, arrays=arrays)


def test_layout_and_hashes_are_what_the_docs_say(saved):
    doc = read_doc(saved)
    assert sorted(doc) == ["body", "files", "integrity", "schema", "schema_version"]
    assert doc["schema"] == SCHEMA and doc["schema_version"] == SCHEMAS[SCHEMA][0]
    npz = saved.with_suffix(".npz")
    assert doc["files"] == {
        "arrays": {"name": "m.npz", "sha256": hashlib.sha256(npz.read_bytes()).hexdigest()}
    }
    # manifest: SHA-256 of the canonical JSON of everything but integrity.sha256
    rest = {**doc, "integrity": {"fields": doc["integrity"]["fields"]}}
    canon = json.dumps(rest, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    assert canonical_json(rest) == canon.encode()
    assert doc["integrity"]["sha256"] == hashlib.sha256(canon.encode()).hexdigest()
    assert sorted(doc["integrity"]["fields"]) == ["names", "nested.a", "nested.b", "order", "rate"]
    # whitespace does not matter, values do
    saved.write_text(json.dumps(doc, indent=8))
    mf = read_model(saved, SCHEMA, arrays=True)
    assert mf.body == BODY


def test_round_trip_of_arrays_is_exact(saved):
    mf = read_model(saved, SCHEMA, arrays=True)
    a = mf.arrays({"W": (2, None), "h": (2,)}, nonfinite=("h",))
    np.testing.assert_array_equal(a["W"], np.arange(6.0).reshape(2, 3))
    assert np.isnan(a["h"][1]) and a["W"].dtype == np.float64


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d["body"].__setitem__("rate", 100.0), "rate"),
        (lambda d: d["body"]["names"].reverse(), "names"),
        (lambda d: d["body"]["nested"].__setitem__("a", 2), "nested.a"),
        (lambda d: d["body"].__setitem__("extra", 1), "extra"),
    ],
)
def test_any_edited_value_is_refused_naming_the_field(saved, change, field):
    edit_json(saved, change)
    with pytest.raises(ModelFileError, match=rf"m\.json.*\['{field}'\].*re-save"):
        read_model(saved, SCHEMA, arrays=True)


def test_edited_file_list_or_hash_record_is_refused(saved):
    edit_json(saved, lambda d: d["files"]["arrays"].__setitem__("sha256", "0" * 64))
    with pytest.raises(ModelFileError, match="manifest SHA-256"):
        read_model(saved, SCHEMA, arrays=True)


def test_edited_array_file_is_refused(saved):
    npz = saved.with_suffix(".npz")
    data = bytearray(npz.read_bytes())
    data[len(data) // 2] ^= 0xFF
    npz.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match=r"'arrays' file .*m\.npz.* has SHA-256"):
        read_model(saved, SCHEMA, arrays=True)


@pytest.mark.parametrize(
    "name", ["../m.npz", "/etc/passwd", "sub/m.npz", "..", "", "C:\\x.npz", 7, None]
)
def test_references_outside_the_folder_are_refused_before_opening(saved, name, monkeypatch):
    edit_json(saved, lambda d: d["files"]["arrays"].__setitem__("name", name), rehash_all=True)
    opened = []
    real = type(saved).read_bytes

    def spy(self):
        opened.append(str(self))
        return real(self)

    monkeypatch.setattr(type(saved), "read_bytes", spy)
    with pytest.raises(ModelFileError, match="only a plain file name in the same folder"):
        read_model(saved, SCHEMA, arrays=True)
    assert opened == [str(saved)]  # only the JSON itself was read


def test_link_out_of_the_folder_is_refused(tmp_path):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    inner = tmp_path / "model"
    inner.mkdir()
    path = write_model(inner / "m.json", SCHEMA, BODY, arrays={"W": np.zeros(2)})
    npz = path.with_suffix(".npz")
    (outside / "m.npz").write_bytes(npz.read_bytes())
    npz.unlink()
    npz.symlink_to(outside / "m.npz")
    with pytest.raises(ModelFileError, match="link out of its folder"):
        read_model(path, SCHEMA, arrays=True)


def test_pickle_in_place_of_npz_is_refused_and_never_run(saved, tmp_path):
    marker = tmp_path / "PICKLE_RAN"
    plant_pickle(saved.with_suffix(".npz"), marker)
    edit_json(saved, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="not a readable .npz.*pickles are never loaded"):
        read_model(saved, SCHEMA, arrays=True)
    assert not marker.exists()


def test_truncated_npz_and_non_numeric_arrays_are_refused(tmp_path, saved):
    npz = saved.with_suffix(".npz")
    npz.write_bytes(npz.read_bytes()[:100])
    edit_json(saved, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="not a readable .npz"):
        read_model(saved, SCHEMA, arrays=True)
    path = write_model(tmp_path / "s.json", SCHEMA, BODY, arrays={"s": np.array(["a", "b"])})
    with pytest.raises(ModelFileError, match=r"non-numeric array\(s\) \['s'\]"):
        read_model(path, SCHEMA, arrays=True)


def test_unknown_missing_and_misshapen_arrays_are_named(saved):
    mf = read_model(saved, SCHEMA, arrays=True)
    with pytest.raises(ModelFileError, match=r"lacks the array\(s\) \['V'\]"):
        mf.arrays({"W": (2, 3), "h": (2,), "V": (1,)}, nonfinite=("h",))
    with pytest.raises(ModelFileError, match=r"unknown array\(s\) \['h'\]"):
        mf.arrays({"W": (2, 3)})
    with pytest.raises(
        ModelFileError, match=r"'W' in 'm.npz' has shape \(2, 3\), expected \(3, 2\)"
    ):
        mf.arrays({"W": (3, 2), "h": (2,)}, nonfinite=("h",))
    with pytest.raises(ModelFileError, match=r"'h' .* non-finite value \(nan\) at index \(1,\)"):
        mf.arrays({"W": (2, 3), "h": (2,)})


def test_field_specs_name_missing_unknown_and_bad_values(saved):
    mf = read_model(saved, SCHEMA, arrays=True)
    spec = {"order": Int(1), "rate": Real(positive=True), "names": Names(), "nested": {}}
    with pytest.raises(ModelFileError, match=r"'nested' has unknown key\(s\) \['a', 'b'\]"):
        mf.fields(spec)
    spec["nested"] = {"a": Int(0), "b": Names(), "c": Int(0)}
    with pytest.raises(ModelFileError, match=r"'nested' lacks the key\(s\) \['c'\]"):
        mf.fields(spec)
    spec["nested"] = {"a": Int(0), "b": Names()}
    with pytest.raises(ModelFileError, match=r"field 'nested.b' must be a list of distinct"):
        mf.fields(spec)
    spec["nested"]["b"] = Labels()
    assert mf.fields(spec)["nested"] == {"a": 1, "b": [1, 2]}
    spec["order"] = Int(3)
    with pytest.raises(ModelFileError, match=r"field 'order' must be an integer >= 3, got 2"):
        mf.fields(spec)


@pytest.mark.parametrize(
    ("field", "value", "ok"),
    [
        (Int(0), "two", False),
        (Int(0), True, False),
        (Int(0), 2.0, False),
        (Real(), "NaN", False),
        (Real(finite=False), "NaN", True),
        (Real(), None, False),
        (Real(none=True), None, True),
        (Real(positive=True), 0.0, False),
        (Str(("c", "n")), "x", False),
        (Names(), ["a", "a"], False),
        (Names(length=2), ["a"], False),
        (Labels(), ["b", "a"], False),
        (Labels(), ["a"], False),
        (Labels(), ["a", 1], False),
        (Labels(first="healthy"), ["healthy", "front", "back"], False),
        (Labels(first="healthy"), ["healthy", "back", "front"], True),
    ],
)
def test_field_kinds(saved, field, value, ok):
    mf = read_model(saved, SCHEMA, arrays=True)
    if ok:
        field.check(value, "x")
        return
    with pytest.raises(ModelFileError, match="field 'x' must be"):
        mf.fields({"x": field}, {"x": value})


def test_non_finite_floats_are_stored_as_strings_and_json_stays_standard(tmp_path):
    path = write_model(tmp_path / "n.json", SCHEMA, {"a": float("nan"), "b": -float("inf")})
    text = path.read_text()
    assert "NaN" in text and json.loads(text)["body"] == {"a": "NaN", "b": "-Infinity"}
    mf = read_model(path, SCHEMA)
    got = mf.fields({"a": Real(finite=False), "b": Real(finite=False)})
    assert np.isnan(got["a"]) and got["b"] == -np.inf


def test_json_damage_duplicates_and_nan_constants(saved):
    saved.write_text(saved.read_text()[:40])
    with pytest.raises(ModelFileError, match="not valid JSON"):
        read_model(saved, SCHEMA)
    saved.write_text('{"schema": 1, "schema": 2}')
    with pytest.raises(ModelFileError, match="duplicate key"):
        read_model(saved, SCHEMA)
    saved.write_text('{"schema": NaN}')
    with pytest.raises(ModelFileError, match="non-standard JSON constant NaN"):
        read_model(saved, SCHEMA)
    saved.write_bytes(b'{"schema": "\xff"}')
    with pytest.raises(ModelFileError, match="not valid JSON"):
        read_model(saved, SCHEMA)
    saved.write_text("[1, 2]")
    with pytest.raises(ModelFileError, match="holds a JSON list"):
        read_model(saved, SCHEMA)


def test_schema_and_version_messages(saved, tmp_path):
    with pytest.raises(ModelFileError, match="holds a 'multirotor-fdi/tsnn' model.*classify.TSNN"):
        read_model(saved, "multirotor-fdi/varx", arrays=True)
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"schema": "multirotor-fdi/tsnn", "schema_version": 1}))
    with pytest.raises(ModelFileError, match="saved by an older version.*re-save"):
        read_model(old, SCHEMA)
    old.write_text(json.dumps({"model": "BPNet", "schema": 1, "params": {}}))
    with pytest.raises(ModelFileError, match="saved by an older version"):
        read_model(old, "multirotor-fdi/bpnet")
    edit_json(saved, lambda d: d.__setitem__("schema_version", 99), rehash_all=True)
    with pytest.raises(ModelFileError, match="schema version 99, this version .* reads version 2"):
        read_model(saved, SCHEMA, arrays=True)
    old.write_text('{"hello": 1}')
    with pytest.raises(ModelFileError, match="not a multirotor-fdi model file"):
        read_model(old, SCHEMA)
    with pytest.raises(ModelFileError, match="does not exist"):
        read_model(tmp_path / "missing.json", SCHEMA)


def test_missing_integrity_or_top_level_keys(saved):
    edit_json(saved, lambda d: d.pop("integrity"))
    with pytest.raises(ModelFileError, match=r"lacks the key\(s\) \['integrity'\]"):
        read_model(saved, SCHEMA, arrays=True)


class _Part:
    def save(self, path):
        return write_model(path, SCHEMA, BODY, arrays={"W": np.ones(3)})


def test_parts_are_checked_and_the_json_is_written_last(tmp_path):
    child = tmp_path / "d.net.json"
    path = write_model(
        tmp_path / "d.json",
        "multirotor-fdi/tsnn-detector",
        {"k": 1},
        parts={"classifier": (child, _Part())},
    )
    mf = read_model(path, "multirotor-fdi/tsnn-detector", parts=("classifier",))
    assert mf.parts == {"classifier": child}
    assert path.stat().st_mtime_ns >= child.stat().st_mtime_ns
    # the part changed after the parent was saved: refused, naming the part
    child.write_text(child.read_text() + " ")
    with pytest.raises(ModelFileError, match=r"'classifier' file .*d\.net\.json.* SHA-256"):
        read_model(path, "multirotor-fdi/tsnn-detector", parts=("classifier",))
    with pytest.raises(ModelFileError, match=r"names the files \['classifier'\], expected"):
        read_model(path, "multirotor-fdi/tsnn-detector")


def test_unstorable_body_fails_before_any_file_is_written(tmp_path):
    with pytest.raises(TypeError, match="body.x is an array"):
        write_model(
            tmp_path / "d.json",
            "multirotor-fdi/tsnn-detector",
            {"x": np.zeros(2)},
            parts={"classifier": (tmp_path / "d.net.json", _Part())},
        )
    assert list(tmp_path.iterdir()) == []


def test_save_to_a_missing_folder_and_suffix(tmp_path):
    with pytest.raises(ModelFileError, match="does not exist; create it first"):
        write_model(tmp_path / "no" / "m.json", SCHEMA, BODY)
    assert write_model(tmp_path / "model", SCHEMA, BODY).name == "model.json"
    assert not list(tmp_path.glob(".*"))  # no temporary files left


def test_seal_is_deterministic():
    doc = {"schema": SCHEMA, "schema_version": 2, "body": BODY, "files": {}}
    assert seal(doc) == seal(json.loads(json.dumps(doc)))


def test_no_pickle_path_in_the_package_code():
    """Every np.load refuses pickles, nothing calls torch.load or imports pickle."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    bad = []
    for pkg in ("flightdata", "sysid", "classify", "detect", "reports"):
        for path in (root / pkg).rglob("*.py"):
            for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                code = line.split("#")[0]
                if code.lstrip().startswith(">>>"):
                    continue
                if re.search(r"\bnp\.load\(", code) and "allow_pickle=False" not in code:
                    bad.append(f"{path.relative_to(root)}:{i}")
                if re.search(r"\btorch\.load\(|^\s*(import|from) (c?pickle|dill)\b", code):
                    bad.append(f"{path.relative_to(root)}:{i}")
                # joblib only for its worker pool (the runner's n_jobs), never load/dump
                if re.search(r"^\s*import joblib|^\s*from joblib\b.*\b(load|dump)\b", code):
                    bad.append(f"{path.relative_to(root)}:{i}")
                if re.search(r"\bjoblib\.(load|dump)\(", code):
                    bad.append(f"{path.relative_to(root)}:{i}")
    assert bad == []
