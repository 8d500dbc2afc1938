"""Putting DataFlash input messages on the output message's time stamps.

ArduPilot writes each message type at its own rate and time; a :class:`~flightdata.Flight`
has one time base. :func:`pair_inputs` takes the output message's ``TimeUS`` as that base
and brings every input channel onto it, by the nearest message or by interpolation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._errors import FlightDataError
from ._dataflash_log import DataFlashLog

__all__ = ["Paired", "median_rate", "pair_inputs"]


def median_rate(t: np.ndarray) -> float:
    """``1 / median(diff(t))`` in Hz, NaN for fewer than two time stamps."""
    return float(1.0 / np.median(np.diff(t))) if t.size > 1 else float("nan")


@dataclass(frozen=True)
class Paired:
    """Inputs on the output time stamps.

    Attributes
    ----------
    U : ndarray of shape (N_kept, n) or None
        Input values at the kept output samples; None without inputs.
    keep : ndarray of bool, shape (N,)
        Output samples that have every input paired.
    rates_hz : dict
        Median rate of each output and input channel, in Hz.
    max_offset_s : float or None
        Largest time between a kept output sample and the input message paired with it
        (nearest pairing only), in seconds.
    """

    U: np.ndarray | None
    keep: np.ndarray
    rates_hz: dict[str, float]
    max_offset_s: float | None


def pair_inputs(
    log: DataFlashLog,
    t: np.ndarray,
    y_message: tuple[str, int | None],
    y_specs: Sequence[str],
    u_specs: Sequence[str],
    u_fields: Sequence[tuple[str, int | None, str]],
    pairing: str,
) -> Paired:
    """Each input channel at the output times ``t``.

    Parameters
    ----------
    log : DataFlashLog
        The log.
    t : ndarray of shape (N,)
        Output time stamps (s since boot), from ``y_message``.
    y_message : (str, int or None)
        Output message type and instance; inputs of the same message need no pairing.
    y_specs, u_specs : sequence of str
        Output and input channel names.
    u_fields : sequence of (message, instance, field)
        The parsed input channels (:func:`~._dataflash_channels.parse_channel`).
    pairing : {"auto", "nearest", "linear"}
        ``"nearest"``: the nearest input message, kept when less than half an output
        period away; ``"linear"``: interpolated, kept inside the input span; ``"auto"``:
        nearest when the two rates agree within 20 % (0.8..1.25), else linear.

    Returns
    -------
    Paired

    Raises
    ------
    FlightDataError
        If an input message type has no complete message, or no output sample can be
        paired with every input.
    """
    source = log.source
    rates = {s: median_rate(t) for s in y_specs}
    keep = np.ones(t.size, dtype=bool)
    U_cols = []
    offsets: list[np.ndarray] = []
    for spec, (msg, inst, col) in zip(u_specs, u_fields):
        tu, x = log.field(msg, col, inst)
        rates[spec] = median_rate(tu)
        if (msg, inst) == y_message:
            U_cols.append(x)
            continue
        if tu.size == 0:
            raise FlightDataError(
                f"DataFlash log {source!r} has no complete {msg} message for u channel {spec!r}"
            )
        how = pairing
        if how == "auto":
            ratio = rates[spec] / rates[y_specs[0]] if tu.size > 1 and t.size > 1 else 1.0
            how = "nearest" if 0.8 <= ratio <= 1.25 else "linear"
        if how == "nearest":
            # nearest input message to each output time, kept when < half a period away
            right = np.clip(np.searchsorted(tu, t), 0, tu.size - 1)
            left = np.clip(right - 1, 0, tu.size - 1)
            pick = np.where(np.abs(t - tu[left]) <= np.abs(tu[right] - t), left, right)
            half = 0.5 / rates[y_specs[0]] if np.isfinite(rates[y_specs[0]]) else np.inf
            keep &= np.abs(tu[pick] - t) <= half
            offsets.append(np.abs(tu[pick] - t))
            U_cols.append(x[pick])
        else:
            keep &= (t >= tu[0]) & (t <= tu[-1])
            U_cols.append(np.interp(t, tu, x))
    if not keep.any():
        raise FlightDataError(
            f"DataFlash log {source!r}: no {y_message[0]} sample has an input message "
            f"{list(u_specs)} close enough to pair with; choose inputs logged during the same "
            "period"
        )
    U = np.column_stack(U_cols)[keep] if U_cols else None
    # largest time between an output sample and the input message paired with it
    offset = float(max(o[keep].max() for o in offsets)) if offsets else None
    return Paired(U=U, keep=keep, rates_hz=rates, max_offset_s=offset)
