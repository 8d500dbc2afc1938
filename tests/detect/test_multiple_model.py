"""MultipleModelDetector: likelihoods against scipy, identification of the faulty input
channel on data from a known VARX, gate behaviour, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import one_blas_thread, simulate_flight  # noqa: F401
from scipy import stats
from statsmodels.stats.proportion import proportion_confint

from detect._multiple_model import MultipleModelDetector
from flightdata import DetectionError, Windows
from sysid import VARX

GAINS = {"rotor1": [0.3, 1, 1, 1], "rotor2": [1, 0.3, 1, 1], "rotor3": [1, 1, 0.3, 1]}


@pytest.fixture(scope="module")
def bank():
    healthy = [simulate_flight(20.0, 100.0, seed=200)]
    model = VARX(2, 2).fit(healthy)
    faulty = [
        simulate_flight(20.0, 100.0, seed=210 + k, input_gain=g, label=lab)
        for k, (lab, g) in enumerate(GAINS.items())
    ]
    det = MultipleModelDetector(model, 0.05).fit(healthy, faulty)
    return model, det


def test_classes_and_class_models(bank):
    model, det = bank
    assert det.classes_ == ["healthy", "rotor1", "rotor2", "rotor3"]
    assert det.models_["healthy"] is model
    # the rotor1 model sees a weaker first input column: B_0[:, 0] shrinks to ~0.3 of it
    b = det.models_["rotor1"].B_[0][:, 0]
    assert np.allclose(b, 0.3 * model.B_[0][:, 0], atol=0.08)


def test_log_likelihoods_match_scipy(bank):
    _, det = bank
    w = simulate_flight(2.0, 100.0, seed=220).window_array(1.0)
    ll = det.log_likelihoods(w)
    for j, lab in enumerate(det.classes_):
        est = det.models_[lab]
        for i in range(len(w)):
            e = est.residuals(w[i])
            ref = stats.multivariate_normal(np.zeros(3), est.sigma_).logpdf(e).sum()
            assert ll[i, j] == pytest.approx(ref, rel=1e-10)


def _identify(det, gains, seed0=300):
    truth, decided = [], []
    for k, (lab, g) in enumerate(gains.items()):
        f = simulate_flight(30.0, 100.0, seed=seed0 + k, input_gain=g, label=lab)
        for d in det.decide_batch(f.window_array(1.0)):
            truth.append(lab)
            decided.append(d.label)
    return np.array(truth), np.array(decided)


def test_identifies_the_faulty_channel_far_better_than_chance(bank):
    model, det = bank
    # without the gate every window goes to the most likely of 4 classes: chance is 1/4;
    # require the 99 % Wilson lower bound of the accuracy above 0.8
    nogate = MultipleModelDetector(model, gate=False).fit(None, _faulty_flights())
    truth, decided = _identify(nogate, GAINS)
    n, k = len(truth), int(np.sum(truth == decided))
    lo, _ = proportion_confint(k, n, alpha=0.01, method="wilson")
    assert lo > 0.8
    # with the chi-square gate, windows the gate flags are identified as well
    truth, decided = _identify(det, GAINS)
    flagged = decided != "healthy"
    assert flagged.sum() >= 10
    assert np.mean(truth[flagged] == decided[flagged]) > 0.8
    # the gate is the weak link for an input-gain fault: the nis test sees only the
    # extra residual variance, the class models see the structure
    assert flagged.mean() < np.mean(truth == _identify(nogate, GAINS)[1])


def test_gate_keeps_healthy_windows_healthy(bank):
    _, det = bank
    f = simulate_flight(60.0, 100.0, seed=400)
    dec = det.decide_batch(f.window_array(1.0))
    fa = np.mean([d.is_fault for d in dec])
    hi = stats.binom.interval(0.99, len(dec), 0.05)[1] / len(dec)
    assert fa <= hi + 0.05  # the healthy VARX is estimated, not exact
    for d in dec:
        assert set(d.extras["log_likelihoods"]) == set(det.classes_)
        assert 0.0 < d.score <= 1.0


def test_without_gate_argmax_over_all_classes(bank):
    model, det = bank
    nogate = MultipleModelDetector(model, gate=False).fit(None, _faulty_flights())
    w = simulate_flight(5.0, 100.0, seed=401).window_array(1.0)
    ll = nogate.log_likelihoods(w)
    labels = [d.label for d in nogate.decide_batch(w)]
    assert labels == [nogate.classes_[i] for i in np.argmax(ll, axis=1)]


def _faulty_flights():
    return [
        simulate_flight(20.0, 100.0, seed=210 + k, input_gain=g, label=lab)
        for k, (lab, g) in enumerate(GAINS.items())
    ]


def test_bad_input(bank):
    model, det = bank
    f = simulate_flight(3.0, 100.0, seed=402)
    with pytest.raises(DetectionError, match="faulty_flights is empty"):
        MultipleModelDetector(model).fit([f], [])
    with pytest.raises(DetectionError, match="label"):
        MultipleModelDetector(model).fit([f], [f.replace(label=None)])
    with pytest.raises(DetectionError, match="cannot be fitted"):
        MultipleModelDetector(model).fit([f], [f.slice_time(0, 0.05).replace(label="rotor1")])
    with pytest.raises(DetectionError, match="max_lag_"):
        det.decide(f.slice_time(0, 0.01))
    with pytest.raises(DetectionError, match="outputs"):
        det.decide_batch(Windows.stack([f.select(y=["y0"])]))


@pytest.mark.slow
def test_identifies_the_faulty_rotor_of_the_hexacopter_scenario():
    from flightdata import scenarios

    flights = scenarios.hexacopter(seed=0, quick=True)  # 1 train + 1 test flight per class
    train = [f for f in flights if f.meta["split"] == "train"]
    test = [f for f in flights if f.meta["split"] == "test"]
    healthy = [f for f in train if f.label == "healthy"]
    model = VARX(2, 2, trend="c").fit(healthy)
    det = MultipleModelDetector(model, 0.05, window_s=10.0)
    det.fit(healthy, [f for f in train if f.label != "healthy"])
    assert det.classes_ == ["healthy", "back", "front", "side"]
    truth, decided = [], []
    for f in test:
        for d in det.decide_batch(f.window_array(10.0, 1.0)):
            truth.append(f.label)
            decided.append(d.label)
    truth, decided = np.array(truth), np.array(decided)
    faulty = truth != "healthy"
    k, n = int(np.sum(truth[faulty] == decided[faulty])), int(faulty.sum())
    lo, _ = proportion_confint(k, n, alpha=0.01, method="wilson")
    # chance among the three rotors is 1/3; stated margin: the 99 % Wilson lower bound of
    # the identification rate over the faulty test windows is at least 0.75
    assert lo >= 0.75


def test_a_class_with_a_stuck_input_drops_that_column():
    # class "stuck3": input u2 holds one value (a failed motor's output); its VARX would be
    # rank deficient, so that class model uses u0, u1, u3 only; the healthy model all four
    healthy = [simulate_flight(20.0, 100.0, seed=60 + k) for k in range(2)]
    base = simulate_flight(20.0, 100.0, seed=62, input_gain=[1, 1, 0, 1])
    u = np.array(base.u)
    u[:, 2] = 0.7
    stuck = base.replace(u=u, label="stuck3")
    other = simulate_flight(20.0, 100.0, seed=63, mean_shift=[0.5, 0, 0], label="shift")
    model = VARX(2, 2).fit(healthy[:1])
    det = MultipleModelDetector(model, 0.05).fit(healthy, [stuck, other])
    assert det.input_columns_ == {
        "healthy": [0, 1, 2, 3],
        "shift": [0, 1, 2, 3],
        "stuck3": [0, 1, 3],
    }
    assert det.models_["stuck3"].n_inputs_ == 3
    # its likelihood equals a VARX fitted on the three varying inputs alone (reference)
    ref = VARX(2, 2).fit([stuck.select(u=["u0", "u1", "u3"])])
    w = stuck.window_array(1.0)
    E = ref.residuals_batch(w.y, w.u[:, :, [0, 1, 3]])
    sig = np.asarray(ref.sigma_)
    ll = (
        -0.5 * np.einsum("wti,ij,wtj->w", E, np.linalg.inv(sig), E)
        - 0.5 * E.shape[1] * (np.linalg.slogdet(2 * np.pi * sig)[1])
    )
    np.testing.assert_allclose(det.log_likelihoods(w)[:, det.classes_.index("stuck3")], ll)
