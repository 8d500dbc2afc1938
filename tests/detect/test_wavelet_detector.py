"""Tests of detect._wavelet: WaveletLSTMDetector and BPDetector."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from classify import wpd_features
from detect import BPDetector, DetectionError, NotFittedError, WaveletLSTMDetector
from flightdata import HEALTHY, Flight

torch.set_num_threads(1)

FS = 200.0
LSTM_SMALL = dict(hidden_size=16, max_epochs=200, patience=50, lr=0.05, batch_size=16)


def _vibration_flight(label: str, seed: int, duration_s: float = 12.0, onset_s=None) -> Flight:
    """Gyro noise plus a 1P-like tone whose amplitude grows with the blade damage."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * FS)) / FS
    amp = {"healthy": 0.0, "broken5": 0.08, "broken15": 0.15}[label]
    f1p = 55.0 + rng.uniform(-2, 2)
    y = 0.02 * rng.standard_normal((t.size, 3))
    tone = np.sin(2 * np.pi * f1p * t + rng.uniform(0, 2 * np.pi))
    on = np.ones_like(t) if onset_s is None else (t >= onset_s).astype(float)
    y += amp * on[:, None] * tone[:, None] * np.array([1.0, 0.8, 0.2])
    meta = {"name": f"{label}_{seed}"}
    if onset_s is not None:
        meta["fault_onset_s"] = onset_s
    return Flight(t, y, label=label, meta=meta, fs=FS)


@pytest.fixture(scope="module")
def toy_flights():
    healthy = [_vibration_flight(HEALTHY, s) for s in range(4)]
    faulty = [_vibration_flight(lab, 10 + s) for lab in ("broken5", "broken15") for s in range(4)]
    test = [
        _vibration_flight(lab, 100 + k) for k, lab in enumerate(["healthy", "broken5", "broken15"])
    ]
    return healthy, faulty, test


@pytest.fixture(scope="module")
def fitted_lstm(toy_flights):
    healthy, faulty, _ = toy_flights
    # the machinery tests use one window per decision (seq_len=1, the default before the
    # study's 8), which keeps them fast and their figures as measured
    return WaveletLSTMDetector(seq_len=1, **LSTM_SMALL).fit(healthy, faulty)


def _accuracy(det, flights) -> float:
    hits, n = 0, 0
    for f in flights:
        w = f.window_array(1.0, 1.0)
        det.reset()
        d = det.decide_batch(w)
        hits += sum(di.label == t for di, t in zip(d, w.labels))
        n += len(w)
    return hits / n


def test_lstm_detector_identifies_toy_faults(fitted_lstm, toy_flights):
    _, _, test = toy_flights
    assert fitted_lstm.classes_ == ["healthy", "broken15", "broken5"]
    assert _accuracy(fitted_lstm, test) == 1.0


def test_decisions_carry_probabilities(fitted_lstm, toy_flights):
    f = toy_flights[2][1]
    ds = fitted_lstm.decide_batch(f.window_array(1.0))
    for d in ds:
        assert set(d.extras["proba"]) == {"healthy", "broken5", "broken15"}
        assert d.statistic == d.score == max(d.extras["proba"].values())
        assert abs(sum(d.extras["proba"].values()) - 1.0) < 1e-12
        assert d.label == max(d.extras["proba"], key=d.extras["proba"].get)
    # decide on a single Flight window gives the same as the batch
    one = fitted_lstm.decide(next(f.windows(1.0)))
    assert one.label == ds[0].label and abs(one.score - ds[0].score) < 1e-12


def test_features_follow_the_axes(toy_flights):
    f = toy_flights[0][0]
    w = f.window_array(1.0)
    det = BPDetector(axes=("x", "z"))
    np.testing.assert_array_equal(det.features(w), np.log(wpd_features(w.y[:, :, [0, 2]])))
    raw = BPDetector(axes=("x", "z"), log_features=False)
    np.testing.assert_array_equal(raw.features(w), wpd_features(w.y[:, :, [0, 2]]))


def test_log_features_refuse_a_dead_gyro_window(toy_flights):
    f = toy_flights[0][0]
    y = f.y.copy()
    y[400:600, 1] = 0.25  # a stuck pitch-rate channel for the third second
    w = f.replace(y=y).window_array(1.0)
    with pytest.raises(DetectionError, match=r"window 2 \(starting at t = 2 s\).*stuck"):
        WaveletLSTMDetector().features(w)
    assert np.isfinite(WaveletLSTMDetector(log_features=False).features(w)).all()


def test_bp_detector_on_the_same_features(toy_flights):
    healthy, faulty, test = toy_flights
    det = BPDetector(max_epochs=1000).fit(healthy, faulty)
    assert det.classes_[0] == HEALTHY
    # clearly separable amplitudes: BP also gets nearly every window
    assert _accuracy(det, test) >= 0.9


def test_per_window_truth_before_the_onset():
    # a fault starting at 6 s: windows ending before it are trained as healthy
    healthy = [_vibration_flight(HEALTHY, 200)]
    faulty = [_vibration_flight("broken15", 201, onset_s=6.0)]
    det = BPDetector(axes=("x",), max_epochs=300).fit(healthy, faulty)
    w = faulty[0].window_array(1.0)
    assert w.labels[:5] == [HEALTHY] * 5 and w.labels[-5:] == ["broken15"] * 5
    labels = [d.label for d in det.decide_batch(w)]
    assert labels[:5] == [HEALTHY] * 5 and labels[-5:] == ["broken15"] * 5


def test_sequential_lstm_keeps_history_between_batches(toy_flights):
    healthy, faulty, test = toy_flights
    det = WaveletLSTMDetector(seq_len=3, **LSTM_SMALL).fit(healthy, faulty)
    assert det.sequential
    w = test[2].window_array(1.0)
    det.reset()
    whole = [d.score for d in det.decide_batch(w)]
    det.reset()
    pieces = [d.score for k in range(len(w)) for d in det.decide_batch([w[k]])]
    np.testing.assert_allclose(pieces, whole, rtol=0, atol=1e-12)
    assert WaveletLSTMDetector().sequential  # seq_len=8 by default
    assert not WaveletLSTMDetector(seq_len=1).sequential


def test_sequence_longer_than_the_flight_is_a_clear_error(toy_flights):
    healthy, faulty, _ = toy_flights
    with pytest.raises(DetectionError, match=r"seq_len=20.*holds only 12"):
        WaveletLSTMDetector(seq_len=20, **LSTM_SMALL).fit(healthy, faulty)


def test_bad_input(toy_flights, fitted_lstm):
    healthy, faulty, _ = toy_flights
    with pytest.raises(NotFittedError):
        WaveletLSTMDetector().decide_batch(healthy[0].window_array(1.0))
    with pytest.raises(DetectionError, match="parameter 'axes'"):
        BPDetector(axes=("x", "w")).fit(healthy, faulty)
    with pytest.raises(DetectionError, match="one class only"):
        BPDetector().fit(healthy, [])
    with pytest.raises(DetectionError, match="trained on windows of 200 samples"):
        fitted_lstm.decide_batch(healthy[0].window_array(0.5))
    with pytest.raises(DetectionError, match="at least 56 samples"):
        BPDetector(window_s=0.25).fit(healthy, faulty)
    two_axes = healthy[0].select(y=["y0", "y1"])
    with pytest.raises(DetectionError, match="2 output channel"):
        BPDetector().fit([two_axes], faulty)
    unlabelled = healthy[0].replace(label=None)
    with pytest.raises(DetectionError, match="has no label"):
        BPDetector().fit([unlabelled], faulty)


@pytest.mark.realdata
def test_end_to_end_on_real_crazypad_logs(shared_data):
    from flightdata import read_log

    def segments(rel: str, label: str) -> list[Flight]:
        f = read_log(shared_data / "crazypad" / rel)
        return [s.resample(100.0).replace(label=label) for s in f.airborne_segments()]

    healthy = segments("normal/E8_log00.bin", HEALTHY)
    faulty = segments("cut_m3_3mm/E8_log00.bin", "cut_m3_3mm")
    det = BPDetector(max_epochs=300).fit(healthy, faulty)
    assert det.fs_ == 100.0 and det.window_length_ == 100
    test = segments("cut_m3_3mm/E8_log01.bin", "cut_m3_3mm")[0]
    w = test.window_array(1.0)
    ds = det.decide_batch(w)
    assert len(ds) == len(w) >= 5
    assert {d.label for d in ds} <= set(det.classes_)
    # a detector trained at 100 Hz refuses windows at another rate (the name/rate check
    # every detector shares, sysid.check_flight)
    with pytest.raises(DetectionError, match=r"fitted at 100 Hz.*sampled at 200 Hz.*resample"):
        det.decide_batch(test.resample(200.0).window_array(0.5))


@pytest.fixture(scope="module")
def ardrone_small():
    scenarios = pytest.importorskip("flightdata.sim.scenarios")
    flights = [f.airborne() for f in scenarios.ardrone(seed=0, quick=True)]
    train = [f for f in flights if f.meta["split"] == "train"]
    test = [f for f in flights if f.meta["split"] == "test"]
    return train, test


def test_end_to_end_on_the_simulated_ardrone_scenario(ardrone_small):
    train, test = ardrone_small
    healthy = [f for f in train if f.label == HEALTHY]
    faulty = [f for f in train if f.label != HEALTHY]
    # quick flights hold 7 windows, fewer than the default sequence of 8
    det = WaveletLSTMDetector(axes=("x", "y", "z"), seed=0, seq_len=1).fit(healthy, faulty)
    assert det.classes_ == ["healthy", "broken15", "broken5"]
    n = sum(len(f.window_array(1.0)) for f in test)
    acc = _accuracy(det, test)
    # the paper's LSTM reaches 96 %; at a true accuracy of 0.9 the chance of scoring
    # below 0.7 on n >= 30 windows is under 1e-3 (binomial tail)
    assert n >= 30
    assert acc >= 0.7
    again = WaveletLSTMDetector(axes=("x", "y", "z"), seed=0, seq_len=1).fit(healthy, faulty)
    w = test[0].window_array(1.0)
    assert [d.score for d in again.decide_batch(w)] == [d.score for d in det.decide_batch(w)]


def test_monitor_timeline_with_a_sequential_lstm(toy_flights):
    from detect import monitor

    healthy, faulty, test = toy_flights
    det = WaveletLSTMDetector(seq_len=2, **LSTM_SMALL).fit(healthy, faulty)
    f = test[1]
    tl = monitor(det, f, window_s=1.0, step_s=1.0)
    det.reset()
    ds = det.decide_batch(f.window_array(1.0))
    assert list(tl["decision"]) == [d.label for d in ds]
    np.testing.assert_allclose(tl["statistic"], [d.statistic for d in ds], rtol=0, atol=1e-12)
    assert list(tl["truth"]) == ["broken5"] * len(ds)


@pytest.mark.parametrize("kind", ["lstm", "bp"])
def test_save_load_gives_the_same_decisions(toy_flights, tmp_path, kind):
    healthy, faulty, test = toy_flights
    if kind == "lstm":
        det = WaveletLSTMDetector(axes=("x", "y"), seq_len=2, **LSTM_SMALL).fit(healthy, faulty)
    else:
        det = BPDetector(axes=("x", "y"), max_epochs=1000).fit(healthy, faulty)
    path = det.save(tmp_path / "det.json")
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["det.json", "det.net.json", "det.net.npz"]
    back = type(det).load(path)
    assert back.get_params() == det.get_params()
    assert back.classes_ == det.classes_ and back.window_length_ == det.window_length_
    assert back.y_names_ == det.y_names_ == healthy[0].y_names and back.fs_ == det.fs_
    for f in test:
        w = f.window_array(1.0)
        a = det.reset().decide_batch(w)
        b = back.reset().decide_batch(w)
        assert [d.label for d in a] == [d.label for d in b]
        np.testing.assert_array_equal([d.score for d in a], [d.score for d in b])


def test_load_refuses_bad_files(fitted_lstm, tmp_path):
    from _modelfile_helpers import edit_json

    from flightdata import ModelFileError

    with pytest.raises(NotFittedError):
        WaveletLSTMDetector().save(tmp_path / "unfitted.json")
    path = fitted_lstm.save(tmp_path / "det.json")
    with pytest.raises(
        ModelFileError,
        match="holds a 'multirotor-fdi/wavelet-lstm-detector' model, expected "
        "'multirotor-fdi/bp-detector'; load it with detect.WaveletLSTMDetector.load",
    ):
        BPDetector.load(path)
    doc = json.loads(path.read_text())
    bad = tmp_path / "old.json"
    bad.write_text(json.dumps({**doc, "schema_version": 0}))
    with pytest.raises(ModelFileError, match="older version.*version 2"):
        WaveletLSTMDetector.load(bad)
    weights = tmp_path / "det.net.npz"
    data = bytearray(weights.read_bytes())
    data[len(data) // 2] ^= 0xFF
    weights.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match="SHA-256"):
        WaveletLSTMDetector.load(path)
    weights.unlink()
    with pytest.raises(ModelFileError, match="does not exist"):
        WaveletLSTMDetector.load(path)
    with pytest.raises(ModelFileError, match="does not exist"):
        WaveletLSTMDetector.load(tmp_path / "nothing.json")
    # the network file is a part of the detector's: editing it is noticed there too
    path = fitted_lstm.save(tmp_path / "det.json")
    edit_json(tmp_path / "det.net.json", lambda d: d["body"]["classes"].reverse(), rehash_all=True)
    with pytest.raises(ModelFileError, match=r"'classifier' file .*det\.net\.json.* SHA-256"):
        WaveletLSTMDetector.load(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["body"]["classes"].reverse(), "'healthy' first"),
        (lambda d: d["body"]["params"].__setitem__("axes", ["x", "q"]), "parameter 'axes'"),
        (lambda d: d["body"]["params"].__setitem__("axes", ["x"]), "the network reads"),
        (lambda d: d["body"]["params"].__setitem__("seq_len", 0), "'seq_len'"),
        (lambda d: d["body"]["params"].__setitem__("hidden_size", 7), "network's parameters"),
        (lambda d: d["body"].__setitem__("window_length", 7), "window_length 7"),
        (lambda d: d["body"]["params"].pop("level"), r"lacks the key\(s\) \['level'\]"),
        # a file saved before the detectors recorded their channels: refused, re-save it
        (lambda d: d["body"].pop("y_names"), r"lacks the key\(s\) \['y_names'\].*re-save"),
        (lambda d: d["body"].__setitem__("y_names", ["p", "p", "r"]), "'y_names' must be"),
        (lambda d: d["files"]["classifier"].__setitem__("name", "/etc/hosts"), "plain file"),
    ],
)
def test_rehashed_edits_are_validated(fitted_lstm, tmp_path, change, message):
    from _modelfile_helpers import edit_json

    from flightdata import ModelFileError

    path = fitted_lstm.save(tmp_path / "det.json")
    edit_json(path, change, rehash_all=True)
    with pytest.raises(ModelFileError, match=message):
        WaveletLSTMDetector.load(path)


@pytest.mark.slow
def test_the_papers_axis_fusion_claim_on_the_ardrone_protocol():
    # Issue 7's evidence, seed 0, the paper's split (train 277/91/77, test 200/50/50):
    # the three-axis LSTM over 8-window sequences (the length grouped cross-validation on
    # the training flights picks in studies/wavelet_axis_fusion.py) must reach the paper's
    # 96 % and beat the BP network on the same log wavelet-packet features.
    from flightdata import scenarios

    flights = [f.airborne() for f in scenarios.ardrone(seed=0)]
    train = [f for f in flights if f.meta["split"] == "train"]
    test = [f for f in flights if f.meta["split"] == "test"]
    healthy = [f for f in train if f.label == HEALTHY]
    faulty = [f for f in train if f.label != HEALTHY]
    lstm = WaveletLSTMDetector(axes=("x", "y", "z"), seed=0, seq_len=8).fit(healthy, faulty)
    bp = BPDetector(axes=("x", "y", "z"), seed=0).fit(healthy, faulty)
    acc_lstm, acc_bp = _accuracy(lstm, test), _accuracy(bp, test)
    assert sum(len(f.window_array(1.0)) for f in test) == 300
    assert acc_lstm >= 0.96
    assert acc_lstm > acc_bp
