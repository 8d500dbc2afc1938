"""Small synthetic flights and a tiny assessment config shared by the reports tests."""

from __future__ import annotations

import functools

import numpy as np

from flightdata import Flight
from reports import assess

_A = np.array([[0.6, 0.1, 0.0], [0.0, 0.5, 0.1], [0.05, 0.0, 0.4]])
_B = 0.5 * np.array([[1, -1, -1, 1], [1, 1, -1, -1], [1, -1, 1, -1]], dtype=float)


def synth_flight(
    seed: int,
    label: str = "healthy",
    *,
    duration_s: float = 12.0,
    fs: float = 50.0,
    onset_s: float | None = None,
    loss: float = 0.6,
    name: str | None = None,
    y_names: tuple[str, ...] = ("p", "q", "r"),
    u_names: tuple[str, ...] = ("m1", "m2", "m3", "m4"),
) -> Flight:
    """A short flight of the known VARX; faulty after ``onset_s`` when label != healthy."""
    rng = np.random.default_rng(seed)
    N = int(duration_s * fs)
    t = np.arange(N) / fs
    u = rng.standard_normal((N, 4))
    Bf = _B.copy()
    Bf[:, 0] *= 1 - loss
    y = np.zeros((N, 3))
    for k in range(1, N):
        faulty = label != "healthy" and (onset_s is None or t[k] >= onset_s)
        y[k] = _A @ y[k - 1] + (Bf if faulty else _B) @ u[k] + 0.3 * rng.standard_normal(3)
    meta = {"name": name or f"{label}_{seed}"}
    if onset_s is not None:
        meta["fault_onset_s"] = onset_s
    return Flight(
        t, y, u, y_names=list(y_names), u_names=list(u_names), label=label, meta=meta, fs=fs
    )


def tiny_flights(**kw) -> list[Flight]:
    """Three healthy and two faulty flights (fault from 4 s)."""
    healthy = [synth_flight(i, name=f"healthy-{i}", **kw) for i in range(3)]
    faulty = [
        synth_flight(10 + i, "rotor1", onset_s=4.0, name=f"rotor1-{i}", **kw) for i in (0, 1)
    ]
    return healthy + faulty


def tiny_config(
    seed: int = 0, flights: list[Flight] | None = None, *, figures: bool = False, **detectors
) -> dict:
    """A tiny leave-one-flight-out configuration on synthetic flights (figures off unless
    asked: they dominate the run time and most tests only need the numbers)."""
    return {
        "title": "tiny assessment",
        "seed": seed,
        "report": {"figures": figures, "max_timelines": 2},
        "datasets": {
            "tiny": {
                "source": "flights",
                "flights": flights if flights is not None else tiny_flights(),
                "split": "loo",
                "windows": {"length_s": 1.0, "step_s": 1.0},
                "model": {"na": 1, "nb": 1, "nk": 0, "max_lag": 5},
                "detectors": detectors or {"chi2": {"alpha": 0.01}, "cusum": {}},
            }
        },
    }


@functools.lru_cache(maxsize=2)
def tiny_assessment(seed: int = 0):
    """The tiny assessment, computed once per session (shared by the report tests)."""
    return assess(tiny_config(seed, figures=True))
