"""Feature blocks of the window learners (:mod:`detect._window_stats`): per-window trims,
collective, command activity, rate spread and increments, periodogram bands, raw moments.

Each block is one physical quantity a weak or unbalanced rotor changes; the learners
concatenate the blocks they are given (:func:`window_features`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flightdata import Windows

from ._motor_inputs import InputMap, motor_commands

__all__ = ["WINDOW_FEATURES", "window_features", "window_stats_features"]

#: Feature blocks :func:`window_features` knows.
WINDOW_FEATURES = ("d_spread", "level", "mean", "spread", "std", "trim", "u_spread", "vibration")


def window_stats_features(windows: Windows) -> np.ndarray:
    r"""Mean and standard deviation of every output and input channel of each window.

    .. math:: x_w = [\bar y_{w,1}, \dots, \bar u_{w,n},\ s_{y_{w,1}}, \dots, s_{u_{w,n}}]

    Parameters
    ----------
    windows : Windows
        A batch of W windows with m outputs and n inputs.

    Returns
    -------
    ndarray of shape (W, 2 (m + n))
        Means first (outputs then inputs), then standard deviations (``ddof=0``), in the
        channels' units.
    """
    X = np.concatenate([np.asarray(windows.y, float), np.asarray(windows.u, float)], axis=2)
    return np.concatenate([X.mean(axis=1), X.std(axis=1)], axis=1)


def window_features(
    windows: Windows,
    features: Sequence[str],
    scale: InputMap | None = None,
    *,
    n_bands: int = 3,
) -> np.ndarray:
    r"""Physical window features, block by block in the order given.

    With :math:`c` the motor commands as fractions of the actuator range
    (:func:`detect._motor_inputs.motor_commands`: Crazyflie commands are mixed into motors
    first) and :math:`y` the body rates:

    * ``"trim"``: :math:`\bar c_{w,i} - \frac1n \sum_j \bar c_{w,j}` per motor (n values);
    * ``"level"``: :math:`\frac1n \sum_j \bar c_{w,j}`, the collective command (1);
    * ``"u_spread"``: :math:`\ln s_{c_i}`, the command activity per motor (n);
    * ``"spread"``: :math:`\ln s_{y_j}` per output (m);
    * ``"d_spread"``: :math:`\ln s_{\Delta y_j}`, the spread of the sample-to-sample
      increments :math:`\Delta y_{t} = y_{t} - y_{t-1}` per output (m), in the outputs'
      units per sample. A vibration proxy: the difference filter has power gain
      :math:`|1 - e^{-i\omega}|^2 = 4 \sin^2(\omega / 2)` (4 at Nyquist, 0.38 at
      :math:`f_s/10`), so it keeps the upper part of the band, where an unbalanced or
      damaged propeller's vibration lands once aliased (its 1P line, 60-300 Hz, lies above
      the Nyquist frequency of 10 and 100 Hz logs), and it is blind to a constant trim and
      nearly blind to slow manoeuvres. In variance, a sinusoid of amplitude
      :math:`a` at :math:`\omega` adds :math:`2 a^2 \sin^2(\omega/2)` to the increment
      variance, white noise of variance :math:`\sigma^2` adds :math:`2\sigma^2`;
    * ``"vibration"``: per output, the log mean periodogram power in ``n_bands`` equal
      bands of :math:`(0, f_s/2]` (m ``n_bands``). At 10 Hz (ArduPilot) and 100 Hz
      (CrazyPAD) the rotor frequency lies above Nyquist, so these bands hold aliased
      broadband vibration, not the 1P line;
    * ``"mean"``, ``"std"``: the baseline's means and standard deviations of every raw
      channel (:func:`window_stats_features`).

    Parameters
    ----------
    windows : Windows
        W windows.
    features : sequence of str
        Blocks among :data:`WINDOW_FEATURES`.
    scale : InputMap, optional
        How the inputs become motor commands on 0..1
        (:func:`detect._motor_inputs.input_map`; ``None``: the inputs' units).
    n_bands : int, default=3
        Bands of ``"vibration"``.

    Returns
    -------
    ndarray of shape (W, p)

    Notes
    -----
    ``"d_spread"`` is not among the default blocks of :class:`WindowFeaturesDetector`.
    Adding it, leave-one-log-out on ``../shared/data`` (``studies/motor_balance_real.py``,
    row ``(+d_spread)``): CrazyPAD detection 89.9 -> 91.0 % (false alarms 25.0 % both),
    six conditions 68.8 -> 71.2 %, ArduPilot hover severity 80.6 -> 83.7 %, hover false
    alarms 15.7 -> 12.0 %, but ArduPilot straight false alarms 18.1 -> 34.0 %: on these
    sets every condition is one session, and vibration tells sessions apart too (the
    healthy ArduPilot session vibrates more than the cut-propeller ones; data README).
    """
    y = np.asarray(windows.y, dtype=np.float64)
    need_c = {"trim", "level", "u_spread"} & set(features)
    c = motor_commands(windows.u, windows.u_names, scale) if need_c else None
    blocks = []
    for name in features:
        if name == "trim":
            cbar = c.mean(axis=1)
            blocks.append(cbar - cbar.mean(axis=1, keepdims=True))
        elif name == "level":
            blocks.append(c.mean(axis=(1, 2))[:, None])
        elif name == "u_spread":
            blocks.append(np.log(c.std(axis=1) + 1e-12))
        elif name == "spread":
            blocks.append(np.log(y.std(axis=1) + 1e-12))
        elif name == "d_spread":
            blocks.append(np.log(np.diff(y, axis=1).std(axis=1) + 1e-12))
        elif name == "vibration":
            P = np.abs(np.fft.rfft(y - y.mean(axis=1, keepdims=True), axis=1)) ** 2
            P = P[:, 1:]  # no DC
            edges = np.linspace(0, P.shape[1], n_bands + 1).round().astype(int)
            bands = [P[:, a:b].mean(axis=1) for a, b in zip(edges[:-1], edges[1:]) if b > a]
            blocks.append(np.log(np.concatenate(bands, axis=1) + 1e-24))
        elif name == "mean":
            blocks.append(window_stats_features(windows)[:, : y.shape[2] + windows.u.shape[2]])
        elif name == "std":
            blocks.append(window_stats_features(windows)[:, y.shape[2] + windows.u.shape[2] :])
    return np.concatenate(blocks, axis=1)
