"""Physically impossible values (issue 15, item 2): non-finite ones are refused with the
sample index; values beyond a sensor's range warn with channel, index and value."""

from __future__ import annotations

import math
import struct
import warnings
import zlib

import numpy as np
import pytest

from flightdata import (
    FDIWarning,
    Flight,
    FlightDataError,
    PhysicalRangeWarning,
    check_limits,
    read_log,
    write_csv,
)
from flightdata._limits import MAX_BODY_RATE_DEG_S, U_LIMITS, Y_LIMITS


def _flight(y, u, y_unit="deg/s", u_unit="us"):
    n = len(y)
    return Flight(np.arange(n) * 0.1, np.asarray(y, float)[:, None],
                  np.asarray(u, float)[:, None], y_names=["RATE.R"], u_names=["RCOU.C1"],
                  y_units=[y_unit], u_units=[u_unit], meta={"name": "x"})  # fmt: skip


def test_the_issue_body_rate_warns_with_channel_index_and_value(tmp_path):
    """A body rate of 1.26e37 deg/s in an edited CSV (read silently before)."""
    f = _flight([1.0, 2.0, 3.0, 1.26e37, 1.26e37], [1500] * 5)
    path = write_csv(f, tmp_path / "f.csv")
    with pytest.warns(PhysicalRangeWarning) as rec:
        g = read_log(path)
    (w,) = rec
    assert (w.message.channel, w.message.index, w.message.value) == ("RATE.R", 3, 1.26e37)
    assert w.message.count == 2 and w.message.limits == (-2000.0, 2000.0)
    assert "'RATE.R' holds 1.26e+37 deg/s at sample 3 (t = 0.3 s)" in str(w.message)
    assert issubclass(w.category, FDIWarning)
    np.testing.assert_array_equal(g.y, f.y)  # kept: a warning, not an error


@pytest.mark.parametrize(
    ("role", "unit", "inside", "outside"),
    [
        ("y", "deg/s", 2000.0, 2000.001),
        ("y", "rad/s", math.radians(2000.0), 34.91),
        ("u", "us", 3000.0, -1.0),
        ("u", "cmd", -65535.0, 65536.0),
        ("u", "1", 1.0, 1.01),
    ],
)
def test_limits_are_inclusive_and_by_role_and_unit(role, unit, inside, outside):
    kw = {f"{role}_unit": unit}
    other = [0.0, 0.0]  # inside every limit of the other role's default unit
    for value, expected in ((inside, 0), (outside, 1)):
        y, u = ([0.0, value], other) if role == "y" else (other, [0.0, value])
        found = check_limits(_flight(y, u, **kw), warn=False)
        assert len(found) == expected
    (v,) = found
    assert (v.role, v.unit, v.index, v.value) == (role, unit, 1, outside)


def test_rotor_speed_in_rad_s_is_not_a_body_rate():
    """Simulated inputs are rotor speeds in rad/s (~1600): only y channels get gyro limits."""
    assert check_limits(_flight([0.1, 0.2], [1600.0, 1650.0], "rad/s", "rad/s"), warn=False) == []


def test_limit_tables_are_the_documented_ones():
    assert MAX_BODY_RATE_DEG_S == 2000.0
    assert Y_LIMITS["rad/s"][1] == pytest.approx(34.906585, abs=1e-6)  # 2000 deg/s
    assert U_LIMITS["us"] == (0.0, 3000.0)


def test_other_limits_and_no_limits():
    f = _flight([0.0, 2500.0], [1500, 1500])
    assert check_limits(f, y_limits={}, warn=False) == []
    (v,) = check_limits(f, y_limits={"deg/s": (-3000.0, 2400.0)}, warn=False)
    assert v.limits == (-3000.0, 2400.0)


def _crazyflie(r_roll):
    names = ["controller.r_roll", "controller.cmd_thrust"]
    out = bytearray(b"\xbc") + struct.pack("<HHH", 2, 1, 0xFFFF) + b"fixedFrequency\x00"
    out += struct.pack("<H", 2) + b"".join(f"{v}(f)".encode() + b"\x00" for v in names)
    for k, r in enumerate(r_roll):
        out += struct.pack("<HQff", 0xFFFF, 10_000_000 + 10_000 * k, r, 36000.0)
    return bytes(out) + struct.pack("<I", zlib.crc32(bytes(out)))


def test_crazyflie_gyro_beyond_range_warns(tmp_path):
    p = tmp_path / "cf.bin"
    p.write_bytes(_crazyflie([0.1, 0.2, 3.0e4, 0.1]))
    with pytest.warns(PhysicalRangeWarning, match=r"'controller.r_roll' holds 30000 rad/s at "
                                                  r"sample 2"):  # fmt: skip
        read_log(p, y=["r_roll"], u=["cmd_thrust"])


def test_non_finite_samples_are_refused_with_the_index(tmp_path):
    p = tmp_path / "cf.bin"
    p.write_bytes(_crazyflie([0.1, 0.2, float("inf"), float("nan")]))
    with pytest.raises(FlightDataError, match=r"'controller.r_roll' .*non-finite value \(inf\) "
                                              r"at sample 2"):  # fmt: skip
        read_log(p, y=["r_roll"], u=["cmd_thrust"])


def test_a_sound_flight_reads_without_warnings(tmp_path):
    path = write_csv(_flight([10.0, -20.0], [1100, 1900]), tmp_path / "ok.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_log(path)


@pytest.mark.realdata
def test_no_real_log_is_beyond_the_limits(shared_data):
    """Every developer log, default and IMU outputs: no false alarm (98 reads)."""
    logs = sorted(shared_data.rglob("*.bin")) + sorted(shared_data.rglob("*.ulg"))
    for p in logs:
        for kw in ({}, {"y": "imu"}) if "ardupilot" in str(p) else ({},):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                f = read_log(p, **kw)
            assert check_limits(f, warn=False) == [], p
