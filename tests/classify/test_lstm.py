"""Tests of classify._lstm: the LSTM classifier over window-feature sequences."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from _modelfile_helpers import edit_arrays, edit_json, plant_pickle
from sklearn.base import clone

from classify import ClassificationError, NotFittedError, WaveletLSTM
from classify._lstm import make_sequences
from flightdata import ModelFileError

torch.set_num_threads(1)

SMALL = dict(hidden_size=6, max_epochs=60, patience=15, batch_size=32)


def _blobs(seed: int = 0, n: int = 30, k: int = 3, p: int = 4, sep: float = 4.0):
    rng = np.random.default_rng(seed)
    centres = sep * np.eye(k, p)
    X = np.concatenate([c + 0.3 * rng.standard_normal((n, p)) for c in centres])
    y = np.repeat(np.array(["healthy", "broken5", "broken15"][:k]), n)
    return X, y


@pytest.fixture(scope="module")
def fitted():
    X, y = _blobs()
    return X, y, WaveletLSTM(**SMALL).fit(X, y)


def _numpy_lstm_proba(model: WaveletLSTM, S: np.ndarray) -> np.ndarray:
    """Closed-form LSTM (PyTorch gate order i, f, g, o) plus softmax, from the state_dict."""
    sd = {k: v.numpy() for k, v in model.net_.state_dict().items()}
    Wi, Wh = sd["lstm.weight_ih_l0"], sd["lstm.weight_hh_l0"]
    b = sd["lstm.bias_ih_l0"] + sd["lstm.bias_hh_l0"]
    H = Wh.shape[1]
    Z = (S - model.mean_) / model.scale_
    h = np.zeros((S.shape[0], H))
    c = np.zeros_like(h)

    def sig(a):
        return 1.0 / (1.0 + np.exp(-a))

    for t in range(S.shape[1]):
        a = Z[:, t] @ Wi.T + h @ Wh.T + b
        i, f, g, o = (
            sig(a[:, :H]),
            sig(a[:, H : 2 * H]),
            np.tanh(a[:, 2 * H : 3 * H]),
            sig(a[:, 3 * H :]),
        )
        c = f * c + i * g
        h = o * np.tanh(c)
    logits = h @ sd["out.weight"].T + sd["out.bias"]
    e = np.exp(logits - logits.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def test_separable_toy_learned_to_100_percent(fitted):
    X, y, m = fitted
    assert m.score(X, y) == 1.0
    assert list(m.classes_) == ["broken15", "broken5", "healthy"]


def test_deterministic_for_a_seed(fitted):
    X, y, m = fitted
    again = WaveletLSTM(**SMALL).fit(X, y)
    np.testing.assert_array_equal(again.predict_proba(X), m.predict_proba(X))
    assert again.history_ == m.history_
    other = WaveletLSTM(**SMALL, seed=1).fit(X, y)
    assert not np.array_equal(other.predict_proba(X), m.predict_proba(X))


def test_predict_proba_rows_sum_to_one(fitted):
    X, _, m = fitted
    Xq = X + 3 * np.random.default_rng(1).standard_normal(X.shape)
    P = m.predict_proba(Xq)
    assert P.shape == (X.shape[0], 3)
    np.testing.assert_allclose(P.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(m.predict(Xq), m.classes_[P.argmax(axis=1)])


def test_network_is_an_lstm_then_softmax(fitted):
    X, _, m = fitted
    S, lengths = make_sequences(X, 4)
    full = lengths == 4
    assert full.sum() == X.shape[0] - 3
    np.testing.assert_allclose(m.predict_proba(S[full]), _numpy_lstm_proba(m, S[full]), rtol=1e-10)
    # a row near the start is read with the history it has: the LSTM over those steps only
    for i in range(3):
        short = S[i : i + 1, : lengths[i]]
        np.testing.assert_allclose(
            m.predict_proba(S[i : i + 1], lengths=lengths[i : i + 1]),
            _numpy_lstm_proba(m, short),
            rtol=1e-10,
        )


def test_early_stopping_keeps_the_best_validation_epoch(fitted):
    _, _, m = fitted
    h = m.history_
    assert len(h["train_loss"]) == len(h["val_loss"]) == m.n_epochs_
    # replay the rule: an epoch improves when its loss falls more than tol below the best
    best, best_epoch = np.inf, 0
    for e, v in enumerate(h["val_loss"]):
        if v < best - m.tol:
            best, best_epoch = v, e
    assert m.best_epoch_ == best_epoch
    assert h["val_loss"][m.best_epoch_] <= min(h["val_loss"]) + m.tol
    assert m.n_epochs_ <= SMALL["max_epochs"]
    stopped_early = m.n_epochs_ < SMALL["max_epochs"]
    assert not stopped_early or m.n_epochs_ - 1 - m.best_epoch_ == SMALL["patience"]


def test_sequence_memory_solves_a_task_one_window_cannot():
    # the class of window t is the sign of a feature of window t-1: invisible at seq_len=1
    rng = np.random.default_rng(3)
    n_flights, n = 6, 40
    X = rng.standard_normal((n_flights * n, 2))
    groups = np.repeat(np.arange(n_flights), n)
    prev = np.roll(X[:, 0], 1)
    keep = np.tile(np.arange(n) > 0, n_flights)
    y = np.where(prev > 0, "a", "b")
    y[~keep] = "a"
    kw = dict(hidden_size=8, max_epochs=150, patience=40, lr=0.02, batch_size=32)
    one = WaveletLSTM(seq_len=1, **kw).fit(X, y, groups=groups)
    two = WaveletLSTM(seq_len=2, **kw).fit(X, y, groups=groups)
    Xt = rng.standard_normal((n_flights * n, 2))
    yt = np.where(np.roll(Xt[:, 0], 1) > 0, "a", "b")
    yt[~keep] = "a"
    acc1 = np.mean(one.predict(Xt, groups=groups)[keep] == yt[keep])
    acc2 = np.mean(two.predict(Xt, groups=groups)[keep] == yt[keep])
    # chance is 0.5; with 234 test windows a binomial(0.5) accuracy exceeds 0.62 with p < 1e-4
    assert acc1 < 0.62
    assert acc2 > 0.9


def test_make_sequences_against_a_loop():
    X = np.arange(14, dtype=float).reshape(7, 2)
    groups = np.array([5, 5, 5, 9, 9, 9, 9])
    groups = np.array([5, 9, 5, 9, 5, 9, 9])  # interleaved groups keep their own order
    S, lengths = make_sequences(X, 3, groups)
    ref = np.zeros((7, 3, 2))
    ref_len = np.empty(7, dtype=int)
    for i in range(7):
        rows = [j for j in range(7) if groups[j] == groups[i]]
        history = rows[max(rows.index(i) - 2, 0) : rows.index(i) + 1]
        ref_len[i] = len(history)
        ref[i, : len(history)] = X[history]
    np.testing.assert_array_equal(S, ref)
    np.testing.assert_array_equal(lengths, ref_len)
    S1, n1 = make_sequences(X, 1)
    np.testing.assert_array_equal(S1, X[:, None, :])
    np.testing.assert_array_equal(n1, np.ones(7))


def test_sequence_longer_than_a_flight_is_a_clear_error():
    X, y = _blobs(n=4)
    groups = np.repeat([0, 1, 2], 4)
    with pytest.raises(ClassificationError, match="seq_len=5 windows is longer than 3 group"):
        WaveletLSTM(seq_len=5, **SMALL).fit(X, y, groups=groups)


def test_save_load_roundtrip_and_tampering(fitted, tmp_path):
    X, _, m = fitted
    path = m.save(tmp_path / "lstm.json")
    back = WaveletLSTM.load(path)
    np.testing.assert_array_equal(back.predict_proba(X), m.predict_proba(X))
    assert back.get_params() == m.get_params() and back.best_epoch_ == m.best_epoch_
    np.testing.assert_array_equal(back.history_["val_loss"], m.history_["val_loss"])
    npz = tmp_path / "lstm.npz"
    # the weights are plain float64 arrays: readable without pickle
    with np.load(npz, allow_pickle=False) as z:
        assert {k[4:] for k in z.files if k.startswith("net.")} == set(m.net_.state_dict())
    data = bytearray(npz.read_bytes())
    data[len(data) // 2] ^= 0xFF
    npz.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match="SHA-256"):
        WaveletLSTM.load(path)
    npz.unlink()
    with pytest.raises(ModelFileError, match="does not exist"):
        WaveletLSTM.load(path)
    path = m.save(tmp_path / "lstm.json")
    edit_json(path, lambda d: d.__setitem__("schema", "multirotor-fdi/bpnet"), rehash_all=True)
    with pytest.raises(ModelFileError, match="expected 'multirotor-fdi/wavelet-lstm'"):
        WaveletLSTM.load(path)


# Issue 15, item 3: the LSTM's mean_ lived in the JSON, outside any checksum.
def test_edited_standardisation_and_weights_are_refused(fitted, tmp_path):
    m = fitted[2]
    path = m.save(tmp_path / "lstm.json")
    edit_arrays(path, lambda a: a["mean"].__setitem__(0, 0.0), rehash_all=False)
    with pytest.raises(ModelFileError, match=r"'arrays' file .*lstm\.npz.* has SHA-256"):
        WaveletLSTM.load(path)
    path = m.save(tmp_path / "lstm.json")
    edit_arrays(path, lambda a: a["mean"].__setitem__(0, np.nan))
    with pytest.raises(ModelFileError, match=r"'mean' in 'lstm.npz' has a non-finite value"):
        WaveletLSTM.load(path)
    path = m.save(tmp_path / "lstm.json")
    key = "net.lstm.weight_hh_l0"
    edit_arrays(path, lambda a: a.__setitem__(key, a[key][:, :3]))
    with pytest.raises(ModelFileError, match=rf"'{key}' in 'lstm.npz' has shape \(24, 3\)"):
        WaveletLSTM.load(path)
    path = m.save(tmp_path / "lstm.json")
    edit_json(path, lambda d: d["body"]["classes"].reverse(), rehash_all=True)
    with pytest.raises(ModelFileError, match="field 'classes' must be a sorted"):
        WaveletLSTM.load(path)


def test_pickle_torch_file_or_truncation_in_place_of_the_weights(fitted, tmp_path):
    m = fitted[2]
    path = m.save(tmp_path / "lstm.json")
    npz = path.with_suffix(".npz")
    plant_pickle(npz, tmp_path / "RAN")
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="pickles are never loaded"):
        WaveletLSTM.load(path)
    assert not (tmp_path / "RAN").exists()
    # a torch .pt (a zip holding a pickle) is not unpickled either
    torch.save(m.net_.state_dict(), npz)
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="non-numeric array"):
        WaveletLSTM.load(path)
    m.save(tmp_path / "lstm.json")
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="not a readable .npz"):
        WaveletLSTM.load(path)


def test_bad_input_and_parameters(fitted):
    X, y, m = fitted
    with pytest.raises(NotFittedError, match="call fit"):
        WaveletLSTM().predict(X)
    Xn = X.copy()
    Xn[3, 1] = np.inf
    with pytest.raises(ClassificationError, match="sample 3, feature 1"):
        m.predict(Xn)
    with pytest.raises(ClassificationError, match="expecting 4 features"):
        m.predict(X[:, :3])
    with pytest.raises(ClassificationError, match="'seq_len'"):
        WaveletLSTM(seq_len=0).fit(X, y)
    with pytest.raises(ClassificationError, match="'validation_fraction'"):
        WaveletLSTM(validation_fraction=1.5).fit(X, y)


def test_sklearn_api_and_global_torch_state(fitted, capsys):
    X, y, _ = fitted
    est = WaveletLSTM(hidden_size=3, lr=0.05)
    assert repr(est) == "WaveletLSTM(hidden_size=3, lr=0.05)"
    assert clone(est).set_params(seq_len=2).seq_len == 2
    torch.set_num_threads(2)
    before = torch.random.get_rng_state()
    WaveletLSTM(hidden_size=3, max_epochs=3, verbose=True).fit(X, y)
    assert torch.get_num_threads() == 2
    assert torch.equal(torch.random.get_rng_state(), before)
    assert "WaveletLSTM" in capsys.readouterr().err
    torch.set_num_threads(1)


@pytest.mark.slow
def test_sklearn_check_estimator():
    import warnings

    from sklearn.utils.estimator_checks import check_estimator

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = check_estimator(WaveletLSTM(hidden_size=4, max_epochs=20), on_fail=None)
    failed = [
        (r["check_name"], str(r["exception"])[:200]) for r in results if r["status"] == "failed"
    ]
    assert failed == []


def test_validation_split_takes_whole_flights_when_it_can():
    from classify._lstm_train import validation_split

    yi = np.repeat([0, 0, 0, 1, 1, 1], 10)
    groups = np.repeat(np.arange(6), 10)
    val = validation_split(yi, groups, 0.34, np.random.default_rng(0))
    for g in range(6):
        assert len(set(val[groups == g])) == 1  # a flight is all-train or all-validation
    for k in (0, 1):
        assert val[yi == k].sum() == 10  # one of three flights per class
    # a class held by one flight falls back to a random share of its rows
    val1 = validation_split(yi, np.zeros(60), 0.2, np.random.default_rng(0))
    assert val1[yi == 0].sum() == 6 and val1[yi == 1].sum() == 6


def test_lengths_must_fit_the_sequences(fitted):
    X, _, m = fitted
    S, _ = make_sequences(X, 4)
    for bad in (np.zeros(len(S), int), np.full(len(S), 5), np.ones(3, int), np.ones(len(S))):
        with pytest.raises(ClassificationError, match=r"lengths must be .* integers in \[1, 4\]"):
            m.predict_proba(S, lengths=bad)
    with pytest.raises(ClassificationError, match="lengths only applies to 3-D X"):
        m.predict_proba(X, lengths=np.ones(len(X), int))
