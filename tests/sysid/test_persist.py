"""VARX model files: JSON + npz round trip, whole-file integrity, validation, no pickle."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _modelfile_helpers import edit_arrays, edit_json, plant_pickle, read_doc
from threadpoolctl import threadpool_limits

from flightdata import Flight
from sysid import VARX, ModelFileError, load_model
from sysid._persist import _ARRAYS, _SCALARS


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """One BLAS thread: the CI machine is shared, and threaded BLAS there is slower."""
    with threadpool_limits(1):
        yield


@pytest.fixture(scope="module")
def fitted():
    rng = np.random.default_rng(0)
    N = 400
    u = rng.standard_normal((N, 2))
    y = np.zeros((N, 2))
    for t in range(1, N):
        y[t] = 0.4 * y[t - 1] + 0.3 * u[t - 1] + 0.1 * rng.standard_normal(2)
    f = Flight(np.arange(N) / 50.0, y, u, y_names=["p", "q"], u_names=["m1", "m2"])
    return VARX(2, 2, 1, trend="c").fit(f, method="wls"), f


def test_round_trip_equals_original(tmp_path, fitted):
    model, f = fitted
    path = model.save(tmp_path / "healthy.json")
    assert path.name == "healthy.json" and (tmp_path / "healthy.npz").is_file()
    back = VARX.load(path)
    assert back.get_params() == model.get_params()
    for k in _ARRAYS:
        np.testing.assert_array_equal(getattr(back, k), getattr(model, k))
    for k in _SCALARS:
        assert getattr(back, k) == getattr(model, k), k
    np.testing.assert_array_equal(back.residuals(f), model.residuals(f))
    assert back.summary() == model.summary()
    assert isinstance(load_model(path), VARX)


def test_npz_loads_without_pickle(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    with np.load(path.with_suffix(".npz"), allow_pickle=False) as z:
        assert set(z.files) == set(_ARRAYS)
    doc = read_doc(path)
    assert doc["schema"] == "multirotor-fdi/varx" and doc["schema_version"] == 2
    assert len(doc["files"]["arrays"]["sha256"]) == 64 and len(doc["integrity"]["sha256"]) == 64


def test_suffix_added(tmp_path, fitted):
    assert fitted[0].save(tmp_path / "model").name == "model.json"


def test_tampered_npz_is_caught(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    edit_arrays(path, lambda a: a.__setitem__("A_", a["A_"] * 1.01), rehash_all=False)
    with pytest.raises(ModelFileError, match="SHA-256"):
        VARX.load(path)


# Issue 15, item 3. Each case loaded silently or raised a raw exception before the one
# model-file format (measured on the previous layout; see docs/model-files.md).
@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d["body"]["fitted"].__setitem__("fs_", 100.0), "fitted.fs_"),
        (lambda d: d["body"]["fitted"].__setitem__("bic_", -99.0), "fitted.bic_"),
        (lambda d: d["body"]["fitted"]["u_names_"].reverse(), "fitted.u_names_"),
        (lambda d: d["body"]["params"].__setitem__("na", 3), "params.na"),
        (lambda d: d["body"]["params"].__setitem__("na", "two"), "params.na"),
    ],
)
def test_edited_json_value_is_refused_naming_it(tmp_path, fitted, change, field):
    path = fitted[0].save(tmp_path / "m.json")
    edit_json(path, change)
    with pytest.raises(ModelFileError, match=rf"m\.json.*\['{field}'\].*re-save"):
        VARX.load(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        # na 2 -> 3 with every hash recomputed: the arrays no longer fit the order
        (
            lambda d: d["body"]["params"].__setitem__("na", 3),
            r"'fitted.n_params_' is 18, but na=3.* give 22",
        ),
        (
            lambda d: d["body"]["params"].__setitem__("na", "two"),
            r"field 'params.na' must be an integer >= 0, got 'two'",
        ),
        (
            lambda d: d["body"]["params"].__setitem__("trend", "x"),
            r"field 'params.trend' must be one of \['c', 'n'\], got 'x'",
        ),
        (
            lambda d: d["body"]["fitted"].__setitem__("zzz_", 1),
            r"'fitted' has unknown key\(s\) \['zzz_'\]",
        ),
        (
            lambda d: d["body"]["params"].pop("trend"),
            r"'params' lacks the key\(s\) \['trend'\]",
        ),
        (lambda d: d["body"].pop("params"), r"'body' lacks the key\(s\) \['params'\]"),
        (
            lambda d: d["body"]["fitted"]["u_names_"].append("m1"),
            r"field 'fitted.u_names_' must be a list of distinct strings",
        ),
        (
            lambda d: d["body"]["fitted"].__setitem__("fs_", -5.0),
            r"'fitted.fs_' must be a positive rate or NaN",
        ),
    ],
)
def test_edited_and_rehashed_values_are_validated(tmp_path, fitted, change, message):
    path = fitted[0].save(tmp_path / "m.json")
    edit_json(path, change, rehash_all=True)
    with pytest.raises(ModelFileError, match=message):
        VARX.load(path)


def test_wrong_shape_array_with_updated_hash(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    edit_arrays(path, lambda a: a.__setitem__("A_", a["A_"][:1]))
    with pytest.raises(ModelFileError, match=r"'A_' in 'm.npz' has shape \(1, 2, 2\), expected"):
        VARX.load(path)


def test_nan_coefficient_with_updated_hash(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    edit_arrays(path, lambda a: a["B_"].__setitem__((1, 0, 1), np.nan))
    with pytest.raises(ModelFileError, match=r"'B_' in 'm.npz' has a non-finite value \(nan\)"):
        VARX.load(path)


@pytest.mark.parametrize("name", ["../m.npz", "/etc/passwd"])
def test_array_reference_outside_the_folder(tmp_path, fitted, name):
    inner = tmp_path / "model"
    inner.mkdir()
    path = fitted[0].save(inner / "m.json")
    (tmp_path / "m.npz").write_bytes(path.with_suffix(".npz").read_bytes())
    edit_json(path, lambda d: d["files"]["arrays"].__setitem__("name", name), rehash_all=True)
    with pytest.raises(ModelFileError, match="only a plain file name.*was not opened"):
        VARX.load(path)


def test_pickle_in_place_of_npz(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    plant_pickle(path.with_suffix(".npz"), tmp_path / "PICKLE_RAN")
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="pickles are never loaded"):
        VARX.load(path)
    assert not (tmp_path / "PICKLE_RAN").exists()


def test_plain_var_and_unknown_rate_round_trip(tmp_path):
    """nb = 0 (empty B_) and fs_ = NaN (fitted on arrays) survive exactly."""
    rng = np.random.default_rng(1)
    y = rng.standard_normal((300, 3))
    model = VARX(2).fit(y)
    back = VARX.load(model.save(tmp_path / "var.json"))
    assert back.B_.shape == (0, 3, 0) and np.isnan(back.fs_)
    np.testing.assert_array_equal(back.residuals(y), model.residuals(y))


def test_wrong_schema_version(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    edit_json(path, lambda d: d.__setitem__("schema_version", 99), rehash_all=True)
    with pytest.raises(ModelFileError, match="schema version 99.*reads version 2"):
        VARX.load(path)


def test_file_of_the_previous_layout_is_refused(tmp_path):
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"schema": "multirotor-fdi/varx", "schema_version": 1}))
    with pytest.raises(ModelFileError, match="saved by an older version.*VARX.save"):
        VARX.load(old)


def test_not_a_model_file(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"hello": 1}')
    with pytest.raises(ModelFileError, match="schema"):
        VARX.load(p)
    p.write_text("not json")
    with pytest.raises(ModelFileError, match="not valid JSON"):
        VARX.load(p)
    with pytest.raises(ModelFileError, match="does not exist"):
        VARX.load(tmp_path / "missing.json")


def test_missing_npz(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    path.with_suffix(".npz").unlink()
    with pytest.raises(ModelFileError, match="keep the files of a model together"):
        VARX.load(path)


def test_save_unfitted_or_bad_folder(tmp_path, fitted):
    with pytest.raises(AttributeError, match="not fitted"):
        VARX(1).save(tmp_path / "m.json")
    with pytest.raises(ModelFileError, match="does not exist"):
        fitted[0].save(tmp_path / "nope" / "m.json")
