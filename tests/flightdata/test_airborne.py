"""Flight.airborne_segments: an explicit lift-off / touch-down test that keeps the fault."""

from __future__ import annotations

import numpy as np
import pytest

from flightdata import Flight, FlightDataError, read_log

T = np.round(np.arange(0, 20, 0.1), 10)  # 10 Hz for 20 s


def _flight(motors, events=None, trim=(0.0, 0.0)):
    return Flight(
        T,
        np.zeros((T.size, 1)),
        motors,
        u_names=[f"C{i + 1}" for i in range(motors.shape[1])],
        meta={"airborne_threshold": 1400.0, "airborne_trim_s": list(trim)},
        events=events,
    )


def _failure():
    """Quad: lift-off at 2 s, motor 3 to 1000 us at 8 s (mean 1375 < 1400 from then on,
    the others at 1500), ground contact at 11 s, motors to 1000 at 11.5 s."""
    u = np.full((T.size, 4), 1000.0)
    air = (T >= 2.0) & (T < 11.5)
    u[air] = 1600.0
    u[(T >= 8.0) & air] = [1500.0, 1500.0, 1000.0, 1500.0]
    return u


def test_a_motor_failure_does_not_end_the_flight_but_the_ground_contact_does():
    ev = [{"time": 11.0, "kind": "message", "text": "SIM Hit ground at 7.7 m/s"}]
    f = _flight(_failure(), ev, trim=(1.0, 3.0))
    (seg,) = f.airborne_segments()
    assert seg.meta["airborne"] == [2.0, 11.0] and seg.meta["airborne_end_by"] == "ground_contact"
    # lead trim 1 s; no tail trim before a ground contact
    assert (seg.t[0], seg.t[-1]) == (3.0, 11.0) and seg.meta["airborne_touchdown_s"] == 11.0
    # the plain threshold test (the earlier behaviour) stops at the failure, minus 3 s
    (old,) = f.airborne_segments(method="threshold")
    assert old.meta["airborne"] == [2.0, 7.9] and old.t[-1] == pytest.approx(4.9)
    assert f.airborne().t[-1] == 11.0


def test_without_events_idle_motors_are_the_touchdown():
    f = _flight(_failure(), trim=(1.0, 3.0))  # no land detector: motors idle at 11.5 s
    (seg,) = f.airborne_segments()
    # a landing ends at the last sustained run above the threshold before the touch-down
    # (here 7.9 s: the mean is below 1400 from the failure on), and the tail is trimmed
    assert seg.meta["airborne_end_by"] == "landing" and seg.meta["airborne"] == [2.0, 7.9]
    assert seg.meta["airborne_touchdown_s"] == 11.5 and seg.t[-1] == pytest.approx(4.9)


def test_a_land_detector_overrides_idle_motors_and_flare_bumps_stay_in_the_landing():
    u = np.full((T.size, 4), 1000.0)
    u[(T >= 2.0) & (T < 10.0)] = 1600.0
    u[(T >= 10.0) & (T < 12.0)] = 1200.0  # all motors low: a fall, or a flare
    u[(T >= 10.5) & (T < 10.8)] = 1500.0  # a 0.2 s bump above the threshold
    u[(T >= 12.0) & (T < 15.0)] = 1600.0  # thrust again before the land detector fires
    ev = [{"time": 1.0, "kind": "event", "name": "AUTO_ARMED"},
          {"time": 16.0, "kind": "event", "name": "LAND_COMPLETE_MAYBE"}]  # fmt: skip
    (seg,) = _flight(u, ev).airborne_segments()
    assert seg.meta["airborne"] == [2.0, 14.9] and seg.meta["airborne_end_by"] == "landing"
    assert seg.meta["airborne_touchdown_s"] == 16.0
    # without the land detector, the idle motors at 10 s end the first flight there, the
    # 0.2 s bump is too short to be a flight, and 12..14.9 s is a second one
    segs = _flight(u).airborne_segments()
    assert [s.meta["airborne"] for s in segs] == [[2.0, 9.9], [12.0, 14.9]]
    flare = u.copy()
    flare[(T >= 12.0) & (T < 15.0)] = 1200.0
    flare[(T >= 12.0) & (T < 12.4)] = 1500.0  # a 0.3 s bump before the touch-down at 16 s
    (seg,) = _flight(flare, ev).airborne_segments()
    assert seg.meta["airborne"] == [2.0, 9.9]  # the bumps belong to the flare


def test_two_flights_and_the_log_ending_in_the_air():
    u = np.full((T.size, 1), 0.0)
    u[(T >= 1.0) & (T < 6.0)] = 3e4
    u[T >= 9.0] = 3e4  # the log stops in the second flight, like the CrazyPAD logs
    f = Flight(T, np.zeros((T.size, 1)), u, meta={"airborne_threshold": 0.0})
    segs = f.airborne_segments(trim_s=(0.5, 1.0))
    assert [s.meta["airborne"] for s in segs] == [[1.0, 5.9], [9.0, 19.9]]
    assert [s.meta["airborne_end_by"] for s in segs] == ["landing", "log_end"]
    assert [(s.t[0], s.t[-1]) for s in segs] == [(1.5, 4.9), (9.5, 18.9)]
    assert f.airborne().meta["airborne"] == [9.0, 19.9]
    with pytest.raises(FlightDataError, match="'method' of Flight.airborne_segments"):
        f.airborne_segments(method="mean")
    with pytest.raises(FlightDataError, match="never stays airborne for 30 s"):
        f.airborne_segments(min_duration_s=30)


@pytest.mark.realdata
def test_every_sitl_airborne_segment_holds_the_onset_and_one_second_after(shared_data):
    paths = sorted((shared_data / "ardupilot-sitl-motor").glob("*-plus/*.bin"))
    assert len(paths) == 16
    lost = 0
    for p in paths:
        f = read_log(p).with_onset("parm:SERVO*_FUNCTION")
        onset = f.meta["fault_onset_s"]
        hits = f.events.loc[f.events["text"].str.startswith("SIM Hit ground"), "time"]
        seg = f.airborne()
        assert seg.t[0] < onset and seg.t[-1] >= onset + 1.0, p
        # the segment ends at the first ground contact the simulator reports
        assert seg.meta["airborne_end_by"] == "ground_contact", p
        assert seg.t[-1] <= hits.iloc[0] < seg.t[-1] + 0.11, p
        w = seg.resample(10.0).window_array(1.0, 1.0)
        assert {"healthy", f.label} <= set(w.labels), p  # windows before and after onset
        old = f.airborne(method="threshold")
        lost += old.t[-1] < onset + 1.0
    assert lost >= 10  # the threshold test cut the fault off on most of these logs
