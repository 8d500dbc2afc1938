"""Page's CUSUM on the log-likelihood ratio of healthy-model residuals."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy import linalg, optimize, special

from flightdata import FAULT, HEALTHY, DetectionError, Flight, Windows

from ._base import Decision
from ._sprt import SequentialResidualDetector
from ._threshold import THRESHOLD_KINDS, atomic_fit, empirical_threshold
from ._validation import check_alpha, check_option, check_positive

__all__ = [
    "CUSUMDetector",
    "cusum_scan",
    "cusum_threshold",
    "increment_cdf",
    "markov_chain_arl",
    "siegmund_arl",
]

#: Siegmund's correction for the overshoot of a Gaussian random walk: rho = 0.583,
#: b = h + 2 rho sigma (Siegmund 1985, Basseville & Nikiforov 1993, eq. 5.2.44).
_SIEGMUND_SHIFT = 1.166


def siegmund_arl(h: float, mu: float, sigma: float) -> float:
    r"""Siegmund's approximation of the average run length of a CUSUM.

    For increments :math:`s_t \sim N(\mu, \sigma^2)`, :math:`\mu \ne 0`,

    .. math::

        \mathrm{ARL} \approx \frac{e^{-2 \mu b / \sigma^2} + 2 \mu b / \sigma^2 - 1}
                               {2 \mu^2 / \sigma^2}, \qquad b = h + 1.166\, \sigma

    Parameters
    ----------
    h : float
        CUSUM threshold (LLR units).
    mu, sigma : float
        Mean and standard deviation of the increments.

    Returns
    -------
    float
        Average run length, in samples.
    """
    b = h + _SIEGMUND_SHIFT * sigma
    x = -2.0 * mu * b / sigma**2
    return (math.exp(x) - x - 1.0) / (2.0 * mu**2 / sigma**2)


def markov_chain_arl(
    h: float, cdf: Callable[[np.ndarray], np.ndarray], n_states: int = 200
) -> float:
    r"""Average run length of a CUSUM by the Brook-Evans Markov-chain approximation.

    The CUSUM value on ``[0, h]`` is discretised into ``M`` states of width
    :math:`w = 2h / (2M - 1)` centred at :math:`x_i = i w` (state 0 holds ``g = 0``);
    with :math:`F` the cdf of one increment, the transient transition matrix is

    .. math::

        R_{ij} = F(x_j - x_i + w/2) - F(x_j - x_i - w/2) \; (j \ge 1), \qquad
        R_{i0} = F(w/2 - x_i)

    and the run lengths from each state solve :math:`(I - R) \ell = \mathbf 1`; the ARL
    from a fresh start is :math:`\ell_0`.

    :math:`R` is a Toeplitz matrix :math:`T` (:math:`T_{ij}` depends on :math:`j - i`)
    but for its first column, so :math:`I - R = (I - T) + d\, e_0^\top`: two Levinson
    solves with :math:`I - T` (:func:`scipy.linalg.solve_toeplitz`, :math:`O(M^2)`, no
    BLAS) and the Sherman-Morrison formula give
    :math:`\ell_0 = z_0 / (1 + y_0)` with :math:`(I - T) z = \mathbf 1`,
    :math:`(I - T) y = d`. It agrees with an LU solve of the full matrix to
    :math:`\kappa(I - R)\, \epsilon` (:math:`\kappa < 10^8` for ARL up to
    :math:`10^5`; measured within :math:`10^{-9}` relative, tested to :math:`10^{-8}`).

    Parameters
    ----------
    h : float
        Threshold (> 0).
    cdf : callable
        Cumulative distribution function of one increment, vectorised.
    n_states : int, default=200
        States ``M``; the error falls like :math:`1/M^2` (200 gives < 0.5 % here).

    Returns
    -------
    float
        Average run length, in samples.

    References
    ----------
    D. Brook, D. A. Evans, "An approach to the probability distribution of CUSUM run
    length", *Biometrika* 59(3), 539-549, 1972.
    """
    M = int(n_states)
    w = 2.0 * h / (2 * M - 1)
    x = np.arange(M) * w
    # R depends on j - i only (a Toeplitz matrix T) but for its first column:
    # evaluate F on the 2M edges (j - i) w -+ w/2 once
    offsets = np.arange(-(M - 1), M)
    edges = cdf(np.concatenate([(offsets - 0.5) * w, [(M - 0.5) * w]]))
    band = edges[1:] - edges[:-1]  # P(increment in ((j-i) w - w/2, (j-i) w + w/2])
    # I - R = (I - T) + d e_0', d = T[:, 0] - R[:, 0]; I - T by its first column and row
    col = -band[M - 1 :: -1]
    row = -band[M - 1 :]
    col[0] += 1.0
    row[0] += 1.0
    d = band[M - 1 :: -1] - cdf(0.5 * w - x)
    # (I - T) [z, y] = [1, d] (Levinson recursion), then Sherman-Morrison:
    # l = z - y z_0 / (1 + y_0), so l_0 = z_0 / (1 + y_0)
    zy = linalg.solve_toeplitz((col, row), np.column_stack([np.ones(M), d]))
    return float(zy[0, 0] / (1.0 + zy[0, 1]))


def increment_cdf(
    mode: str, m: int, k: float, delta2: float
) -> Callable[[np.ndarray], np.ndarray]:
    r"""The cdf of one LLR increment under H0.

    ``mode="variance"``: :math:`s = -rac{m}{2}\ln k + rac{1}{2}(1 - rac{1}{k}) q`,
    :math:`q \sim \chi^2(m)`; ``mode="mean"``: :math:`s \sim N(-\delta^2/2, \delta^2)`.

    Parameters
    ----------
    mode : {"mean", "variance"}
    m : int
        Number of residual channels.
    k : float
        Covariance inflation (variance mode).
    delta2 : float
        Squared whitened shift (mean mode).
    """
    # scipy.special's chdtr and ndtr are what stats.chi2.cdf and stats.norm.cdf evaluate,
    # without their argument handling (the Markov chain calls this on every h tried)
    if mode == "variance":
        off, c = -0.5 * m * math.log(k), 0.5 * (1.0 - 1.0 / k)
        return lambda z: special.chdtr(m, np.maximum((z - off) / c, 0.0))
    sd = math.sqrt(delta2)
    return lambda z: special.ndtr((z + 0.5 * delta2) / sd)


_ARL_METHODS = ("auto", "lorden", "markov", "siegmund")


def cusum_threshold(
    arl0: float,
    mode: str,
    delta2: float = 0.0,
    *,
    m: int = 3,
    k: float = 2.0,
    method: str = "auto",
) -> float:
    r"""Threshold ``h`` giving a target in-control average run length ``arl0``.

    Parameters
    ----------
    arl0 : float
        Target average run length between false alarms under H0, in samples.
    mode : {"mean", "variance"}
        Fault hypothesis of the LLR increments.
    delta2 : float, default=0.0
        Squared Mahalanobis size of the mean shift, :math:`\delta^	op \delta`
        (``mode="mean"``).
    m : int, default=3
        Number of residual channels (``mode="variance"``).
    k : float, default=2.0
        Covariance inflation under H1 (``mode="variance"``).
    method : {"auto", "lorden", "markov", "siegmund"}, default="auto"
        How ``h`` is found: ``"siegmund"`` solves Siegmund's approximation
        (:func:`siegmund_arl`, Gaussian increments, ``mode="mean"`` only);
        ``"markov"`` solves the Brook-Evans approximation (:func:`markov_chain_arl`)
        for the exact increment distribution (:func:`increment_cdf`); ``"lorden"``
        takes ``h = ln(arl0)``, Lorden's bound :math:`\mathrm{ARL}_0 \ge e^h` for any
        CUSUM on a log-likelihood ratio (conservative: the real run length is longer,
        about 8 times for ``k = 2, m = 3``). ``"auto"`` is Siegmund for the mean mode and
        Markov for the variance mode.

    Returns
    -------
    float

    Notes
    -----
    Choice: ``"auto"``. Both approximations use the healthy distribution of the
    increments, exact when the VARX is the true model; checked against each other and
    against simulated run lengths in ``tests/test_cusum.py``.
    """
    if method == "auto":
        method = "siegmund" if mode == "mean" else "markov"
    if method == "lorden":
        return math.log(arl0)
    if method == "siegmund":
        if mode != "mean":
            raise DetectionError(
                "Siegmund's approximation needs Gaussian increments (mode='mean'); use "
                "arl_method='markov' or 'lorden' for mode='variance'"
            )
        delta = math.sqrt(delta2)

        def arl(h: float) -> float:
            return siegmund_arl(h, -0.5 * delta2, delta)

        lo = max(0.0, -_SIEGMUND_SHIFT * delta + 1e-9)
    else:
        cdf = increment_cdf(mode, m, k, delta2)

        def arl(h: float) -> float:
            return markov_chain_arl(h, cdf)

        lo = 1e-6

    def gap(h: float) -> float:
        return math.log(arl(h)) - math.log(arl0)

    if gap(lo) >= 0:
        return lo
    hi = 1.0
    while gap(hi) < 0:
        hi *= 2.0
    return float(optimize.brentq(gap, lo, hi, xtol=1e-8))


def cusum_scan(
    s: np.ndarray, g0: float, h: float, *, chunk: int = 256
) -> tuple[list[int], float, float]:
    r"""Page's CUSUM :math:`g_t = \max(0, g_{t-1} + s_t)`, alarm and reset at ``g_t >= h``.

    The one-array form: the detectors scan whole batches with
    :func:`~detect._scan.scan_windows` (same decisions, tested against this).
    Vectorised per chunk through the Lindley identity
    :math:`g_t = S_t - \min(0, \min_{j \le t} S_j)`, :math:`S_t = g_0 + \sum_{i \le t} s_i`.

    Parameters
    ----------
    s : ndarray of shape (N,)
        LLR increments.
    g0 : float
        CUSUM value before ``s[0]`` (>= 0).
    h : float
        Threshold.
    chunk : int, default=256
        Samples per vectorised step.

    Returns
    -------
    alarms : list of int
        Indices of the samples where ``g`` reached ``h`` (then reset to 0).
    final : float
        ``g`` after the last sample.
    peak : float
        Largest ``g`` reached (``-inf`` when ``s`` is empty).
    """
    alarms: list[int] = []
    pos, n, g = 0, s.shape[0], float(g0)
    peak = -math.inf
    while pos < n:
        end = min(n, pos + chunk)
        c = g + np.cumsum(s[pos:end])
        gt = c - np.minimum(0.0, np.minimum.accumulate(c))
        hit = np.flatnonzero(gt >= h)
        if hit.size == 0:
            peak = max(peak, float(gt.max()))
            g, pos = float(gt[-1]), end
            continue
        j = int(hit[0])
        peak = max(peak, float(gt[: j + 1].max()))
        alarms.append(pos + j)
        g, pos = 0.0, pos + j + 1
    return alarms, g, peak


class CUSUMDetector(SequentialResidualDetector):
    r"""Page's cumulative-sum test on the log-likelihood ratio of the residuals.

    .. math::

        g_t = \max(0,\ g_{t-1} + s_t), \qquad \text{alarm when } g_t \ge h

    with :math:`s_t` the LLR of the fault hypothesis (covariance inflation
    ``Sigma1 = k Sigma0`` or a mean shift, see :func:`~detect._sprt.llr_increments`).
    After an alarm ``g`` restarts from 0. The state carries over from window to window
    within a flight (:meth:`reset` at each new flight).

    Parameters
    ----------
    model : sysid.VARX
        The healthy model. Fitted: used as it is. Unfitted (e.g. ``VARX(4, 4, 0)``):
        fitted by :meth:`fit` on the healthy flights (the rule of every model-based
        detector, :func:`detect._base.fitted_model`).
    arl0 : float, default=1000.0
        Target in-control average run length (mean samples between false alarms on a
        healthy flight), in residual samples. At 200 Hz, 1000 samples is 5 s.
    alpha : float, default=0.05
        Per-window false-alarm probability for ``threshold="empirical"``, in (0, 1).
    mode : {"mean", "variance"}, default="variance"
        Fault hypothesis.
    k : float, default=2.0
        Covariance inflation factor under H1 (> 1).
    shift : array_like of shape (m,), optional
        Residual mean under H1 (``mode="mean"``); default from the faulty flights.
    threshold : {"empirical", "theoretical"}, default="theoretical"
        ``"theoretical"``: ``h`` from ``arl0`` by :func:`cusum_threshold`.
        ``"empirical"``: the ``1 - alpha`` quantile of the largest ``g`` of each
        healthy calibration window (state carried over within each flight).
    arl_method : {"auto", "lorden", "markov", "siegmund"}, default="auto"
        How the theoretical ``h`` is found from ``arl0`` (see :func:`cusum_threshold`).
    window_s : float, default=1.0
        Window length in seconds for the flights given to :meth:`fit`.
    step_s : float, optional
        Step between those windows in seconds; default ``window_s``.

    Attributes
    ----------
    model_ : sysid.VARX
        The fitted healthy model used at decision time (``model`` or its fitted clone).
    threshold_ : float
        The CUSUM threshold ``h``.
    threshold_kind_ : str
    arl_method_ : str
        The resolved ``arl_method``.
    shift_, delta_ : ndarray of shape (m,)
        Mean shift under H1 and its whitened form.
    classes_ : list of str

    Notes
    -----
    Choice of threshold: see :func:`cusum_threshold` (Siegmund's approximation for the
    Gaussian mean-shift LLR, the Brook-Evans Markov chain for the chi-square variance
    LLR; Lorden's conservative bound ``h = ln ARL0`` on request).
    ``extras`` holds ``alarms`` (sample indices in the window's new residuals),
    ``decision_samples`` (samples from the last reset to each alarm) and ``g``.

    References
    ----------
    E. S. Page, "Continuous inspection schemes", *Biometrika* 41, 100-115, 1954.
    G. Lorden, "Procedures for reacting to a change in distribution", *Ann. Math.
    Statist.* 42, 1897-1908, 1971. D. Siegmund, *Sequential Analysis*, Springer, 1985.
    M. Basseville, I. Nikiforov, *Detection of Abrupt Changes*, 1993, sec. 5.2.
    """

    def __init__(
        self,
        model: Any,
        arl0: float = 1000.0,
        *,
        alpha: float = 0.05,
        mode: str = "variance",
        k: float = 2.0,
        shift: Any = None,
        threshold: str = "theoretical",
        arl_method: str = "auto",
        window_s: float = 1.0,
        step_s: float | None = None,
    ) -> None:
        self.model = model
        self.arl0 = arl0
        self.arl_method = arl_method
        self.alpha = alpha
        self.mode = mode
        self.k = k
        self.shift = shift
        self.threshold = threshold
        self.window_s = window_s
        self.step_s = step_s

    @atomic_fit
    def fit(
        self,
        healthy_flights: Sequence[Flight] | None = None,
        faulty_flights: Sequence[Flight] | None = None,
    ) -> CUSUMDetector:
        """Set the hypothesis and the threshold; returns ``self``.

        Parameters
        ----------
        healthy_flights : sequence of Flight, optional
            Needed for ``threshold="empirical"``.
        faulty_flights : sequence of Flight, optional
            Used to estimate ``shift`` when ``mode="mean"`` and ``shift`` is None.

        Raises
        ------
        DetectionError
            If a parameter is invalid or needed flights are missing.
        """
        owner = type(self).__name__
        alpha = check_alpha(self.alpha, owner=owner)
        check_positive(self.arl0, "arl0", owner=owner, minimum=1.0)
        kind = check_option(self.threshold, "threshold", THRESHOLD_KINDS, owner=owner)
        self._setup_model(healthy_flights)
        self._setup_hypotheses(faulty_flights)
        self.classes_ = [HEALTHY, FAULT]
        self.threshold_kind_ = kind
        delta2 = float(self.delta_ @ self.delta_)
        method = check_option(self.arl_method, "arl_method", _ARL_METHODS, owner=owner)
        if method == "auto":
            method = "siegmund" if self.mode == "mean" else "markov"
        self.arl_method_ = method
        self.threshold_ = cusum_threshold(
            float(self.arl0),
            self.mode,
            delta2,
            m=self.n_outputs_,
            k=float(self.k),
            method=method,
        )
        if kind == "empirical":
            if healthy_flights is None or not list(healthy_flights):
                raise DetectionError(
                    f"{owner}(threshold='empirical') needs healthy calibration flights; "
                    "pass fit(healthy_flights) or use threshold='theoretical'"
                )
            peaks = []
            for w in self._calibration(healthy_flights):
                # each flight from a fresh state, no alarm: the largest g of each window
                self.reset()
                scan = self._scan(w, math.inf, clamp=True)
                peaks.append(scan.window_stat()[scan.n_new > 0])
            self.threshold_ = empirical_threshold(
                np.concatenate(peaks),
                alpha,
                owner=owner,
                window_s=self.window_s,
                step_s=self.step_s,
            )
        self.reset()
        return self

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        h = self.threshold_
        scan = self._scan(windows, h, clamp=True)
        stat, g = scan.window_stat().tolist(), scan.final.tolist()
        alarms, times = scan.idx.tolist(), scan.samples.tolist()
        out = []
        for i, (lo, hi) in enumerate(zip(scan.bounds[:-1], scan.bounds[1:])):
            out.append(
                Decision(
                    FAULT if hi > lo else HEALTHY,
                    stat[i],
                    h,
                    extras={"alarms": alarms[lo:hi], "decision_samples": times[lo:hi], "g": g[i]},
                )
            )
        return out
