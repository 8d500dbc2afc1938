"""Window features of the motor-balance test: the trim pattern of the motor commands in
Helmert coordinates, the output spread and the collective level."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._motor_inputs import helmert

__all__ = ["FEATURES", "motor_balance_features"]

#: Feature blocks, in the order :func:`motor_balance_features` stacks them.
FEATURES = ("trim", "spread", "level")


def motor_balance_features(
    c: np.ndarray, y: np.ndarray, features: Sequence[str] = ("trim",)
) -> np.ndarray:
    r"""Window features of the motor-balance test.

    With :math:`c_{w,t,i}` the normalised command of motor ``i`` at sample ``t`` of window
    ``w`` and :math:`H` the Helmert basis of the zero-sum subspace (:func:`helmert`):

    * ``"trim"``: :math:`H \bar c_w`, the coordinates of each motor's window mean minus
      the all-motor mean (n - 1 values);
    * ``"spread"``: :math:`\ln s_{y_j}`, log standard deviation of each output (m values);
    * ``"level"``: :math:`\frac{1}{n}\sum_i \bar c_{w,i}`, the collective command (1 value).

    Parameters
    ----------
    c : ndarray of shape (W, L, n)
        Normalised motor commands (:func:`detect._motor_inputs.motor_commands`).
    y : ndarray of shape (W, L, m)
        Outputs (body rates).
    features : sequence of str, default=("trim",)
        Which blocks, in this order.

    Returns
    -------
    ndarray of shape (W, p)
    """
    blocks = []
    cbar = c.mean(axis=1)
    for name in features:
        if name == "trim":
            blocks.append(cbar @ helmert(c.shape[2]).T)
        elif name == "spread":
            # log of the standard deviation; the floor keeps a frozen gyro finite
            blocks.append(np.log(np.asarray(y, dtype=np.float64).std(axis=1) + 1e-12))
        elif name == "level":
            blocks.append(cbar.mean(axis=1, keepdims=True))
    return np.concatenate(blocks, axis=1)
