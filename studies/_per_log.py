"""Where the held-out errors of a leave-one-log-out run sit, log by log, beside the physical
quantities that explain them (trims, collective, vibration proxy).

A window-level rate hides which logs carry the errors; with six healthy CrazyPAD logs
(two healthy ArduPilot hover flights) one unusual log is 17 % (50 %) of the healthy
windows. :func:`per_log_table` prints one row per log: its windows, the share decided
wrongly and what they were called, then the columns of ``describe(flights_of_the_log)``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence

import numpy as np

from detect._motor_inputs import input_map, motor_commands
from flightdata import HEALTHY, Flight

__all__ = ["crazypad_physics", "hover_physics", "per_log_table"]


def _d_spread(flights: Sequence[Flight]) -> np.ndarray:
    """ln sd of the body-rate increments over the log (the ``d_spread`` block)."""
    inc = np.vstack([np.diff(np.asarray(f.y, float), axis=0) for f in flights])
    return np.log(inc.std(axis=0))


def crazypad_physics(flights: Sequence[Flight]) -> dict[str, float]:
    """Mean ``cmd_roll/pitch/yaw`` as per mille of ``cmd_thrust`` (R, P, Y), the M3 command
    offset ``m3 - mean(m) = R/2 - P/2 + Y`` (Bitcraze mixer, data README), the thrust
    (per mille of 65535) and ``d_spread`` of roll, pitch, yaw."""
    u = np.vstack([np.asarray(f.u, float) for f in flights])
    T = u[:, 3].mean()
    R, P, Y = (1e3 * u[:, :3].mean(axis=0) / T).tolist()
    d = _d_spread(flights)
    return {
        "R": R,
        "P": P,
        "Y": Y,
        "m3": R / 2 - P / 2 + Y,
        "T": 1e3 * T / 65535.0,
        "inc_r": d[0],
        "inc_p": d[1],
        "inc_y": d[2],
    }


def hover_physics(flights: Sequence[Flight]) -> dict[str, float]:
    """Per-motor trims ``c_i - mean(c)`` and the collective ``mean(c)`` as per mille of the
    PWM range (``RC3_MIN/MAX``), the largest trim's motor, and ``d_spread`` of R, P, Y."""
    c = np.vstack([motor_commands(f.u, f.u_names, input_map(f.meta, f.u_names)) for f in flights])
    cbar = c.mean(axis=0)
    trim = 1e3 * (cbar - cbar.mean())
    d = _d_spread(flights)
    out = {f"C{i + 1}": float(v) for i, v in enumerate(trim)}
    out.update(
        {
            "level": 1e3 * float(cbar.mean()),
            "max_at": float(np.argmax(trim) + 1),
            "inc_r": d[0],
            "inc_p": d[1],
            "inc_y": d[2],
        }
    )
    return out


def per_log_table(
    title: str,
    run,
    flights: Sequence[Flight],
    describe: Callable[[Sequence[Flight]], dict[str, float]],
    *,
    log_of: Callable[[Flight], str] = lambda f: f.log,
) -> None:
    """Print one row per log: windows, % wrong, what they were called, ``describe``.

    Parameters
    ----------
    title : str
    run : _lofo.Run
        Held-out decisions (``run.flight`` holds flight names).
    flights : sequence of Flight
        The flights of the run (labels as the run saw them).
    describe : callable
        Physical columns of a log from its flights.
    log_of : callable
        The log a flight belongs to (both CrazyPAD segments share one).
    """
    by_log: dict[str, list[Flight]] = {}
    for f in flights:
        by_log.setdefault(log_of(f), []).append(f)
    log_of_name = {f.name: log_of(f) for f in flights}
    fl = np.asarray([log_of_name.get(n, n) for n in run.flight], dtype=object)
    t = np.asarray(run.truth, dtype=object)
    d = np.asarray(run.decision, dtype=object)
    rows = []
    for log, fs in by_log.items():
        sel = fl == log
        phys = describe(fs)
        wrong = d[sel] != t[sel]
        called = Counter(str(x) for x in d[sel][wrong])
        rows.append((str(fs[0].label), log, int(sel.sum()), 100.0 * wrong.mean(), called, phys))
    rows.sort(key=lambda r: (r[0] != HEALTHY, r[0], r[1]))
    cols = list(rows[0][5])
    print()
    print(f"{title} ({run.name}): per log, held out")
    print(
        f"  {'truth':<13s}{'log':<26s}{'win':>5s}{'wrong %':>9s}  {'called':<24s}"
        + "".join(f"{c:>8s}" for c in cols)
    )
    for truth, log, n, err, called, phys in rows:
        c = ", ".join(f"{k} {v}" for k, v in called.most_common(2)) or "-"
        name = log.split("/", 1)[-1][-26:]
        vals = [f"{phys[k]:8.2f}" if k.startswith("inc") else f"{phys[k]:8.1f}" for k in cols]
        print(f"  {truth[:12]:<13s}{name:<26s}{n:5d}{err:9.1f}  {c[:24]:<24s}" + "".join(vals))
