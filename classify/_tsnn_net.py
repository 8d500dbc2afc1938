"""The TSNN classifier of method A: a Bayesian-regularised one-hidden-layer tanh network.

:class:`TSNN` is the network of Dutta et al., trained by the evidence framework
(:func:`~classify.trainbr`, as MATLAB's ``trainbr``) on the residuals and Jacobian
products of :class:`~classify._mlp_jacobian.TanhMLPProblem`; saved and loaded as a model
file (JSON + ``.npz``, :mod:`flightdata._modelfile`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from flightdata import ClassificationError
from flightdata._modelfile import AnyJSON, Bool, Int, Labels, Real, Str, read_model, write_model
from flightdata._validation import check_is_fitted

from ._evidence import SPACES, TrainBRResult, trainbr
from ._mlp_jacobian import TanhMLPProblem
from ._validation import check_int, check_option, check_positive, check_X, check_y

__all__ = ["TSNN", "SCHEMA"]

#: The schema id of a TSNN model file (its version: ``flightdata._modelfile.SCHEMAS``).
SCHEMA = "multirotor-fdi/tsnn"

#: Columns of the training history (one row per Levenberg-Marquardt iteration).
_HISTORY = ("E_D", "E_W", "F", "gamma", "alpha", "beta", "mu")

_SPEC = {
    "params": {
        "hidden": Int(1),
        "max_iter": Int(1),
        "n_restarts": Int(1),
        "mu": Real(positive=True),
        "tol": Real(positive=True),
        "space": Str(SPACES),
        "class_weight": AnyJSON(),
        "seed": Int(0),
    },
    "classes": Labels(),
    "n_features_in": Int(1),
    "alpha": Real(positive=True),
    "beta": Real(positive=True),
    "gamma": Real(),
    "n_weights": Int(1),
    "n_iter": Int(0),
    "log_evidence": Real(finite=False),
    "space": Str(("sample", "weight")),
    "converged": Bool(),
}


class TSNN(ClassifierMixin, BaseEstimator):
    r"""Time-series assisted neural network: a Bayesian-regularised tanh MLP classifier.

    .. math:: h(x) = \tanh(W_2^\top \tanh(W_1^\top x + b_1) + b_2)

    One output per class, trained on coded targets (+1 for the window's class, -1 for
    the others) by minimising ``beta E_D + alpha E_W`` with :func:`trainbr`
    (Levenberg-Marquardt with MacKay's evidence re-estimation, as MATLAB's ``trainbr``).
    With the paper's sizes the quad network has 1029 x 8 + 8 + 8 x 2 + 2 = 8,258 weights,
    more than there are training windows, so the curvature is decomposed in sample space
    (Woodbury identity on J J') and a fit takes seconds.

    Parameters
    ----------
    hidden : int, default=8
        Hidden units (8 for the quad, 2 for the hexa in the paper).
    max_iter : int, default=100
        Levenberg-Marquardt iterations per restart.
    n_restarts : int, default=3
        Independent seeded initialisations; the fit of largest evidence is kept.
    mu : float, default=0.005
        Initial Levenberg-Marquardt damping.
    tol : float, default=1e-6
        Relative change of F and gamma that stops training.
    space : {"auto", "sample", "weight"}, default="auto"
        Where the curvature is decomposed (see :func:`trainbr`).
    class_weight : {"balanced"}, dict or None, default=None
        ``"balanced"`` weighs each sample's squared errors by ``N / (K n_c)`` (n_c windows
        of its class), i.e. E_D becomes a weighted sum, so that a rare class (few healthy
        flights against many faulty ones) is not simply outvoted. A dict maps class labels
        to weights (missing classes weigh 1). None: the paper's unweighted MSE.
    seed : int, default=0
        Seed of the weight initialisation (``np.random.default_rng(seed)``).

    Attributes
    ----------
    classes_ : ndarray
        Class labels, sorted.
    n_features_in_ : int
        Number of input features.
    mean_, scale_ : ndarray of shape (n_features_in_,)
        Standardisation fitted on the training data only.
    coefs_ : list of ndarray
        ``[W1 (p, H), W2 (H, K)]``; ``intercepts_`` is ``[b1, b2]``.
    alpha_, beta_, gamma_ : float
        Hyper-parameters and effective number of parameters of the kept fit.
    n_weights_ : int
        N_w = p H + H + H K + K.
    n_iter_ : int
        Iterations of the kept fit.
    log_evidence_ : float
        Laplace log evidence of the kept fit; ``evidences_`` lists all restarts.
    history_ : list of dict
        Training curve of the kept fit (``E_D``, ``E_W``, ``F``, ``gamma``, ``alpha``,
        ``beta``, ``mu`` per iteration).
    space_ : str
        The resolved ``space``.

    See Also
    --------
    trainbr : the trainer.
    residual_ccf_features : the TSNN input features.

    Notes
    -----
    Choice: ``predict_proba`` maps each output from (-1, 1) to (0, 1) by ``(h + 1) / 2``
    and normalises the row to sum 1; ``predict`` is the class of the largest output.
    Choice: every class needs at least two training samples.
    Choice: the initial weights follow Nguyen-Widrow scaling (each hidden unit's weight
    vector has norm 0.7 H^(1/p) on standardised inputs).

    References
    ----------
    .. [1] D. J. C. MacKay, "Bayesian interpolation", Neural Computation 4(3), 1992.
    .. [2] F. D. Foresee and M. T. Hagan, "Gauss-Newton approximation to Bayesian
       learning", Proc. IEEE ICNN 1997.
    .. [3] Dutta et al., "Rotor fault detection and identification on multicopter based on
       statistical data-driven methods: experimental assessment via flight tests".

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(60, 4)); y = (X[:, 0] + X[:, 1] > 0).astype(int)
    >>> clf = TSNN(hidden=2, n_restarts=1, seed=0).fit(X, y)
    >>> bool(clf.score(X, y) > 0.9)
    True
    """

    def __init__(
        self,
        hidden: int = 8,
        *,
        max_iter: int = 100,
        n_restarts: int = 3,
        mu: float = 0.005,
        tol: float = 1e-6,
        space: str = "auto",
        class_weight: str | dict | None = None,
        seed: int = 0,
    ) -> None:
        self.hidden = hidden
        self.max_iter = max_iter
        self.n_restarts = n_restarts
        self.mu = mu
        self.tol = tol
        self.space = space
        self.class_weight = class_weight
        self.seed = seed

    # ------------------------------------------------------------------ fit
    def _check_params(self) -> None:
        owner = "TSNN"
        check_int(self.hidden, "hidden", owner=owner, minimum=1)
        check_int(self.max_iter, "max_iter", owner=owner, minimum=1)
        check_int(self.n_restarts, "n_restarts", owner=owner, minimum=1)
        check_positive(self.mu, "mu", owner=owner)
        check_positive(self.tol, "tol", owner=owner)
        check_option(self.space, "space", SPACES, owner=owner)
        if self.class_weight is not None and not isinstance(self.class_weight, dict):
            check_option(self.class_weight, "class_weight", ("balanced",), owner=owner)
        check_int(self.seed, "seed", owner=owner, minimum=0)

    def fit(self, X: Any, y: Any) -> TSNN:
        """Fit the network to features ``X`` and labels ``y``.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features)
            Feature vectors (e.g. :func:`residual_ccf_features`).
        y : array_like of shape (n_samples,)
            Class labels (strings or integers), at least two classes with two samples each.

        Returns
        -------
        TSNN
            ``self``.

        Raises
        ------
        ClassificationError
            On invalid parameters, non-finite or non-2-D ``X``, a continuous target, a
            single class or a class with one sample.
        """
        self._check_params()
        X = check_X(X, "TSNN")
        y = check_y(y, X.shape[0], "TSNN")
        classes, y_idx, counts = np.unique(y, return_inverse=True, return_counts=True)
        few = [str(c) for c, k in zip(classes, counts) if k < 2]
        if few:
            raise ClassificationError(
                f"TSNN: class(es) {sorted(few)} have a single sample in y; every class needs "
                "at least 2 training samples, add windows of these classes or drop them"
            )
        N, p = X.shape
        self.mean_ = X.mean(axis=0)
        sd = X.std(axis=0)
        self.scale_ = np.where(sd > 1e-12 * (1 + np.abs(self.mean_)), sd, 1.0)
        Xs = (X - self.mean_) / self.scale_
        K = classes.size
        # coded targets: +1 for the sample's class, -1 otherwise
        T = -np.ones((N, K))
        T[np.arange(N), y_idx] = 1.0
        H = int(self.hidden)
        weights = None
        if self.class_weight == "balanced":
            # w_n = N / (K n_c): every class carries the same total weight
            weights = (N / (K * counts))[y_idx]
        elif isinstance(self.class_weight, dict):
            cw = np.array([float(self.class_weight.get(c, 1.0)) for c in classes.tolist()])
            if not np.all(np.isfinite(cw)) or np.any(cw < 0):
                raise ClassificationError(
                    f"class_weight of TSNN must map classes to weights >= 0, got "
                    f"{self.class_weight!r}"
                )
            weights = cw[y_idx]
        problem = TanhMLPProblem(Xs, T, H, weights)
        rng = np.random.default_rng(self.seed)
        best: TrainBRResult | None = None
        evidences = []
        for _ in range(int(self.n_restarts)):
            w0 = self._init_weights(rng, p, H, K)
            res = trainbr(
                problem,
                w0,
                max_iter=int(self.max_iter),
                mu=float(self.mu),
                tol=float(self.tol),
                space=self.space,
            )
            evidences.append(res.log_evidence)
            if best is None or res.log_evidence > best.log_evidence:
                best = res
        assert best is not None
        W1, b1, W2, b2 = problem.unpack(best.w)
        self.classes_ = classes
        self.n_features_in_ = p
        self.coefs_ = [W1.copy(), W2.copy()]
        self.intercepts_ = [b1.copy(), b2.copy()]
        self.alpha_, self.beta_, self.gamma_ = best.alpha, best.beta, best.gamma
        self.n_weights_ = problem.n_weights
        self.n_iter_ = best.n_iter
        self.log_evidence_ = best.log_evidence
        self.evidences_ = evidences
        self.history_ = best.history
        self.space_ = best.space
        self.converged_ = best.converged
        return self

    @staticmethod
    def _init_weights(rng: np.random.Generator, p: int, H: int, K: int) -> np.ndarray:
        # Nguyen-Widrow: hidden weight vectors of norm 0.7 H^(1/p), biases U(-norm, norm)
        beta_nw = 0.7 * H ** (1.0 / p)
        W1 = rng.normal(size=(p, H))
        W1 *= beta_nw / np.linalg.norm(W1, axis=0, keepdims=True)
        b1 = rng.uniform(-beta_nw, beta_nw, size=H)
        W2 = rng.uniform(-0.5, 0.5, size=(H, K))
        b2 = rng.uniform(-0.5, 0.5, size=K)
        return np.concatenate([W1.ravel(), b1, W2.ravel(), b2])

    # ------------------------------------------------------------------ predict
    def _outputs(self, X: Any) -> np.ndarray:
        check_is_fitted(self, "coefs_")
        X = check_X(X, "TSNN", n_features=self.n_features_in_)
        Xs = (X - self.mean_) / self.scale_
        z = np.tanh(Xs @ self.coefs_[0] + self.intercepts_[0])
        return np.tanh(z @ self.coefs_[1] + self.intercepts_[1])

    def decision_outputs(self, X: Any) -> np.ndarray:
        """Network outputs h(x) in (-1, 1), one column per class.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of shape (n_samples, n_classes)
        """
        return self._outputs(X)

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class probabilities, ``(h + 1) / 2`` normalised per row.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of shape (n_samples, n_classes)
        """
        h = self._outputs(X)
        q = np.clip((h + 1.0) / 2.0, 1e-12, None)
        return q / q.sum(axis=1, keepdims=True)

    def predict(self, X: Any) -> np.ndarray:
        """Class of the largest network output.

        Parameters
        ----------
        X : array_like of shape (n_samples, n_features_in_)

        Returns
        -------
        ndarray of shape (n_samples,)
        """
        proba = self.predict_proba(X)
        return self.classes_[np.argmax(proba, axis=1)]

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the fitted network to ``path`` (JSON) and ``path.with_suffix(".npz")``.

        The model-file format of :mod:`flightdata._modelfile` (schema
        ``"multirotor-fdi/tsnn"``): parameters, classes and evidence in the JSON; the
        standardisation, the weights, the restarts' evidences and the training history
        in the ``.npz``. No pickle; written atomically, the JSON last.

        Parameters
        ----------
        path : str or Path
            The JSON file (its folder must exist).

        Returns
        -------
        Path
            The JSON path.
        """
        check_is_fitted(self, "coefs_")
        body = {
            "params": self.get_params(),
            "classes": self.classes_.tolist(),
            "n_features_in": int(self.n_features_in_),
            "alpha": self.alpha_,
            "beta": self.beta_,
            "gamma": self.gamma_,
            "n_weights": int(self.n_weights_),
            "n_iter": int(self.n_iter_),
            "log_evidence": self.log_evidence_,
            "space": self.space_,
            "converged": bool(self.converged_),
        }
        history = np.array([[h[k] for k in _HISTORY] for h in self.history_], dtype=np.float64)
        arrays = {
            "mean": self.mean_,
            "scale": self.scale_,
            "W1": self.coefs_[0],
            "b1": self.intercepts_[0],
            "W2": self.coefs_[1],
            "b2": self.intercepts_[1],
            "evidences": np.asarray(self.evidences_, dtype=np.float64),
            "history": history.reshape(-1, len(_HISTORY)),
        }
        return write_model(path, SCHEMA, body, arrays=arrays)

    @classmethod
    def load(cls, path: str | Path) -> TSNN:
        """Read a network written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If a file is missing, of another schema or version, edited after saving, or
            its content does not fit together: parameters, a class list that is not
            sorted and distinct, weight shapes other than the features, hidden units and
            classes give, non-finite weights, ``n_weights`` other than
            :math:`pH + H + HK + K`.
        """
        mf = read_model(path, SCHEMA, arrays=True)
        doc = mf.fields(_SPEC)
        est = cls(**doc["params"])
        try:
            est._check_params()
        except ClassificationError as exc:
            raise mf.error(str(exc)) from None
        p, H, K = doc["n_features_in"], int(est.hidden), len(doc["classes"])
        # N_w = p H + H + H K + K
        if doc["n_weights"] != p * H + H + H * K + K:
            raise mf.error(
                f"field 'n_weights' is {doc['n_weights']}, but p={p} features, H={H} hidden "
                f"units and K={K} classes give {p * H + H + H * K + K}"
            )
        a = mf.arrays(
            {
                "mean": (p,),
                "scale": (p,),
                "W1": (p, H),
                "b1": (H,),
                "W2": (H, K),
                "b2": (K,),
                "evidences": (int(est.n_restarts),),
                "history": (None, len(_HISTORY)),
            },
            nonfinite=("evidences", "history"),
            why=f"p={p}, H={H}, K={K}, n_restarts={est.n_restarts}",
        )
        if not (a["scale"] > 0).all():
            raise mf.error("array 'scale' has a value <= 0; feature scales must be positive")
        est.classes_ = np.asarray(doc["classes"])
        est.n_features_in_ = p
        est.mean_, est.scale_ = a["mean"], a["scale"]
        est.coefs_ = [a["W1"], a["W2"]]
        est.intercepts_ = [a["b1"], a["b2"]]
        est.alpha_, est.beta_, est.gamma_ = doc["alpha"], doc["beta"], doc["gamma"]
        est.n_weights_ = doc["n_weights"]
        est.n_iter_ = doc["n_iter"]
        est.log_evidence_ = doc["log_evidence"]
        est.evidences_ = a["evidences"].tolist()
        est.history_ = [dict(zip(_HISTORY, map(float, row))) for row in a["history"]]
        est.space_ = doc["space"]
        est.converged_ = doc["converged"]
        return est
