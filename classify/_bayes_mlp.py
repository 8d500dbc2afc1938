"""Bayesian-regularised one-hidden-layer network (the TSNN classifier of method A).

:class:`TSNN` is the network of Dutta et al. trained as MATLAB's ``trainbr``: Gauss-Newton
/ Levenberg-Marquardt steps on ``F = beta E_D + alpha E_W`` with MacKay's re-estimation
of ``alpha`` and ``beta`` from the effective number of parameters ``gamma``.
:func:`trainbr` is the trainer itself, for any least-squares problem that exposes
Jacobian products (the tests run it on a linear model whose evidence has a closed form).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.linalg
import scipy.sparse
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import DataConversionWarning
from sklearn.utils.multiclass import type_of_target

from flightdata import ClassificationError
from flightdata._validation import check_is_fitted

from ._validation import check_int, check_option, check_positive

__all__ = ["TSNN", "TrainBRResult", "trainbr"]

_SPACES = ("auto", "sample", "weight")


class LeastSquaresProblem(Protocol):
    """What :func:`trainbr` needs from a model: residuals and Jacobian products.

    ``prepare(w)`` returns a state (the forward pass at ``w``) that the other methods
    reuse; ``r`` are the residuals (model minus target), ``J = dr/dw``.
    """

    n_errors: int
    n_weights: int

    def prepare(self, w: np.ndarray) -> Any:
        """Forward pass at weights ``w`` (N_w,); the state the other methods take."""

    def residuals(self, state: Any) -> np.ndarray:
        """Residuals r (N_e,), model output minus target."""

    def jvp(self, state: Any, v: np.ndarray) -> np.ndarray:
        """J v for a weight-space vector v (N_w,), returns (N_e,)."""

    def vjp(self, state: Any, r: np.ndarray) -> np.ndarray:
        """J' r for an error-space vector r (N_e,), returns (N_w,)."""

    def gram(self, state: Any) -> np.ndarray:
        """J J' (N_e, N_e), used in sample space."""

    def jacobian(self, state: Any) -> np.ndarray:
        """J (N_e, N_w), used in weight space."""


@dataclass(frozen=True)
class TrainBRResult:
    """Outcome of :func:`trainbr`.

    Attributes
    ----------
    w : ndarray of shape (N_w,)
        Most probable weights found.
    alpha, beta : float
        Hyper-parameters of the prior ``exp(-alpha E_W)`` and likelihood ``exp(-beta E_D)``.
    gamma : float
        Effective number of parameters at ``w``.
    log_evidence : float
        Laplace approximation of ``ln p(D | alpha, beta)``.
    n_iter : int
        Levenberg-Marquardt iterations taken.
    space : str
        ``"sample"`` (Woodbury on J J') or ``"weight"`` (J' J).
    history : list of dict
        Per iteration: ``E_D``, ``E_W``, ``F``, ``gamma``, ``alpha``, ``beta``, ``mu``.
    converged : bool
        True when the stopping rule, not the iteration limit, ended the fit.
    """

    w: np.ndarray
    alpha: float
    beta: float
    gamma: float
    log_evidence: float
    n_iter: int
    space: str
    history: list[dict[str, float]] = field(default_factory=list)
    converged: bool = True


class _Curvature:
    """The Gauss-Newton matrix at one point, with Cholesky solves, traces and log-dets.

    In sample space M = J J' (N_e x N_e), in weight space M = J' J (N_w x N_w); the
    non-zero eigenvalues of the two agree, which gives gamma and ln det A in either space.
    """

    def __init__(self, problem: LeastSquaresProblem, state: Any, space: str) -> None:
        self.problem, self.state, self.space = problem, state, space
        if space == "sample":
            self.M = problem.gram(state)
        elif hasattr(problem, "normal_matrix"):
            self.M = problem.normal_matrix(state)
        else:
            J = problem.jacobian(state)
            self.M = J.T @ J
        self.size = self.M.shape[0]
        self._chol: dict[tuple[float, float], tuple[np.ndarray, bool]] = {}

    def _factor(self, beta: float, c: float) -> tuple[np.ndarray, bool]:
        key = (beta, c)
        if key not in self._chol:
            A = beta * self.M
            A[np.diag_indices_from(A)] += c
            self._chol = {key: scipy.linalg.cho_factor(A, lower=True, check_finite=False)}
        return self._chol[key]

    def solve(self, v: np.ndarray, beta: float, c: float) -> np.ndarray:
        """Return (beta J'J + c I)^{-1} v."""
        cf = self._factor(beta, c)
        if self.space == "weight":
            return scipy.linalg.cho_solve(cf, v, check_finite=False)
        # Woodbury: (cI + beta J'J)^-1 = (1/c) [I - beta J' (cI + beta J J')^-1 J]
        Jv = self.problem.jvp(self.state, v)
        inner = scipy.linalg.cho_solve(cf, Jv, check_finite=False)
        return (v - beta * self.problem.vjp(self.state, inner)) / c

    def gamma_logdet(self, alpha: float, beta: float, n_weights: int) -> tuple[float, float]:
        """gamma = N_w - alpha tr((beta J'J + alpha I)^-1) and ln det(2 beta J'J + 2 alpha I).

        In sample space the N_w - N_e zero eigenvalues of J'J add (N_w - N_e) / alpha to
        the trace, so gamma = N_e - alpha tr((beta J J' + alpha I)^-1).
        """
        c, lower = self._factor(beta, alpha)
        Linv = scipy.linalg.solve_triangular(c, np.eye(self.size), lower=True, check_finite=False)
        trace = float(np.sum(Linv * Linv))
        gamma = self.size - alpha * trace
        logdet = 2.0 * float(np.sum(np.log(np.diag(c))))
        logdet += (n_weights - self.size) * math.log(alpha) + n_weights * math.log(2.0)
        return gamma, logdet


def _log_evidence(F: float, alpha: float, beta: float, logdet: float, n_w: int, n_e: int) -> float:
    # ln p(D|alpha,beta) = -F - ln det(A)/2 + (N_w/2) ln(2 pi) - (N_w/2) ln(pi/alpha)
    #                      - (N_e/2) ln(pi/beta)
    return (
        -F
        - 0.5 * logdet
        + 0.5 * n_w * math.log(2 * math.pi)
        - 0.5 * n_w * math.log(math.pi / alpha)
        - 0.5 * n_e * math.log(math.pi / beta)
    )


def trainbr(
    problem: LeastSquaresProblem,
    w0: np.ndarray,
    *,
    max_iter: int = 100,
    mu: float = 0.005,
    mu_dec: float = 0.1,
    mu_inc: float = 10.0,
    mu_max: float = 1e10,
    tol: float = 1e-6,
    space: str = "auto",
    n_inner: int = 1,
    beta_max: float = 1e3,
    damping: float = 0.5,
) -> TrainBRResult:
    r"""Bayesian regularisation by Levenberg-Marquardt, as MATLAB's ``trainbr``.

    Minimises

    .. math:: F(w) = \beta E_D + \alpha E_W,\quad E_D = \sum r^2,\quad E_W = \sum w^2,

    and re-estimates the hyper-parameters at every iteration (MacKay 1992; Foresee and
    Hagan 1997, eqs. 13-14):

    .. math::

        \gamma = N_w - 2\alpha\,\mathrm{tr}(A^{-1}),\quad
        \alpha = \frac{\gamma}{2 E_W},\quad \beta = \frac{N - \gamma}{2 E_D},

    with the Gauss-Newton Hessian :math:`A = 2\beta J^\top J + 2\alpha I` and N the number
    of error terms. Each step solves
    :math:`(\beta J^\top J + (\alpha + \mu) I)\,\Delta w = -(\beta J^\top r + \alpha w)`;
    ``mu`` shrinks by ``mu_dec`` after a step that lowers F and grows by ``mu_inc``
    until one does.

    Parameters
    ----------
    problem : LeastSquaresProblem
        Residuals and Jacobian products of the model.
    w0 : ndarray of shape (N_w,)
        Initial weights.
    max_iter : int, default=100
        Iteration limit.
    mu, mu_dec, mu_inc, mu_max : float
        Levenberg-Marquardt damping, its decrease and increase factors, and the value at
        which training stops (MATLAB's defaults).
    tol : float, default=1e-6
        Stop when F (at fixed alpha, beta) and gamma change by less than this, relatively.
    space : {"auto", "sample", "weight"}, default="auto"
        ``"sample"`` decomposes the N x N matrix J J' and applies the Woodbury identity
        (fast when there are more weights than error terms, as the 8,258-weight quad
        network trained on a few hundred windows); ``"weight"`` decomposes J' J.
        ``"auto"`` picks the smaller.
    n_inner : int, default=1
        Hyper-parameter re-estimations per Levenberg-Marquardt step (cheap: the
        factorisation of the curvature is shared).
    beta_max : float, default=1e3
        Upper bound of beta (noise variance ``1 / (2 beta)`` at least 5e-4 on the +-1
        targets).

    Returns
    -------
    TrainBRResult

    Notes
    -----
    With the eigenvalues :math:`s_i` of :math:`J^\top J` (equal to the non-zero ones of
    :math:`J J^\top`), :math:`\gamma = \sum_i \beta s_i / (\beta s_i + \alpha)` and
    :math:`\ln\det A` are computed exactly in either space.
    Choice: the first re-estimation uses :math:`\gamma = \min(N, N_w) / 2` (MATLAB starts
    from alpha = 0, beta = 1, which gives beta = 0 when there are more weights than
    errors). Choice: beta is kept positive by capping gamma at N - 1/2. Choice: after the
    first iteration alpha and beta move to the geometric mean of their old value and the
    fixed-point value: the raw fixed point oscillates (gamma jumping between about 10 %
    and 90 % of N) when there are more weights than errors. Choice: beta is capped at
    ``beta_max``: with more weights than errors the network can interpolate the coded
    targets, E_D goes to 0 and the raw beta (and the evidence) to infinity, which would
    make the restart of largest evidence simply the one that interpolates best.

    References
    ----------
    .. [1] D. J. C. MacKay, "Bayesian interpolation", Neural Computation 4(3), 415-447,
       1992. https://doi.org/10.1162/neco.1992.4.3.415
    .. [2] F. D. Foresee and M. T. Hagan, "Gauss-Newton approximation to Bayesian
       learning", Proc. IEEE ICNN 1997, 1930-1935. https://doi.org/10.1109/ICNN.1997.614194
    """
    check_option(space, "space", _SPACES, owner="trainbr")
    n_w, n_e = problem.n_weights, problem.n_errors
    if space == "auto":
        space = "sample" if n_e < n_w else "weight"
    w = np.array(w0, dtype=np.float64)
    state = problem.prepare(w)
    r = problem.residuals(state)
    ED, EW = float(r @ r), float(w @ w)
    gamma = 0.5 * min(n_e, n_w)
    history: list[dict[str, float]] = []
    converged = False
    alpha = beta = 1.0
    F_prev = gamma_prev = math.nan
    it = 0
    for it in range(1, max_iter + 1):
        curv = _Curvature(problem, state, space)
        for _inner in range(1 if it == 1 else n_inner):
            if it > 1 or _inner > 0:
                gamma = curv.gamma_logdet(alpha, beta, n_w)[0]
            # MacKay re-estimation: alpha = gamma / (2 E_W), beta = (N - gamma) / (2 E_D)
            gamma = min(max(gamma, 0.0), n_e - 0.5)
            alpha_fp = gamma / (2.0 * max(EW, 1e-300))
            beta_fp = min((n_e - gamma) / (2.0 * max(ED, 1e-300)), beta_max)
            if it == 1:
                alpha, beta = alpha_fp, beta_fp
            else:
                # damped in log space against the oscillation of the raw fixed point
                alpha = alpha ** (1.0 - damping) * alpha_fp**damping
                beta = beta ** (1.0 - damping) * beta_fp**damping
        F = beta * ED + alpha * EW
        # half gradient of F: beta J'r + alpha w
        g = beta * problem.vjp(state, r) + alpha * w
        stepped = False
        while mu <= mu_max:
            dw = -curv.solve(g, beta, alpha + mu)
            w_new = w + dw
            st_new = problem.prepare(w_new)
            r_new = problem.residuals(st_new)
            ED_new, EW_new = float(r_new @ r_new), float(w_new @ w_new)
            F_new = beta * ED_new + alpha * EW_new
            if np.isfinite(F_new) and F_new < F:
                mu *= mu_dec
                stepped = True
                break
            mu *= mu_inc
        history.append(dict(E_D=ED, E_W=EW, F=F, gamma=gamma, alpha=alpha, beta=beta, mu=mu))
        if not stepped:
            converged = True
            break
        w, state, r, ED, EW = w_new, st_new, r_new, ED_new, EW_new
        small_F = abs(F - F_new) <= tol * max(abs(F), 1e-300)
        small_g = abs(gamma - gamma_prev) <= max(tol * gamma, 1e-3)
        if small_F and small_g and abs(F_prev - F) <= 10 * tol * abs(F):
            converged = True
            break
        F_prev, gamma_prev = F, gamma
    curv = _Curvature(problem, state, space)
    gamma, logdet = curv.gamma_logdet(alpha, beta, n_w)
    F = beta * ED + alpha * EW
    logev = _log_evidence(F, alpha, beta, logdet, n_w, n_e)
    return TrainBRResult(
        w=w,
        alpha=float(alpha),
        beta=float(beta),
        gamma=float(gamma),
        log_evidence=float(logev),
        n_iter=it,
        space=space,
        history=history,
        converged=converged,
    )


class _MLPProblem:
    """Residuals h(x) - t of the tanh-tanh network and their Jacobian products."""

    def __init__(
        self, X: np.ndarray, T: np.ndarray, hidden: int, weights: np.ndarray | None = None
    ) -> None:
        self.X, self.T = X, T
        # per-sample weights enter as sqrt(w_n) on every residual of sample n
        self.sw = None if weights is None else np.sqrt(np.asarray(weights, float))[:, None]
        self.N, self.p = X.shape
        self.K = T.shape[1]
        self.H = hidden
        self.n_errors = self.N * self.K
        self.n_weights = self.p * self.H + self.H + self.H * self.K + self.K
        self._Gp1: np.ndarray | None = None

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, ...]:
        p, H, K = self.p, self.H, self.K
        i = p * H
        W1 = w[:i].reshape(p, H)
        b1 = w[i : i + H]
        W2 = w[i + H : i + H + H * K].reshape(H, K)
        b2 = w[i + H + H * K :]
        return W1, b1, W2, b2

    def prepare(self, w: np.ndarray) -> dict[str, np.ndarray]:
        W1, b1, W2, b2 = self.unpack(w)
        # h(x) = tanh(W2' tanh(W1' x + b1) + b2)
        z = np.tanh(self.X @ W1 + b1)
        h = np.tanh(z @ W2 + b2)
        return dict(W2=W2, z=z, h=h, g=1.0 - h * h, dz=1.0 - z * z)

    def residuals(self, st: dict[str, np.ndarray]) -> np.ndarray:
        r = st["h"] - self.T
        return (r if self.sw is None else r * self.sw).ravel()

    def jvp(self, st: dict[str, np.ndarray], v: np.ndarray) -> np.ndarray:
        U1, ub1, U2, ub2 = self.unpack(v)
        A = self.X @ U1 + ub1
        out = st["g"] * (st["z"] @ U2 + ub2 + (st["dz"] * A) @ st["W2"])
        return (out if self.sw is None else out * self.sw).ravel()

    def vjp(self, st: dict[str, np.ndarray], r: np.ndarray) -> np.ndarray:
        r = r.reshape(self.N, self.K)
        s = st["g"] * (r if self.sw is None else r * self.sw)
        back = (s @ st["W2"].T) * st["dz"]
        return np.concatenate(
            [(self.X.T @ back).ravel(), back.sum(0), (st["z"].T @ s).ravel(), s.sum(0)]
        )

    def _D(self, st: dict[str, np.ndarray]) -> np.ndarray:
        # D[n, k, j] = g[n, k] W2[j, k] (1 - z[n, j]^2): d h_nk / d a1_nj
        return st["g"][:, :, None] * st["W2"].T[None] * st["dz"][:, None, :]

    def gram(self, st: dict[str, np.ndarray]) -> np.ndarray:
        N, K = self.N, self.K
        if self._Gp1 is None:
            self._Gp1 = self.X @ self.X.T + 1.0
        D = self._D(st).reshape(N * K, self.H)
        # first layer: (x_n . x_n' + 1) (D_nk . D_n'k')
        G = (D @ D.T).reshape(N, K, N, K) * self._Gp1[:, None, :, None]
        # second layer: delta_kk' g_nk g_n'k (z_n . z_n' + 1)
        Zp1 = st["z"] @ st["z"].T + 1.0
        g = st["g"]
        for k in range(K):
            G[:, k, :, k] += np.outer(g[:, k], g[:, k]) * Zp1
        G = G.reshape(N * K, N * K)
        if self.sw is not None:
            d = np.repeat(self.sw[:, 0], K)
            G *= np.outer(d, d)
        return G

    def normal_matrix(self, st: dict[str, np.ndarray]) -> np.ndarray:
        """J' J (N_w, N_w) from its Kronecker blocks, without forming J.

        With x~ = [x, 1] and z~ = [z, 1], row (n, k) of J is
        [x~_n (x) D_nk, z~_n (x) g_nk e_k] (times sqrt(w_n) when weighted).
        """
        N, K, H, p = self.N, self.K, self.H, self.p
        w = np.ones(N) if self.sw is None else self.sw[:, 0] ** 2
        Xt = np.hstack([self.X, np.ones((N, 1))])
        Zt = np.hstack([st["z"], np.ones((N, 1))])
        D = self._D(st)  # (N, K, H)
        g = st["g"]
        n1, n2 = (p + 1) * H, (H + 1) * K
        A = np.empty((n1 + n2, n1 + n2))
        # first layer: sum_n w_n (x~ x~') (x) M_n, M_n = sum_k D_nk D_nk'
        M = np.einsum("nkj,nkl->njl", D, D) * w[:, None, None]
        A11 = np.empty((p + 1, H, p + 1, H))
        for j in range(H):
            for j2 in range(j, H):
                blk = Xt.T @ (M[:, j, j2][:, None] * Xt)
                A11[:, j, :, j2] = blk
                A11[:, j2, :, j] = blk.T
        A[:n1, :n1] = A11.reshape(n1, n1)
        # cross: sum_n w_n (x~_n (x) D_nk)(z~_n (x) g_nk e_k)'
        A12 = np.zeros((p + 1, H, H + 1, K))
        for k in range(K):
            B = (w * g[:, k])[:, None] * D[:, k, :]  # (N, H)
            C = (B[:, :, None] * Zt[:, None, :]).reshape(N, H * (H + 1))
            A12[:, :, :, k] = (Xt.T @ C).reshape(p + 1, H, H + 1)
        A[:n1, n1:] = A12.reshape(n1, n2)
        A[n1:, :n1] = A[:n1, n1:].T
        # second layer: delta_kk' sum_n w_n g_nk^2 z~ z~'
        A22 = np.zeros((H + 1, K, H + 1, K))
        for k in range(K):
            A22[:, k, :, k] = Zt.T @ ((w * g[:, k] ** 2)[:, None] * Zt)
        A[n1:, n1:] = A22.reshape(n2, n2)
        return A

    def jacobian(self, st: dict[str, np.ndarray]) -> np.ndarray:
        N, K, H, p = self.N, self.K, self.H, self.p
        D = self._D(st)
        J1 = np.einsum("ni,nkj->nkij", self.X, D).reshape(N * K, p * H)
        Jb1 = D.reshape(N * K, H)
        eye = np.eye(K)
        J2 = st["g"][:, :, None, None] * st["z"][:, None, :, None] * eye[None, :, None, :]
        J2 = J2.reshape(N * K, H * K)
        Jb2 = (st["g"][:, :, None] * eye[None]).reshape(N * K, K)
        J = np.hstack([J1, Jb1, J2, Jb2])
        return J if self.sw is None else J * np.repeat(self.sw[:, 0], K)[:, None]


def _check_X(X: Any, name: str, owner: str) -> np.ndarray:
    if scipy.sparse.issparse(X):
        raise ClassificationError(
            f"{owner} does not accept sparse input for {name}; convert it with X.toarray()"
        )
    try:
        a = np.asarray(X)
        if a.dtype.kind in "cO" and np.iscomplexobj(a):
            raise ClassificationError(
                f"{name} of {owner} is complex; pass real-valued features (Complex data not "
                "supported)"
            )
        a = np.asarray(a, dtype=np.float64)
    except ClassificationError:
        raise
    except TypeError as exc:
        raise TypeError(f"{name} of {owner} must be numeric: {exc}") from None
    except ValueError as exc:
        raise ClassificationError(f"{name} of {owner} must be numeric: {exc}") from None
    if a.ndim != 2:
        raise ClassificationError(
            f"{name} of {owner} must be a 2-D array (n_samples, n_features), got shape "
            f"{a.shape}. Reshape your data with x.reshape(-1, 1) for one feature or "
            "x.reshape(1, -1) for one sample"
        )
    if a.shape[0] < 1:
        raise ClassificationError(
            f"{name} of {owner} has 0 sample(s) (shape={a.shape}) while a minimum of 1 is required"
        )
    if a.shape[1] < 1:
        raise ClassificationError(
            f"{name} of {owner} has 0 feature(s) (shape={a.shape}) while a minimum of 1 is "
            "required. Pass at least one feature"
        )
    if not np.isfinite(a).all():
        i, j = np.argwhere(~np.isfinite(a))[0]
        raise ClassificationError(
            f"{name} of {owner} contains NaN or infinity (first at sample {i}, feature {j}); "
            "remove or impute such values"
        )
    return a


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
        check_option(self.space, "space", _SPACES, owner=owner)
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
        if y is None:
            raise ClassificationError(
                "TSNN requires y to be passed, but the target y is None; pass one label per sample"
            )
        X = _check_X(X, "X", "TSNN")
        y = np.asarray(y)
        if y.ndim == 2 and y.shape[1] == 1:
            warnings.warn(
                "A column-vector y was passed when a 1d array was expected; use y.ravel()",
                DataConversionWarning,
                stacklevel=2,
            )
            y = y.ravel()
        if y.ndim != 1 or y.shape[0] != X.shape[0]:
            raise ClassificationError(
                f"y of TSNN must be 1-D with one label per sample ({X.shape[0]}), got shape "
                f"{y.shape}"
            )
        kind = type_of_target(y)
        if kind not in ("binary", "multiclass"):
            raise ClassificationError(
                f"Unknown label type: {kind!r}. TSNN is a classifier: pass class labels, "
                "not continuous values"
            )
        classes, y_idx, counts = np.unique(y, return_inverse=True, return_counts=True)
        if classes.size < 2:
            raise ClassificationError(
                f"TSNN got only one class {classes.tolist()} in y; a classifier needs at "
                "least 2 classes (e.g. healthy and faulty windows)"
            )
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
        problem = _MLPProblem(Xs, T, H, weights)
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
        X = _check_X(X, "X", "TSNN")
        if X.shape[1] != self.n_features_in_:
            raise ClassificationError(
                f"X has {X.shape[1]} features, but TSNN is expecting {self.n_features_in_} "
                "features as input; compute the features with the same channels and max_lag"
            )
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

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, Any]:
        """Fitted state as JSON-able metadata and arrays (used by the model files).

        Returns
        -------
        dict
            ``{"meta": {...}, "arrays": {name: ndarray}}``.
        """
        check_is_fitted(self, "coefs_")
        meta = dict(
            params=self.get_params(),
            classes=[c.item() if isinstance(c, np.generic) else c for c in self.classes_],
            n_features_in=int(self.n_features_in_),
            alpha=self.alpha_,
            beta=self.beta_,
            gamma=self.gamma_,
            n_weights=int(self.n_weights_),
            n_iter=int(self.n_iter_),
            log_evidence=self.log_evidence_,
            evidences=[float(v) for v in self.evidences_],
            history=self.history_,
            space=self.space_,
            converged=bool(self.converged_),
        )
        arrays = dict(
            mean=self.mean_,
            scale=self.scale_,
            W1=self.coefs_[0],
            b1=self.intercepts_[0],
            W2=self.coefs_[1],
            b2=self.intercepts_[1],
        )
        return {"meta": meta, "arrays": arrays}

    @classmethod
    def from_state(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> TSNN:
        """Rebuild a fitted TSNN from :meth:`get_state` output.

        Parameters
        ----------
        meta : dict
            The ``"meta"`` part.
        arrays : dict of ndarray
            The ``"arrays"`` part.

        Returns
        -------
        TSNN
        """
        est = cls(**meta["params"])
        est.classes_ = np.asarray(meta["classes"])
        est.n_features_in_ = int(meta["n_features_in"])
        est.mean_, est.scale_ = np.asarray(arrays["mean"]), np.asarray(arrays["scale"])
        est.coefs_ = [np.asarray(arrays["W1"]), np.asarray(arrays["W2"])]
        est.intercepts_ = [np.asarray(arrays["b1"]), np.asarray(arrays["b2"])]
        est.alpha_, est.beta_ = float(meta["alpha"]), float(meta["beta"])
        est.gamma_ = float(meta["gamma"])
        est.n_weights_ = int(meta["n_weights"])
        est.n_iter_ = int(meta["n_iter"])
        est.log_evidence_ = float(meta["log_evidence"])
        est.evidences_ = list(meta["evidences"])
        est.history_ = list(meta["history"])
        est.space_ = str(meta["space"])
        est.converged_ = bool(meta["converged"])
        return est
