"""Wald's sequential probability ratio test on the residuals of a healthy VARX.

Also holds the machinery shared with :class:`CUSUMDetector`: the log-likelihood-ratio
increments of the two fault hypotheses and the sample bookkeeping that lets a
sequential test run over overlapping windows without counting a sample twice.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flightdata import FAULT, HEALTHY, DetectionError, Flight, Windows

from ._base import Decision, check_flights
from ._scan import scan_windows
from ._sprt_window import llr_cdf, window_threshold
from ._threshold import THRESHOLD_KINDS, ResidualDetector, atomic_fit, empirical_threshold
from ._validation import check_alpha, check_option, check_positive, check_vector

__all__ = ["SPRTDetector", "llr_increments", "scan_crossings"]

_MODES = ("mean", "variance")


def llr_increments(Z: np.ndarray, mode: str, k: float, delta: np.ndarray | None) -> np.ndarray:
    r"""Per-sample log-likelihood ratios of a fault hypothesis against the healthy one.

    On whitened residuals :math:`z_t = L^{-1} e_t` (:math:`\Sigma_0 = L L^\top`):

    variance inflation, :math:`H_1: e_t \sim N(0, k \Sigma_0)`,

    .. math:: s_t = -\frac{m}{2} \ln k + \frac{1}{2}\left(1 - \frac{1}{k}\right) z_t^\top z_t

    mean shift, :math:`H_1: e_t \sim N(\mu, \Sigma_0)`, :math:`\delta = L^{-1} \mu`,

    .. math:: s_t = \delta^\top z_t - \frac{1}{2} \delta^\top \delta

    Parameters
    ----------
    Z : ndarray of shape (..., N, m)
        Whitened residuals.
    mode : {"mean", "variance"}
        Fault hypothesis.
    k : float
        Covariance inflation factor (> 1), used when ``mode="variance"``.
    delta : ndarray of shape (m,) or None
        Whitened mean shift, used when ``mode="mean"``.

    Returns
    -------
    ndarray of shape (..., N)
    """
    if mode == "variance":
        m = Z.shape[-1]
        q = np.einsum("...m,...m->...", Z, Z)
        return -0.5 * m * math.log(k) + 0.5 * (1.0 - 1.0 / k) * q
    return Z @ delta - 0.5 * float(delta @ delta)


class SequentialResidualDetector(ResidualDetector):
    """Shared parts of the SPRT and CUSUM detectors (hypotheses and sample bookkeeping).

    The sequential state lives in private attributes cleared by :meth:`reset`. A window
    whose residual samples were already seen (overlapping windows, ``step_s <
    window_s``) contributes only its new samples; a window that starts before the
    previous one starts a new flight and resets the state. A batch is scanned at once
    (:func:`~detect._scan.scan_windows`, vectorised across its windows) and decides as
    the same windows fed one per call.
    """

    sequential = True

    def reset(self) -> SequentialResidualDetector:
        """Clear the sequential state (call at the start of each flight)."""
        self._stat = 0.0
        self._count = 0
        self._last_t: float | None = None
        self._last_start: float | None = None
        return self

    def _setup_hypotheses(self, faulty_flights: Any) -> None:
        owner = type(self).__name__
        check_option(self.mode, "mode", _MODES, owner=owner)
        if self.mode == "variance":
            check_positive(self.k, "k", owner=owner, minimum=1.0)
            self.delta_ = np.zeros(self.n_outputs_)
            self.shift_ = np.zeros(self.n_outputs_)
            return
        if self.shift is not None:
            self.shift_ = check_vector(self.shift, "shift", self.n_outputs_, owner=owner)
        else:
            flights = check_flights(faulty_flights, "faulty_flights", allow_empty=True)
            batches = []
            for f in flights:
                w = f.window_array(self.window_s, self.step_s)
                keep = [lab not in (None, HEALTHY) for lab in w.labels]
                if any(keep):
                    batches.append(self._residuals(w)[np.asarray(keep)])
            if not batches:
                raise DetectionError(
                    f"{owner}(mode='mean') needs the fault's residual mean: pass shift=[...] "
                    "(one value per output, in the outputs' units) or faulty flights to fit()"
                )
            self.shift_ = np.concatenate([b.reshape(-1, self.n_outputs_) for b in batches]).mean(
                axis=0
            )
        self.delta_ = self.whitener_ @ self.shift_
        if float(self.delta_ @ self.delta_) <= 0.0:
            raise DetectionError(f"parameter 'shift' of {owner} must not be all zeros")

    def _increments(self, windows: Windows) -> np.ndarray:
        return llr_increments(self._whitened(windows), self.mode, float(self.k), self.delta_)

    def _new_sample_mask(self, windows: Windows, N: int) -> tuple[np.ndarray, np.ndarray]:
        """Which of each window's ``N`` residual samples were not processed before, and
        which windows start a new flight (they begin before the previous window);
        updates the bookkeeping to the batch's last window."""
        if not hasattr(self, "_last_t"):
            self.reset()
        ts = np.asarray(windows.t_start, dtype=np.float64)
        half = 0.5 / windows.fs
        times = ts[:, None] + (self.max_lag_ + np.arange(N)) / windows.fs
        prev_start = np.empty_like(ts)
        prev_start[1:] = ts[:-1]
        prev_start[0] = math.nan if self._last_start is None else self._last_start
        fresh = ts < prev_start
        # last residual time of the window before (None after a reset: keep everything)
        prev_last = np.empty_like(ts)
        prev_last[1:] = times[:-1, -1]
        prev_last[0] = -math.inf if self._last_t is None else self._last_t + half
        prev_last[1:] += half
        prev_last[fresh] = -math.inf
        self._last_t = float(times[-1, -1])
        self._last_start = float(ts[-1])
        return times > prev_last[:, None], fresh

    def _scan(
        self, windows: Windows, upper: float, lower: float = -math.inf, *, clamp: bool = False
    ) -> _Scan:
        """The recursion over every new residual sample of a batch (:func:`scan_windows`),
        from the state the previous batch left; updates that state."""
        X = self._increments(windows)
        keep, fresh = self._new_sample_mask(windows, X.shape[1])
        if fresh[0]:
            self._stat, self._count = 0.0, 0
        V, H, final = scan_windows(
            np.where(keep, X, 0.0), self._stat, fresh, upper=upper, lower=lower, clamp=clamp
        )
        V[~keep] = -math.inf
        res = _collect(V, H, final, keep, fresh, self._stat, self._count)
        self._stat, self._count = float(final[-1]), res.pending
        return res


@dataclass
class _Scan:
    """What the scan of a batch gives each window (see :func:`_collect`)."""

    keep: np.ndarray  # (W, N) bool, the new samples of each window
    V: np.ndarray  # (W, N) state after each sample, -inf where not new
    final: np.ndarray  # (W,) state after each window
    entry: np.ndarray  # (W,) state before each window
    n_new: np.ndarray  # (W,) new samples per window
    rows: np.ndarray  # (E,) window of each event (a stop of the sum), in order
    idx: np.ndarray  # (E,) index of each event among its window's new samples
    gpos: np.ndarray  # (E,) index of each event among the batch's new samples
    values: np.ndarray  # (E,) state that stopped the sum
    samples: np.ndarray  # (E,) samples from the run's restart to the event
    bounds: list[int]  # events of window i are [bounds[i], bounds[i + 1])
    pending: int  # samples after the last restart, at the end of the batch

    def window_stat(self) -> np.ndarray:
        """Each window's largest state; the entry state for a window with no new sample."""
        peak = self.V.max(axis=1) if self.V.shape[1] else np.full(self.V.shape[0], -math.inf)
        return np.where(self.n_new > 0, peak, self.entry)

    def run_peaks(self) -> np.ndarray:
        """The largest state of each run that ended at an event (one flight, no reset)."""
        if not self.gpos.size:
            return np.empty(0)
        stream = self.V[self.keep][: int(self.gpos[-1]) + 1]
        return np.maximum.reduceat(stream, self.gpos - self.samples + 1)


def _collect(
    V: np.ndarray,
    H: np.ndarray,
    final: np.ndarray,
    keep: np.ndarray,
    fresh: np.ndarray,
    entry: float,
    count: int,
) -> _Scan:
    """Events per window and the samples each run took, from :func:`scan_windows`.

    ``samples`` of an event counts from the sample after the previous event, or after
    the state's last restart before the batch (``count`` samples before it), or from
    the first new sample of a window that starts a flight.
    """
    W, N = V.shape
    n_new = keep.sum(axis=1)
    state_in = np.empty(W)
    state_in[0], state_in[1:] = entry, final[:-1]
    state_in[fresh] = 0.0
    rows, cols = np.nonzero(H)
    # keep is a suffix of each row: the new samples start at N - n_new
    idx = cols - (N - n_new[rows])
    offset = np.zeros(W + 1, dtype=np.int64)
    np.cumsum(n_new, out=offset[1:])
    gpos = offset[rows] + idx
    # the virtual event before each flight segment's first run
    seg = np.cumsum(fresh)
    virtual = np.concatenate([[-int(count) - 1], offset[np.flatnonzero(fresh)] - 1])
    prev = virtual[seg[rows]]
    if rows.size > 1:
        prev[1:] = np.where(seg[rows[1:]] == seg[rows[:-1]], gpos[:-1], prev[1:])
    last = gpos[-1] if rows.size and seg[rows[-1]] == seg[-1] else virtual[seg[-1]]
    return _Scan(
        keep=keep,
        V=V,
        final=final,
        entry=state_in,
        n_new=n_new,
        rows=rows,
        idx=idx,
        gpos=gpos,
        values=V[rows, cols],
        samples=gpos - prev,
        bounds=np.searchsorted(rows, np.arange(W + 1)).tolist(),
        pending=int(offset[-1] - 1 - last),
    )


class SPRTDetector(SequentialResidualDetector):
    r"""Wald's sequential probability ratio test on healthy-model residuals.

    The log-likelihood ratio :math:`S_n = \sum_{t \le n} s_t` (increments from
    :func:`llr_increments`) is accumulated sample by sample; the test decides

    .. math::

        S_n \ge \ln A \Rightarrow \text{fault}, \qquad
        S_n \le \ln B \Rightarrow \text{healthy}, \qquad
        A = \frac{1 - \beta}{\alpha}, \quad B = \frac{\beta}{1 - \alpha}

    and restarts from :math:`S = 0` after every decision, so it runs for the whole
    flight. A window is labelled ``"fault"`` when a fault decision falls inside it.

    Parameters
    ----------
    model : sysid.VARX
        The healthy model. Fitted: used as it is. Unfitted (e.g. ``VARX(4, 4, 0)``):
        fitted by :meth:`fit` on the healthy flights (the rule of every model-based
        detector, :func:`detect._base.fitted_model`).
    alpha : float, default=0.05
        Probability of deciding fault under H0 (per test run), in (0, 1).
    beta : float, default=0.05
        Probability of deciding healthy under H1 (per test run), in (0, 1).
    mode : {"mean", "variance"}, default="variance"
        Fault hypothesis: covariance inflation ``Sigma1 = k Sigma0`` or a mean shift.
    k : float, default=2.0
        Covariance inflation factor under H1 (> 1, dimensionless).
    shift : array_like of shape (m,), optional
        Residual mean under H1, in the outputs' units. Default: the mean residual of
        the faulty flights given to :meth:`fit` (``mode="mean"`` only).
    threshold : {"empirical", "theoretical"}, default="theoretical"
        ``"theoretical"``: Wald's ``ln A``. ``"empirical"``: ``ln A`` is the ``1 - alpha``
        quantile of the largest LLR reached by each test run on the healthy flights
        (runs stopped at ``ln B``), which fixes the run's false-decision rate at
        ``alpha`` without the Gaussian model.
    alpha_scope : {"run", "window"}, default="window"
        What ``alpha`` bounds: each window's decision (the unit :func:`monitor` and the
        reports decide on), or each SPRT test run (Wald's sense). A window holds several
        runs (a run stops at ``ln B`` after a few tens of samples), so with ``"run"`` the
        share of healthy windows decided faulty is far above ``alpha`` (78 % of 1 s
        windows at ``alpha = 0.05`` on simulated hover). With ``"window"``, ``ln A`` is
        the ``1 - alpha`` quantile of the per-window LLR peak on the calibration windows
        (``threshold="empirical"``), or solves "probability of a fault decision among a
        healthy window's new samples = alpha" for the Gaussian increments
        (``"theoretical"``, :func:`~detect._sprt_window.window_threshold`), for windows
        of ``window_s`` every ``step_s``.
    window_s : float, default=1.0
        Window length in seconds: the windows cut from the flights given to :meth:`fit`,
        and the windows a theoretical per-window threshold is computed for.
    step_s : float, optional
        Step between those windows in seconds; default ``window_s``.

    Attributes
    ----------
    model_ : sysid.VARX
        The fitted healthy model used at decision time (``model`` or its fitted clone).
    threshold_ : float
        ``ln A``, the upper (fault) threshold on the LLR.
    lower_threshold_ : float
        ``ln B``, the lower (healthy) threshold.
    threshold_kind_ : str
        ``"theoretical"`` or ``"empirical"``.
    shift_ : ndarray of shape (m,)
        Mean shift under H1 (zeros for ``mode="variance"``).
    delta_ : ndarray of shape (m,)
        Whitened shift ``L^{-1} shift_``.
    classes_ : list of str
        ``["healthy", "fault"]``.

    window_samples_ : int
        New residual samples per window that a theoretical per-window threshold assumes
        (0 for the other thresholds).

    Notes
    -----
    With ``alpha_scope="run"``, Wald's inequalities bound the realised error rates of a
    run by ``alpha / (1 - beta)`` and ``beta / (1 - alpha)`` (overshoot makes them
    conservative in practice). Choice: ``alpha_scope="window"`` by default, because every
    consumer of this detector (``monitor``, ``fdi assess``, the false-alarm columns)
    counts windows; ``beta`` still sets the healthy threshold ``ln B``.

    Choice: a window's ``statistic`` is the largest LLR reached inside it, so
    ``statistic >= threshold`` exactly when a fault decision fell in the window;
    ``extras`` holds every decision of the window (``decisions``), the samples each
    took from its restart (``decision_samples``, a run may start in an earlier window),
    and the LLR at the window's end (``llr``). Residuals restart at each window, so
    the first ``p`` samples of every non-overlapping window are not tested.

    References
    ----------
    A. Wald, "Sequential tests of statistical hypotheses", *Ann. Math. Statist.* 16(2),
    117-186, 1945. M. Basseville, I. Nikiforov, *Detection of Abrupt Changes*,
    Prentice Hall, 1993, sec. 4.3.
    """

    def __init__(
        self,
        model: Any,
        alpha: float = 0.05,
        beta: float = 0.05,
        *,
        mode: str = "variance",
        k: float = 2.0,
        shift: Any = None,
        threshold: str = "theoretical",
        alpha_scope: str = "window",
        window_s: float = 1.0,
        step_s: float | None = None,
    ) -> None:
        self.model = model
        self.alpha = alpha
        self.beta = beta
        self.mode = mode
        self.k = k
        self.shift = shift
        self.threshold = threshold
        self.alpha_scope = alpha_scope
        self.window_s = window_s
        self.step_s = step_s

    @atomic_fit
    def fit(
        self,
        healthy_flights: Sequence[Flight] | None = None,
        faulty_flights: Sequence[Flight] | None = None,
    ) -> SPRTDetector:
        """Set the hypotheses and thresholds; returns ``self``.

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
        beta = check_alpha(self.beta, "beta", owner=owner)
        kind = check_option(self.threshold, "threshold", THRESHOLD_KINDS, owner=owner)
        scope = check_option(self.alpha_scope, "alpha_scope", ("run", "window"), owner=owner)
        self._setup_model(healthy_flights)
        self._setup_hypotheses(faulty_flights)
        self.classes_ = [HEALTHY, FAULT]
        self.threshold_kind_ = kind
        # ln A = ln((1 - beta) / alpha), ln B = ln(beta / (1 - alpha))
        self.lower_threshold_ = math.log(beta / (1.0 - alpha))
        self.threshold_ = math.log((1.0 - beta) / alpha)
        self.window_samples_ = 0
        if kind == "theoretical" and scope == "window":
            n = self._new_samples_per_window(healthy_flights)
            cdf = llr_cdf(
                self.mode, self.n_outputs_, float(self.k), float(self.delta_ @ self.delta_)
            )
            self.threshold_ = window_threshold(alpha, self.lower_threshold_, n, cdf, owner=owner)
            self.window_samples_ = n
        if kind == "empirical":
            if healthy_flights is None or not list(healthy_flights):
                raise DetectionError(
                    f"{owner}(threshold='empirical') needs healthy calibration flights; "
                    "pass fit(healthy_flights) or use threshold='theoretical'"
                )
            maxima = []
            for w in self._calibration(healthy_flights):
                # each flight from a fresh state, no upper stop
                self.reset()
                scan = self._scan(w, math.inf, self.lower_threshold_)
                peaks = scan.window_stat() if scope == "window" else scan.run_peaks()
                maxima.append(np.maximum(peaks, 0.0))
            maxima = np.concatenate(maxima)
            unit = "windows" if scope == "window" else "test runs"
            span = {"window_s": self.window_s, "step_s": self.step_s} if scope == "window" else {}
            self.threshold_ = empirical_threshold(maxima, alpha, owner=owner, unit=unit, **span)
        self.reset()
        return self

    def _new_samples_per_window(self, healthy_flights: Any) -> int:
        """New residual samples a window of ``window_s`` every ``step_s`` brings: ``L - p``
        for windows that do not overlap, the step's samples for overlapping ones."""
        fs = float(getattr(self.model_, "fs_", math.nan))
        if not math.isfinite(fs):
            flights = check_flights(healthy_flights, "healthy_flights", allow_empty=True)
            if not flights:
                raise DetectionError(
                    f"{type(self).__name__}(alpha_scope='window', threshold='theoretical') "
                    "needs the sample rate to know how many samples a window holds: the "
                    "model has no fs_ (fitted on arrays); pass healthy flights to fit() or "
                    "alpha_scope='run'"
                )
            fs = float(flights[0].fs)
        L = int(round(float(self.window_s) * fs))
        step = L if self.step_s is None else int(round(float(self.step_s) * fs))
        n = min(L - self.max_lag_, step)
        if n < 1:
            raise DetectionError(
                f"{type(self).__name__}: windows of {self.window_s} s at {fs:.6g} Hz hold "
                f"{L} samples, not more than the model's lag max_lag_ = {self.max_lag_}; use "
                "longer windows"
            )
        return n

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        a, b = self.threshold_, self.lower_threshold_
        scan = self._scan(windows, a, b)
        stat, llr = scan.window_stat().tolist(), scan.final.tolist()
        labels = [FAULT if up else HEALTHY for up in (scan.values >= a).tolist()]
        # samples from each run's restart to its decision (the first run of a window may
        # have started in an earlier window)
        times = scan.samples.tolist()
        out = []
        for i, (lo, hi) in enumerate(zip(scan.bounds[:-1], scan.bounds[1:])):
            decisions = labels[lo:hi]
            out.append(
                Decision(
                    FAULT if FAULT in decisions else HEALTHY,
                    stat[i],
                    a,
                    extras={
                        "decisions": decisions,
                        "decision_samples": times[lo:hi],
                        "llr": llr[i],
                        "lower_threshold": b,
                    },
                )
            )
        return out


def scan_crossings(
    s: np.ndarray, start: float, upper: float, lower: float, *, chunk: int = 256
) -> tuple[list[tuple[int, float, float]], float, float]:
    """Run a cumulative sum over ``s`` from ``start``, restarting at 0 at every crossing.

    The one-array form: the detectors scan whole batches with
    :func:`~detect._scan.scan_windows` (same decisions, tested against this).

    Parameters
    ----------
    s : ndarray of shape (N,)
        Increments.
    start : float
        Value of the sum before ``s[0]``.
    upper, lower : float
        The sum stops (and restarts from 0) when it reaches ``>= upper`` or ``<= lower``.
    chunk : int, default=256
        Samples summed per vectorised step (keeps the cost linear in N).

    Returns
    -------
    events : list of (index, value, run_peak)
        Sample index of each crossing, the sum there, and the largest sum of that run.
    final : float
        The sum after the last sample.
    peak : float
        The largest sum reached over all of ``s`` (``-inf`` when ``s`` is empty).
    """
    events: list[tuple[int, float, float]] = []
    pos, n, S = 0, s.shape[0], float(start)
    peak = run_peak = -math.inf
    while pos < n:
        end = min(n, pos + chunk)
        c = S + np.cumsum(s[pos:end])
        hit = np.flatnonzero((c >= upper) | (c <= lower))
        if hit.size == 0:
            run_peak = max(run_peak, float(c.max()))
            peak = max(peak, run_peak)
            S, pos = float(c[-1]), end
            continue
        j = int(hit[0])
        run_peak = max(run_peak, float(c[: j + 1].max()))
        peak = max(peak, run_peak)
        events.append((pos + j, float(c[j]), run_peak))
        S, run_peak, pos = 0.0, -math.inf, pos + j + 1
    return events, S, peak
