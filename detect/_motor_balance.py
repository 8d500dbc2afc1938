"""Motor balance: a Hotelling T² test on the motor-command trim pattern, with the rotor
named from the airframe's mixer and the thrust deficit it implies (the class; its parts
are ``_motor_features``, ``_motor_covariance``, ``_motor_evidence``, ``_motor_naming``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from flightdata import FAULT, HEALTHY, DetectionError, Flight, Windows

from ._base import Decision, Detector, as_windows, check_flights, check_is_fitted
from ._motor_covariance import (
    Whitener,
    effective_sample_size,
    f_pvalue,
    f_threshold,
    fit_reference,
    held_out_t2,
)
from ._motor_evidence import EVIDENCE, flight_t2, new_flight
from ._motor_features import FEATURES as _FEATURES
from ._motor_features import motor_balance_features
from ._motor_inputs import input_map, mixer, motor_commands, weak_rotor_patterns
from ._motor_naming import identify_rotor, resolve_frame
from ._threshold import THRESHOLD_KINDS, atomic_fit, empirical_p_value, empirical_threshold
from ._validation import check_alpha, check_option, check_positive

__all__ = ["MotorBalanceDetector", "effective_sample_size", "motor_balance_features"]

_REFERENCES = ("aircraft", "pooled")
_CALIBRATIONS = ("cross", "train")
_LABELS = ("fault", "rotor")
#: Group key of flights whose metadata names no aircraft.
_NO_AIRCRAFT = "?"


class MotorBalanceDetector(Detector):
    r"""Hotelling T² test of the motor-command trim pattern, rotor identification from the
    mixer, and the implied thrust deficit.

    A controller that holds attitude with a weak rotor commands that rotor harder: the
    per-window trim pattern (each motor's mean command minus the all-motor mean) moves
    away from its healthy value along a direction fixed by the airframe's mixer. With
    :math:`x_w` the window features (:func:`motor_balance_features`), :math:`\mu` the
    healthy mean (of the window's aircraft with ``reference="aircraft"``) and :math:`S` the
    pooled healthy covariance,

    .. math::

        T^2_w = (x_w - \mu)^\top S^{-1} (x_w - \mu), \qquad
        \frac{T^2_w}{1 + 1/N} \sim \frac{\nu p}{\nu - p + 1} F(p, \nu - p + 1)
        \quad \text{under } H_0

    (Hotelling 1931; :math:`p` the rank of :math:`S`, :math:`N` the effective number of
    healthy windows, :math:`\nu = N - G` for ``G`` reference groups). A window is faulty
    when :math:`T^2_w` exceeds the threshold. The faulty rotor is then the one whose
    weak-rotor pattern :math:`g_k = C P e_k` (:func:`detect._motor_inputs.weak_rotor_patterns`:
    the command rise that restores rotor ``k``'s lost thrust, projected on the mixer's
    columns and centred) the trim deviation :math:`d` (in motor space, all motors on one
    command scale) follows most, with a positive sign (the weak rotor's command rises):

    .. math::

        z_k = \frac{g_k^\top d}{\lVert g_k \rVert}, \qquad
        \hat k = \arg\max_k z_k, \qquad
        \hat\delta = \frac{g_{\hat k}^\top d}{g_{\hat k}^\top g_{\hat k}}

    unless a motor is stuck (below). The thrust deficit follows from thrust
    :math:`\propto c^\gamma` and the other motors' command :math:`c_h = \bar c - \hat\delta/n`
    (:math:`\bar c` the window's mean command): :math:`(1 - \eta)(c_h + \hat\delta)^\gamma =
    c_h^\gamma`, exact for a quad (only the weak motor moves), first-order for a hexa.

    Parameters
    ----------
    alpha : float, default=0.05
        Target false-alarm probability per window, in (0, 1).
    features : sequence of {"trim", "spread", "level"}, default=("trim",)
        Feature blocks (:func:`motor_balance_features`). ``"trim"`` is required.
    threshold : {"empirical", "theoretical"}, default="theoretical"
        ``"theoretical"``: the F quantile above. ``"empirical"``: the ``1 - alpha``
        order statistic of the healthy calibration statistics (see ``calibration``).
    window_s : float, default=1.0
        Window length in seconds (calibration and decisions).
    step_s : float, optional
        Step between calibration windows in seconds; default ``window_s``.
    frame : str, default="auto"
        Mixer geometry (:data:`detect._motor_inputs.FRAMES`); ``"auto"`` reads it from the
        first healthy flight's metadata (ArduPilot ``FRAME_CLASS``/``FRAME_TYPE``, the
        Crazyflie commands, the simulator's ``meta["frame"]``), and takes a quad-X for
        four unnamed motors (any quad layout gives the same identification, P = I).
    reference : {"pooled", "aircraft"}, default="pooled"
        ``"aircraft"`` centres each window on the healthy mean of its aircraft
        (``meta["aircraft"]``; see :meth:`add_reference`) instead of the pooled mean.
    calibration : {"cross", "train"}, default="cross"
        Healthy statistics for the empirical threshold and ``healthy_false_alarm_``:
        ``"cross"`` scores each healthy flight against a mean and covariance estimated
        without it (when there are at least two); ``"train"`` scores them in-sample.
    stuck_s : float, default=0.3
        A motor whose command stayed exactly constant for the last ``stuck_s`` seconds of
        a window (or longer), while another motor moved by more than ``stuck_z`` times
        its healthy sample-to-sample jitter during that constant run, or while it sits
        more than ``stuck_z`` healthy standard deviations from its trim, is a stuck
        actuator; it is named before the projection rule.
    stuck_z : float, default=5.0
        See ``stuck_s``.
    thrust_exponent : float, default=2.0
        :math:`\gamma` in the thrust deficit (rotor thrust grows with the square of speed).
    label : {"fault", "rotor"}, default="fault"
        Label of a faulty window: the generic ``"fault"`` or ``"rotor<k>"``; the rotor is
        in ``extras["rotor"]`` either way.
    evidence : {"window", "flight"}, default="window"
        ``"window"``: T² of each window alone. ``"flight"``: T² of the mean of the
        flight's windows so far (since :meth:`reset`; a window starting before the
        previous one starts a new flight), on the same null distribution
        (:mod:`detect._motor_evidence`); the detector is then sequential. The rotor is
        named from the window either way.

    Attributes
    ----------
    classes_ : list of str
        ``["healthy", "fault"]`` or ``["healthy", "rotor1", ...]``.
    frame_ : str
        The mixer geometry used.
    mixer_ : ndarray of shape (n, 4)
    patterns_ : ndarray of shape (n, n)
        Weak-rotor trim patterns, one column per rotor.
    mean_ : ndarray of shape (p,)
        Pooled healthy mean of the features.
    references_ : dict of str to ndarray
        Healthy mean per aircraft (``reference="aircraft"``).
    covariance_ : ndarray of shape (p, p)
        Pooled healthy covariance about the reference means.
    n_windows_, n_eff_ : int, float
        Healthy windows, and their effective number (:func:`effective_sample_size`).
    df_ : (int, float)
        The F distribution's degrees of freedom ``(p, nu - p + 1)``.
    threshold_ : float
        Threshold on T².
    calibration_statistics_ : ndarray
        Sorted healthy calibration statistics.
    healthy_false_alarm_ : float
        Share of them above ``threshold_``.
    scale_ : InputMap or None
        Input map of the first training flight (:func:`detect._motor_inputs.input_map`);
        decisions use their flight's own when the windows carry it.
    window_length_ : int
        Samples per window.
    sample_sd_ : ndarray of shape (n,)
        Healthy per-sample standard deviation of each motor's centred command.
    jitter_sd_ : ndarray of shape (n,)
        Healthy sample-to-sample jitter of each motor's command (1.4826 times the median
        absolute step).

    See Also
    --------
    ChiSquareDetector : chi-square test of healthy-model residuals.
    WindowFeaturesDetector : the same physical features into a learned classifier.

    Notes
    -----
    Choice: overlapping windows. The mean and covariance use every healthy window; the
    degrees of freedom use the effective number of independent windows
    (:func:`effective_sample_size`, Bartlett kernel over at least the overlapping lags).
    Trims drift within a flight and differ between flights (battery, session), which this
    counts as correlation; with few healthy flights the empirical threshold under
    ``calibration="cross"`` is the honest one.

    Choice: rank. The trim pattern sums to zero, so it is expressed in n - 1 Helmert
    coordinates; the covariance is inverted on its numerical range (eigenvalues above
    1e-10 of the largest), so a constant motor in the healthy data never makes a
    rank-deficient solve, and ``p`` is that rank.

    Choice: the rotor is named by ordinary (not covariance-weighted) projection. The healthy
    covariance describes turbulence and session drift, not the fault; weighting by its
    inverse lets nearly singular healthy directions decide the name (measured on the
    simulated hexa: every rotor misnamed), while all motors share one command scale.

    Choice: stuck actuators. A failed ESC or an output taken over by another function
    holds a constant command that the mixer no longer moves (ArduPilot SITL logs, data
    README 2c), in either direction, so the GLR's "rises most" rule does not apply; the
    stuck motor with the longest constant run is named (``extras["mode"] = "stuck"``).

    Choice: persistence. A rotor fault lasts, healthy trim excursions pass (manoeuvres,
    gusts); ``evidence="flight"`` weighs the flight so far (the two-sample T² of its
    mean trim), which is the test for a fault present from take-off, at the cost of a
    slower response to a fault that starts in flight (diluted by the healthy part).

    Choice: the log rate. ArduPilot logs RCOU and RATE at 10 Hz and CrazyPAD at 100 Hz;
    the rotor's 1P line (about 100 Hz on a 10-inch quad, several hundred Hz on a
    Crazyflie) is far above Nyquist, so no rotor-frequency band is observable and
    ``"spread"`` is the broadband (aliased) rate variability. The trim pattern is a
    window mean, which the rate does not limit.

    Related work: ArduPilot's motor-loss check (``AP_MotorsMatrix::check_for_failed_motor``)
    low-pass filters each motor's thrust command (0.5 s) and flags the highest one when
    it exceeds 1.5 times the mean on frames of six or more motors; PX4's imbalanced-
    propeller check (``FailureDetector``, ``FD_IMB_PROP_THR``) compares a low-pass filtered
    IMU vibration metric with a fixed threshold. Neither states a false-alarm rate.

    References
    ----------
    H. Hotelling, "The generalization of Student's ratio", *Ann. Math. Statist.* 2(3),
    360-378, 1931. R. L. Mason, N. D. Tracy, J. C. Young, "Decomposition of T² for
    multivariate control chart interpretation", *J. Quality Technology* 27(2), 99-108,
    1995 (T² for process monitoring with estimated parameters). W. K. Newey, K. D. West,
    "A simple, positive semi-definite, heteroskedasticity and autocorrelation consistent
    covariance matrix", *Econometrica* 55(3), 703-708, 1987.

    Examples
    --------
    >>> det = MotorBalanceDetector(alpha=0.01, window_s=1.0).fit(healthy_flights)  # doctest: +SKIP
    >>> d = det.decide(window)  # doctest: +SKIP
    >>> d.label, d.extras["rotor"], d.extras["thrust_deficit_pct"]  # doctest: +SKIP
    ('fault', 3, 11.8)
    """

    def __init__(
        self,
        alpha: float = 0.05,
        *,
        features: Sequence[str] = ("trim",),
        threshold: str = "theoretical",
        window_s: float = 1.0,
        step_s: float | None = None,
        frame: str = "auto",
        reference: str = "pooled",
        calibration: str = "cross",
        stuck_s: float = 0.3,
        stuck_z: float = 5.0,
        thrust_exponent: float = 2.0,
        label: str = "fault",
        evidence: str = "window",
    ) -> None:
        self.alpha = alpha
        self.features = features
        self.threshold = threshold
        self.window_s = window_s
        self.step_s = step_s
        self.frame = frame
        self.reference = reference
        self.calibration = calibration
        self.stuck_s = stuck_s
        self.stuck_z = stuck_z
        self.thrust_exponent = thrust_exponent
        self.label = label
        self.evidence = evidence

    # ------------------------------------------------------------------ set-up
    def _check_params(self) -> tuple[str, ...]:
        owner = type(self).__name__
        check_alpha(self.alpha, owner=owner)
        check_option(self.threshold, "threshold", THRESHOLD_KINDS, owner=owner)
        check_option(self.reference, "reference", _REFERENCES, owner=owner)
        check_option(self.calibration, "calibration", _CALIBRATIONS, owner=owner)
        check_option(self.label, "label", _LABELS, owner=owner)
        check_option(self.evidence, "evidence", EVIDENCE, owner=owner)
        check_positive(self.window_s, "window_s", owner=owner)
        if self.step_s is not None:
            check_positive(self.step_s, "step_s", owner=owner)
        check_positive(self.stuck_s, "stuck_s", owner=owner)
        check_positive(self.stuck_z, "stuck_z", owner=owner)
        check_positive(self.thrust_exponent, "thrust_exponent", owner=owner)
        feats = (self.features,) if isinstance(self.features, str) else tuple(self.features)
        bad = [f for f in feats if f not in _FEATURES]
        if bad or "trim" not in feats or len(set(feats)) != len(feats):
            raise DetectionError(
                f"parameter 'features' of {owner} must be distinct names among "
                f"{sorted(_FEATURES)} including 'trim', got {list(feats)!r}"
            )
        return tuple(f for f in _FEATURES if f in feats)

    def _group(self, meta: dict[str, Any] | None) -> str:
        if self.reference == "pooled" or meta is None:
            return _NO_AIRCRAFT
        return str(meta.get("aircraft") or _NO_AIRCRAFT)

    def _commands(self, windows: Windows, scale: Any) -> np.ndarray:
        return motor_commands(windows.u, windows.u_names, scale)

    def _flight_features(self, f: Flight) -> tuple[np.ndarray, np.ndarray]:
        w = f.window_array(self.window_s, self.step_s)
        keep = np.array([lab in (None, HEALTHY) for lab in w.labels], dtype=bool)
        if not len(w) or not keep.any():
            return np.zeros((0, 0)), np.zeros((0, 0, 0))
        c = self._commands(w, input_map(f.meta, f.u_names))[keep]
        return motor_balance_features(c, w.y[keep], self.features_), c

    # ------------------------------------------------------------------ fit
    @atomic_fit
    def fit(
        self,
        healthy_flights: Sequence[Flight],
        faulty_flights: Sequence[Flight] | None = None,
    ) -> MotorBalanceDetector:
        """Estimate the healthy trim distribution and set the threshold; returns ``self``.

        Parameters
        ----------
        healthy_flights : sequence of Flight
            Healthy flights (a flight with ``meta["fault_onset_s"]`` gives its windows
            before the onset).
        faulty_flights : sequence of Flight, optional
            Unused (the test needs no fault data); accepted for the common interface.

        Raises
        ------
        DetectionError
            If a parameter is invalid, the flights differ in channels, no flight holds a
            window, or there are too few effective windows for the feature count.
        """
        owner = type(self).__name__
        self.features_ = self._check_params()
        flights = check_flights(healthy_flights, "healthy_flights")
        ref = flights[0]
        for f in flights[1:]:
            if f.u_names != ref.u_names or f.y_names != ref.y_names:
                raise DetectionError(
                    f"{owner}: flight {f.name!r} has channels y={f.y_names}, u={f.u_names} "
                    f"but {ref.name!r} has y={ref.y_names}, u={ref.u_names}; select one set"
                )
        probe = motor_commands(ref.u[None, :1], ref.u_names, None)
        n = probe.shape[2]
        if n < 3:
            raise DetectionError(
                f"{owner} needs the commands of at least 3 motors, flight {ref.name!r} has "
                f"inputs {ref.u_names}"
            )
        self.frame_ = resolve_frame(self.frame, ref, n, owner=owner)
        self.mixer_ = mixer(self.frame_)
        self.patterns_ = weak_rotor_patterns(self.mixer_)
        self.scale_ = input_map(ref.meta, ref.u_names)
        self.classes_ = [HEALTHY, FAULT] if self.label == "fault" else [HEALTHY] + _rotor_labels(n)
        Xs, groups, names, dev, cmds = [], [], [], [], []
        for f in flights:
            X, c = self._flight_features(f)
            if X.size:
                Xs.append(X)
                groups.append(self._group(f.meta))
                names.append(f.name)
                dev.append((c - c.mean(axis=2, keepdims=True)).reshape(-1, n))
                cmds.append(c)
        if not Xs:
            raise DetectionError(
                f"{owner}: none of the {len(flights)} healthy flight(s) holds a full window of "
                f"{self.window_s} s; pass longer flights or a shorter window_s"
            )
        step = self.window_s if self.step_s is None else self.step_s
        overlap = max(0, math.ceil(self.window_s / step - 1e-9) - 1)
        fit = fit_reference(Xs, groups, overlap)
        self.mean_, self.references_, self.covariance_ = fit["mean"], fit["refs"], fit["S"]
        self._white = Whitener(self.covariance_)
        self.n_windows_ = int(sum(len(X) for X in Xs))
        self.n_eff_ = float(fit["n_eff"])
        self._n_eff_group = fit["n_eff_group"]
        p = self._white.rank
        nu = self.n_eff_ - len(self.references_)
        if p < 1 or nu - p + 1 <= 1:
            raise DetectionError(
                f"{owner}: {self.n_windows_} healthy windows count as {self.n_eff_:.1f} "
                f"independent ones, too few for {p} features and "
                f"{len(self.references_)} reference group(s); pass more or longer healthy "
                "flights, or fewer features"
            )
        self.df_ = (p, float(nu - p + 1))
        self._nu = float(nu)
        allc = np.vstack(dev)
        self.sample_sd_ = allc.std(axis=0)
        # robust sample-to-sample jitter: 1.4826 median |c_t - c_{t-1}| per motor
        steps = np.vstack([np.abs(np.diff(x, axis=1)).reshape(-1, n) for x in cmds])
        self.jitter_sd_ = 1.4826 * np.median(steps, axis=0)
        self.window_length_ = int(round(self.window_s * ref.fs))
        self.fs_ = float(ref.fs)
        self.u_names_, self.y_names_ = list(ref.u_names), list(ref.y_names)
        # calibration statistics
        run = None if self.evidence == "window" else (self.window_s, step)
        if self.calibration == "cross" and len(Xs) >= 2:
            q = np.concatenate(
                [held_out_t2(Xs, groups, i, overlap, run=run) for i in range(len(Xs))]
            )
        elif run is None:
            q = np.concatenate([self._t2(X, g) for X, g in zip(Xs, groups)])
        else:
            q = np.concatenate([self._flight_t2(X, g) for X, g in zip(Xs, groups)])
        self.calibration_statistics_ = np.sort(q)
        self.threshold_kind_ = self.threshold
        if self.threshold == "empirical":
            self.threshold_ = empirical_threshold(q, float(self.alpha), owner=owner)
        else:
            self.threshold_ = self._f_threshold(_NO_AIRCRAFT)
        self.healthy_false_alarm_ = float(np.mean(q > self.threshold_))
        return self

    def add_reference(
        self, healthy_flights: Sequence[Flight], *, aircraft: str | None = None
    ) -> MotorBalanceDetector:
        """Reference one aircraft to its own healthy flights (its mean; the covariance stays).

        Parameters
        ----------
        healthy_flights : sequence of Flight
            Healthy flights of one aircraft.
        aircraft : str, optional
            Its name; default the flights' ``meta["aircraft"]``.

        Returns
        -------
        self

        Raises
        ------
        DetectionError
            With ``reference="pooled"``, or when the flights name several aircraft or
            hold no window.
        """
        check_is_fitted(self)
        owner = type(self).__name__
        if self.reference != "aircraft":
            raise DetectionError(
                f"{owner}.add_reference needs reference='aircraft'; this detector uses "
                f"reference={self.reference!r}"
            )
        flights = check_flights(healthy_flights, "healthy_flights")
        keys = {aircraft or self._group(f.meta) for f in flights}
        if len(keys) != 1:
            raise DetectionError(
                f"{owner}.add_reference got flights of several aircraft {sorted(keys)}; "
                "pass one aircraft's flights (or aircraft='name')"
            )
        Xs = [X for X in (self._flight_features(f)[0] for f in flights) if X.size]
        if not Xs:
            raise DetectionError(f"{owner}.add_reference: no flight holds a full window")
        key = keys.pop()
        self.references_[key] = np.vstack(Xs).mean(axis=0)
        self._n_eff_group[key] = float(sum(len(X) for X in Xs))
        return self

    # ------------------------------------------------------------------ statistics
    def _f_threshold(self, group: str) -> float:
        n_g = self._n_eff_group.get(group, self.n_eff_)
        return f_threshold(float(self.alpha), self.df_, self._nu, n_g)

    def _f_pvalue(self, q: np.ndarray, group: str) -> np.ndarray:
        return f_pvalue(q, self.df_, self._nu, self._n_eff_group.get(group, self.n_eff_))

    def _mu(self, group: str) -> tuple[np.ndarray, str]:
        if group in self.references_:
            return self.references_[group], group
        return self.mean_, "pooled"

    def _t2(self, X: np.ndarray, group: str) -> np.ndarray:
        return self._white.quad(X - self._mu(group)[0])

    def _flight_t2(self, X: np.ndarray, group: str, windows: Windows | None = None) -> np.ndarray:
        """Flight-so-far T²; given the ``windows``, continuing and updating the state."""
        run = None if windows is None else getattr(self, "_run", None)
        fresh = None
        if windows is not None:
            ts = np.asarray(windows.t_start, dtype=np.float64)
            fresh = new_flight(ts, None if run is None else run[0])
        step = self.window_s if self.step_s is None else self.step_s
        N, mu = self._n_eff_group.get(group, self.n_eff_), self._mu(group)[0]
        q, state = flight_t2(
            X, mu, self._white, N, self.window_s, step, fresh=fresh, state=run and run[1]
        )
        if windows is not None:
            self._run = (float(ts[-1]), state)
        return q

    @property
    def sequential(self) -> bool:  # type: ignore[override]
        """True with ``evidence="flight"`` (decisions depend on the flight's earlier windows)."""
        return getattr(self, "evidence", "window") == "flight"

    def reset(self) -> MotorBalanceDetector:
        """Forget the flight so far (``evidence="flight"``); call at each new flight."""
        self._run: tuple[float, Any] | None = None
        return self

    def _check(self, windows: Windows) -> None:
        owner = type(self).__name__
        if windows.u_names != self.u_names_ or windows.y.shape[2] != len(self.y_names_):
            raise DetectionError(
                f"{owner}: windows have u={windows.u_names} but the detector was fitted on "
                f"u={self.u_names_}; select the training channels first"
            )
        if windows.length != self.window_length_:
            raise DetectionError(
                f"{owner} was calibrated on windows of {self.window_length_} samples, got "
                f"{windows.length}; cut windows of window_s = {self.window_s} s or refit"
            )

    def _prepare(self, windows: Windows) -> tuple[np.ndarray, np.ndarray, str, Any]:
        self._check(windows)
        meta = None if windows.flight is None else windows.flight.meta
        scale = self.scale_ if meta is None else input_map(meta, windows.u_names)
        c = self._commands(windows, scale)
        X = motor_balance_features(c, windows.y, self.features_)
        return X, c, self._group(meta), scale

    def statistic(self, windows: Windows | Sequence[Flight]) -> np.ndarray:
        """Hotelling T² of each window alone, without deciding (with
        ``evidence="flight"`` the decisions weigh the flight so far instead).

        Parameters
        ----------
        windows : Windows or sequence of Flight
            Windows with the training channels and length.

        Returns
        -------
        ndarray of shape (W,)
        """
        check_is_fitted(self)
        X, _, group, _ = self._prepare(as_windows(windows))
        return self._t2(X, group)

    def identify(self, windows: Windows | Sequence[Flight]) -> dict[str, np.ndarray]:
        """Rotor, its GLR scores, stuck motors and the thrust deficit, for every window.

        Parameters
        ----------
        windows : Windows or sequence of Flight
            Windows with the training channels and length.

        Returns
        -------
        dict of str to ndarray
            ``rotor`` (1-based, shape (W,)), ``scores`` (W, n), ``mode`` (``"weak"`` or
            ``"stuck"``), ``stuck`` (W, n) booleans, ``delta`` (the trim coefficient, in
            command units), ``thrust_deficit_pct`` and ``trim_offset_pct`` (NaN when the
            actuator range is unknown).
        """
        check_is_fitted(self)
        X, c, group, scale = self._prepare(as_windows(windows))
        return self._identify(X, c, group, scale)

    def _identify(
        self, X: np.ndarray, c: np.ndarray, group: str, scale: Any
    ) -> dict[str, np.ndarray]:
        return identify_rotor(
            X,
            c,
            self._mu(group)[0],
            self.patterns_,
            fs=self.fs_,
            stuck_s=self.stuck_s,
            stuck_z=self.stuck_z,
            sample_sd=self.sample_sd_,
            jitter_sd=self.jitter_sd_,
            thrust_exponent=self.thrust_exponent,
            scale=scale,
        )

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        X, c, group, scale = self._prepare(windows)
        if self.evidence == "flight":
            q = self._flight_t2(X, group, windows)
        else:
            q = self._t2(X, group)
        if self.threshold_kind_ == "empirical":
            thr = self.threshold_
            p = empirical_p_value(q, self.calibration_statistics_)
        else:
            thr = self._f_threshold(group)
            p = self._f_pvalue(q, group)
        ident = self._identify(X, c, group, scale)
        ref = self._mu(group)[1]
        out = []
        for i, (s, pv) in enumerate(zip(q.tolist(), p.tolist())):
            k = int(ident["rotor"][i])
            fault = s > thr
            label = HEALTHY if not fault else (FAULT if self.label == "fault" else f"rotor{k}")
            out.append(
                Decision(
                    label,
                    float(s),
                    float(thr),
                    float(pv),
                    extras={
                        "rotor": k,
                        "mode": str(ident["mode"][i]),
                        "rotor_scores": ident["scores"][i].tolist(),
                        "stuck": [int(j) + 1 for j in np.flatnonzero(ident["stuck"][i])],
                        "thrust_deficit_pct": float(ident["thrust_deficit_pct"][i]),
                        "trim_offset_pct": float(ident["trim_offset_pct"][i]),
                        "reference": ref,
                        "df": self.df_,
                    },
                )
            )
        return out


def _rotor_labels(n: int) -> list[str]:
    return [f"rotor{k}" for k in range(1, n + 1)]
