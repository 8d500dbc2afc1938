"""Model files: JSON + npz round trip, schema version, tamper detection, no pickle."""

from __future__ import annotations

import json

import numpy as np
import pytest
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
    doc = json.loads(path.read_text())
    assert doc["schema_version"] == 1 and len(doc["arrays"]["sha256"]) == 64


def test_suffix_added(tmp_path, fitted):
    assert fitted[0].save(tmp_path / "model").name == "model.json"


def test_tampered_npz_is_caught(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    npz = path.with_suffix(".npz")
    with np.load(npz) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["A_"] = arrays["A_"] * 1.01
    np.savez(npz, **arrays)
    with pytest.raises(ModelFileError, match="SHA-256"):
        VARX.load(path)


def test_wrong_schema_version(tmp_path, fitted):
    path = fitted[0].save(tmp_path / "m.json")
    doc = json.loads(path.read_text())
    doc["schema_version"] = 99
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="schema version 99.*reads version 1"):
        VARX.load(path)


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
    with pytest.raises(ModelFileError, match="keep the .json and .npz"):
        VARX.load(path)


def test_save_unfitted_or_bad_folder(tmp_path, fitted):
    with pytest.raises(AttributeError, match="not fitted"):
        VARX(1).save(tmp_path / "m.json")
    with pytest.raises(ModelFileError, match="does not exist"):
        fitted[0].save(tmp_path / "nope" / "m.json")
