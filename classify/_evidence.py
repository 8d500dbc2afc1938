"""The evidence framework trainer: Bayesian regularisation by Levenberg-Marquardt.

:func:`trainbr` is MATLAB's ``trainbr`` for any least-squares problem that exposes
residuals and Jacobian products (:class:`LeastSquaresProblem`): Gauss-Newton /
Levenberg-Marquardt steps on ``F = beta E_D + alpha E_W`` with MacKay's re-estimation
of ``alpha`` and ``beta`` from the effective number of parameters ``gamma``, and the
Laplace log evidence of the result. :class:`~classify.TSNN` trains its network with it;
the tests run it on a linear model whose evidence has a closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.linalg

from ._validation import check_option

__all__ = ["LeastSquaresProblem", "TrainBRResult", "trainbr", "SPACES"]

#: Where the curvature may be decomposed (see :func:`trainbr`).
SPACES = ("auto", "sample", "weight")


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
    The last Cholesky factor of ``beta M + c I`` is kept, so a solve and a trace at the
    same ``(beta, c)`` share it.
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
        # LAPACK factors the scaled copies in place when they are in Fortran order; M is
        # symmetric, so a C-ordered M is used as its transpose, without a copy
        if not self.M.flags.f_contiguous:
            self.M = self.M.T if self.M.flags.c_contiguous else np.asfortranarray(self.M)
        self.size = self.M.shape[0]
        self._key: tuple[float, float] | None = None
        self._cf: tuple[np.ndarray, bool] | None = None

    def _factor(self, beta: float, c: float) -> tuple[np.ndarray, bool]:
        if self._key != (beta, c) or self._cf is None:
            A = beta * self.M
            A[np.diag_indices_from(A)] += c
            # only the lower triangle is read and overwritten; A is ours, no copy
            self._cf = scipy.linalg.cho_factor(A, lower=True, overwrite_a=True, check_finite=False)
            self._key = (beta, c)
        return self._cf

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
        the trace, so gamma = N_e - alpha tr((beta J J' + alpha I)^-1). With
        ``beta M + alpha I = L L'``, the trace is the squared Frobenius norm of
        ``L^-1`` (one triangular inversion, a third of the cost of solving L X = I).
        """
        c, _lower = self._factor(beta, alpha)
        Linv, info = scipy.linalg.lapack.dtrtri(c, lower=1)
        if info != 0:  # pragma: no cover - a Cholesky factor has a non-zero diagonal
            raise np.linalg.LinAlgError(f"dtrtri failed (info={info})")
        # the strict upper triangle of Linv is left over from A: sum the columns' lower
        # parts (contiguous in Fortran order)
        trace = float(sum(col[j:] @ col[j:] for j, col in enumerate(Linv.T)))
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
        ``"auto"`` picks the smaller: the factorisations (size^3 / 3 each, about four per
        iteration) cost more than forming either matrix. Both give the same iterates.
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
    :math:`\ln\det A` are computed exactly in either space. In sample space (Woodbury),
    with :math:`K = J J^\top` (N x N) and shift c,
    :math:`(\beta J^\top J + c I)^{-1} v = (v - \beta J^\top (\beta K + c I)^{-1} J v) / c`,
    :math:`\ln\det(\beta J^\top J + \alpha I) = (N_w - N) \ln\alpha + \ln\det(\beta K + \alpha I)`
    and :math:`\gamma = N - \alpha\,\mathrm{tr}((\beta K + \alpha I)^{-1})`.
    Choice: one Cholesky factorisation per shift (the re-estimation of alpha and beta and
    each ``mu`` trial), the trace from the triangular inverse of the factor, rather than
    one eigendecomposition per Jacobian that would serve every shift: measured at
    N = 1018 (the ArduPilot hover set), ``numpy.linalg.eigh`` costs 13-16 Cholesky
    factorisations and an iteration needs about three plus one triangular inversion.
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
    check_option(space, "space", SPACES, owner="trainbr")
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
    if curv.state is not state:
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
