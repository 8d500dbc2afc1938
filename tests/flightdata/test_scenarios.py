"""The paper protocols: counts, splits, rates, durations, labels, segments, determinism."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from flightdata import HEALTHY, SimulationError, scenarios


def _counts(flights):
    return Counter((f.meta["class"], f.meta["split"]) for f in flights)


# ---------------------------------------------------------------- mambo
@pytest.fixture(scope="module")
def mambo_short():
    """The Mambo flight set cut to 2 s, fault at 1 s (metadata, helpers and determinism)."""
    return scenarios.mambo(seed=0, duration_s=2.0, onset_s=1.0)


@pytest.fixture(scope="module")
def mambo_one():
    """One flight per class (healthy, 10 %, 20 %) at the protocol's full duration."""
    return scenarios.mambo(seed=0, n_flights=1)


class _Recorder:
    """Stands in for simulate_batch to check a scenario's plan without simulating."""

    def __call__(self, airframe, duration_s, fs, maneuver, wind, faults, seeds, **kw):
        self.args = dict(airframe=airframe, duration_s=duration_s, fs=fs, wind=wind)
        self.faults, self.kw = faults, kw
        return []


@pytest.mark.parametrize(
    ("func", "airframe", "duration", "fs"),
    [("mambo", "mambo", 46.0, 200.0), ("hexacopter", "hexa680", 60.0, 10.0)],
)
def test_protocol_durations_and_rates(monkeypatch, func, airframe, duration, fs):
    rec = _Recorder()
    # each protocol's own module (flightdata.sim._mambo, ._hexacopter) calls simulate_batch
    monkeypatch.setattr(f"flightdata.sim._{func}.simulate_batch", rec)
    getattr(scenarios, func)(seed=0)
    assert rec.args["airframe"] == airframe
    assert rec.args["duration_s"] == duration and rec.args["fs"] == fs
    assert len(rec.faults) == {"mambo": 32, "hexacopter": 48}[func]


def test_mambo_counts_splits_and_labels(mambo_short):
    fl = mambo_short
    assert len(fl) == 32
    assert _counts(fl) == {
        ("healthy", "train"): 3,
        ("healthy", "test"): 13,
        ("front10", "train"): 3,
        ("front10", "test"): 5,
        ("front20", "test"): 8,
    }
    assert Counter(f.label for f in fl) == {HEALTHY: 16, "front": 16}
    for f in fl:
        assert f.fs == 200.0 and f.u_names == ["w1", "w2", "w3", "w4"]
        assert f.meta["scenario"] == "mambo" and f.meta["airframe"] == "mambo"
        if f.label == HEALTHY:
            assert f.meta["fault"] is None and f.meta["fault_onset_s"] is None
            assert f.meta["severity"] == 0.0
        else:
            assert f.meta["fault"]["rotor"] == 1
            assert f.meta["fault"]["thrust_loss"] == f.meta["severity"] in (0.1, 0.2)
            assert f.meta["fault_onset_s"] == 1.0
    assert len({f.name for f in fl}) == 32
    assert "mambo_healthy_03" in {f.name for f in fl}


@pytest.mark.slow
def test_mambo_segments_and_fault_compensation(mambo_one):
    healthy, front10, front20 = mambo_one
    assert healthy.duration_s >= 45.0
    assert healthy.airborne().n_samples == healthy.n_samples - 200
    seg = scenarios.healthy_segment(healthy)
    assert seg.n_samples == 1000 and seg.t[0] == 5.0
    assert scenarios.fault_segment(front10).n_samples == 3000
    for f, loss in ((front10, 0.1), (front20, 0.2)):
        before = scenarios.healthy_segment(f).u.mean(0)
        after = scenarios.steady_segment(f).u.mean(0)
        assert after[0] / before[0] == pytest.approx(1 / (1 - loss), rel=0.02)
        w = f.window_array(1.0)
        truth = np.array(w.labels)
        assert np.all(truth[w.t_end < 20.0] == HEALTHY)
        assert np.all(truth[w.t_end >= 20.0] == "front")
    assert set(healthy.window_array(1.0).labels) == {HEALTHY}


def test_mambo_quick_is_small_and_consistent():
    fl = scenarios.mambo(seed=0, quick=True, duration_s=3.0, onset_s=1.0)
    assert len(fl) == 5 and {f.meta["split"] for f in fl} == {"train", "test"}


# ---------------------------------------------------------------- hexacopter
@pytest.fixture(scope="module")
def hexa_short():
    """The hexacopter flight set cut to 2 s (counts, metadata, days)."""
    return scenarios.hexacopter(seed=0, duration_s=2.0)


def test_hexacopter_counts_rotors_and_days(hexa_short):
    fl = hexa_short
    assert len(fl) == 48
    want = {("healthy", "train"): 2, ("healthy", "test"): 1}
    for cls in ("front", "side", "back"):
        want.update({(cls, "train"): 10, (cls, "test"): 5})
    assert _counts(fl) == want
    rotors = {"front": 3, "side": 1, "back": 6}
    for f in fl:
        assert f.fs == 10.0 and f.u_names == [f"C{i}" for i in range(1, 7)]
        assert f.u_units == ["us"] * 6
        if f.label != HEALTHY:
            assert f.meta["fault"]["rotor"] == rotors[f.label]
            assert f.meta["fault"]["tip_loss"] == pytest.approx(1 / 6)
            assert f.meta["fault_onset_s"] == 0.0
    # wind differs between days, and every fault class flies on several days
    by_day = {f.meta["day"]: f.meta["wind"]["turbulence"] for f in fl}
    assert len(set(by_day.values())) == len(by_day) >= 2
    for cls in rotors:
        assert len({f.meta["day"] for f in fl if f.label == cls}) >= 2


def test_hexacopter_tip_loss_signature():
    fl = scenarios.hexacopter(seed=1, n_flights=1, duration_s=12.0)
    assert [f.label for f in fl] == ["healthy", "front", "side", "back"]
    assert all(f.n_samples == 120 for f in fl)
    base = fl[0].slice_time(2.0, None).u.mean(0)
    for f, motor in zip(fl[1:], (3, 1, 6)):
        assert np.argmax(f.slice_time(2.0, None).u.mean(0) - base) == motor - 1


# ---------------------------------------------------------------- ardrone
@pytest.mark.slow
def test_ardrone_gives_the_papers_window_counts():
    fl = scenarios.ardrone(seed=0)
    got = Counter()
    for f in fl:
        assert f.fs == 200.0
        w = f.airborne().window_array(1.0)
        assert len(w) == f.meta["n_windows"]
        assert set(w.labels) == {f.label}
        got[(f.meta["split"], f.label)] += len(w)
    assert got == {
        ("train", "healthy"): 277,
        ("train", "broken5"): 91,
        ("train", "broken15"): 77,
        ("test", "healthy"): 200,
        ("test", "broken5"): 50,
        ("test", "broken15"): 50,
    }
    faults = {f.label: f.meta["fault"] for f in fl if f.label != HEALTHY}
    assert faults["broken5"]["mass_loss"] == 0.05 and faults["broken5"]["blades"] == [1, 2]
    assert faults["broken15"]["mass_loss"] == 0.15 and faults["broken15"]["blades"] == [2, 4]


def test_ardrone_flies_in_the_protocols_vibration_environment():
    # The logged snapshot of the 1 kHz IMU carries white noise of std N_g sqrt(1000 / 2);
    # on healthy roll rates it dominates sample-to-sample differences (std sqrt(2) sigma).
    # With 1800+ samples a std estimate is within a few % (SE ~ 1/sqrt(N)); the band
    # [0.9, 1.15] rejects the bare preset (4e-4 rad/s/sqrt(Hz), a ratio of 0.27).
    sigma = scenarios.ARDRONE_VIBRATION["gyro_noise_density"] * np.sqrt(1000.0 / 2.0)
    fl = [f.airborne() for f in scenarios.ardrone(seed=0, quick=True) if f.label == HEALTHY]
    for f in fl:
        ratio = np.diff(f.y[:, 0]).std() / np.sqrt(2.0) / sigma
        assert 0.9 < ratio < 1.15, (f.name, ratio)


# ---------------------------------------------------------------- helpers, determinism, errors
def test_split_helper(mambo_short):
    train = scenarios.split(mambo_short, "train")
    assert len(train) == 6 and all(f.meta["split"] == "train" for f in train)
    with pytest.raises(SimulationError, match="'test' or 'train'"):
        scenarios.split(mambo_short, "validation")


def test_same_seed_same_scenario_other_seed_other_flights(mambo_short):
    again = scenarios.mambo(seed=0, duration_s=2.0, onset_s=1.0, cache=False)
    assert all(np.array_equal(a.y, b.y) and a.meta == b.meta for a, b in zip(mambo_short, again))
    other = scenarios.mambo(seed=1, duration_s=2.0, onset_s=1.0, cache=False)
    assert not np.array_equal(mambo_short[0].y, other[0].y)
    # flights within a scenario use independent sub-seeds
    assert not np.array_equal(mambo_short[0].y, mambo_short[1].y)
    assert len(mambo_short) == 32 and mambo_short[0].n_samples == 400


def test_cache_returns_equal_independent_copies(mambo_short):
    a = scenarios.mambo(seed=0, duration_s=2.0, onset_s=1.0)
    assert all(np.array_equal(p.y, q.y) and p.meta == q.meta for p, q in zip(a, mambo_short))
    a[0].meta["split"] = "edited"
    assert scenarios.mambo(seed=0, duration_s=2.0, onset_s=1.0)[0].meta["split"] == "train"


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(SimulationError, match=r"\['ardrone', 'hexacopter', 'mambo'\]"):
        scenarios.get("crazyflie")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: scenarios.mambo(seed=-1), "seed"),
        (lambda: scenarios.hexacopter(n_flights=0), "n_flights"),
        (lambda: scenarios.ardrone(windows_per_flight=0), "windows_per_flight"),
        (lambda: scenarios.mambo(duration_s=-5.0), "duration_s"),
        (lambda: scenarios.mambo(duration_s=2.0), r"onset_s=20.0\) of flight 'mambo_front10_01'"),
        (lambda: scenarios.ardrone(windows={"train": {"broken10": 3}}), "broken10"),
        (lambda: scenarios.ardrone(windows=[3]), "'windows'"),
    ],
)
def test_bad_scenario_arguments(call, match):
    with pytest.raises(SimulationError, match=match):
        call()


def test_segment_of_a_too_short_flight_says_so(mambo_short):
    with pytest.raises(SimulationError, match="duration_s"):
        scenarios.fault_segment(mambo_short[0])


def test_ardrone_propellers_per_class_or_per_flight():
    # "per_class" (the paper): every flight of a class, train and test, flies the same
    # propeller set; "per_flight": each flight draws its own, so two flights of one class
    # differ in their broken rotors' imbalance (residual 2 % everywhere else).
    per_class = scenarios.ardrone(seed=0, quick=True)
    per_flight = scenarios.ardrone(seed=0, quick=True, propellers="per_flight")
    for cls in ("healthy", "broken5", "broken15"):
        sets = {tuple(f.meta["imbalance_pct"]) for f in per_class if f.label == cls}
        assert len(sets) == 1, (cls, sets)
        assert {f.meta["split"] for f in per_class if f.label == cls} == {"train", "test"}
    broken5 = [f.meta["imbalance_pct"] for f in per_flight if f.label == "broken5"]
    assert len({tuple(p) for p in broken5}) == len(broken5) >= 2
    assert all(np.allclose(p[2:], 2.0) for p in broken5)
    # the flights' other random inputs are the same in both variants
    a = next(f for f in per_class if f.label == HEALTHY)
    b = next(f for f in per_flight if f.label == HEALTHY)
    assert np.array_equal(a.u, b.u)
    with pytest.raises(SimulationError, match="'propellers'.*per_class"):
        scenarios.ardrone(propellers="random")
