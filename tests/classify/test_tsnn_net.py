"""Tests of classify._tsnn_net: the TSNN classifier and its model file."""

from __future__ import annotations

import numpy as np
import pytest
from _modelfile_helpers import edit_arrays, edit_json, plant_pickle
from sklearn.model_selection import cross_val_score
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.estimator_checks import check_estimator

from classify import TSNN
from flightdata import ClassificationError, ModelFileError, NotFittedError


def test_sample_and_weight_space_give_the_same_fit():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(30, 6))
    y = (X[:, 0] - X[:, 1] > 0).astype(int)
    a = TSNN(hidden=3, n_restarts=1, max_iter=15, space="sample").fit(X, y)
    b = TSNN(hidden=3, n_restarts=1, max_iter=15, space="weight").fit(X, y)
    assert a.space_ == "sample" and b.space_ == "weight"
    np.testing.assert_allclose(a.coefs_[0], b.coefs_[0], atol=1e-8)
    np.testing.assert_allclose([a.gamma_, a.alpha_], [b.gamma_, b.alpha_], rtol=1e-8)


def _noisy(n: int, seed: int):
    g = np.random.default_rng(seed)
    X = g.uniform(-2, 2, size=(n, 2))
    y = (X[:, 0] + X[:, 1] > 0).astype(int)
    flip = g.random(n) < 0.2  # 20 % label noise: the Bayes rate is 0.8
    y[flip] = 1 - y[flip]
    return X, y


@pytest.mark.slow
def test_beats_an_unregularised_fit_on_held_out_noisy_data():
    gaps = []
    for rep in range(3):
        X, y = _noisy(80, rep)
        Xt, yt = _noisy(5000, 100 + rep)
        bayes = TSNN(hidden=16, n_restarts=2, seed=rep).fit(X, y).score(Xt, yt)
        plain = MLPClassifier(
            (16,),
            activation="tanh",
            alpha=0.0,
            solver="lbfgs",
            max_iter=20000,
            tol=1e-10,
            random_state=rep,
        ).fit(X, y)
        assert plain.score(X, y) > 0.9  # the unregularised net memorises the label noise
        gaps.append(bayes - plain.score(Xt, yt))
    # std. error of a paired accuracy difference on 5000 points is < 0.01; mean over 3 reps
    assert np.mean(gaps) > 0.03, gaps


def test_effective_parameters_and_history():
    X, y = _noisy(80, 7)
    clf = TSNN(hidden=16, n_restarts=2, seed=1).fit(X, y)
    assert clf.n_weights_ == 2 * 16 + 16 + 16 * 2 + 2
    assert 0 < clf.gamma_ < clf.n_weights_
    assert clf.alpha_ > 0 and clf.beta_ > 0
    assert len(clf.history_) == clf.n_iter_ and len(clf.evidences_) == 2
    assert clf.log_evidence_ == max(clf.evidences_)


def test_deterministic_with_a_seed():
    X, y = _noisy(50, 3)
    a = TSNN(hidden=4, seed=5).fit(X, y)
    b = TSNN(hidden=4, seed=5).fit(X, y)
    np.testing.assert_array_equal(a.coefs_[0], b.coefs_[0])
    np.testing.assert_array_equal(a.predict_proba(X), b.predict_proba(X))


def test_string_labels_proba_and_file_round_trip(tmp_path):
    rng = np.random.default_rng(4)
    X = rng.normal(size=(60, 3))
    y = np.array(["healthy", "front", "back"])[np.argmax(X, axis=1)]
    clf = TSNN(hidden=4, n_restarts=1).fit(X, y)
    P = clf.predict_proba(X)
    np.testing.assert_allclose(P.sum(axis=1), 1.0)
    np.testing.assert_array_equal(clf.predict(X), clf.classes_[P.argmax(axis=1)])
    assert clf.score(X, y) > 0.8
    back = TSNN.load(clf.save(tmp_path / "net.json"))
    np.testing.assert_array_equal(back.predict_proba(X), P)
    assert back.get_params() == clf.get_params() and back.history_ == clf.history_
    assert back.evidences_ == clf.evidences_ and back.classes_.tolist() == clf.classes_.tolist()


def test_sklearn_cross_val_score_and_pipeline():
    X, y = _noisy(60, 9)
    pipe = make_pipeline(StandardScaler(), TSNN(hidden=2, n_restarts=1, max_iter=30))
    scores = cross_val_score(pipe, X, y, cv=3)
    assert scores.shape == (3,) and np.all((scores >= 0) & (scores <= 1))


def test_check_estimator():
    # every scikit-learn common check, none skipped (array-API check self-skips)
    check_estimator(TSNN(hidden=4, n_restarts=1, max_iter=30))


def test_bad_input():
    X, y = _noisy(20, 0)
    with pytest.raises(ClassificationError, match="single sample"):
        TSNN().fit(X[:5], np.array([0, 0, 0, 0, 1]))
    with pytest.raises(ClassificationError, match="one class"):
        TSNN().fit(X, np.zeros(20))
    with pytest.raises(ClassificationError, match="Unknown label type"):
        TSNN().fit(X, np.linspace(0, 1, 20))
    with pytest.raises(ClassificationError, match="hidden"):
        TSNN(hidden=0).fit(X, y)
    with pytest.raises(NotFittedError):
        TSNN().predict(X)
    clf = TSNN(hidden=2, n_restarts=1, max_iter=5).fit(X, y)
    with pytest.raises(ClassificationError, match="expecting 2 features"):
        clf.predict(np.ones((3, 5)))
    Xn = X.copy()
    Xn[3, 1] = np.nan
    with pytest.raises(ClassificationError, match="NaN"):
        TSNN().fit(Xn, y)


def test_balanced_class_weight_raises_minority_recall():
    def make(n, seed):
        g = np.random.default_rng(seed)
        y = (g.random(n) < 0.1).astype(int)  # 10 % minority class
        X = g.normal(size=(n, 2))
        X[y == 1] += 1.5
        return X, y

    X, y = make(200, 0)
    Xt, yt = make(4000, 1)
    recall = {}
    for cw in (None, "balanced"):
        pred = TSNN(hidden=3, n_restarts=1, class_weight=cw).fit(X, y).predict(Xt)
        recall[cw] = np.mean(pred[yt == 1] == 1)
    # ~400 minority test windows: a recall difference of 0.1 is > 3 standard errors
    assert recall["balanced"] > recall[None] + 0.1, recall


# ------------------------------------------------------------------ model file (issue 15)
@pytest.fixture(scope="module")
def three_class():
    rng = np.random.default_rng(4)
    X = rng.normal(size=(60, 3))
    y = np.array(["healthy", "front", "back"])[np.argmax(X, axis=1)]
    return X, TSNN(hidden=4, n_restarts=2, max_iter=20).fit(X, y)


def test_reversed_class_list_is_refused(tmp_path, three_class):
    """Reversing the classes would flip every decision; refused with or without re-hash."""
    X, clf = three_class
    path = clf.save(tmp_path / "net.json")
    edit_json(path, lambda d: d["body"]["classes"].reverse())
    with pytest.raises(ModelFileError, match=r"\['classes'\] do not match the hashes"):
        TSNN.load(path)
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="field 'classes' must be a sorted list"):
        TSNN.load(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda d: d["body"]["params"].__setitem__("hidden", 5),
            r"'n_weights' is 31, but .* give 38",
        ),
        (lambda d: d["body"].__setitem__("n_weights", 7), r"'n_weights' is 7, but p=3"),
        (lambda d: d["body"]["params"].__setitem__("space", "x"), r"'params.space' must be one"),
        (
            lambda d: d["body"]["params"].__setitem__("class_weight", "even"),
            r"'class_weight' of TSNN must be one of \['balanced'\]",
        ),
        (lambda d: d["body"].pop("alpha"), r"'body' lacks the key\(s\) \['alpha'\]"),
        (lambda d: d["body"]["params"].__setitem__("new", 1), r"unknown key\(s\) \['new'\]"),
    ],
)
def test_rehashed_edits_are_validated(tmp_path, three_class, change, message):
    path = three_class[1].save(tmp_path / "net.json")
    edit_json(path, change, rehash_all=True)
    with pytest.raises(ModelFileError, match=message):
        TSNN.load(path)


def test_nan_weight_and_wrong_shape_with_updated_hash(tmp_path, three_class):
    path = three_class[1].save(tmp_path / "net.json")
    edit_arrays(path, lambda a: a["W2"].__setitem__((0, 0), np.nan))
    with pytest.raises(ModelFileError, match=r"'W2' in 'net.npz' has a non-finite value"):
        TSNN.load(path)
    path = three_class[1].save(tmp_path / "net.json")
    edit_arrays(path, lambda a: a.__setitem__("mean", a["mean"][:2]))
    with pytest.raises(ModelFileError, match=r"'mean' in 'net.npz' has shape \(2,\), expected"):
        TSNN.load(path)


def test_pickle_in_place_of_the_npz(tmp_path, three_class):
    path = three_class[1].save(tmp_path / "net.json")
    plant_pickle(path.with_suffix(".npz"), tmp_path / "RAN")
    edit_json(path, lambda d: None, rehash_all=True)
    with pytest.raises(ModelFileError, match="pickles are never loaded"):
        TSNN.load(path)
    assert not (tmp_path / "RAN").exists()


def test_integer_labels_round_trip(tmp_path):
    X, y = _noisy(40, 2)
    clf = TSNN(hidden=2, n_restarts=1, max_iter=10).fit(X, y)
    back = TSNN.load(clf.save(tmp_path / "int.json"))
    assert back.classes_.dtype == clf.classes_.dtype
    np.testing.assert_array_equal(back.predict(X), clf.predict(X))
