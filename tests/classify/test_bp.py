"""Tests of classify._bp: the BP-network baseline."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from _modelfile_helpers import edit_arrays, edit_json, plant_pickle
from sklearn.base import clone

from classify import BPNet, ClassificationError, NotFittedError
from flightdata import ConvergenceWarning, ModelFileError


def _blobs(seed: int = 0, n: int = 30, k: int = 3, p: int = 5, sep: float = 4.0):
    """k Gaussian clusters of unit spread whose centres are ``sep`` apart on axis j."""
    rng = np.random.default_rng(seed)
    centres = sep * np.eye(k, p)
    X = np.concatenate([c + rng.standard_normal((n, p)) * 0.3 for c in centres])
    y = np.repeat(np.array([f"c{i}" for i in range(k)]), n)
    return X, y


def test_separable_toy_learned_to_100_percent():
    X, y = _blobs()
    net = BPNet(hidden=5, max_epochs=500).fit(X, y)
    assert net.score(X, y) == 1.0
    assert list(net.classes_) == ["c0", "c1", "c2"]
    # loss of a well-fitted softmax falls far below chance level ln(3)
    assert net.history_["loss"][-1] < 0.1 * np.log(3)


def test_xor_needs_and_uses_the_hidden_layer():
    X = np.array([[0, 0], [0, 1], [1, 0], [1, 1]] * 10, dtype=float)
    y = np.array([0, 1, 1, 0] * 10)
    net = BPNet(hidden=4, activation="tanh", lr=0.5, max_epochs=3000, tol=0).fit(X, y)
    assert net.score(X, y) == 1.0


def test_deterministic_for_a_seed():
    X, y = _blobs(seed=1)
    a = BPNet(hidden=4, max_epochs=50, tol=0, seed=3).fit(X, y)
    b = BPNet(hidden=4, max_epochs=50, tol=0, seed=3).fit(X, y)
    c = BPNet(hidden=4, max_epochs=50, tol=0, seed=4).fit(X, y)
    np.testing.assert_array_equal(a.W1_, b.W1_)
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))
    assert not np.array_equal(a.W1_, c.W1_)


def test_predict_proba_is_a_distribution():
    X, y = _blobs(seed=2)
    net = BPNet(hidden=3, max_epochs=20, tol=0).fit(X, y)
    Xq = X + 5 * np.random.default_rng(0).standard_normal(X.shape)
    P = net.predict_proba(Xq)
    assert P.shape == (X.shape[0], 3)
    np.testing.assert_allclose(P.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert (P >= 0).all()
    np.testing.assert_array_equal(net.predict(Xq), net.classes_[P.argmax(axis=1)])


@pytest.mark.parametrize("activation", ["sigmoid", "tanh"])
def test_backprop_gradient_matches_finite_differences(activation):
    X, y = _blobs(seed=5, n=8, p=3)
    net = BPNet(hidden=4, activation=activation, max_epochs=3, tol=0).fit(X, y)
    Z = net._scale(X)
    T = np.eye(3)[np.unique(y, return_inverse=True)[1]]
    _, _, grads = net._loss_grads(Z, T)
    eps = 1e-6
    for name, g in zip(("W1_", "b1_", "W2_", "b2_"), grads):
        theta = getattr(net, name)
        num = np.zeros_like(theta)
        for idx in np.ndindex(theta.shape):
            old = theta[idx]
            theta[idx] = old + eps
            lp = net._loss_grads(Z, T)[0]
            theta[idx] = old - eps
            lm = net._loss_grads(Z, T)[0]
            theta[idx] = old
            num[idx] = (lp - lm) / (2 * eps)
        # central differences: error O(eps^2) plus rounding ~1e-16 / eps
        np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-8)


def test_momentum_update_rule_on_the_first_two_steps():
    X, y = _blobs(seed=6, n=10, p=3)
    lr, beta = 0.3, 0.7
    ref = BPNet(hidden=3, lr=lr, momentum=beta, max_epochs=1, tol=0).fit(X, y)
    # re-create the initial weights: one step back from epoch 1 is theta0 = theta1 + lr g0
    net2 = BPNet(hidden=3, lr=lr, momentum=beta, max_epochs=2, tol=0).fit(X, y)
    Z = ref._scale(X)
    T = np.eye(3)[np.unique(y, return_inverse=True)[1]]
    g1 = ref._loss_grads(Z, T)[2]
    # v0 = -lr g0 = theta1 - theta0; v1 = beta v0 - lr g1; theta2 = theta1 + v1
    init = BPNet(hidden=3, lr=1e-300, momentum=0.0, max_epochs=1, tol=0).fit(X, y)
    for k, name in enumerate(("W1_", "b1_", "W2_", "b2_")):
        v0 = getattr(ref, name) - getattr(init, name)
        expected = getattr(ref, name) + beta * v0 - lr * g1[k]
        np.testing.assert_allclose(getattr(net2, name), expected, rtol=1e-12, atol=1e-14)


def test_save_load_roundtrip(tmp_path):
    X, y = _blobs(seed=7)
    net = BPNet(hidden=4, max_epochs=40, tol=0).fit(X, y)
    path = net.save(tmp_path / "bp.json")
    back = BPNet.load(path)
    np.testing.assert_array_equal(back.predict_proba(X), net.predict_proba(X))
    assert back.get_params() == net.get_params()
    assert list(back.classes_) == list(net.classes_)
    assert not list(tmp_path.glob("*.tmp"))


def test_load_rejects_other_schema_and_damage(tmp_path):
    X, y = _blobs(seed=8)
    path = BPNet(hidden=2, max_epochs=5, tol=0).fit(X, y).save(tmp_path / "bp.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bp.json", "bp.npz"]
    edit_json(path, lambda d: d.__setitem__("schema_version", 99), rehash_all=True)
    with pytest.raises(ModelFileError, match="schema version 99"):
        BPNet.load(path)
    with pytest.raises(ModelFileError, match="does not exist"):
        BPNet.load(tmp_path / "missing.json")
    (tmp_path / "trunc.json").write_text(path.read_text()[:50])
    with pytest.raises(ModelFileError, match="not valid JSON"):
        BPNet.load(tmp_path / "trunc.json")
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"model": "BPNet", "schema": 1, "arrays": {"W1_": [[0.0]]}}))
    with pytest.raises(ModelFileError, match="saved by an older version"):
        BPNet.load(old)


# Issue 15, item 3: the BP weights lived in the JSON with no checksum at all.
def test_edited_weights_are_refused(tmp_path):
    X, y = _blobs(seed=8)
    net = BPNet(hidden=2, max_epochs=5, tol=0).fit(X, y)
    path = net.save(tmp_path / "bp.json")
    edit_arrays(path, lambda a: a["W1_"].__setitem__((0, 0), 5.0), rehash_all=False)
    with pytest.raises(ModelFileError, match=r"'arrays' file .*bp\.npz.* has SHA-256"):
        BPNet.load(path)
    path = net.save(tmp_path / "bp.json")
    edit_arrays(path, lambda a: a.__setitem__("W1_", a["W1_"][:, :1]))
    with pytest.raises(ModelFileError, match=r"'W1_' in 'bp.npz' has shape \(5, 1\), expected"):
        BPNet.load(path)
    path = net.save(tmp_path / "bp.json")
    edit_arrays(path, lambda a: a["b2_"].__setitem__(1, np.inf))
    with pytest.raises(ModelFileError, match=r"'b2_' in 'bp.npz' has a non-finite value"):
        BPNet.load(path)


@pytest.mark.parametrize(
    ("change", "rehash", "message"),
    [
        (lambda d: d["body"]["classes"].reverse(), False, r"\['classes'\]"),
        (lambda d: d["body"]["classes"].reverse(), True, "field 'classes' must be a sorted"),
        (lambda d: d["body"]["params"].__setitem__("momentum", 1.5), True, "'momentum'"),
        (lambda d: d["body"]["params"].__setitem__("hidden", "2"), True, "'params.hidden'"),
        (lambda d: d["body"].pop("n_epochs"), True, r"lacks the key\(s\) \['n_epochs'\]"),
        (
            lambda d: d["files"]["arrays"].__setitem__("name", "../bp.npz"),
            True,
            "only a plain file name",
        ),
    ],
)
def test_edited_json_is_refused(tmp_path, change, rehash, message):
    X, y = _blobs(seed=8)
    path = BPNet(hidden=2, max_epochs=5, tol=0).fit(X, y).save(tmp_path / "bp.json")
    edit_json(path, change, rehash_all=rehash)
    with pytest.raises(ModelFileError, match=message):
        BPNet.load(path)


def test_pickle_in_place_of_the_npz(tmp_path):
    X, y = _blobs(seed=8)
    path = BPNet(hidden=2, max_epochs=5, tol=0).fit(X, y).save(tmp_path / "bp.json")
    plant_pickle(path.with_suffix(".npz"), tmp_path / "RAN")
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="pickles are never loaded"):
        BPNet.load(path)
    assert not (tmp_path / "RAN").exists()


def test_bad_input_and_parameters():
    X, y = _blobs(seed=9)
    with pytest.raises(NotFittedError, match="call fit"):
        BPNet().predict(X)
    Xn = X.copy()
    Xn[4, 2] = np.nan
    with pytest.raises(ClassificationError, match="sample 4, feature 2"):
        BPNet().fit(Xn, y)
    with pytest.raises(ClassificationError, match="'momentum'"):
        BPNet(momentum=1.0).fit(X, y)
    with pytest.raises(ClassificationError, match=r"\['sigmoid', 'tanh'\]"):
        BPNet(activation="relu").fit(X, y)
    with pytest.raises(ClassificationError, match="one class only"):
        BPNet().fit(X, np.zeros(len(y)))
    net = BPNet(hidden=2, max_epochs=3, tol=0).fit(X, y)
    with pytest.raises(ClassificationError, match="expecting 5 features"):
        net.predict(X[:, :4])


def test_sklearn_params_and_clone():
    net = BPNet(hidden=7, lr=0.2)
    assert net.get_params()["hidden"] == 7
    assert repr(net) == "BPNet(hidden=7, lr=0.2)"
    c = clone(net).set_params(hidden=3)
    assert c.hidden == 3 and net.hidden == 7


def test_convergence_warning_when_epochs_run_out():
    X, y = _blobs(seed=10)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        BPNet(hidden=3, lr=1e-4, max_epochs=20, tol=1e-12).fit(X, y)
    assert any(issubclass(w.category, ConvergenceWarning) for w in rec)


def test_sklearn_check_estimator():
    from sklearn.utils.estimator_checks import check_estimator

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = check_estimator(BPNet(max_epochs=200), on_fail=None)
    failed = [
        (r["check_name"], str(r["exception"])[:200]) for r in results if r["status"] == "failed"
    ]
    assert failed == []
