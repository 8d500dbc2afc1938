"""The flights of a dataset as the assessment uses them: logs read and labelled, onsets
set (truth only), channels selected, inputs normalised, resampled, trimmed to the airborne
part (or split into every airborne segment); the fold group of each flight (its log
file), and the healthy part before the onset of an in-flight fault."""

from __future__ import annotations

from collections.abc import Sequence

from flightdata import HEALTHY, ConfigError, Flight, FlightDataError, read_log, scenarios

from .specs import DatasetSpec

__all__ = ["before_onset", "fold_groups", "load_flights", "single_log_classes"]


def load_flights(ds: DatasetSpec, seed: int) -> list[Flight]:
    if ds.source == "scenario":
        flights = list(scenarios.get(ds.scenario)(seed=seed, **dict(ds.options)))
    elif ds.source == "flights":
        flights = list(ds.flights)
    else:
        flights = []
        for spec in ds.logs:
            for path, shown, label in zip(spec.paths, spec.shown, spec.file_labels):
                f = read_log(path, label=label)
                meta = dict(f.meta)
                meta["name"] = shown
                meta["source"] = shown
                if spec.split:
                    meta["split"] = spec.split
                if spec.session is not None:
                    meta["session"] = spec.session
                if spec.aircraft is not None:
                    meta["aircraft"] = spec.aircraft
                flights.append(f.replace(meta=meta, label=label))
    out = []
    for f in flights:
        if ds.onset is not None and f.label not in (None, HEALTHY):
            try:  # truth only; the label stays
                f = f.with_onset(ds.onset, label=None)
            except FlightDataError as exc:
                raise ConfigError(f"configuration key 'datasets.{ds.name}.onset': {exc}") from None
        if ds.y or ds.u:
            f = f.select(y=list(ds.y) if ds.y else None, u=list(ds.u) if ds.u else None)
        if ds.normalise_inputs:
            f = f.normalised()
        if ds.resample_hz:
            f = f.resample(ds.resample_hz)
        elif not f.is_uniform:
            raise ConfigError(
                f"flight {f.name!r} of dataset {ds.name!r} is not uniformly sampled; set "
                f"'datasets.{ds.name}.resample_hz' (e.g. 10.0)"
            )
        if ds.source == "logs" and ds.airborne == "all":
            for k, seg in enumerate(f.airborne_segments()):
                out.append(seg.replace(meta={**seg.meta, "name": f"{f.name}#{k}"}))
            continue
        if ds.source == "logs" and ds.airborne:
            f = f.airborne()
        out.append(f)
    return out


def fold_groups(ds: DatasetSpec, flights: Sequence[Flight]) -> list[str] | None:
    """Each flight's fold group: its log file (``group = "log"``), or None (each flight
    its own fold)."""
    if ds.group != "log":
        return None
    return [f.log for f in flights]


def before_onset(faulty: Sequence[Flight]) -> list[Flight]:
    """The healthy part of each faulty flight: its samples up to the fault onset (truth;
    ``healthy_before_onset``), as a healthy flight named ``<flight>#before-onset``."""
    out = []
    for f in faulty:
        onset = f.meta.get("fault_onset_s")
        if onset is None or float(onset) <= f.t[0]:
            continue
        meta = {k: v for k, v in f.meta.items() if not k.startswith("fault_")}
        meta["name"] = f"{f.name}#before-onset"
        out.append(f.slice_time(None, float(onset)).replace(label=HEALTHY, meta=meta))
    return out


def single_log_classes(flights: Sequence[Flight], groups: Sequence[str] | None) -> list[str]:
    """Fault classes with one log: held out, no detector trains on an example of them."""
    keys = groups if groups is not None else [f.name for f in flights]
    logs: dict[str, set] = {}
    for f, g in zip(flights, keys):
        if f.label not in (None, HEALTHY):
            logs.setdefault(str(f.label), set()).add(g)
    return sorted(c for c, g in logs.items() if len(g) == 1)
