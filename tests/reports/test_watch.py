"""``fdi watch`` and ``fdi replay`` end to end over loopback (127.0.0.1 only, a free port),
and the live loop in process on the messages a log stands for.

The real-log test replays ``ardupilot-sitl-motor/hexa-plus/m3.bin`` into ``fdi watch``
with a motor-balance detector fitted on the pre-onset parts of the five other hexa logs,
and compares the first alarm with the log's fault onset from
``find_onset(flight, "parm:SERVO*_FUNCTION")`` (the detector never sees it): at or after
it, within 1 s. The decisions the watch printed are compared with the decisions of
``decide_batch`` on the offline windows at the same times (the same decision code).
"""

from __future__ import annotations

import csv
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from detect import MotorBalanceDetector, load_detector
from flightdata import HEALTHY, find_onset, read_log
from flightdata.logs._mavlink import replay, replay_messages
from reports.live import AirborneGate, watch

ROOT = Path(__file__).resolve().parents[2]


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_watch(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "reports.cli.main", "watch", *args]
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT
    )


def wait_listening(proc: subprocess.Popen, lines: list[str]) -> None:
    """Read the watch's stdout until it listens (its socket is bound then)."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.rstrip("\n"))
        if line.startswith("watching "):
            return
    raise AssertionError(f"fdi watch did not start: {lines} {proc.stderr.read()}")


@pytest.fixture(scope="module")
def hexa_detector(shared_data, tmp_path_factory):
    folder = shared_data / "ardupilot-sitl-motor" / "hexa-plus"
    healthy = []
    for p in sorted(folder.glob("m[1245-9].bin")):
        f = read_log(p)
        onset = find_onset(f, "parm:SERVO*_FUNCTION").time_s
        lift = f.airborne_segments()[0].t[0]
        healthy.append(f.slice_time(lift + 2.0, onset).replace(label=HEALTHY))
    assert len(healthy) == 5
    det = MotorBalanceDetector(alpha=0.01, window_s=1.0, step_s=0.1).fit(healthy)
    return det.save(tmp_path_factory.mktemp("det") / "hexa_mb.json"), folder / "m3.bin"


@pytest.mark.realdata
def test_replayed_m3_alarms_within_one_second_of_the_failure(hexa_detector, tmp_path):
    det_path, log = hexa_detector
    port = free_udp_port()
    out = tmp_path / "live.csv"
    proc = start_watch(
        [f"udpin:127.0.0.1:{port}", "--model", str(det_path), "--out", str(out), "--timeout", "3"]
    )
    lines: list[str] = []
    try:
        wait_listening(proc, lines)
        sent = replay(log, f"udpout:127.0.0.1:{port}", speed=20.0)
        # the sender restarts: the same flight again, as fast as the socket takes it
        replay(log, f"udpout:127.0.0.1:{port}", speed=float("inf"))
        rest, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    lines += rest.splitlines()
    assert proc.returncode == 0, err
    assert sent["counts"]["ATTITUDE"] == sent["counts"]["SERVO_OUTPUT_RAW"] == 347
    flight = read_log(log)
    onset = find_onset(flight, "parm:SERVO*_FUNCTION").time_s
    restarts = [i for i, ln in enumerate(lines) if "clock went back" in ln]
    assert len(restarts) == 1 and "the sender restarted; new flight" in lines[restarts[0]]
    # in each flight the first alarm is at or after the onset and within 1 s of it
    for part in (lines[: restarts[0]], lines[restarts[0] :]):
        alarms = [ln for ln in part if ln.startswith("ALARM at ")]
        assert alarms, part
        first = float(alarms[0].split()[2])
        assert onset <= first <= onset + 1.0, (onset, alarms)
    assert sum(ln.startswith("airborne at ") for ln in lines) >= 2
    assert any(ln.startswith("RATE.R <- ATTITUDE.rollspeed x 57.2958") for ln in lines)
    assert lines[-2].startswith("stopped: no data for 3 s")
    # the CSV holds the printed decisions; none is a fault before the onset
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    decided = [ln for ln in lines if " s  " in ln and "statistic" in ln]
    assert len(rows) == len(decided) > 100
    assert not [r for r in rows if r["decision"] != HEALTHY and float(r["time_s"]) < onset]
    # the same decision code as offline: decide_batch on the log's own windows that end
    # at the same times gives the same labels (the live grid differs from the log's
    # sample times by the ms rounding of time_boot_ms, so statistics differ slightly)
    det = load_detector(det_path)
    w = flight.window_array(1.0, 0.1)
    offline = {round(float(t), 1): d.label for t, d in zip(w.t_end, det.decide_batch(w))}
    same = [offline.get(round(float(r["time_s"]), 1)) == r["decision"] for r in rows]
    assert sum(same) >= 0.95 * len(rows)


def test_watch_ends_by_itself_without_data(tmp_path):
    """No sender: --timeout ends the watch with exit 0 and one 'stopped' line."""
    import numpy as np

    from detect import ChiSquareDetector
    from flightdata import Flight
    from sysid import VARX

    rng = np.random.default_rng(0)
    t = np.arange(400) / 10.0
    y = rng.normal(size=(400, 3))
    u = 1500 + rng.normal(size=(400, 4))
    f = Flight(
        t,
        y,
        u,
        y_names=["RATE.R", "RATE.P", "RATE.Y"],
        u_names=[f"RCOU.C{i}" for i in range(1, 5)],
    )
    det = ChiSquareDetector(VARX(1, 1, 0).fit(f)).fit([f])
    path = det.save(tmp_path / "d.json")
    proc = start_watch(
        [f"udpin:127.0.0.1:{free_udp_port()}", "--model", str(path), "--timeout", "1"]
    )
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert out.splitlines()[-1].startswith("stopped: no data for 1 s (--timeout); 0 windows")


def test_ctrl_c_ends_the_watch_with_one_line_and_exit_130(tmp_path):
    import signal

    from detect import ChiSquareDetector
    from flightdata import Flight
    from sysid import VARX

    rng = np.random.default_rng(1)
    f = Flight(
        np.arange(300) / 10.0,
        rng.normal(size=(300, 3)),
        1500 + rng.normal(size=(300, 4)),
        y_names=["RATE.R", "RATE.P", "RATE.Y"],
        u_names=[f"RCOU.C{i}" for i in range(1, 5)],
    )
    path = ChiSquareDetector(VARX(1, 1, 0).fit(f)).fit([f]).save(tmp_path / "d.json")
    proc = start_watch([f"udpin:127.0.0.1:{free_udp_port()}", "--model", str(path)])
    wait_listening(proc, [])
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err == "fdi watch: interrupted\n"


def test_replay_refuses_a_bad_speed():
    from reports.cli.main import main

    with pytest.raises(SystemExit):
        main(["replay", "x.bin", "--to", "udpout:127.0.0.1:9", "--speed", "0"])


def test_airborne_gate_stays_open_while_a_motor_lifts():
    """The reader's rule (flightdata._airborne): a mean below the threshold with a motor
    still lifting is not a touch-down; every motor at or below it is."""
    gate = AirborneGate([0, 1, 2, 3], 1400.0, 1.0)
    t = np.arange(0.0, 6.0, 0.1)
    u = np.full((t.size, 4), 1640.0)
    u[:5] = 1000.0  # on the ground, then lift-off at 0.5 s
    u[40:50] = [1600.0, 1650.0, 1000.0, 1150.0]  # one motor failed: mean 1350, two lift
    u[50:] = 1100.0  # every motor idle: touch-down at 5.0 s
    lines = gate.update(t[:45], u[:45])
    assert lines[0].startswith("airborne at 0.500 s") and len(lines) == 1
    assert gate.open(3.0) and not gate.open(1.4)
    lines = gate.update(t, u)
    assert gate.liftoff is None
    assert lines == [
        "on the ground at 5.000 s (every motor command <= 1400): not deciding until lift-off"
    ]


class _Replayed:
    """A MAVLink connection that hands out a log's messages (replay_messages), then none."""

    def __init__(self, path):
        self._msgs = iter(replay_messages(path))

    def recv_match(self, type=None, blocking=True, timeout=None):
        for _, kind, fields in self._msgs:
            if type is None or kind in type:
                return SimpleNamespace(get_type=lambda k=kind: k, **fields)
        return None


@pytest.mark.realdata
def test_live_quad_plus_m3_names_rotor_3_within_one_second(shared_data):
    """SITL quad-plus m3.bin through the live loop (watch(), airborne gate on): motor 3
    fails and the opposite motor 4 drops to near idle, so the mean command falls below
    1400 us while motors 1 and 2 lift. The live windows ending within 1 s after the onset
    (truth: the log's SERVO3_FUNCTION change, never shown to the detector) are decided,
    and they name rotor 3 as the study's offline windows do (studies/motor_balance_real.py:
    the last window within 1 s, and the majority)."""
    folder = shared_data / "ardupilot-sitl-motor" / "quad-plus"
    healthy = []
    for p in sorted(folder.glob("*.bin")):
        if p.stem == "m3":
            continue
        f = read_log(p)
        onset = find_onset(f, "parm:SERVO*_FUNCTION").time_s
        lift = f.airborne_segments()[0].t[0]
        healthy.append(f.slice_time(lift + 2.0, onset).replace(label=HEALTHY))
    assert len(healthy) == 9
    det = MotorBalanceDetector(alpha=0.01, window_s=1.0, step_s=0.1).fit(healthy)
    log = folder / "m3.bin"
    onset = find_onset(read_log(log), "parm:SERVO*_FUNCTION").time_s
    lines: list[str] = []
    summary = watch(_Replayed(log), det, emit=lines.append, timeout_s=0.0)
    post = [r for r in summary.rows if onset < r["time_s"] <= onset + 1.0]
    # one window every 0.1 s after the onset: the gate did not close at the mean's drop
    assert len(post) == 10, [ln for ln in lines if "ground" in ln]
    assert all(r["decision"] != HEALTHY for r in post)
    names = [r["rotor"] for r in post]
    assert names[-1] == 3 and names.count(3) > len(names) / 2, names
    # the provisional name of the first faulty window is corrected by a line
    fixed = [ln for ln in lines if ln.startswith("rotor at ")]
    assert fixed and fixed[0].split(": ")[1].startswith("3 (stuck actuator)"), fixed
    assert onset < float(fixed[0].split()[2]) <= onset + 1.0
