"""Data preparation shared by ``bench_tsnn.py`` and ``eval_tsnn.py`` (not part of the package).

Simulated scenarios are cached as JSON + npz per flight when ``FDI_CACHE`` names a folder
(the simulator takes minutes for the full protocols); nothing is cached otherwise.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from flightdata import HEALTHY, Flight, scenarios


def _cache_dir() -> Path | None:
    d = os.environ.get("FDI_CACHE")
    return Path(d) if d else None


def _save(flights: list[Flight], folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for i, f in enumerate(flights):
        np.savez(folder / f"{i:03d}.npz", t=f.t, y=f.y, u=f.u)
        doc = dict(
            y_names=f.y_names,
            u_names=f.u_names,
            label=f.label,
            fs=f.fs,
            meta=json.loads(json.dumps(f.meta, default=str)),
        )
        (folder / f"{i:03d}.json").write_text(json.dumps(doc))
    (folder / "done").write_text(str(len(flights)))


def _load(folder: Path) -> list[Flight]:
    n = int((folder / "done").read_text())
    out = []
    for i in range(n):
        doc = json.loads((folder / f"{i:03d}.json").read_text())
        with np.load(folder / f"{i:03d}.npz") as z:
            out.append(
                Flight(
                    z["t"],
                    z["y"],
                    z["u"],
                    y_names=doc["y_names"],
                    u_names=doc["u_names"],
                    label=doc["label"],
                    meta=doc["meta"],
                    fs=doc["fs"],
                )
            )
    return out


def scenario(name: str, seed: int = 0, quick: bool = False) -> list[Flight]:
    """``scenarios.<name>(seed, quick=quick)``, cached under ``$FDI_CACHE`` when set."""
    cache = _cache_dir()
    folder = None if cache is None else cache / f"{name}_{seed}_{int(quick)}"
    if folder is not None and (folder / "done").is_file():
        return _load(folder)
    flights = getattr(scenarios, name)(seed=seed, quick=quick)
    if folder is not None:
        _save(flights, folder)
    return flights


def halves(f: Flight) -> list[Flight]:
    """A flight cut in two, so that a healthy model can be cross-fitted on one flight."""
    mid = f.t[0] + 0.5 * f.duration_s
    a, b = f.slice_time(None, mid - 1e-9), f.slice_time(mid, None)
    return [
        a.replace(meta={**f.meta, "name": f.name + "_a"}),
        b.replace(meta={**f.meta, "name": f.name + "_b"}),
    ]


def mambo_protocol(seed: int = 0, quick: bool = False):
    """(model flights, healthy training, faulty training, test) steady segments.

    The paper's protocol: the healthy model and the network train on the designated
    training flights; healthy flights give their healthy steady segment (5-10 s), faulty
    flights their fault-compensated segment (30-45 s).
    """
    fl = scenario("mambo", seed, quick)
    train, test = scenarios.split(fl, "train"), scenarios.split(fl, "test")
    model = [scenarios.healthy_segment(f) for f in train if f.label == HEALTHY]
    if len(model) == 1:
        model = halves(model[0])
    faulty = [scenarios.fault_segment(f) for f in train if f.label != HEALTHY]
    tests = [scenarios.steady_segment(f) for f in test]
    return model, model, faulty, tests
