"""Head contact: head impact time (HIT) and head impact speed.

Pedestrian certification (Euro NCAP TB 024) and the seed's chapter 7 validation describe head
impact by the time of first head contact with the vehicle and the head's speed relative to the
vehicle at that time. pedsafe detects contact on the resultant head contact force:

- ``head_impact_time`` is the first time the head contact force reaches
  :data:`HEAD_CONTACT_THRESHOLD_N` = 100 N, linearly interpolated between the two samples that
  bracket the crossing;
- ``head_impact_speed`` is ``|v_head|`` (relative to the vehicle), each component linearly
  interpolated to that time.

Why a fixed 100 N and not a fraction of the peak: the peak may belong to a later, harder impact
(or be small), so a fraction-of-peak threshold moves the detected onset with a quantity unrelated
to first contact; a fixed force does not. 100 N is 2.3 g on a 4.5 kg head (a 50th-percentile male
head; Hybrid III head mass 4.54 kg, 49 CFR 572.32), above the numerical contact chatter of a
multibody or FE model, and 1 - 2 % of a windscreen or bonnet impact
force (several kN), so the onset error is a small fraction of a millisecond for a real impact. Pass
``threshold`` to change it.

Filtering: the onset is detected on the unfiltered force (``cfc=None`` default). A zero-phase CFC
filter spreads a force step over about ``1/CFC`` s on both sides, which would move the onset
earlier by an amount set by the class, not by the contact. The peak scalp and face forces use CFC
600 as all contact forces (:func:`pedsafe.criteria.limbs.contact_force`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..signals.channel import Channel
from .limbs import _filtered, _positive, _same_time, _signal

__all__ = [
    "HEAD_CONTACT_THRESHOLD_N",
    "HeadImpact",
    "first_crossing",
    "head_impact_time",
    "speed_at",
    "head_impact",
]

#: Head contact force that marks first head contact, N (see the module notes for the reasoning).
HEAD_CONTACT_THRESHOLD_N = 100.0


@dataclass(frozen=True)
class HeadImpact:
    """First head contact."""

    #: Head impact time, s.
    time: float
    #: Head speed relative to the vehicle at that time, m/s.
    speed: float


def first_crossing(time, values, threshold: float) -> float | None:
    """First time ``values`` reaches ``threshold``, linearly interpolated, or None if never.

    Parameters
    ----------
    time : array_like
        Sample times, s (same length as ``values``).
    values : array_like
        Samples (any unit; ``threshold`` in the same unit).
    threshold : float
        Level to reach.
    """
    t = _signal(time, "time")
    x = _signal(values, "values")
    if t.shape != x.shape:
        raise InputError("values", f"shape {x.shape}", f"shape {t.shape} (as time)")
    above = np.flatnonzero(x >= threshold)
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(t[0])
    x0, x1 = x[i - 1], x[i]
    frac = (threshold - x0) / (x1 - x0)
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def head_impact_time(
    contact_force: Channel,
    *,
    threshold: float = HEAD_CONTACT_THRESHOLD_N,
    cfc: int | None = None,
) -> float | None:
    """Head impact time, s: first time ``|head_contact_force|`` reaches ``threshold``.

    Parameters
    ----------
    contact_force : Channel
        ``head_contact_force``, N (a magnitude; its absolute value is used).
    threshold : float
        Contact force that marks first contact, N (default 100 N).
    cfc : int or None
        Filter class applied to the force before detection (default None: unfiltered).

    Returns
    -------
    float or None
        None when the force never reaches ``threshold`` (no head contact in the record).
    """
    thr = _positive(threshold, "threshold", "a positive force (N)")
    f = _filtered(contact_force, cfc)
    return first_crossing(f.time, np.abs(f.values), thr)


def speed_at(velocity: tuple[Channel, Channel, Channel], time: float) -> float:
    """``|v|`` at ``time`` (s), each component linearly interpolated, m/s.

    Parameters
    ----------
    velocity : tuple of 3 Channel
        ``head_vel_x``, ``head_vel_y``, ``head_vel_z``, m/s, on one time base.
    time : float
        Time, s, inside the record.
    """
    if len(velocity) != 3:
        raise InputError("velocity", len(velocity), "three channels (x, y, z)")
    vx = _filtered(velocity[0], None)
    for v in velocity[1:]:
        _same_time(vx, _filtered(v, None))
    t = float(time)
    if not (vx.time[0] <= t <= vx.time[-1]):
        raise InputError("time", t, f"a time inside the record [{vx.time[0]:.6g}, {vx.time[-1]:.6g}] s")
    comps = np.array([np.interp(t, v.time, v.values) for v in velocity])
    return float(np.sqrt(np.sum(comps**2)))


def head_impact(
    contact_force: Channel,
    velocity: tuple[Channel, Channel, Channel],
    *,
    threshold: float = HEAD_CONTACT_THRESHOLD_N,
    cfc: int | None = None,
) -> HeadImpact | None:
    """Head impact time and speed from the head contact force and the head velocity.

    Parameters
    ----------
    contact_force : Channel
        ``head_contact_force``, N.
    velocity : tuple of 3 Channel
        ``head_vel_x``, ``head_vel_y``, ``head_vel_z``, m/s, relative to the vehicle, on the time base
        of the force.
    threshold : float
        Contact force that marks first contact, N (default 100 N).
    cfc : int or None
        Filter class applied to the force before detection (default None: unfiltered).

    Returns
    -------
    HeadImpact or None
        None when the force never reaches ``threshold``.
    """
    for v in velocity:
        _same_time(_filtered(contact_force, None), _filtered(v, None))
    t_hit = head_impact_time(contact_force, threshold=threshold, cfc=cfc)
    if t_hit is None:
        return None
    return HeadImpact(t_hit, speed_at(velocity, t_hit))
