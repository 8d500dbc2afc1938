"""Learned detectors of method B: wavelet-packet gyro features into an LSTM or a BP network.

Each 1 s window of the selected gyro axes becomes ``8`` wavelet-packet standard deviations
per axis (:func:`classify.wpd_features`); an LSTM over consecutive windows
(:class:`WaveletLSTMDetector`) or the BP baseline (:class:`BPDetector`) decides the
health class. The ``axes`` parameter selects the fusion method of the paper: ``("x",)``,
``("x", "y")`` or ``("x", "y", "z")``.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from classify import BPNet, WaveletLSTM, wpd_features
from classify._lstm import make_sequences
from flightdata import (
    HEALTHY,
    ClassificationError,
    DetectionError,
    Flight,
    FlightDataError,
    Windows,
)
from flightdata._modelfile import AnyJSON, Int, Labels, Names, Real, read_model, write_model

from ._base import (
    Decision,
    Detector,
    check_flights,
    check_is_fitted,
    match_flight,
    names_record,
)

__all__ = ["WaveletLSTMDetector", "BPDetector"]


#: Gyro axis names and the column of ``Flight.y`` they read (body rates p, q, r).
AXES = {"x": 0, "y": 1, "z": 2}


def _check_axes(axes: Any, owner: str) -> list[int]:
    if isinstance(axes, str):
        axes = (axes,)
    try:
        axes = list(axes)
    except TypeError:
        axes = [axes]
    bad = [a for a in axes if a not in AXES]
    if not axes or bad or len(set(axes)) != len(axes):
        raise DetectionError(
            f"parameter 'axes' of {owner} must be distinct names among {sorted(AXES)} (e.g. "
            f"('x', 'y', 'z') to fuse all three gyro axes), got {tuple(axes)!r}"
        )
    return [AXES[a] for a in axes]


class _WaveletDetector(Detector):
    """Shared machinery: windows -> WPD features -> classifier -> decisions."""

    #: The classifier class (its ``load`` reads the network file).
    _net_type: Any = None
    #: The schema id of the detector's model file (``flightdata._modelfile.SCHEMAS``).
    _schema: str = ""

    @abstractmethod
    def _classifier(self) -> Any:
        """A fresh, unfitted classifier built from the detector's parameters."""

    @property
    def _seq_len(self) -> int:
        return 1

    @property
    def sequential(self) -> bool:  # type: ignore[override]
        """True when decisions use earlier windows (``seq_len > 1``)."""
        return self._seq_len > 1

    def _columns(self, names: Sequence[str], m: int, where: str) -> list[int]:
        cols = _check_axes(self.axes, type(self).__name__)
        if m <= max(cols):
            raise DetectionError(
                f"{where} has {m} output channel(s) {list(names)}, but axes {tuple(self.axes)} "
                f"read gyro columns {cols} (x, y, z = y columns 0, 1, 2); pass flights whose "
                "y holds the three body rates"
            )
        return cols

    def features(self, windows: Windows) -> np.ndarray:
        """Wavelet-packet features of a batch, shape (W, 2**level * len(axes)).

        Parameters
        ----------
        windows : Windows
            Equal-length windows (e.g. ``flight.window_array(window_s, step_s)``).

        Returns
        -------
        ndarray
            Features, axis-major in the order of ``axes``; their natural logarithm when
            ``log_features`` is true.

        Raises
        ------
        DetectionError
            If a window is too short for the level, holds NaN, or (with ``log_features``)
            has a node with no signal at all (a stuck or zero-filled gyro).
        """
        owner = type(self).__name__
        cols = self._columns(windows.y_names, windows.y.shape[2], "the windows")
        try:
            F = wpd_features(
                windows.y[:, :, cols],
                wavelet=self.wavelet,
                level=self.level,
                stat=self.stat,
                mode=self.mode,
            )
        except ClassificationError as exc:
            raise DetectionError(f"{owner}: {exc}") from None
        if not self.log_features:
            return F
        stuck = np.ptp(windows.y[:, :, cols], axis=1) == 0
        dead = np.flatnonzero(stuck.any(axis=1) | (F <= 0).any(axis=1))
        if dead.size:
            k = int(dead[0])
            raise DetectionError(
                f"{owner}: window {k} (starting at t = {windows.t_start[k]:.6g} s) "
                f"has a wavelet-packet node with zero {self.stat}, so log_features cannot "
                "take its logarithm: the gyro is constant there (stuck sensor or zero-filled "
                "log); drop those samples or pass log_features=False"
            )
        return np.log(F)

    def fit(
        self, healthy_flights: Sequence[Flight], faulty_flights: Sequence[Flight] | None = None
    ) -> _WaveletDetector:
        """Train on labelled flights; each window's label is its per-window truth.

        Parameters
        ----------
        healthy_flights : sequence of Flight
            Healthy flights (label ``"healthy"``).
        faulty_flights : sequence of Flight
            Faulty flights, labelled with their fault class; with
            ``meta["fault_onset_s"]`` the windows before the onset count as healthy.

        Returns
        -------
        Detector
            ``self``, fitted.

        Raises
        ------
        DetectionError
            If a flight has no label, is shorter than ``seq_len`` windows, holds fewer
            than three gyro axes, is sampled at another rate than the first flight, or
            only one class is present.
        """
        owner = type(self).__name__
        healthy = check_flights(healthy_flights, "healthy_flights")
        faulty = check_flights(faulty_flights, "faulty_flights", allow_empty=True)
        flights = healthy + faulty
        T = self._seq_len
        feats, labels, groups = [], [], []
        fs0 = flights[0].fs
        names0 = list(flights[0].y_names)
        for g, f in enumerate(flights):
            if f.label is None:
                raise DetectionError(
                    f"flight {f.name!r} passed to {owner}.fit has no label; set "
                    "Flight.label ('healthy' or the fault class) before training"
                )
            if abs(f.fs - fs0) > 1e-6 * fs0:
                raise DetectionError(
                    f"flight {f.name!r} is sampled at {f.fs:.6g} Hz but {flights[0].name!r} at "
                    f"{fs0:.6g} Hz; resample all flights to one rate (Flight.resample)"
                )
            record = names_record(f, names0, None, fs0)
            if record is not None:  # outputs by name, in the first flight's order
                f = match_flight(record, f, owner)
            try:
                w = f.window_array(self.window_s, self.step_s)
            except FlightDataError as exc:
                raise DetectionError(f"{owner}.fit: {exc}") from None
            if len(w) < T:
                raise DetectionError(
                    f"{owner}(seq_len={T}) needs sequences of {T} windows of {self.window_s} s "
                    f"(step {self.step_s} s), but flight {f.name!r} ({f.duration_s:.3g} s) "
                    f"holds only {len(w)}; use a smaller seq_len or longer flights"
                )
            self._columns(f.y_names, f.m, f"flight {f.name!r}")
            feats.append(self.features(w))
            labels.extend(w.labels)
            groups.append(np.full(len(w), g))
        y = np.asarray(labels, dtype=object).astype(str)
        present = sorted(set(y.tolist()))
        if len(present) < 2:
            raise DetectionError(
                f"{owner}.fit got windows of one class only ({present}); pass healthy and "
                "faulty flights"
            )
        X = np.concatenate(feats)
        clf = self._classifier()
        try:
            if isinstance(clf, WaveletLSTM):
                clf.fit(X, y, groups=np.concatenate(groups))
            else:
                clf.fit(X, y)
        except ClassificationError as exc:
            raise DetectionError(f"{owner}.fit: {exc}") from None
        self.classifier_ = clf
        self.classes_ = [HEALTHY] + [c for c in present if c != HEALTHY]
        self.fs_ = float(fs0)
        self.y_names_, self.u_names_ = names0, None
        self.window_length_ = int(round(self.window_s * fs0))
        self.n_windows_ = int(X.shape[0])
        self._history: np.ndarray | None = None
        return self

    def reset(self) -> Detector:
        """Forget the earlier windows of the flight (call at the start of a new flight)."""
        self._history = None
        return self

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Save the fitted detector as a model file with its network as a part. No pickle.

        The network goes to ``<stem>.net.json`` and ``<stem>.net.npz`` (the classifier's
        own ``save``); ``path`` (schema ``"multirotor-fdi/wavelet-lstm-detector"`` or
        ``"multirotor-fdi/bp-detector"``) holds the detector's parameters and the window
        geometry, names the network with its SHA-256, and is written last.

        Parameters
        ----------
        path : str or Path
            The JSON file to write, conventionally ``*.json``.

        Returns
        -------
        Path
            The JSON path.
        """
        check_is_fitted(self)
        path = Path(path)
        body = {
            "params": self.get_params(),
            "classes": list(self.classes_),
            "fs": self.fs_,
            "y_names": list(self.y_names_),
            "window_length": self.window_length_,
            "n_windows": self.n_windows_,
        }
        net = (path.with_name(path.stem + ".net.json"), self.classifier_)
        return write_model(path, self._schema, body, parts={"classifier": net})

    @classmethod
    def load(cls, path: str | Path) -> _WaveletDetector:
        """Load a detector written by :meth:`save`.

        Raises
        ------
        ModelFileError
            If a file is missing, of another schema or version (another detector's file
            included), edited after saving (the detector file or its network), or its
            content does not fit together: parameters, the class list (``"healthy"``
            first, the faults sorted) against the network's, the window geometry, the
            network's feature count against ``axes`` and ``level``.
        """
        mf = read_model(path, cls._schema, parts=("classifier",))
        keys = cls().get_params()
        doc = mf.fields(
            {
                "params": {k: AnyJSON() for k in keys},
                "classes": Labels(first=HEALTHY),
                "fs": Real(positive=True),
                "y_names": Names(),
                "window_length": Int(1),
                "n_windows": Int(1),
            }
        )
        params = dict(doc["params"])
        if isinstance(params["axes"], list):
            params["axes"] = tuple(params["axes"])
        det = cls(**params)
        try:
            cols = _check_axes(det.axes, cls.__name__)
            det._seq_len  # noqa: B018 - validates seq_len
        except DetectionError as exc:
            raise mf.error(str(exc)) from None
        clf = cls._net_type.load(mf.parts["classifier"])
        expect_net = det._classifier().get_params()
        checks = [
            (
                sorted(doc["classes"]) == sorted(str(c) for c in clf.classes_),
                f"classes {doc['classes']} differ from the network's {clf.classes_.tolist()}",
            ),
            (
                clf.n_features_in_ == len(cols) * 2 ** int(det.level),
                f"the network reads {clf.n_features_in_} features, but axes {list(det.axes)} "
                f"at level {det.level} give {len(cols) * 2 ** int(det.level)}",
            ),
            (
                all(clf.get_params()[k] == v for k, v in expect_net.items()),
                "the network's parameters differ from the ones the detector gives it",
            ),
            (
                doc["window_length"] == int(round(det.window_s * doc["fs"])),
                f"window_length {doc['window_length']} is not window_s x fs = "
                f"{det.window_s} x {doc['fs']}",
            ),
        ]
        for ok, message in checks:
            if not ok:
                raise mf.error(message)
        det.classifier_ = clf
        det.classes_ = doc["classes"]
        det.fs_ = doc["fs"]
        det.y_names_, det.u_names_ = doc["y_names"], None
        det.window_length_ = doc["window_length"]
        det.n_windows_ = doc["n_windows"]
        det._history = None
        return det

    def _decide_windows(self, windows: Windows) -> list[Decision]:
        owner = type(self).__name__
        if windows.length != self.window_length_ or abs(windows.fs - self.fs_) > 1e-6 * self.fs_:
            raise DetectionError(
                f"{owner} was trained on windows of {self.window_length_} samples at "
                f"{self.fs_:.6g} Hz ({self.window_s} s), got {windows.length} samples at "
                f"{windows.fs:.6g} Hz; cut windows with window_s={self.window_s} from flights "
                "at the training rate"
            )
        X = self.features(windows)
        T = self._seq_len
        clf = self.classifier_
        if T > 1:
            # an online sequence: the last T - 1 windows seen since reset() come first;
            # sequences of the windows before a full history are shorter, as in training
            hist = getattr(self, "_history", None)
            full = X if hist is None else np.concatenate([hist, X])
            S, lengths = make_sequences(full, min(T, full.shape[0]), None)
            n = X.shape[0]
            P = clf.predict_proba(S[-n:], lengths=lengths[-n:])
            self._history = full[-(T - 1) :]
        else:
            P = clf.predict_proba(X)
        classes = [str(c) for c in clf.classes_]
        out = []
        for p in P:
            k = int(np.argmax(p))
            proba = {c: float(v) for c, v in zip(classes, p)}
            out.append(
                Decision(classes[k], float(p[k]), score=float(p[k]), extras={"proba": proba})
            )
        return out


class WaveletLSTMDetector(_WaveletDetector):
    r"""Wavelet-packet gyro features of consecutive windows into an LSTM (method B).

    For each window of ``window_s`` seconds the selected gyro axes give
    :math:`2^j` wavelet-packet node standard deviations each (24 features for three axes
    at level 3); an LSTM over the last ``seq_len`` windows' features and a softmax layer
    give the class probabilities; the decision is the most probable class.

    Parameters
    ----------
    axes : sequence of {"x", "y", "z"}, default=("x", "y", "z")
        Gyro axes fused (``Flight.y`` columns 0, 1, 2: roll, pitch, yaw rate).
    seed : int, default=0
        Seed of the network's initialisation, validation split and batch order.
    window_s, step_s : float, default=1.0
        Window length and step, in seconds.
    seq_len : int, default=8
        Windows per LSTM sequence; above 1 the detector is sequential (``reset()``
        between flights) and every training flight must hold ``seq_len`` windows. Choice:
        8, the length grouped 4-fold cross-validation over the training flights picks on
        the ``ardrone`` protocol (``studies/wavelet_axis_fusion.py``, seed 0: 98.3 % test
        accuracy with three axes, against 94.6 % with 1); pass 1 for the paper's
        window-by-window network.
    wavelet, level, stat, mode
        Passed to :func:`classify.wpd_features` (``"db4"``, 3, ``"std"``,
        ``"symmetric"``).
    log_features : bool, default=True
        Feed the network the logarithm of the node statistics (see Notes).
    hidden_size, max_epochs, patience, lr, batch_size, validation_fraction, verbose
        Passed to :class:`classify.WaveletLSTM`.

    Attributes
    ----------
    classes_ : list of str
        ``"healthy"`` first, then the fault labels seen in training.
    classifier_ : classify.WaveletLSTM
        The trained network.
    fs_ : float
        Sample rate of the training flights, in Hz.
    y_names_ : list of str
        Output channels of the first training flight; flights whose outputs are a
        permutation of them are reordered by name (:meth:`Detector.check_flight`), so
        ``axes`` x, y, z read ``y_names_[0]``, ``[1]``, ``[2]``.
    u_names_ : None
        The inputs are not read (not matched).
    window_length_ : int
        Samples per window.
    n_windows_ : int
        Training windows.

    Notes
    -----
    Decisions carry ``statistic = score =`` the winning probability and
    ``extras["proba"]``, all class probabilities. Choice: training labels are per-window
    truth (``Flight.window_array(...).labels``), so windows before a fault onset count as
    healthy.

    Choice: the network reads :math:`\log \sigma_k`, not :math:`\sigma_k`
    (``log_features=True``). A node's standard deviation is a scale: an imbalance that
    raises the vibration by a factor moves :math:`\log \sigma_k` by the same amount at
    any flight's noise level, and the estimate from the :math:`n_k` coefficients of a
    window is close to Gaussian in the log, with standard deviation about
    :math:`1/\sqrt{2 n_k}` (0.14 for the 25 coefficients of a 200-sample window at
    level 3), where :math:`\sigma_k` itself is skewed. The paper feeds the standard
    deviations and leaves their scaling open. Grouped 4-fold cross-validation on the
    training flights of the ``ardrone`` scenario (seeds 0-2) favoured the log at every
    sequence length from 1 to 12 windows, by 0.4-5 points (``log_features=False``
    reproduces the paper's input; ``studies/wavelet_axis_fusion.py`` prints both).

    Examples
    --------
    >>> from detect import WaveletLSTMDetector
    >>> from flightdata import scenarios
    >>> flights = [f.airborne() for f in scenarios.ardrone(seed=0, quick=True)]
    >>> train = [f for f in flights if f.meta["split"] == "train"]
    >>> # quick flights hold 7 windows, fewer than the default sequence of 8
    >>> det = WaveletLSTMDetector(axes=("x", "y", "z"), seed=0, seq_len=1).fit(
    ...     [f for f in train if f.label == "healthy"],
    ...     [f for f in train if f.label != "healthy"])
    >>> det.classes_
    ['healthy', 'broken15', 'broken5']
    >>> d = det.decide(next(flights[-1].windows(1.0)))
    >>> d.label in det.classes_, 0.0 < d.score <= 1.0
    (True, True)
    """

    _net_type = WaveletLSTM
    _schema = "multirotor-fdi/wavelet-lstm-detector"

    def __init__(
        self,
        axes: Sequence[str] = ("x", "y", "z"),
        seed: int = 0,
        *,
        window_s: float = 1.0,
        step_s: float = 1.0,
        seq_len: int = 8,
        wavelet: str = "db4",
        level: int = 3,
        stat: str = "std",
        mode: str = "symmetric",
        log_features: bool = True,
        hidden_size: int = 32,
        max_epochs: int = 300,
        patience: int = 30,
        lr: float = 0.01,
        batch_size: int = 64,
        validation_fraction: float = 0.2,
        verbose: bool = False,
    ) -> None:
        self.axes = axes
        self.seed = seed
        self.window_s = window_s
        self.step_s = step_s
        self.seq_len = seq_len
        self.wavelet = wavelet
        self.level = level
        self.stat = stat
        self.mode = mode
        self.log_features = log_features
        self.hidden_size = hidden_size
        self.max_epochs = max_epochs
        self.patience = patience
        self.lr = lr
        self.batch_size = batch_size
        self.validation_fraction = validation_fraction
        self.verbose = verbose

    @property
    def _seq_len(self) -> int:
        if isinstance(self.seq_len, bool) or not isinstance(self.seq_len, int | np.integer):
            raise DetectionError(
                f"parameter 'seq_len' of {type(self).__name__} must be an integer >= 1, got "
                f"{self.seq_len!r}"
            )
        if self.seq_len < 1:
            raise DetectionError(
                f"parameter 'seq_len' of {type(self).__name__} must be an integer >= 1, got "
                f"{self.seq_len!r}"
            )
        return int(self.seq_len)

    def _classifier(self) -> WaveletLSTM:
        return WaveletLSTM(
            seq_len=self._seq_len,
            hidden_size=self.hidden_size,
            max_epochs=self.max_epochs,
            patience=self.patience,
            lr=self.lr,
            batch_size=self.batch_size,
            validation_fraction=self.validation_fraction,
            seed=self.seed,
            verbose=self.verbose,
        )


class BPDetector(_WaveletDetector):
    r"""Wavelet-packet gyro features of each window into the BP network baseline.

    The same features as :class:`WaveletLSTMDetector`, classified window by window by
    :class:`classify.BPNet` (one sigmoid hidden layer, gradient descent with momentum).

    Parameters
    ----------
    axes : sequence of {"x", "y", "z"}, default=("x", "y", "z")
        Gyro axes fused (``Flight.y`` columns 0, 1, 2).
    seed : int, default=0
        Seed of the weight initialisation.
    window_s, step_s : float, default=1.0
        Window length and step, in seconds.
    wavelet, level, stat, mode
        Passed to :func:`classify.wpd_features`.
    log_features : bool, default=True
        Feed the network the logarithm of the node statistics, as
        :class:`WaveletLSTMDetector` does (the same features for both).
    hidden, activation, lr, momentum, max_epochs
        Passed to :class:`classify.BPNet`.

    Attributes
    ----------
    classes_ : list of str
        ``"healthy"`` first, then the fault labels seen in training.
    classifier_ : classify.BPNet
        The trained network.
    fs_, y_names_, u_names_, window_length_, n_windows_
        As in :class:`WaveletLSTMDetector`.
    """

    _net_type = BPNet
    _schema = "multirotor-fdi/bp-detector"

    def __init__(
        self,
        axes: Sequence[str] = ("x", "y", "z"),
        seed: int = 0,
        *,
        window_s: float = 1.0,
        step_s: float = 1.0,
        wavelet: str = "db4",
        level: int = 3,
        stat: str = "std",
        mode: str = "symmetric",
        log_features: bool = True,
        hidden: int = 10,
        activation: str = "sigmoid",
        lr: float = 0.5,
        momentum: float = 0.9,
        max_epochs: int = 2000,
    ) -> None:
        self.axes = axes
        self.seed = seed
        self.window_s = window_s
        self.step_s = step_s
        self.wavelet = wavelet
        self.level = level
        self.stat = stat
        self.mode = mode
        self.log_features = log_features
        self.hidden = hidden
        self.activation = activation
        self.lr = lr
        self.momentum = momentum
        self.max_epochs = max_epochs

    def _classifier(self) -> BPNet:
        return BPNet(
            hidden=self.hidden,
            activation=self.activation,
            lr=self.lr,
            momentum=self.momentum,
            max_epochs=self.max_epochs,
            seed=self.seed,
        )
