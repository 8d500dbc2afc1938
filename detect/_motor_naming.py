"""Naming the faulty rotor of the motor-balance test: the weak-rotor projection on the
mixer's patterns, the stuck-actuator rule, and the thrust deficit the trim implies."""

from __future__ import annotations

from typing import Any

import numpy as np

from flightdata import DetectionError, Flight

from ._motor_inputs import frame_of, helmert, mixer

__all__ = ["identify_rotor", "resolve_frame", "trailing_run"]


def resolve_frame(frame: str, f: Flight, n: int, *, owner: str) -> str:
    """The mixer geometry of a detector's ``frame`` parameter for flight ``f`` with ``n``
    motors: ``"auto"`` reads it from the metadata (:func:`detect._motor_inputs.frame_of`)
    and takes a quad-X for four unnamed motors (P = I for any quad layout).

    Raises
    ------
    DetectionError
        When the metadata names no frame for other than four motors, or the frame's motor
        count differs from the flight's.
    """
    name = frame_of(f.meta, f.u_names) if frame == "auto" else str(frame)
    if name is None:
        if n != 4:
            raise DetectionError(
                f"{owner}: flight {f.name!r} has {n} motors and its metadata names no "
                "frame; pass frame='hexa-x' (or another of detect._motor_inputs.FRAMES)"
            )
        name = "quad-x"
    M = mixer(name)
    if M.shape[0] != n:
        raise DetectionError(
            f"{owner}: frame {name!r} has {M.shape[0]} motors but flight {f.name!r} has "
            f"{n} motor inputs {f.u_names}; pass the right frame or select the motor "
            "channels"
        )
    return name


def trailing_run(c: np.ndarray, tol: float) -> np.ndarray:
    """Samples at the end of each window over which each motor's command stayed constant.

    Parameters
    ----------
    c : ndarray of shape (W, L, n)
        Motor commands.
    tol : float
        Largest sample-to-sample change that counts as constant, in command units.

    Returns
    -------
    ndarray of int, shape (W, n)
        In ``1..L`` (the last sample alone is a run of 1).
    """
    eq = np.abs(np.diff(c, axis=1)) <= tol
    return np.cumprod(eq[:, ::-1, :], axis=1).sum(axis=1) + 1


def identify_rotor(
    X: np.ndarray,
    c: np.ndarray,
    mu: np.ndarray,
    patterns: np.ndarray,
    *,
    fs: float,
    stuck_s: float,
    stuck_z: float,
    sample_sd: np.ndarray,
    jitter_sd: np.ndarray,
    thrust_exponent: float,
    scale: Any,
) -> dict[str, np.ndarray]:
    r"""Rotor, its GLR scores, stuck motors and the thrust deficit of every window.

    The rules of :class:`detect.MotorBalanceDetector` (see its docstring): with
    :math:`d = H^\top (x_{\mathrm{trim}} - \mu_{\mathrm{trim}})` the centred trim deviation
    in motor space and :math:`g_k` the weak-rotor patterns (columns of ``patterns``),

    .. math::

        z_k = \frac{g_k^\top d}{\lVert g_k \rVert}, \qquad
        \hat k = \arg\max_k z_k, \qquad
        \hat\delta = \frac{g_{\hat k}^\top d}{g_{\hat k}^\top g_{\hat k}},

    unless a motor is stuck (a constant trailing run of ``stuck_s`` seconds while it sits
    ``stuck_z`` healthy standard deviations from its trim or another motor moved), and
    :math:`(1 - \eta)(c_h + \hat\delta)^\gamma = c_h^\gamma` with
    :math:`c_h = \bar c - \hat\delta / n`.

    Parameters
    ----------
    X : ndarray of shape (W, p)
        Window features (:func:`detect._motor_features.motor_balance_features`), trim first.
    c : ndarray of shape (W, L, n)
        The windows' normalised motor commands.
    mu : ndarray of shape (p,)
        Healthy reference mean of the features.
    patterns : ndarray of shape (n, n)
        Weak-rotor patterns, one column per rotor
        (:func:`detect._motor_inputs.weak_rotor_patterns`).
    fs : float
        Sample rate, Hz.
    stuck_s : float
        Shortest constant trailing run of a stuck motor, s.
    stuck_z : float
        Distance from the trim (healthy standard deviations) or movement of the others
        (healthy jitters) that makes a constant run a stuck motor.
    sample_sd, jitter_sd : ndarray of shape (n,)
        Healthy per-sample standard deviation and sample-to-sample jitter of each motor.
    thrust_exponent : float
        :math:`\gamma`.
    scale : InputMap or None
        The windows' input map; without an actuator range the deficit is NaN.

    Returns
    -------
    dict of str to ndarray
        ``rotor`` (1-based, shape (W,)), ``scores`` (W, n), ``mode`` (``"weak"`` or
        ``"stuck"``), ``stuck`` (W, n) booleans, ``delta`` (the trim coefficient, in
        command units), ``thrust_deficit_pct`` and ``trim_offset_pct``.
    """
    n = c.shape[2]
    # centred trim deviation in motor space: d = H' (x_trim - mu_trim)
    d = (X - mu)[:, : n - 1] @ helmert(n)
    G = patterns  # column k: g_k = C P e_k
    num = d @ G  # g_k' d
    den = np.einsum("ik,ik->k", G, G)  # g_k' g_k
    scores = num / np.sqrt(np.maximum(den, 1e-300))
    rotor = np.argmax(scores, axis=1)
    delta = num[np.arange(len(X)), rotor] / np.maximum(den[rotor], 1e-300)
    # stuck: a constant trailing run of stuck_s seconds, far from the healthy trim
    need = max(2, int(round(stuck_s * fs)))
    run = trailing_run(c, 1e-9)
    last = c[:, -1, :]
    trim_mu = helmert(n).T @ mu[: n - 1]
    dev = (last - last.mean(axis=1, keepdims=True)) - trim_mu
    sd = np.maximum(sample_sd, 1e-12)
    far = np.abs(dev) > stuck_z * sd
    # the others moved during the constant run, by more than stuck_z times their
    # healthy sample-to-sample jitter (in a calm hover every motor stays near still)
    others_moved = np.zeros_like(far)
    jit = stuck_z * np.maximum(jitter_sd, 1e-12)
    for i, k in zip(*np.nonzero(run >= need)):
        tail = c[i, -int(run[i, k]) :, :]
        moved = (tail.max(axis=0) - tail.min(axis=0)) > jit
        moved[k] = False
        others_moved[i, k] = moved.any()
    stuck = (run >= need) & (far | others_moved)
    moving = (run < need).any(axis=1)
    mode = np.full(len(X), "weak", dtype=object)
    for i in np.flatnonzero(stuck.any(axis=1) & moving):
        cand = np.flatnonzero(stuck[i])
        best = cand[np.lexsort((-np.abs(dev[i, cand]), -run[i, cand]))[0]]
        rotor[i], mode[i] = best, "stuck"
        delta[i] = dev[i, best]
    # the other motors' command before the fault: c_h = cbar - delta / n (1' P e_k = 1)
    level = c.mean(axis=(1, 2)) - delta / n
    if scale is None or scale.low is None:
        deficit = offset = np.full(len(X), np.nan)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            # (1 - eta) (c_h + delta)^gamma = c_h^gamma
            ratio = np.clip(level / (level + delta), 0.0, None)
            deficit = 100.0 * (1.0 - ratio**thrust_exponent)
            offset = 100.0 * delta / level
    return {
        "rotor": rotor + 1,
        "scores": scores,
        "mode": mode,
        "stuck": stuck,
        "delta": delta,
        "thrust_deficit_pct": deficit,
        "trim_offset_pct": offset,
    }
