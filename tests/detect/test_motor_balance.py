"""MotorBalanceDetector: T² against a closed form (numpy, scipy.stats.f), false alarms
within a binomial bound, rotor and severity on simulated rotor faults (quad, hexa), stuck
actuators, and the real logs (ArduPilot SITL motor failures, one CrazyPAD fold)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from _detect_helpers import one_blas_thread  # noqa: F401
from scipy import linalg, stats

from detect import MotorBalanceDetector, load_detector
from detect._motor_balance import effective_sample_size
from detect._motor_inputs import crazyflie_motors, helmert, mixer, weak_rotor_patterns
from detect.registry import get
from flightdata import HEALTHY, DetectionError, Flight, RotorFault, read_log, simulate_batch


def _gauss_flight(seed, *, n=4, T=400.0, fs=10.0, mean=None, stuck=None, label=HEALTHY):
    """A flight whose motor commands are iid Gaussian around a trim (so window means are
    iid); ``stuck = (motor, value, from_s)`` freezes one motor."""
    rng = np.random.default_rng(seed)
    N = int(T * fs)
    u = 1500.0 + 10.0 * rng.standard_normal((N, n)) + (0.0 if mean is None else mean)
    if stuck is not None:
        k, value, t0 = stuck
        u[int(t0 * fs) :, k] = value
    y = rng.standard_normal((N, 3))
    return Flight(np.arange(N) / fs, y, u, label=label, meta={"rc_range": [1000.0, 2000.0]})


def test_t2_matches_an_independent_closed_form():
    healthy = [_gauss_flight(s, T=200.0) for s in (1, 2)]
    det = MotorBalanceDetector(alpha=0.05, window_s=1.0).fit(healthy)
    test = _gauss_flight(3, T=30.0, mean=np.array([8.0, 0, 0, 0]))
    # reference: another orthonormal basis of the zero-sum space, np.cov and np.linalg.inv
    B = linalg.null_space(np.ones((1, 4)))
    feats = [((f.u - 1000.0) / 1000.0).reshape(-1, 10, 4).mean(axis=1) @ B for f in healthy]
    X = np.vstack(feats)
    m, C = X.mean(axis=0), np.cov(X.T)
    x = ((test.u - 1000.0) / 1000.0).reshape(-1, 10, 4).mean(axis=1) @ B
    ref = np.einsum("wi,ij,wj->w", x - m, np.linalg.inv(C), x - m)
    np.testing.assert_allclose(det.statistic(test.window_array(1.0)), ref, rtol=1e-8)
    # theoretical threshold: T2/(1+1/N) ~ nu p/(nu-p+1) F(p, nu-p+1), nu = N_eff - 1
    N, p = det.n_eff_, 3
    nu = N - 1
    thr = (1 + 1 / N) * nu * p / (nu - p + 1) * stats.f.isf(0.05, p, nu - p + 1)
    assert det.threshold_ == pytest.approx(thr, rel=1e-12)
    assert det.df_ == (3, pytest.approx(nu - p + 1))
    # non-overlapping iid windows: N_eff close to the 400 windows
    assert 300 < det.n_eff_ <= 400


def test_theoretical_false_alarms_within_a_binomial_bound():
    det = MotorBalanceDetector(alpha=0.05, window_s=1.0).fit([_gauss_flight(s) for s in (4, 5)])
    w = [_gauss_flight(s, T=200.0).window_array(1.0) for s in range(10, 15)]
    fa = sum(sum(d.is_fault for d in det.decide_batch(x)) for x in w)
    n = sum(len(x) for x in w)
    lo, hi = stats.binom.interval(0.999, n, 0.05)
    assert lo <= fa <= hi, (fa, n)


def test_flight_evidence_matches_a_running_two_sample_t2():
    """evidence="flight": the T² of the flight-so-far mean, n N / (n + N) (x_k - mu)'
    S^-1 (x_k - mu) (Hotelling's two-sample form), here from np.cumsum and
    np.linalg.inv, on the one-window scale (divided by N / (1 + N)); one call or one
    window per call give the same, and a window starting earlier starts a new flight."""
    healthy = [_gauss_flight(s, T=200.0) for s in (1, 2)]
    kw = {"alpha": 0.05, "window_s": 1.0}
    win = MotorBalanceDetector(**kw).fit(healthy)
    det = MotorBalanceDetector(**kw, evidence="flight").fit(healthy)
    assert det.sequential and not win.sequential
    assert det.threshold_ == win.threshold_ and det.n_eff_ == win.n_eff_
    test = _gauss_flight(3, T=30.0, mean=np.array([3.0, 0, 0, 0]))
    w = test.window_array(1.0)
    B = helmert(4).T
    feats = lambda f: ((f.u - 1000.0) / 1000.0).reshape(-1, 10, 4).mean(axis=1) @ B  # noqa: E731
    X = np.vstack([feats(f) for f in healthy])
    Sinv = np.linalg.inv(np.cov(X.T))
    x = feats(test)
    k = np.arange(1, len(x) + 1)[:, None]
    D = np.cumsum(x, axis=0) / k - X.mean(axis=0)
    N = det.n_eff_
    n = k[:, 0].astype(float)  # non-overlapping windows: n_k = k
    ref = np.einsum("wi,ij,wj->w", D, Sinv, D) * (n * N / (n + N)) * (1 + N) / N
    q = np.array([d.statistic for d in det.reset().decide_batch(w)])
    np.testing.assert_allclose(q, ref, rtol=1e-8)
    one = [det.decide_batch(w.batch_of(i))[0].statistic for i in range(len(w))]
    np.testing.assert_allclose(one, q, rtol=1e-12)  # continues from the last call
    # the same flight again, without reset: its first window starts a new run
    again = det.decide_batch(w)
    np.testing.assert_allclose([d.statistic for d in again], q, rtol=1e-12)
    assert q[0] == pytest.approx(win.decide_batch(w)[0].statistic, rel=1e-12)
    # a small lasting offset: single windows rarely see it, the flight so far does
    long = _gauss_flight(4, T=200.0, mean=np.array([3.0, -3.0, 0, 0]))
    lw = long.window_array(1.0)
    single = np.mean([d.is_fault for d in win.decide_batch(lw)])
    flight = [d.is_fault for d in det.reset().decide_batch(lw)]
    # single windows: noncentrality 18 us^2 / (10 us^2) = 1.8, power about 0.19 (chi-square)
    assert single < 0.3 and all(flight[100:]), (single, np.mean(flight))
    # under H0 the flight-so-far statistic keeps the one-window law: its 20th window
    # alarms in alpha of independent healthy flights (binomial bound)
    last = [
        det.reset().decide_batch(_gauss_flight(s, T=20.0).window_array(1.0))[-1]
        for s in range(100, 500)
    ]
    lo, hi = stats.binom.interval(0.999, len(last), 0.05)
    assert lo <= sum(d.is_fault for d in last) <= hi
    with pytest.raises(DetectionError, match="'evidence'"):
        MotorBalanceDetector(evidence="session").fit(healthy)


def test_flight_evidence_saved_and_loaded(tmp_path):
    """A loaded detector keeps evidence="flight" and starts a new flight (no state saved)."""
    det = MotorBalanceDetector(window_s=1.0, evidence="flight").fit([_gauss_flight(1, T=100.0)])
    w = _gauss_flight(2, T=20.0, mean=np.array([3.0, 0, 0, 0])).window_array(1.0)
    det.decide_batch(w)  # leaves a flight in progress
    back = load_detector(det.save(tmp_path / "mb.json"))
    assert back.evidence == "flight" and back.sequential
    ref = [d.statistic for d in det.reset().decide_batch(w)]
    assert [d.statistic for d in back.decide_batch(w)] == pytest.approx(ref, rel=1e-12)


def test_effective_sample_size_counts_overlap():
    # windows of 10 iid samples stepped 2: N_eff ~ W step / window = W / 5
    rng = np.random.default_rng(6)
    x = rng.standard_normal((20000, 3))
    Z = np.lib.stride_tricks.sliding_window_view(x, 10, axis=0)[::2].mean(axis=2)
    W = Z.shape[0]
    assert effective_sample_size(Z - Z.mean(axis=0), overlap=4) == pytest.approx(W / 5, rel=0.15)
    assert effective_sample_size(Z[::5] - Z.mean(axis=0), overlap=0) == pytest.approx(
        W / 5, rel=0.15
    )


def test_mixers_and_weak_rotor_patterns():
    # Crazyflie mixer of the data README
    m = crazyflie_motors(np.array([100.0, 50.0, 10.0, 40000.0]))
    np.testing.assert_allclose(
        m, [40000 - 50 + 25 + 10, 40000 - 50 - 25 - 10, 40000 + 50 - 25 + 10, 40000 + 50 + 25 - 10]
    )
    H = helmert(5)
    np.testing.assert_allclose(H @ H.T, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(H @ np.ones(5), 0.0, atol=1e-12)
    # a quad's mixer is square: only the weak motor rises (P = I)
    G = weak_rotor_patterns(mixer("quad-plus"))
    np.testing.assert_allclose(G, np.eye(4) - 0.25, atol=1e-12)
    # hexa: the weak motor rises, its opposite falls (P e_k has 2/3 on k)
    G = weak_rotor_patterns(mixer("hexa-x"))
    np.testing.assert_allclose(np.diag(G) + 1 / 6, 2 / 3, atol=1e-12)
    with pytest.raises(DetectionError, match="unknown frame 'octa'"):
        mixer("octa")


@pytest.fixture(scope="module", params=["mambo", "hexa680"])
def rotor_faults(request):
    n = 4 if request.param == "mambo" else 6
    fs = 50.0 if n == 4 else 10.0
    faults = [None, None] + [
        RotorFault(rotor=k, onset_s=5.0, thrust_loss=0.15) for k in range(1, n + 1)
    ]
    flights = simulate_batch(
        request.param, duration_s=20.0, fs=fs, faults=faults, seeds=list(range(len(faults)))
    )
    return n, [f.airborne() for f in flights]


def test_names_the_rotor_and_its_thrust_deficit(rotor_faults):
    n, flights = rotor_faults
    det = MotorBalanceDetector(alpha=0.01, window_s=2.0, step_s=1.0).fit(flights[:2])
    assert det.frame_ == ("quad-x" if n == 4 else "hexa-x")
    # thrust_loss is a loss of rotor speed: thrust deficit 1 - 0.85^2 = 27.75 %
    truth = 100.0 * (1.0 - 0.85**2)
    for k, f in enumerate(flights[2:], start=1):
        w = f.window_array(2.0, 1.0)
        late = w.t_start >= f.meta["fault_onset_s"] + 2.0
        ds = [d for d, keep in zip(det.decide_batch(w), late) if keep]
        assert all(d.is_fault and d.extras["rotor"] == k for d in ds), f.label
        deficit = np.median([d.extras["thrust_deficit_pct"] for d in ds])
        # exact for a quad; first order for the hexa (measured 24.5-26.9 %)
        assert deficit == pytest.approx(truth, abs=1.5 if n == 4 else 4.0)


def test_stuck_actuator_in_training_and_decision():
    # a healthy flight with a constant motor: the covariance loses rank, fit must not fail
    frozen = _gauss_flight(7, T=100.0, stuck=(1, 1500.0, 0.0))
    det = MotorBalanceDetector(alpha=0.05, window_s=1.0).fit([_gauss_flight(8), frozen])
    assert np.isfinite(det.threshold_)
    # motor 3 stops following the mixer and holds 1300 us: named as stuck
    f = _gauss_flight(9, T=20.0, stuck=(2, 1300.0, 10.0))
    ds = det.decide_batch(f.window_array(1.0))
    late = [d for d, t in zip(ds, f.window_array(1.0).t_start) if t >= 10.0]
    assert all(d.is_fault and d.extras["rotor"] == 3 for d in late)
    assert all(d.extras["mode"] == "stuck" for d in late)


def test_raw_and_normalised_flights_give_the_same_statistic():
    def ranged(f):
        rng = {c: {"min": 1000.0, "max": 2000.0, "signed": False} for c in f.u_names}
        return f.replace(meta={"input_range": rng})

    healthy = [ranged(_gauss_flight(s, T=100.0)) for s in (1, 2)]
    test = ranged(_gauss_flight(3, T=20.0, mean=np.array([8.0, 0, 0, 0])))
    raw = MotorBalanceDetector(window_s=1.0).fit(healthy)
    norm = MotorBalanceDetector(window_s=1.0).fit([f.normalised() for f in healthy])
    np.testing.assert_allclose(
        raw.statistic(test.window_array(1.0)),
        norm.statistic(test.normalised().window_array(1.0)),
        rtol=1e-9,
    )
    d = raw.decide_batch(test.window_array(1.0))[0]
    assert np.isfinite(d.extras["thrust_deficit_pct"])


def test_bad_input():
    h = [_gauss_flight(1, T=50.0)]
    with pytest.raises(DetectionError, match="'features'"):
        MotorBalanceDetector(features=("spread",)).fit(h)
    with pytest.raises(DetectionError, match="'reference'"):
        MotorBalanceDetector(reference="session").fit(h)
    det = MotorBalanceDetector(window_s=1.0).fit(h)
    with pytest.raises(DetectionError, match="calibrated on windows of 10 samples"):
        det.decide_batch(h[0].window_array(2.0))
    six = _gauss_flight(1, n=6, T=50.0)
    with pytest.raises(DetectionError, match="names no frame"):
        MotorBalanceDetector().fit([six])
    assert get("motor_balance").build(window_s=2.0).window_s == 2.0


# ---------------------------------------------------------------------------- real logs
def _sitl_onset(path):
    """Test-engineer truth: the first PARM change of a SERVOn_FUNCTION (pymavlink)."""
    from pymavlink import mavutil

    log, first = mavutil.mavlink_connection(str(path)), {}
    while (msg := log.recv_match(type=["PARM"])) is not None:
        name = msg.Name
        if name.startswith("SERVO") and name.endswith("_FUNCTION"):
            if name in first and msg.Value != first[name]:
                return msg.TimeUS / 1e6, int(name[5:-9])
            first.setdefault(name, msg.Value)
    raise AssertionError(f"no SERVOn_FUNCTION change in {path}")


@pytest.mark.realdata
def test_sitl_failed_motor_named_within_one_second(shared_data):
    for frame in ("hexa-plus", "quad-plus"):
        flights = []
        for path in sorted((shared_data / "ardupilot-sitl-motor" / frame).glob("m?.bin")):
            onset, motor = _sitl_onset(path)
            assert motor == int(path.stem[1])  # the file name agrees with the log
            f = read_log(path)
            start = f.airborne_segments()[0].t[0] + 2.0
            f = f.slice_time(start, onset + 1.5)
            flights.append((f.replace(meta={**f.meta, "fault_onset_s": onset}), onset, motor))
        for i, (f, onset, motor) in enumerate(flights):
            healthy = [g.slice_time(None, o) for j, (g, o, _) in enumerate(flights) if j != i]
            det = MotorBalanceDetector(alpha=0.01, window_s=1.0, step_s=0.1).fit(healthy)
            w = f.slice_time(onset + 1.0 - 1.05, onset + 1.0 + 0.01).window_array(1.0)
            d = det.decide_batch(w)[-1]
            assert d.is_fault and d.extras["rotor"] == motor, (frame, motor, d.extras)


@pytest.mark.realdata
def test_crazypad_fold_names_m3(shared_data):
    """One leave-one-log-out fold: healthy logs of both aircraft but E8_log01, each
    aircraft referenced to its own; E8_log01 healthy and with a 3 mm cut on M3."""
    with open(shared_data / "manifest.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["dataset"] == "crazypad"]
    healthy, test = [], {}
    for r in rows:
        held = r["flight_id"] == "E8_log01"
        if r["condition"] not in ("normal", "cut_m3_3mm") or (
            r["condition"] != "normal" and not held
        ):
            continue
        for s in read_log(shared_data / r["path"]).airborne_segments():
            s = s.resample(100.0)
            s = s.replace(meta={**s.meta, "aircraft": r["aircraft"]})
            (test.setdefault(r["condition"], []) if held else healthy).append(s)
    det = MotorBalanceDetector(alpha=0.03, window_s=1.0, reference="aircraft").fit(healthy)
    assert det.frame_ == "crazyflie" and sorted(det.references_) == ["cf21_E8", "cf21_E9"]
    dec = {
        c: [d for s in fl for d in det.decide_batch(s.window_array(1.0))] for c, fl in test.items()
    }
    assert np.mean([d.is_fault for d in dec["normal"]]) <= 0.1
    cut = [d for d in dec["cut_m3_3mm"] if d.is_fault]
    assert len(cut) >= 0.7 * len(dec["cut_m3_3mm"])
    assert all(d.extras["rotor"] == 3 and d.extras["reference"] == "cf21_E8" for d in cut)
