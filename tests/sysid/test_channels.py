"""VARX.check_flight: a model matches flights by channel name and refuses other aircraft.

Each refusal is compared with the one difference it must name; the reorder is compared
with Flight.select of the model's channels (an independent path to the same arrays).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from flightdata import Flight, FlightDataError
from flightdata._modelfile import seal
from sysid import VARX, check_flight

Y = ["RATE.R", "RATE.P", "RATE.Y"]
U = ["RCOU.C1", "RCOU.C2", "RCOU.C3", "RCOU.C4"]


def _flight(seed: int, *, fs: float = 10.0, y=Y, u=U, units=True, meta=None, N=400) -> Flight:
    rng = np.random.default_rng(seed)
    uu = rng.standard_normal((N, len(u)))
    yy = np.zeros((N, len(y)))
    for t in range(1, N):
        yy[t] = 0.5 * yy[t - 1] + 0.2 * uu[t - 1].sum() + 0.1 * rng.standard_normal(len(y))
    kw = {"y_units": ["deg/s"] * len(y), "u_units": ["us"] * len(u)} if units else {}
    return Flight(
        np.arange(N) / fs,
        yy,
        uu,
        y_names=y,
        u_names=u,
        meta={"name": f"ardupilot-{seed}.bin", **(meta or {})},
        fs=fs,
        **kw,
    )


@pytest.fixture(scope="module")
def model():
    meta = {"frame": "Frame: QUAD/X", "rc_range": [1000, 2000]}
    return VARX(2, 2).fit([_flight(s, meta=meta) for s in (1, 2)])


def test_model_records_what_it_was_fitted_on(model):
    assert model.y_names_ == Y and model.u_names_ == U and model.fs_ == pytest.approx(10.0)
    assert model.y_units_ == ["deg/s"] * 3 and model.u_units_ == ["us"] * 4
    assert model.fitted_on_["airframe"] == "Frame: QUAD/X"
    assert model.fitted_on_["inputs_normalised"] is False
    assert model.fitted_on_["input_normalisation"] is None
    assert model.fitted_on_["flights"] == ["ardupilot-1.bin", "ardupilot-2.bin"]
    assert VARX(1).fit(np.zeros((50, 2)) + np.arange(100).reshape(50, 2) % 7).y_units_ == ["", ""]


def test_matching_flight_is_returned_as_it_is(model):
    f = _flight(3)
    assert model.check_flight(f) is f
    w = f.window_array(2.0)
    assert model.check_flight(w) is w


def test_permutation_is_reordered_by_name(model):
    f = _flight(3)
    perm = f.select(y=Y[::-1], u=[U[2], U[0], U[3], U[1]])
    back = model.check_flight(perm)
    assert back.y_names == Y and back.u_names == U
    np.testing.assert_array_equal(back.y, f.y)
    np.testing.assert_array_equal(back.u, f.u)
    np.testing.assert_array_equal(model.residuals(back), model.residuals(f))
    wb = model.check_flight(perm.window_array(2.0))
    np.testing.assert_array_equal(wb.u, f.window_array(2.0).u)


def test_crazypad_channels_are_refused_with_one_line(model):
    cf = _flight(
        4,
        y=["controller.r_roll", "controller.r_pitch", "controller.r_yaw"],
        u=["controller.cmd_roll", "controller.cmd_pitch", "controller.cmd_yaw", "m4"],
    )
    with pytest.raises(FlightDataError) as exc:
        model.check_flight(cf)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg == (
        "model fitted on 3 outputs y = [RATE.R, RATE.P, RATE.Y] at 10 Hz; flight "
        "'ardupilot-4.bin' has 3 outputs y = [controller.r_roll, controller.r_pitch, "
        "controller.r_yaw]: refit the model on this aircraft or map channels with channel_map="
    )
    assert msg.endswith("map channels with channel_map=")


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"u": U[:3]}, "another motor count"),
        ({"u": [*U, "RCOU.C5", "RCOU.C6"]}, "another motor count"),
        ({"u": [*U[:3], "RCOU.C9"]}, "no channel [RCOU.C4]"),
        ({"fs": 9.0}, "is sampled at 9 Hz"),
        ({"meta": {"input_normalisation": {"schema": 1}}}, "model fitted on raw inputs"),
        ({"meta": {"frame": "Frame: HEXA/X"}}, "airframe"),
    ],
)
def test_each_difference_is_named(model, change, needle):
    with pytest.raises(FlightDataError) as exc:
        model.check_flight(_flight(5, **change))
    assert needle in str(exc.value)


def test_other_units_are_refused_unknown_units_are_not(model):
    f = _flight(6)
    rad = f.replace(y_units=["rad/s"] * 3)
    with pytest.raises(FlightDataError, match="RATE.R: 'deg/s' vs 'rad/s'"):
        model.check_flight(rad)
    assert model.check_flight(_flight(6, units=False)).y_names == Y


def test_sample_rate_within_the_tolerance_passes(model):
    assert model.check_flight(_flight(7, fs=10.005)).fs == pytest.approx(10.005)


def test_channel_map_renames_then_matches(model):
    f = _flight(8, y=["gx", "gy", "gz"])
    mapped = model.check_flight(f, {"gx": "RATE.R", "gy": "RATE.P", "gz": "RATE.Y"})
    assert mapped.y_names == Y
    np.testing.assert_array_equal(mapped.y, f.y)
    with pytest.raises(FlightDataError, match="does not have"):
        model.check_flight(f, {"nope": "RATE.R"})
    with pytest.raises(FlightDataError, match="duplicate"):
        model.check_flight(f, {"gx": "RATE.R", "gy": "RATE.R", "gz": "RATE.Y"})


def test_model_fitted_on_arrays_matches_by_position():
    rng = np.random.default_rng(0)
    model = VARX(1, 1).fit(rng.standard_normal((300, 3)), rng.standard_normal((300, 4)))
    f = _flight(9)
    assert check_flight(model, f) is f
    with pytest.raises(FlightDataError, match="another motor count"):
        check_flight(model, _flight(9, u=U[:2]))


def test_record_survives_save_and_load_and_old_files_load(model, tmp_path):
    path = model.save(tmp_path / "m.json")
    back = VARX.load(path)
    assert back.y_units_ == model.y_units_ and back.u_units_ == model.u_units_
    assert back.fitted_on_ == model.fitted_on_
    with pytest.raises(FlightDataError, match="raw inputs"):
        back.check_flight(_flight(5, meta={"input_normalisation": {"schema": 1}}))
    # a file written before the record existed loads with it unknown
    doc = json.loads(path.read_text())
    for k in ("y_units_", "u_units_", "fitted_on_"):
        doc["body"]["fitted"].pop(k)
    path.write_text(json.dumps(seal(doc)))
    old = VARX.load(path)
    assert old.y_units_ == [""] * 3 and old.fitted_on_ == {}
    assert old.check_flight(_flight(5, meta={"input_normalisation": {"schema": 1}})).u_names == U


def test_normalised_model_refuses_raw_inputs_but_not_another_range():
    """Flight.normalised maps each flight with its own range: maps may differ, presence not."""
    ranges = {c: (1000.0, 2000.0) for c in U}
    flights = [_flight(s).normalised(ranges) for s in (1, 2)]
    model = VARX(2, 2).fit(flights)
    assert model.fitted_on_["inputs_normalised"] is True
    assert model.u_units_ == ["1"] * 4
    with pytest.raises(FlightDataError, match=r"normalised inputs \(Flight.normalised\)"):
        model.check_flight(_flight(3))
    other = _flight(3).normalised({c: (1100.0, 1900.0) for c in U})
    assert model.check_flight(other) is other
