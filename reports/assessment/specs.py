"""What a validated assessment configuration holds: frozen specs of the datasets, their logs,
windows, healthy-model settings and detectors (read and checked by :mod:`.config`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from detect import registry
from flightdata import Flight

__all__ = ["AssessConfig", "DatasetSpec", "DetectorSpec", "LogSpec", "ModelSpec", "WindowSpec"]


@dataclass(frozen=True)
class LogSpec:
    """One glob of user logs with its label.

    Attributes
    ----------
    key : str
        The config key, e.g. ``"datasets.hover.logs[0]"``.
    glob : str
        The pattern as written in the configuration.
    label : str
        Health class of every matching file (``"healthy"`` or a fault label).
    split : {"train", "test"} or None
        Assignment for ``split = "assigned"``; None otherwise.
    paths : tuple of str
        Matching files, sorted, as absolute paths (never shown in reports).
    shown : tuple of str
        The same files as reports name them: relative to the configuration folder, or
        to the parent of the dataset's common folder (never absolute).
    glob_shown : str
        The pattern as reports show it (an absolute pattern made relative the same way).
    session : str or None
        The session (day, battery, place) the logs were flown in, for the report's
        sessions caveat; None when not given.
    labels : tuple of str
        The label of each file (``labels = "filename"`` gives each its own); empty means
        ``label`` for all.
    aircraft : str or None
        The airframe the logs were flown on (``meta["aircraft"]``: the per-aircraft
        reference of ``motor_balance``/``window_features``); None when not given.
    """

    key: str
    glob: str
    label: str
    split: str | None
    paths: tuple[str, ...]
    shown: tuple[str, ...]
    glob_shown: str = ""
    session: str | None = None
    labels: tuple[str, ...] = ()
    aircraft: str | None = None

    @property
    def file_labels(self) -> tuple[str, ...]:
        """One label per file of :attr:`paths`."""
        return self.labels or (self.label,) * len(self.paths)


@dataclass(frozen=True)
class WindowSpec:
    """Window geometry: ``length_s`` and ``step_s``, in seconds."""

    length_s: float
    step_s: float


@dataclass(frozen=True)
class ModelSpec:
    """Healthy-model identification settings.

    Attributes
    ----------
    na, nb, nk : tuple of int
        Candidate orders; a single value each means no order search.
    criterion : {"aic", "bic", "bic_det"}
        Column of the order-selection table to minimise (``bic`` is the paper's
        ``ln(trace(Sigma)) + d ln(N) / N``).
    max_lag : int
        Lags of the residual correlation functions used in validation.
    alpha : float
        Significance level of the validation bands and tests.
    method : {"ols", "wls"}
        Estimation method passed to ``VARX.fit``.
    """

    na: tuple[int, ...]
    nb: tuple[int, ...]
    nk: tuple[int, ...]
    criterion: str = "bic"
    max_lag: int = 20
    alpha: float = 0.05
    method: str = "ols"

    @property
    def searches(self) -> bool:
        """True when more than one order combination is a candidate."""
        return len(self.na) * len(self.nb) * len(self.nk) > 1


@dataclass(frozen=True)
class DetectorSpec:
    """One detector to run: its config name, registry type and parameters."""

    name: str
    type: str
    params: Mapping[str, Any]
    key: str

    @property
    def entry(self) -> registry.DetectorType:
        """The :mod:`detect.registry` entry."""
        return registry.DETECTORS[self.type]


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset of an assessment (see :mod:`.config` for the keys).

    ``onset`` (seconds or a ``KIND:PATTERN`` rule of :func:`flightdata.find_onset`) marks
    the fault onset of every faulty flight (truth only: detectors never see events);
    ``labels`` is ``"given"`` (each log entry's ``label``) or ``"filename"`` (entries
    without a ``label`` take the file name's: ``m3.bin`` -> ``rotor3``);
    ``normalise_inputs`` maps inputs to 0..1 (:meth:`flightdata.Flight.normalised`).
    ``airborne``: True (the longest steady airborne segment of each log), False (the
    whole log) or ``"all"`` (every airborne segment, one flight each, named
    ``<log>#<k>``). ``group``: ``"log"`` (leave-one-out holds out every flight of one log
    file together; the default) or ``"flight"``. ``healthy_before_onset``: the part of
    each faulty training flight before its fault onset also trains as a healthy flight.
    """

    name: str
    source: str
    split: str
    windows: WindowSpec
    model: ModelSpec
    detectors: tuple[DetectorSpec, ...]
    scenario: str | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    logs: tuple[LogSpec, ...] = ()
    flights: tuple[Flight, ...] = ()
    resample_hz: float | None = None
    airborne: bool | str = True
    y: tuple[str, ...] | None = None
    u: tuple[str, ...] | None = None
    onset: float | str | None = None
    labels: str = "given"
    normalise_inputs: bool = False
    group: str = "log"
    healthy_before_onset: bool = False

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description without absolute paths (for the report)."""
        out: dict[str, Any] = {"source": self.source, "split": self.split}
        if self.scenario:
            out["scenario"] = self.scenario
        if self.options:
            out["options"] = dict(self.options)
        if self.logs:
            out["logs"] = [
                {"glob": s.glob_shown, "label": s.label, "split": s.split, "files": list(s.shown)}
                | ({"session": s.session} if s.session is not None else {})
                | ({"aircraft": s.aircraft} if s.aircraft is not None else {})
                for s in self.logs
            ]
        if self.flights:
            out["flights"] = [f.name for f in self.flights]
        if self.resample_hz:
            out["resample_hz"] = self.resample_hz
        if self.source == "logs":
            out["airborne"] = self.airborne
            if self.labels != "given":
                out["labels"] = self.labels
        if self.onset is not None:
            out["onset"] = self.onset
        if self.healthy_before_onset:
            out["healthy_before_onset"] = True
        if self.group != "log":
            out["group"] = self.group
        if self.normalise_inputs:
            out["normalise_inputs"] = True
        if self.y:
            out["y"] = list(self.y)
        if self.u:
            out["u"] = list(self.u)
        out["windows"] = {"length_s": self.windows.length_s, "step_s": self.windows.step_s}
        m = self.model
        out["model"] = {
            "na": list(m.na),
            "nb": list(m.nb),
            "nk": list(m.nk),
            "criterion": m.criterion,
            "max_lag": m.max_lag,
            "alpha": m.alpha,
            "method": m.method,
        }
        out["detectors"] = {d.name: {"type": d.type, **dict(d.params)} for d in self.detectors}
        return out


@dataclass(frozen=True)
class AssessConfig:
    """A validated assessment configuration.

    Attributes
    ----------
    title : str
        Report title.
    seed : int
        Seed of every random step (simulation, network initialisation, shuffling).
    datasets : tuple of DatasetSpec
        The datasets, in configuration order.
    source : str
        Where the configuration came from: the file name (no folder), or ``"<dict>"``.
    figures : bool
        ``report.figures``: draw figures (default True; False makes a quick text report).
    max_timelines : int
        ``report.max_timelines``: monitoring timelines drawn per detector (one flight per
        class, at most this many; default 3).
    min_healthy_flights : int
        ``report.min_healthy_flights``: healthy test flights below which the report
        flags the false-alarm rates as resting on too few flights (default 3).
    save_detectors : bool
        ``report.save_detectors``: after the evaluation, fit each saveable detector on all
        flights of its dataset and write ``detectors/<dataset>-<detector>.json`` with the
        report (default False).
    n_jobs : int
        ``n_jobs``: worker processes for the detectors' folds (1: none, the default;
        -1: one per core). The numbers do not depend on it, so the report does not show
        it.
    """

    title: str
    seed: int
    datasets: tuple[DatasetSpec, ...]
    source: str = "<dict>"
    figures: bool = True
    max_timelines: int = 3
    min_healthy_flights: int = 3
    n_jobs: int = 1
    save_detectors: bool = False

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description (no absolute paths, no clock times)."""
        return {
            "title": self.title,
            "seed": self.seed,
            "source": self.source,
            "report": {
                "figures": self.figures,
                "max_timelines": self.max_timelines,
                "min_healthy_flights": self.min_healthy_flights,
                **({"save_detectors": True} if self.save_detectors else {}),
            },
            "datasets": {d.name: d.describe() for d in self.datasets},
        }
