"""Actuator ranges recorded by the readers, and Flight.normalised()."""

from __future__ import annotations

import numpy as np
import pytest

from flightdata import NORMALISATION_SCHEMA, Flight, FlightDataError, read_log, write_csv
from flightdata.logs._ranges import dataflash_input_range, ulog_input_range

MOTORS = ["RCOU.C1", "RCOU.C2"]


@pytest.mark.parametrize(
    ("params", "want"),
    [
        ({"MOT_PWM_MIN": 1100, "MOT_PWM_MAX": 1900, "RC3_MIN": 1000, "RC3_MAX": 2000},
         (1100.0, 1900.0, "MOT_PWM_MIN/MOT_PWM_MAX", False)),
        ({"MOT_PWM_MIN": 0, "MOT_PWM_MAX": 0, "RC3_MIN": 1021, "RC3_MAX": 1990},
         (1021.0, 1990.0, "RC3_MIN/RC3_MAX", False)),
        ({"MOT_PWM_MIN": 0, "MOT_PWM_MAX": 0}, (1000.0, 2000.0, "assumed 1000..2000 us", True)),
        ({}, (1000.0, 2000.0, "assumed 1000..2000 us", True)),
    ],
)  # fmt: skip
def test_ardupilot_range_falls_back_from_mot_pwm_to_rc3_to_assumed(params, want):
    r = dataflash_input_range(params, [*MOTORS, "RATE.R"], MOTORS)
    assert sorted(r) == MOTORS  # only motor channels get a range
    e = r["RCOU.C1"]
    assert (e["min"], e["max"], e["source"], e["assumed"]) == want and e["signed"] is False


def test_px4_range_per_output_then_bank_then_global():
    params = {"PWM_MAIN_MIN3": 950, "PWM_MAIN_MIN1": -1, "PWM_MIN": 1075, "PWM_MAX": 1950,
              "PWM_AUX_MIN": 1010, "PWM_AUX_MAX": 1990}  # fmt: skip
    names = ["actuator_outputs.output[0]", "actuator_outputs.output[2]",
             "actuator_outputs[1].output[0]", "actuator_motors.control[0]", "x.y"]  # fmt: skip
    r = ulog_input_range(params, names)
    got = {k: (v["min"], v["max"], v["source"], v["assumed"]) for k, v in r.items()}
    assert got == {
        names[0]: (1075.0, 1950.0, "PWM_MIN/PWM_MAX", False),
        names[1]: (950.0, 1950.0, "PWM_MAIN_MIN3/PWM_MAX", False),
        names[2]: (1010.0, 1990.0, "PWM_AUX_MIN/PWM_AUX_MAX", False),
        names[3]: (0.0, 1.0, "actuator_motors (normalised by PX4)", False),
    }
    r = ulog_input_range({"PWM_MAX": 1900}, names[:1])[names[0]]
    assert (r["min"], r["max"], r["assumed"]) == (1000.0, 1900.0, True)


def _flight():
    t = np.arange(0, 10, 0.1)
    u = np.column_stack([1000 + 50 * t, 1500 + 0 * t, np.sin(t) * 30000])
    return Flight(
        t,
        np.zeros((t.size, 1)),
        u,
        u_names=["m1", "m2", "roll"],
        u_units=["us", "us", ""],
        meta={
            "motor_channels": ["m1", "m2"],
            "airborne_threshold": 1400.0,
            "input_range": {
                "m1": {
                    "min": 1000.0,
                    "max": 2000.0,
                    "signed": False,
                    "source": "MOT_PWM_MIN/MOT_PWM_MAX",
                    "assumed": False,
                },
                "m2": {
                    "min": 1000.0,
                    "max": 2000.0,
                    "signed": False,
                    "source": "assumed 1000..2000 us",
                    "assumed": True,
                },
            },
        },
    )


def test_normalised_maps_each_channel_and_records_the_map():
    f = _flight()
    with pytest.raises(FlightDataError, match=r"no actuator range for input\(s\) \['roll'\]"):
        f.normalised()
    g = f.normalised(ranges={"roll": {"min": -32767, "max": 32767, "signed": True}})
    # by hand: PWM (u - 1000) / 1000 on 0..1, the signed command u / 32767 on -1..1
    np.testing.assert_allclose(g.u[:, 0], (f.u[:, 0] - 1000) / 1000, rtol=0, atol=1e-15)
    np.testing.assert_allclose(g.u[:, 1], 0.5, rtol=0, atol=1e-15)
    np.testing.assert_allclose(g.u[:, 2], f.u[:, 2] / 32767, rtol=0, atol=1e-15)
    assert g.u_units == ["1", "1", "1"] and g.meta["airborne_threshold"] == pytest.approx(0.4)
    norm = g.meta["input_normalisation"]
    assert norm["schema"] == NORMALISATION_SCHEMA == 1 and norm["assumed"] is True
    assert norm["formula"] == "(u - offset) / scale" and list(norm["channels"]) == f.u_names
    assert norm["channels"]["m1"] == {
        "offset": 1000.0, "scale": 1000.0, "min": 1000.0, "max": 2000.0, "signed": False,
        "source": "MOT_PWM_MIN/MOT_PWM_MAX", "assumed": False, "unit": "us",
    }  # fmt: skip
    assert norm["channels"]["roll"]["offset"] == 0.0 and norm["channels"]["roll"]["scale"] == 32767
    assert "input_normalisation" not in f.meta  # a copy
    h = g.normalised()  # already normalised: unchanged
    np.testing.assert_array_equal(h.u, g.u)
    assert h.meta == g.meta
    sel = f.select(u=["m1", "m2"]).normalised(ranges={"m2": (1100, 1900)})
    np.testing.assert_allclose(sel.u[:, 1], 0.5)
    assert sel.meta["input_normalisation"]["channels"]["m2"]["source"] == "given"
    with pytest.raises(FlightDataError, match="finite min < max, got 5.0..5.0"):
        f.select(u=["m1"]).normalised(ranges={"m1": (5, 5)})


def test_normalisation_travels_through_files(tmp_path):
    g = _flight().select(u=["m1", "m2"]).normalised()
    back = read_log(write_csv(g, tmp_path / "n.csv"))
    assert back.meta["input_normalisation"] == g.meta["input_normalisation"]
    np.testing.assert_array_equal(back.u, g.u)


@pytest.mark.realdata
def test_real_logs_normalise_and_keep_their_airborne_part(shared_data):
    f = read_log(shared_data / "ardupilot-quad-props/hover/cut25mm_1.bin")
    g = f.normalised()
    ch = g.meta["input_normalisation"]["channels"]["RCOU.C1"]
    assert (ch["min"], ch["max"], ch["source"]) == (1021.0, 1990.0, "RC3_MIN/RC3_MAX")
    np.testing.assert_allclose(g.u, (f.u - 1021.0) / 969.0, rtol=0, atol=1e-12)
    # the airborne threshold is mapped with the inputs: the same segment
    np.testing.assert_array_equal(g.airborne().t, f.airborne().t)
    s = read_log(shared_data / "ardupilot-sitl-motor/hexa-plus/m3.bin").normalised()
    assert s.meta["input_normalisation"]["channels"]["RCOU.C6"]["source"] == (
        "MOT_PWM_MIN/MOT_PWM_MAX"
    )
    c = read_log(shared_data / "crazypad/normal/E8_log00.bin")
    n = c.normalised()
    np.testing.assert_allclose(n.u[:, 3], c.u[:, 3] / 65535.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(n.u[:, :3], c.u[:, :3] / 32767.0, rtol=0, atol=1e-15)
    assert n.meta["input_normalisation"]["assumed"] is False
    np.testing.assert_array_equal(n.airborne().t, c.airborne().t)
    p = read_log(shared_data / "px4/bench_quad_2016.ulg").normalised()
    ch = p.meta["input_normalisation"]["channels"]["actuator_outputs.output[0]"]
    assert (ch["min"], ch["max"], ch["source"]) == (1075.0, 1950.0, "PWM_MIN/PWM_MAX")
    v = read_log(shared_data / "px4/vtol_excerpt.ulg")
    assert v.meta["input_range"]["actuator_outputs.output[2]"]["source"] == "PWM_MAIN_MIN3/PWM_MAX"
