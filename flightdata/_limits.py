"""Physical limits of logged channels: values no sensor or actuator of a multicopter gives.

A value beyond these limits is a damaged record, a unit mix-up or a decoding error, not
flight data. :func:`read_log` checks every flight it returns against them and warns with a
:class:`~flightdata.PhysicalRangeWarning` per channel (channel, first sample index, value,
limits, count); the samples are kept, because a user may know better (a gyro with a wider
range). Non-finite values are not handled here: :class:`~flightdata.Flight` refuses them
with a :class:`~flightdata.FlightDataError` naming the channel and the sample.

The limits are looked up by the channel's role (output ``y`` or input ``u``) and unit:

=====  ===============  =============================  =====================================
role   unit             limits                         why
=====  ===============  =============================  =====================================
y      ``rad/s``        +-34.9 (2000 deg/s)            full scale of common MEMS gyros
                                                       (ICM-20602, ICM-42688, BMI088,
                                                       MPU-6000 at their widest: 2000 deg/s)
y      ``deg/s``        +-2000                         the same in deg/s
y      ``deg``          +-360                          attitude angles (yaw 0..360 or +-180)
y      ``g``            +-32                           twice the +-16 g full scale of common
                                                       accelerometers
y      ``m/s/s``,       +-313.8 (32 g)                 the same in m/s^2
       ``m/s^2``
u      ``us``           0..3000                        PWM pulse width (ESC/servo 1000-2000
                                                       us; 0 when an output is off)
u      ``cmd``          +-65535                        Crazyflie 16-bit motor-command scale
u      ``1``            +-1                            normalised actuator command (PX4)
u      ``rad/s``        +-10000                        rotor speed (about 95 000 rpm)
=====  ===============  =============================  =====================================

Channels with other units (or none) are not checked.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ._errors import PhysicalRangeWarning

__all__ = ["Y_LIMITS", "U_LIMITS", "MAX_BODY_RATE_DEG_S", "LimitViolation", "check_limits"]

#: Largest body rate a gyro reports, deg/s (a generous full scale; see the module table).
MAX_BODY_RATE_DEG_S = 2000.0
_G = 9.80665
_RATE_RAD_S = math.radians(MAX_BODY_RATE_DEG_S)

#: (low, high) per unit for outputs ``y``.
Y_LIMITS: dict[str, tuple[float, float]] = {
    "rad/s": (-_RATE_RAD_S, _RATE_RAD_S),
    "deg/s": (-MAX_BODY_RATE_DEG_S, MAX_BODY_RATE_DEG_S),
    "deg": (-360.0, 360.0),
    "g": (-32.0, 32.0),
    "m/s/s": (-32.0 * _G, 32.0 * _G),
    "m/s^2": (-32.0 * _G, 32.0 * _G),
}
#: (low, high) per unit for inputs ``u``.
U_LIMITS: dict[str, tuple[float, float]] = {
    "us": (0.0, 3000.0),
    "cmd": (-65535.0, 65535.0),
    "1": (-1.0, 1.0),
    "rad/s": (-10000.0, 10000.0),
}


@dataclass(frozen=True)
class LimitViolation:
    """Samples of one channel beyond its physical limits.

    Attributes
    ----------
    channel : str
        Channel name.
    role : {"y", "u"}
        Output or input.
    unit : str
        The channel's unit, which chose the limits.
    index : int
        First sample beyond the limits (0-based).
    t : float
        Its time, s.
    value : float
        Its value.
    limits : (float, float)
        The limits.
    count : int
        Samples of the channel beyond the limits.
    """

    channel: str
    role: str
    unit: str
    index: int
    t: float
    value: float
    limits: tuple[float, float]
    count: int

    def message(self, source: str) -> str:
        """One line for a warning."""
        lo, hi = self.limits
        return (
            f"{source}: {self.role} channel {self.channel!r} holds {self.value:.6g} "
            f"{self.unit} at sample {self.index} (t = {self.t:.6g} s), beyond the physical "
            f"range [{lo:.6g}, {hi:.6g}] {self.unit} ({self.count} sample(s) in all); the "
            "record is damaged or the unit is wrong; the samples are kept: drop them or fix "
            "the unit (flightdata.check_limits documents the limits)"
        )


def check_limits(
    flight: object,
    *,
    y_limits: Mapping[str, tuple[float, float]] | None = None,
    u_limits: Mapping[str, tuple[float, float]] | None = None,
    warn: bool = True,
) -> list[LimitViolation]:
    """Channels of a flight beyond the physical limits of their unit (see the module table).

    Parameters
    ----------
    flight : Flight
        The flight.
    y_limits, u_limits : mapping of str to (float, float), optional
        ``{unit: (low, high)}`` for outputs and inputs; default :data:`Y_LIMITS` and
        :data:`U_LIMITS`. Pass ``{}`` to check nothing.
    warn : bool, default=True
        Also issue one :class:`~flightdata.PhysicalRangeWarning` per channel.

    Returns
    -------
    list of LimitViolation
        One per channel with a sample beyond its limits, outputs first.

    Examples
    --------
    >>> import numpy as np
    >>> from flightdata import Flight
    >>> from flightdata._limits import check_limits
    >>> f = Flight(np.arange(3) * 0.1, [[0.1], [1.26e37], [0.2]], y_names=["R"],
    ...            y_units=["deg/s"])
    >>> [(v.channel, v.index, v.value) for v in check_limits(f, warn=False)]
    [('R', 1, 1.26e+37)]
    """
    tables = {
        "y": Y_LIMITS if y_limits is None else y_limits,
        "u": U_LIMITS if u_limits is None else u_limits,
    }
    out = []
    for role in ("y", "u"):
        x = getattr(flight, role)
        for j, (name, unit) in enumerate(
            zip(getattr(flight, f"{role}_names"), getattr(flight, f"{role}_units"))
        ):
            if unit not in tables[role]:
                continue
            lo, hi = tables[role][unit]
            bad = (x[:, j] < lo) | (x[:, j] > hi)
            if bad.any():
                i = int(np.argmax(bad))
                out.append(
                    LimitViolation(
                        name,
                        role,
                        unit,
                        i,
                        float(flight.t[i]),
                        float(x[i, j]),
                        (float(lo), float(hi)),
                        int(bad.sum()),
                    )  # fmt: skip
                )
    if warn:
        source = str(getattr(flight, "meta", {}).get("source") or getattr(flight, "name", ""))
        for v in out:
            warnings.warn(
                PhysicalRangeWarning(
                    v.message(f"flight {source!r}"),
                    channel=v.channel,
                    index=v.index,
                    value=v.value,
                    limits=v.limits,
                    count=v.count,
                ),  # fmt: skip
                stacklevel=3,
            )
    return out
