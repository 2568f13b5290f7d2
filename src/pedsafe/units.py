"""Unit conversion at the edges.

pedsafe computes in SI (m, s, kg, N, N m, rad). Readers convert a value given in one of the units
below to SI with :func:`to_si`; nothing else in the package converts units.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

__all__ = ["STANDARD_GRAVITY", "SI_UNITS", "to_si", "si_unit_of", "known_units"]

#: Standard acceleration of gravity, m/s^2 (CGPM 1901; ISO 80000-3).
STANDARD_GRAVITY = 9.80665

# unit symbol -> (SI symbol, factor, offset): si = value * factor + offset
_UNITS: dict[str, tuple[str, float]] = {
    # time
    "s": ("s", 1.0),
    "ms": ("s", 1e-3),
    "us": ("s", 1e-6),
    # length
    "m": ("m", 1.0),
    "mm": ("m", 1e-3),
    "cm": ("m", 1e-2),
    # velocity
    "m/s": ("m/s", 1.0),
    "mm/ms": ("m/s", 1.0),
    "km/h": ("m/s", 1.0 / 3.6),
    "kph": ("m/s", 1.0 / 3.6),
    "mph": ("m/s", 0.44704),
    # acceleration
    "m/s^2": ("m/s^2", 1.0),
    "m/s2": ("m/s^2", 1.0),
    "g": ("m/s^2", STANDARD_GRAVITY),
    "G": ("m/s^2", STANDARD_GRAVITY),
    # force
    "N": ("N", 1.0),
    "kN": ("N", 1e3),
    "lbf": ("N", 4.4482216152605),
    # moment
    "N m": ("N m", 1.0),
    "Nm": ("N m", 1.0),
    "N*m": ("N m", 1.0),
    "N.m": ("N m", 1.0),
    "kN m": ("N m", 1e3),
    "Nmm": ("N m", 1e-3),
    "N mm": ("N m", 1e-3),
    # angle
    "rad": ("rad", 1.0),
    "deg": ("rad", math.pi / 180.0),
    # angular velocity / acceleration
    "rad/s": ("rad/s", 1.0),
    "deg/s": ("rad/s", math.pi / 180.0),
    "rad/s^2": ("rad/s^2", 1.0),
    "rad/s2": ("rad/s^2", 1.0),
    "krad/s^2": ("rad/s^2", 1e3),
    "deg/s^2": ("rad/s^2", math.pi / 180.0),
    # mass
    "kg": ("kg", 1.0),
    # dimensionless
    "1": ("1", 1.0),
    "": ("1", 1.0),
    "%": ("1", 1e-2),
}

#: The SI units pedsafe uses internally.
SI_UNITS = frozenset(si for si, _ in _UNITS.values())


def known_units() -> list[str]:
    """Return the unit symbols :func:`to_si` accepts, sorted."""
    return sorted(u for u in _UNITS if u)


def si_unit_of(unit: str, *, field: str = "unit") -> str:
    """Return the SI unit that ``unit`` converts to.

    Raises
    ------
    InputError
        If ``unit`` is not a known unit symbol.
    """
    try:
        return _UNITS[unit.strip()][0]
    except KeyError:
        raise InputError(field, unit, "one of: " + ", ".join(known_units())) from None


def to_si(values, unit: str, *, field: str = "unit") -> tuple[np.ndarray, str]:
    """Convert ``values`` given in ``unit`` to SI.

    Parameters
    ----------
    values : array_like
        Values in ``unit``.
    unit : str
        Unit symbol, e.g. ``"g"``, ``"ms"``, ``"kN"``, ``"deg"``.
    field : str
        Name reported in the error if the unit is unknown.

    Returns
    -------
    (ndarray, str)
        The values in SI and the SI unit symbol.

    Examples
    --------
    >>> from pedsafe.units import to_si
    >>> to_si([1.0, 2.5], "g")
    (array([ 9.80665 , 24.516625]), 'm/s^2')
    >>> v, unit = to_si(40.0, "km/h")
    >>> round(float(v), 4), unit
    (11.1111, 'm/s')
    >>> to_si(1.0, "furlong")
    Traceback (most recent call last):
    ...
    pedsafe.errors.InputError: unit: got 'furlong'; allowed: one of: %, 1, G, N, N m, ...
    """
    si = si_unit_of(unit, field=field)
    factor = _UNITS[unit.strip()][1]
    arr = np.asarray(values, dtype=float)
    return (arr * factor if factor != 1.0 else arr.copy()), si
