"""flightdata.logs._mavlink: MAVLink messages as DataFlash channels, and a log as messages.

References: the unit conversions by their definitions (rad/s * 180/pi = deg/s, MAVLink
gyro in mrad/s), and the log's own RATE/RCOU records read by ``read_log``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from flightdata import FlightDataError, read_log
from flightdata.logs._mavlink import PREFER_S, ChannelMap, replay_messages


def msg(kind, **fields):
    return SimpleNamespace(get_type=lambda: kind, **fields)


def attitude(ms, p=0.1, q=-0.2, r=0.3):
    return msg("ATTITUDE", time_boot_ms=ms, rollspeed=p, pitchspeed=q, yawspeed=r)


def imu(us, x=100, y=-200, z=300):
    return msg("RAW_IMU", time_usec=us, xgyro=x, ygyro=y, zgyro=z)


def servo(us, port=0, **kw):
    vals = {f"servo{i}_raw": 1000 + i for i in range(1, 17)}
    return msg("SERVO_OUTPUT_RAW", time_usec=us, port=port, **{**vals, **kw})


def test_rates_in_the_logs_units():
    cm = ChannelMap(["RATE.R", "RATE.P", "RATE.Y"])
    s, lines = cm.sample(attitude(12345))
    assert s.t == pytest.approx(12.345)
    deg = 180.0 / math.pi
    assert s.values == pytest.approx(
        {"RATE.R": 0.1 * deg, "RATE.P": -0.2 * deg, "RATE.Y": 0.3 * deg}
    )
    assert lines[0] == "RATE.R <- ATTITUDE.rollspeed x 57.2958 (rad/s -> deg/s)"
    g = ChannelMap(["IMU.GyrX", "IMU.GyrY", "IMU.GyrZ"])
    s, _ = g.sample(imu(2_000_000))
    assert s.t == 2.0 and s.values == pytest.approx(
        {"IMU.GyrX": 0.1, "IMU.GyrY": -0.2, "IMU.GyrZ": 0.3}
    )


def test_preferred_source_and_fallback():
    cm = ChannelMap(["RATE.R"])
    assert cm.sample(imu(1_000_000))[0] is None  # waits for ATTITUDE
    s, lines = cm.sample(attitude(1100))
    assert cm.chosen == {"RATE.R": "ATTITUDE.rollspeed"} and s.source == "ATTITUDE"
    fb = ChannelMap(["RATE.R"])
    assert fb.sample(imu(1_000_000))[0] is None
    s, lines = fb.sample(imu(int((1.0 + PREFER_S) * 1e6)))
    assert fb.chosen == {"RATE.R": "RAW_IMU.xgyro"}
    assert s.values["RATE.R"] == pytest.approx(0.1 * 180.0 / math.pi)
    assert "mrad/s -> deg/s" in lines[0]


def test_servo_outputs_ports_and_wrap():
    cm = ChannelMap(["RCOU.C1", "RCOU.C12"])
    s, _ = cm.sample(servo(5_000_000))
    assert s.values == {"RCOU.C1": 1001.0, "RCOU.C12": 1012.0}
    cm2 = ChannelMap(["RCOU.C9"])
    s, _ = cm2.sample(servo(10, port=1))  # port 1: servo1_raw is output 9
    assert s.values == {"RCOU.C9": 1001.0}
    s1, _ = cm.sample(servo(2**32 - 1_000))
    s2, _ = cm.sample(servo(500))  # uint32 wrap, not a restart
    assert s2.t - s1.t == pytest.approx(1500e-6)


def test_unknown_channel_is_refused():
    with pytest.raises(
        FlightDataError, match=r"no MAVLink message gives the channel\(s\) \['p'\]"
    ):
        ChannelMap(["p", "RATE.R"])


@pytest.mark.realdata
def test_replay_messages_carry_the_log(shared_data):
    path = shared_data / "ardupilot-sitl-motor" / "hexa-plus" / "m3.bin"
    msgs = replay_messages(path)
    kinds = [k for _, k, _ in msgs]
    assert kinds.count("ATTITUDE") == kinds.count("SERVO_OUTPUT_RAW") == 347
    assert [t for t, _, _ in msgs] == sorted(t for t, _, _ in msgs)
    f = read_log(path)
    att = [(t, m) for t, k, m in msgs if k == "ATTITUDE"]
    rate = np.degrees([m["rollspeed"] for _, m in att])
    np.testing.assert_allclose(rate, f.y[:, 0], rtol=1e-12, atol=1e-12)
    servo = np.array(
        [[m[f"servo{i}_raw"] for i in range(1, 7)] for t, k, m in msgs if k == "SERVO_OUTPUT_RAW"]
    )
    np.testing.assert_array_equal(servo, f.u)
    assert kinds.count("HEARTBEAT") == int(msgs[-1][0] - msgs[0][0]) + 1
