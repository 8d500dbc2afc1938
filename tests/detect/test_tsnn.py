"""Tests of detect._tsnn: the TSNN detector end to end on a small simulated scenario."""

from __future__ import annotations

import numpy as np
import pytest

from detect import TSNNDetector, monitor
from flightdata import HEALTHY, DetectionError, Flight, ModelFileError, scenarios
from sysid import VARX


def _halves(f: Flight) -> list[Flight]:
    mid = f.t[0] + 0.5 * f.duration_s
    a = f.slice_time(None, mid - 1e-9)
    b = f.slice_time(mid, None)
    return [
        a.replace(meta={**f.meta, "name": f.name + "_a"}),
        b.replace(meta={**f.meta, "name": f.name + "_b"}),
    ]


@pytest.fixture(scope="module")
def scenario():
    """Quick mambo protocol: train/test flights cut to their steady segments."""
    fl = scenarios.mambo(seed=0, quick=True)
    train, test = scenarios.split(fl, "train"), scenarios.split(fl, "test")
    healthy = []
    for f in train:
        if f.label == HEALTHY:
            # healthy and (still healthy) fault segment: two model flights each
            healthy += _halves(scenarios.healthy_segment(f)) + [scenarios.fault_segment(f)]
    faulty = [scenarios.fault_segment(f) for f in train if f.label != HEALTHY]
    tests = [scenarios.steady_segment(f) for f in test]
    return healthy, faulty, tests


@pytest.fixture(scope="module")
def fitted(scenario):
    healthy, faulty, _ = scenario
    return TSNNDetector(VARX(4, 4, 0), max_lag=20, hidden=8, n_restarts=2, max_iter=40).fit(
        healthy, faulty
    )


def test_end_to_end_accuracy_and_cross_fitting(scenario, fitted):
    healthy, _, tests = scenario
    assert fitted.n_features_ == 1029  # (m + n)^2 (L + 1), m = 3, n = 4, L = 20
    assert fitted.classifier_.n_weights_ == 8258
    assert sorted(fitted.cross_fitted_) == sorted(f.name for f in healthy)
    correct = total = 0
    for f in tests:
        d = fitted.decide_batch(f.window_array(1.0, 1.0))
        correct += sum(x.label == f.label for x in d)
        total += len(d)
    # 21 test windows; floor 15/21: below it a detector with a true accuracy of 0.9
    # would land with probability < 1.5 % (binomial tail)
    assert correct >= 15, (correct, total)


def test_deterministic_with_a_seed(scenario, fitted):
    healthy, faulty, tests = scenario
    again = TSNNDetector(VARX(4, 4, 0), max_lag=20, hidden=8, n_restarts=2, max_iter=40).fit(
        healthy, faulty
    )
    w = tests[0].window_array(1.0, 1.0)
    np.testing.assert_array_equal(fitted.predict_proba(w), again.predict_proba(w))


# The fit of ``fitted`` as the trainer computed it before its sample-space algebra was
# rewritten (commit 8638e4b: a Cholesky per shift, tr(A^-1) from solve_triangular with the
# identity, the Gram with explicit outer products): alpha, beta, gamma, log evidence, the
# restarts' evidences, decisions ("H" healthy, "F" front) and P(healthy) of the test windows.
_RECORDED_FIT = (1.6652410076484292, 999.9989272959596, 11.083213172990003, 98.11757836419201)
_RECORDED_EVIDENCES = (98.11638676244887, 98.11757836419201)
_RECORDED_DECISIONS = ("HHHFH", "HFHFFFFF", "FFFFFFFF")
_RECORDED_P_HEALTHY = (
    0.682386627569639, 0.9923824504058936, 0.9274510809879668, 0.04140715712855969,
    0.994680005364369, 0.825021581121586, 0.0018918887130616, 0.504232596592179,
    0.13116398182714328, 0.00200362215806718, 0.03581282793712019, 0.02341225248166788,
    0.00200889334536962, 0.00162732766919959, 0.00307188348812135, 0.00169649951420733,
    0.0016218060863283, 0.00254778215394899, 0.00166868474857425, 0.00163797009357499,
    0.00402994169245652,
)  # fmt: skip


def test_fit_and_decisions_match_the_recorded_trainer(scenario, fitted):
    tests = scenario[2]
    c = fitted.classifier_
    assert c.space_ == "sample" and c.n_iter_ == 40
    np.testing.assert_allclose(
        [c.alpha_, c.beta_, c.gamma_, c.log_evidence_], _RECORDED_FIT, rtol=1e-8
    )
    np.testing.assert_allclose(c.evidences_, _RECORDED_EVIDENCES, rtol=1e-8)
    decisions = tuple(
        "".join("H" if d.label == HEALTHY else "F" for d in fitted.decide_batch(w))
        for w in (f.window_array(1.0, 1.0) for f in tests)
    )
    assert decisions == _RECORDED_DECISIONS
    p = np.concatenate([fitted.predict_proba(f.window_array(1.0, 1.0))[:, 0] for f in tests])
    np.testing.assert_allclose(p, _RECORDED_P_HEALTHY, rtol=1e-8)


def test_decisions_and_monitor(scenario, fitted):
    f = scenario[2][1]
    d = fitted.decide(next(f.windows(1.0, 1.0)))
    assert d.label in fitted.classes_ and np.isnan(d.threshold)
    assert d.statistic == d.score == max(d.extras["proba"].values())
    tl = monitor(fitted, f, window_s=1.0, step_s=1.0)
    assert len(tl) == len(f.window_array(1.0, 1.0))
    assert set(tl["decision"]) <= set(fitted.classes_)


def test_ablation_uses_signal_features(scenario):
    healthy, faulty, tests = scenario
    det = TSNNDetector(
        VARX(4, 4, 0), max_lag=5, hidden=2, features="signal", n_restarts=1, max_iter=20
    ).fit(healthy, faulty)
    assert det.n_features_ == 49 * 6 and det.cross_fitted_ == []
    w = tests[0].window_array(1.0, 1.0)
    from classify import signal_ccf_features

    np.testing.assert_allclose(det.features_of(w), signal_ccf_features(w.y, w.u, 5))


def test_save_load_round_trip(tmp_path, scenario, fitted):
    path = fitted.save(tmp_path / "tsnn.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "tsnn.json",
        "tsnn.net.json",
        "tsnn.net.npz",
        "tsnn.varx.json",
        "tsnn.varx.npz",
    ]
    back = TSNNDetector.load(path)
    w = scenario[2][2].window_array(1.0, 1.0)
    np.testing.assert_array_equal(back.predict_proba(w), fitted.predict_proba(w))
    assert back.get_params(deep=False).keys() == fitted.get_params(deep=False).keys()
    npz = tmp_path / "tsnn.net.npz"
    npz.write_bytes(npz.read_bytes()[:-3] + b"xyz")
    with pytest.raises(ModelFileError, match="SHA-256"):
        TSNNDetector.load(path)


# Issue 15, item 3: the detector file and both of its parts are covered.
@pytest.mark.parametrize(
    ("target", "change", "rehash", "message"),
    [
        # reversing the class list would flip every decision
        ("tsnn.json", lambda d: d["body"]["classes"].reverse(), False, r"\['classes'\]"),
        (
            "tsnn.json",
            lambda d: d["body"]["classes"].reverse(),
            True,
            r"field 'classes' must be .*'healthy' first",
        ),
        ("tsnn.net.json", lambda d: d["body"]["classes"].reverse(), False, "'classifier' file"),
        (
            "tsnn.json",
            lambda d: d["files"]["model"].__setitem__("name", "../tsnn.varx.json"),
            True,
            "only a plain file name",
        ),
        (
            "tsnn.json",
            lambda d: d["files"]["classifier"].__setitem__("name", "/etc/passwd"),
            True,
            "only a plain file name",
        ),
        ("tsnn.json", lambda d: d["body"]["params"].__setitem__("max_lag", 3), False, "max_lag"),
        (
            "tsnn.json",
            lambda d: d["body"]["params"].__setitem__("features", "raw"),
            True,
            r"'features' of TSNNDetector must be one of \['residual', 'signal'\]",
        ),
        (
            "tsnn.json",
            lambda d: d["body"]["params"].__setitem__("hidden", 3),
            True,
            r"parameters \['hidden', .*\] differ from the network's",
        ),
        (
            "tsnn.json",
            lambda d: d["body"]["params"].pop("extra"),
            True,
            r"'params' lacks the key\(s\) \['extra'\]",
        ),
        (
            "tsnn.json",
            lambda d: d["body"].__setitem__("n_windows", 5),
            True,
            "n_windows 5 is not the sum of class_counts",
        ),
        (
            "tsnn.varx.json",
            lambda d: d["body"]["fitted"].__setitem__("fs_", 100.0),
            False,
            "'model' file",
        ),
    ],
)
def test_edited_files_are_refused(tmp_path, fitted, target, change, rehash, message):
    from _modelfile_helpers import edit_json

    inner = tmp_path / "m"
    inner.mkdir()
    path = fitted.save(inner / "tsnn.json")
    for name in ("tsnn.varx.json", "tsnn.varx.npz"):
        (tmp_path / name).write_bytes((inner / name).read_bytes())
    edit_json(inner / target, change, rehash_all=rehash)
    with pytest.raises(ModelFileError, match=message):
        TSNNDetector.load(path)


def test_pickle_in_place_of_a_part(tmp_path, fitted):
    from _modelfile_helpers import edit_json, plant_pickle

    path = fitted.save(tmp_path / "tsnn.json")
    plant_pickle(tmp_path / "tsnn.varx.npz", tmp_path / "RAN")
    edit_json(tmp_path / "tsnn.varx.json", lambda d: None, rehash_all=True)
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="pickles are never loaded"):
        TSNNDetector.load(path)
    assert not (tmp_path / "RAN").exists()


def test_bad_input(scenario, fitted):
    healthy, faulty, tests = scenario
    f = tests[0]
    # windows of mixed lengths
    w1 = f.slice_time(f.t[0], f.t[0] + 0.995)
    w2 = f.slice_time(f.t[0], f.t[0] + 0.5)
    with pytest.raises(DetectionError, match="length"):
        fitted.decide_batch([w1, w2])
    # windows of another length than the training windows
    with pytest.raises(DetectionError, match="trained on windows"):
        fitted.decide_batch(f.window_array(0.5, 0.5))
    # a healthy model with other channel counts than the flights
    two = VARX(2, 2, 0).fit([h.select(y=["p", "q"]) for h in healthy])
    with pytest.raises(DetectionError, match="outputs"):
        TSNNDetector(two, max_lag=3, model_flights=None).fit(healthy, faulty)
    with pytest.raises(DetectionError, match="outputs"):
        fitted.decide_batch(f.select(y=["p", "q"]).window_array(1.0, 1.0))
    # a class with a single window
    one = faulty[0].slice_time(faulty[0].t[0], faulty[0].t[0] + 1.2)
    with pytest.raises(DetectionError, match="single training window"):
        TSNNDetector(VARX(2, 2, 0), max_lag=3).fit(healthy, [one])
    # cross-fitting needs two model flights
    with pytest.raises(DetectionError, match="at least two flights"):
        TSNNDetector(VARX(2, 2, 0), max_lag=3).fit(healthy[:1], faulty)
    with pytest.raises(DetectionError, match="features"):
        TSNNDetector(VARX(2, 2, 0), features="raw").fit(healthy, faulty)
    unlabeled = healthy[0].replace(label=None)
    with pytest.raises(DetectionError, match="no label"):
        TSNNDetector(VARX(2, 2, 0)).fit([unlabeled], faulty)


def _pwm_flight(seed, *, trim=(0, 0, 0, 0), label="healthy", T=30.0):
    """Motor PWM around 1500 us with a per-motor trim (us), 10 Hz, ArduPilot range 1000-2000."""
    rng = np.random.default_rng(seed)
    N = int(T * 10)
    u = 1500.0 + np.asarray(trim, float) + 8.0 * rng.standard_normal((N, 4))
    y = rng.standard_normal((N, 3))
    return Flight(np.arange(N) / 10.0, y, u, label=label, meta={"rc_range": [1000.0, 2000.0]})


def test_improved_detector_keeps_its_input_range_and_schema(tmp_path):
    """The subclass's fitted input range is saved; the base class refuses its file."""
    from _modelfile_helpers import edit_json

    from detect import TSNNImprovedDetector

    healthy = [_pwm_flight(40), _pwm_flight(41)]
    faulty = [_pwm_flight(42, trim=(15, 0, 0, 0), label="rotor1")]
    kw = dict(max_lag=2, hidden=2, window_s=2.0, step_s=2.0, n_restarts=1, max_iter=5)
    det = TSNNImprovedDetector(VARX(1, 1, trend="c"), cross_fit=False, **kw).fit(healthy, faulty)
    assert det.scale_ == ((1000.0,) * 4, (1000.0,) * 4)  # per channel (offset, scale)
    path = det.save(tmp_path / "imp.json")
    back = TSNNImprovedDetector.load(path)
    assert back.scale_ == det.scale_
    w = _pwm_flight(43, trim=(15, 0, 0, 0)).window_array(2.0)
    np.testing.assert_array_equal(back.predict_proba(w), det.predict_proba(w))
    with pytest.raises(ModelFileError, match="load it with detect.TSNNImprovedDetector.load"):
        TSNNDetector.load(path)
    bad = {"offset": [1000.0] * 4, "scale": [-1000.0] * 4}
    edit_json(path, lambda d: d["body"].__setitem__("scale", bad), rehash_all=True)
    with pytest.raises(ModelFileError, match="field 'scale' must be null or"):
        TSNNImprovedDetector.load(path)
