"""What a model was fitted on, and the one check that a flight matches it, by name.

A VARX records the channels it was fitted on (``y_names_``, ``u_names_``, in order), their
units (``y_units_``, ``u_units_``), the sample rate (``fs_``), the motor count
(``n_inputs_``) and, in ``fitted_on_``, the airframe and the input normalisation of the
estimation flights when their ``meta`` says so. :func:`check_flight` compares a flight (or
a batch of windows) with that record **by name**: a flight whose channels are a
permutation of the model's is reordered to the model's order; one that misses a channel,
has another sample rate, another motor count, other units or another input
normalisation is refused with one line naming the difference.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from flightdata import Flight, FlightDataError, Windows

__all__ = ["FS_RTOL", "NORMALISATION_KEY", "check_flight", "fitted_on"]

#: Relative sample-rate difference beyond which a flight is refused (0.1 %).
FS_RTOL = 1e-3

#: The ``Flight.meta`` key :meth:`Flight.normalised` writes (the per-channel input map).
NORMALISATION_KEY = "input_normalisation"

#: ``Flight.meta`` keys naming the airframe, in order of preference.
_AIRFRAME_KEYS = ("airframe", "frame")


def _agree(values: list[Any]) -> Any:
    """The common value of ``values`` (None when they differ or are all None)."""
    known = [v for v in values if v is not None]
    if not known or any(v != known[0] for v in known[1:]):
        return None
    return known[0]


def fitted_on(flights: Sequence[Flight]) -> dict[str, Any]:
    """The record a model keeps of its estimation flights (JSON-serialisable).

    Parameters
    ----------
    flights : sequence of Flight
        The estimation flights (empty for arrays).

    Returns
    -------
    dict
        ``y_units``, ``u_units`` (one string per channel, ``""`` where unknown or where
        the flights disagree), ``airframe`` (``meta["airframe"]`` or ``meta["frame"]``
        when all flights agree, else None), ``inputs_normalised`` (True when every flight
        was normalised by :meth:`Flight.normalised`, False when none was, None when
        mixed), ``input_normalisation`` (the flights' common ``meta["input_normalisation"]``
        map, None when absent or different)
        and ``flights`` (their names).
    """
    flights = list(flights)
    if not flights:
        return {
            "y_units": None,
            "u_units": None,
            "airframe": None,
            "inputs_normalised": None,
            "input_normalisation": None,
            "flights": [],
        }

    def units(what: str) -> list[str]:
        cols = zip(*(getattr(f, f"{what}_units") for f in flights))
        return [u[0] if all(v == u[0] for v in u) else "" for u in cols]

    airframe = None
    for key in _AIRFRAME_KEYS:
        airframe = _agree([f.meta.get(key) for f in flights])
        if airframe is not None:
            break
    has = {NORMALISATION_KEY in f.meta for f in flights}
    normalised = has.pop() if len(has) == 1 else None
    norm = _agree([f.meta.get(NORMALISATION_KEY) for f in flights])
    return {
        "y_units": units("y"),
        "u_units": units("u"),
        "airframe": None if airframe is None else str(airframe),
        "inputs_normalised": normalised,
        "input_normalisation": norm,
        "flights": [f.name for f in flights],
    }


def _same(a: Any, b: Any) -> bool:
    try:
        x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    except (TypeError, ValueError):
        return bool(a == b)
    return x.shape == y.shape and bool(np.allclose(x, y, rtol=1e-9, atol=0.0))


def _fmt(names: Sequence[str]) -> str:
    """``[a, b, c]``, with runs such as ``RCOU.C1, ..., RCOU.C4`` as ``RCOU.C1..C4``."""
    names = list(names)
    if len(names) >= 3:
        stems = [n.rstrip("0123456789") for n in names]
        nums = [n[len(s) :] for n, s in zip(names, stems)]
        if (
            len(set(stems)) == 1
            and all(nums)
            and [int(v) for v in nums] == list(range(int(nums[0]), int(nums[0]) + len(names)))
        ):
            tail = stems[0].rsplit(".", 1)[-1]
            return f"[{names[0]}..{tail}{nums[-1]}]"
    if len(names) > 6:
        return "[" + ", ".join(names[:4]) + f", ... ({len(names)} channels)]"
    return "[" + ", ".join(names) + "]"


def _default_names(names: Sequence[str], prefix: str) -> bool:
    return list(names) == [f"{prefix}{i}" for i in range(len(names))]


def _rename(data: Flight | Windows, channel_map: Mapping[str, str], where: str) -> Any:
    if not isinstance(channel_map, Mapping):
        raise FlightDataError(
            f"channel_map must be a mapping {{flight channel: model channel}}, got "
            f"{type(channel_map).__name__}"
        )
    names = list(data.y_names) + list(data.u_names)
    unknown = sorted(str(k) for k in channel_map if k not in names)
    if unknown:
        raise FlightDataError(
            f"channel_map names {unknown} that {where} does not have; its channels are "
            f"y = {_fmt(data.y_names)}, u = {_fmt(data.u_names)}"
        )
    y = [str(channel_map.get(n, n)) for n in data.y_names]
    u = [str(channel_map.get(n, n)) for n in data.u_names]
    if len(set(y + u)) != len(y + u):
        raise FlightDataError(
            f"channel_map {dict(channel_map)} gives {where} duplicate channel names "
            f"y = {y}, u = {u}; map each channel to a different name"
        )
    if isinstance(data, Windows):
        return dataclasses.replace(data, y_names=y, u_names=u)
    return data.replace(y_names=y, u_names=u)


def _reorder(data: Flight | Windows, yi: list[int], ui: list[int], y: list[str], u: list[str]):
    if isinstance(data, Windows):
        return dataclasses.replace(
            data, y=data.y[:, :, yi], u=data.u[:, :, ui], y_names=list(y), u_names=list(u)
        )
    return data.select(y=y, u=u)


def check_flight(
    model: Any, data: Flight | Windows, channel_map: Mapping[str, str] | None = None
) -> Flight | Windows:
    """Check a flight (or windows) against what ``model`` was fitted on; reorder by name.

    Parameters
    ----------
    model : sysid.VARX
        A fitted model (any object with ``y_names_``, ``u_names_``, ``n_outputs_`` and
        ``n_inputs_``; ``fs_``, ``y_units_``, ``u_units_`` and ``fitted_on_`` are checked
        when present).
    data : Flight or Windows
        The flight or window batch to apply the model to.
    channel_map : mapping of str to str, optional
        ``{flight channel name: model channel name}``, applied first, for logs that call
        the same signal by another name (e.g. ``{"gyro.x": "p"}``).

    Returns
    -------
    Flight or Windows
        ``data`` itself when its channels are the model's in the model's order; else a
        copy with the channels renamed (``channel_map``) and reordered to the model's.

    Raises
    ------
    FlightDataError
        One line naming the difference: a channel the model has and the flight lacks (or
        the reverse), another number of inputs (motor count), a sample rate more than
        :data:`FS_RTOL` away, other units, another airframe or another input
        normalisation.

    Notes
    -----
    Choice: of the input normalisation only its presence is compared (a model fitted on
    :meth:`Flight.normalised` inputs refuses raw ones, and the reverse): the maps of two
    flights of one aircraft may differ (PWM ranges recalibrated between sessions), and
    mapping each flight with its own range is what makes them comparable. Choice: a model
    fitted on arrays (channels ``y0..``, ``u0..`` and no sample rate) matches by position,
    checking only the channel counts. Choice: the check is strict both ways (no extra
    channel is dropped silently): select the model's channels with :meth:`Flight.select`
    first when a log holds more.
    """
    where = (
        f"flight {data.name!r}"
        if isinstance(data, Flight)
        else (f"flight {data.flight.name!r}" if data.flight is not None else "the windows")
    )
    if channel_map:
        data = _rename(data, channel_map, where)
    ym, um = list(model.y_names_), list(model.u_names_)
    yf, uf = list(data.y_names), list(data.u_names)
    fs_m = float(getattr(model, "fs_", math.nan))
    rate = f" at {fs_m:.6g} Hz" if math.isfinite(fs_m) else ""
    fix = "refit the model on this aircraft or map channels with channel_map="
    fitted_on_arrays = (
        _default_names(ym, "y") and _default_names(um, "u") and not math.isfinite(fs_m)
    )

    def refuse(what: str, got: str) -> FlightDataError:
        return FlightDataError(f"model fitted on {what}{rate}; {where} has {got}: {fix}")

    n_m, n_f = int(model.n_inputs_), len(uf)
    if n_m != n_f:
        raise refuse(
            f"{n_m} inputs u = {_fmt(um)}",
            f"{n_f} inputs u = {_fmt(uf)} (another motor count)",
        )
    if fitted_on_arrays:
        if len(yf) != len(ym):
            raise refuse(f"{len(ym)} outputs y = {_fmt(ym)}", f"{len(yf)} outputs y = {_fmt(yf)}")
        return data
    for what, kind, mine, theirs in (("y", "outputs", ym, yf), ("u", "inputs", um, uf)):
        if set(mine) != set(theirs) or len(mine) != len(theirs):
            missing = [c for c in mine if c not in theirs]
            extra = [c for c in theirs if c not in mine]
            diff = []
            if len(missing) == len(mine):
                pass
            elif missing:
                diff.append(f"no channel {_fmt(missing)}")
            if extra and len(missing) < len(mine):
                diff.append(f"channel(s) {_fmt(extra)} the model does not know")
            note = f" ({', '.join(diff)})" if diff else ""
            raise refuse(
                f"{len(mine)} {kind} {what} = {_fmt(mine)}",
                f"{len(theirs)} {kind} {what} = {_fmt(theirs)}{note}",
            )
    fs_f = float(data.fs)
    if math.isfinite(fs_m) and abs(fs_f - fs_m) > FS_RTOL * fs_m:
        raise FlightDataError(
            f"model fitted at {fs_m:.6g} Hz; {where} is sampled at {fs_f:.6g} Hz, so the "
            f"model's lags would mean other delays: resample it with "
            f"Flight.resample({fs_m:.6g}) or refit the model at this rate"
        )
    yi, ui = [yf.index(c) for c in ym], [uf.index(c) for c in um]
    flight = data if isinstance(data, Flight) else data.flight
    if flight is not None:
        _check_record(model, flight, data, yi, ui, where, rate)
    if yi == list(range(len(ym))) and ui == list(range(len(um))):
        return data
    return _reorder(data, yi, ui, ym, um)


def _check_record(
    model: Any, flight: Flight, data: Any, yi: list[int], ui: list[int], where: str, rate: str
) -> None:
    """Units, airframe and input normalisation, where both sides know them."""
    fix = "refit the model on this aircraft or convert the flight"
    names = (list(model.y_names_), list(model.u_names_))
    rec = getattr(model, "fitted_on_", None) or {}
    normalised = rec.get("inputs_normalised")
    theirs = NORMALISATION_KEY in flight.meta
    if normalised is not None and bool(normalised) != theirs:
        how = ("normalised inputs (Flight.normalised)", "raw inputs")
        raise FlightDataError(
            f"model fitted on {how[not normalised]}{rate}; {where} has "
            f"{how[not theirs]}, so the same number means another command: "
            + ("normalise it with flight.normalised()" if normalised else "pass the raw flight")
            + " or refit the model"
        )
    af = rec.get("airframe")
    their_af = next((flight.meta[k] for k in _AIRFRAME_KEYS if flight.meta.get(k)), None)
    if af and their_af and str(their_af) != af:
        raise FlightDataError(
            f"model fitted on airframe {af!r}{rate}; {where} is airframe {str(their_af)!r}: "
            "refit the model on this aircraft"
        )
    # the flight's units in the flight's own channel order (windows keep the source's)
    if flight is not data and (flight.y_names != data.y_names or flight.u_names != data.u_names):
        return
    for k, what in enumerate(("y", "u")):
        mine = getattr(model, f"{what}_units_", None)
        if not mine:
            continue
        theirs = getattr(flight, f"{what}_units")
        theirs = [theirs[i] for i in (yi if what == "y" else ui)]
        bad = [
            f"{c}: {a!r} vs {b!r}" for c, a, b in zip(names[k], mine, theirs) if a and b and a != b
        ]
        if bad:
            raise FlightDataError(
                f"model fitted on {what} units {dict(zip(names[k], mine))}{rate}; {where} has "
                f"other units ({'; '.join(bad)}): {fix}"
            )
