"""Benchmark of method B: wavelet-packet feature throughput and LSTM training time.

Run: ``.venv/bin/python benchmarks/bench_wavelet.py``. Everything is measured in this one
run, on this machine:

1. windows/s of :func:`classify.wpd_features` on a batch of 1 s, 200 Hz, 3-axis windows,
   against the baseline of a per-window, per-axis ``pywt.WaveletPacket`` loop (the same
   numbers, checked exactly); best of 3 runs each, as the machine is shared; target
   >= 5,000 windows/s batched.
2. seconds to train :class:`detect.WaveletLSTMDetector` (sequences of 1 and of 8
   windows, the length the study picks) on the ``ardrone`` training
   protocol (277/91/77 one-second windows; the scenario's training flights when
   ``flightdata.sim.scenarios.ardrone`` is available, else synthetic vibration flights of
   the same size); target < 60 s on the 2-core machine.
"""

from __future__ import annotations

import time

import numpy as np
import pywt
import torch

from classify import wpd_features
from detect import WaveletLSTMDetector
from flightdata import HEALTHY, Flight

torch.set_num_threads(1)

N_WINDOWS = 3000
N_LOOP = 300
REPEATS = 3
FS = 200.0


def _loop_features(x: np.ndarray) -> np.ndarray:
    """The baseline: one ``pywt.WaveletPacket`` per window and axis."""
    W, _, A = x.shape
    out = np.empty((W, 8 * A))
    for i in range(W):
        for c in range(A):
            wp = pywt.WaveletPacket(x[i, :, c], "db4", mode="symmetric", maxlevel=3)
            out[i, 8 * c : 8 * (c + 1)] = [
                np.std(n.data, ddof=1) for n in wp.get_level(3, order="freq")
            ]
    return out


def _best_of(fn, x: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    """Shortest wall time of ``repeats`` calls (the machine is shared), and the result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(x)
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_features() -> tuple[float, float]:
    x = np.random.default_rng(0).standard_normal((N_WINDOWS, 200, 3))
    wpd_features(x[:10])  # warm-up
    t_batch, batched = _best_of(wpd_features, x, REPEATS)
    t_loop, loop = _best_of(_loop_features, x[:N_LOOP], REPEATS)
    if not np.array_equal(batched[:N_LOOP], loop):
        raise SystemExit("batched features differ from the pywt.WaveletPacket loop")
    return N_WINDOWS / t_batch, N_LOOP / t_loop


def _training_flights() -> tuple[list[Flight], list[Flight], str]:
    try:
        from flightdata import scenarios

        flights = [f.airborne() for f in scenarios.ardrone(seed=0)]
    except (ImportError, AttributeError):
        flights = None
    if flights:
        train = [f for f in flights if f.meta.get("split", "train") == "train"]
        healthy = [f for f in train if f.label == HEALTHY]
        faulty = [f for f in train if f.label != HEALTHY]
        return healthy, faulty, "flightdata.sim.scenarios.ardrone(seed=0), training flights"
    rng = np.random.default_rng(0)
    out: dict[str, list[Flight]] = {}
    for label, n, amp in (("healthy", 277, 0.0), ("broken5", 91, 0.05), ("broken15", 77, 0.15)):
        t = np.arange(int(n * FS)) / FS
        y = 0.02 * rng.standard_normal((t.size, 3))
        y += amp * np.sin(2 * np.pi * 55.0 * t)[:, None] * np.array([1.0, 0.8, 0.2])
        out[label] = [Flight(t, y, label=label, meta={"name": label}, fs=FS)]
    return out["healthy"], out["broken5"] + out["broken15"], "synthetic 277/91/77 s flights"


def bench_training(seq_len: int = 1) -> tuple[float, int, str]:
    healthy, faulty, source = _training_flights()
    t0 = time.perf_counter()
    det = WaveletLSTMDetector(axes=("x", "y", "z"), seed=0, seq_len=seq_len)
    det.fit(healthy, faulty)
    return time.perf_counter() - t0, det.n_windows_, source


def main() -> None:
    rate_b, rate_l = bench_features()
    print("wavelet-packet features, 1 s windows at 200 Hz, 3 axes, db4 level 3")
    print(f"  batched wpd_features          : {rate_b:10,.0f} windows/s ({N_WINDOWS} windows)")
    print(f"  pywt.WaveletPacket loop (base): {rate_l:10,.0f} windows/s ({N_LOOP} windows)")
    print(
        f"  speed-up                      : {rate_b / rate_l:10.1f} x   (target >= 5,000/s: "
        f"{'met' if rate_b >= 5000 else 'NOT met'})"
    )
    for T in (1, 8):
        secs, n, source = bench_training(T)
        print(f"WaveletLSTMDetector(seq_len={T}) training on {n} windows ({source})")
        print(
            f"  wall time                     : {secs:10.1f} s   (target < 60 s: "
            f"{'met' if secs < 60 else 'NOT met'})"
        )


if __name__ == "__main__":
    main()
