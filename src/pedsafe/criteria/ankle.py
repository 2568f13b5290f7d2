"""Ankle criteria: xversion (inversion/eversion) angle and the axial force paired with it.

Seed §4.10, Eq 4.25 (Funk et al. 2002) predicts AIS 2+ ankle injury from the xversion angle
``phi`` (deg) *and* the axial compressive force ``F`` (kN) in the tibia local system::

    P = 1 - exp(-exp(lambda)),   lambda = 4.94 ln(phi) - 17.7 - 0.5 F        (as printed)

Two scalars enter one risk, so they must be taken at one instant. pedsafe reports the pair at the
time of the peak angle magnitude (the metrics ``ankle_xversion_angle`` and ``ankle_axial_force``):

- the angle is the primary injury mechanism (the risk is 4.94-power in ``phi`` and only
  exponential-linear in ``F``), and the seed reads "the Xversion angle and the axial force
  measured at the ankle joint" as one state;
- the peak angle is the metric a user compares against the model's tolerances; the force at that
  instant is what the joint carried while the ligaments were most stretched.

Because the printed force term lowers the risk (compression protective; its sign could not be
verified against Funk 2002, see docs/research/equations-check.md §5), the peak-angle instant is not
always the instant of highest risk. :func:`ankle_load_at_peak_funk` therefore also finds the pair
at the time-maximum of ``lambda(t)``; its risk is the largest the record reaches. It is public API
(not a registered metric) so a risk engineer can compare the two pairings.

Filtering: the angle at CFC 180 (:data:`CFC_ANKLE_ANGLE`, the vocabulary's default for joint
angles, as the EEVC WG17 legform knee angle) and the force at CFC 600 (:data:`CFC_ANKLE_FORCE`, the
SAE J211/1 class of lower-leg load cells). Axial force sign: tension positive, compression
``max(-F, 0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..signals.channel import Channel
from .limbs import _filtered, _same_shape, _same_time, _signal, peak_magnitude

__all__ = [
    "CFC_ANKLE_ANGLE",
    "CFC_ANKLE_FORCE",
    "FUNK_ANGLE_COEFFICIENT",
    "FUNK_INTERCEPT",
    "FUNK_FORCE_COEFFICIENT_PER_KN",
    "AnkleLoad",
    "funk_predictor",
    "ankle_load_at_peak_angle",
    "ankle_load_at_peak_funk",
    "ankle_loading",
    "ankle_xversion_angle",
]

#: Ankle xversion angle: CFC 180 (pedsafe default for joint angles, as the EEVC WG17 knee angle).
CFC_ANKLE_ANGLE = 180
#: Ankle axial force: CFC 600 (SAE J211/1 recommended class for lower-leg load cells).
CFC_ANKLE_FORCE = 600

#: Seed Eq 4.25 (Funk et al. 2002), coefficient of ln(phi[deg]).
FUNK_ANGLE_COEFFICIENT = 4.94
#: Seed Eq 4.25, constant term (subtracted).
FUNK_INTERCEPT = 17.7
#: Seed Eq 4.25, coefficient of the axial compressive force in kN (subtracted, as printed).
FUNK_FORCE_COEFFICIENT_PER_KN = 0.5

_N_PER_KN = 1e3


@dataclass(frozen=True)
class AnkleLoad:
    """One instant of ankle loading."""

    #: |xversion angle|, rad.
    angle: float
    #: Axial compressive force, N (``max(-F, 0)``, tension-positive F).
    force: float
    #: Time of the instant, s (the sample index when no time base was given).
    time: float


def _pair(angle, force) -> tuple[np.ndarray, np.ndarray]:
    a = _signal(angle, "angle")
    f = _signal(force, "force")
    _same_shape(a, f, "angle", "force")
    return np.abs(a), np.maximum(-f, 0.0)


def _time(time, n: int) -> np.ndarray:
    if time is None:
        return np.arange(n, dtype=float)
    t = _signal(time, "time")
    if t.size != n:
        raise InputError("time", f"{t.size} samples", f"{n} samples (as angle)")
    return t


def funk_predictor(angle, force) -> np.ndarray:
    """``lambda(t) = 4.94 ln(phi_deg) - 17.7 - 0.5 F_kN`` of seed Eq 4.25 (dimensionless).

    Parameters
    ----------
    angle : array_like
        Xversion angle, rad (sign ignored).
    force : array_like
        Axial force, N, tension positive (only compression enters).

    Returns
    -------
    ndarray
        ``lambda`` per sample; ``-inf`` where the angle is 0.
    """
    phi, comp = _pair(angle, force)
    phi_deg = np.degrees(phi)
    with np.errstate(divide="ignore"):
        log_phi = np.log(phi_deg)
    return (FUNK_ANGLE_COEFFICIENT * log_phi - FUNK_INTERCEPT
            - FUNK_FORCE_COEFFICIENT_PER_KN * comp / _N_PER_KN)


def ankle_load_at_peak_angle(angle, force, time=None) -> AnkleLoad:
    """Peak |angle| and the compressive force at that instant (first instant if tied).

    Parameters
    ----------
    angle : array_like
        Xversion angle, rad.
    force : array_like
        Axial force, N, tension positive.
    time : array_like, optional
        Sample times, s.
    """
    phi, comp = _pair(angle, force)
    t = _time(time, phi.size)
    i = int(np.argmax(phi))
    return AnkleLoad(float(phi[i]), float(comp[i]), float(t[i]))


def ankle_load_at_peak_funk(angle, force, time=None) -> AnkleLoad | None:
    """The (angle, force) pair at the time-maximum of :func:`funk_predictor`.

    Returns None when the angle is zero throughout (the predictor is ``-inf``).
    """
    lam = funk_predictor(angle, force)
    if not np.isfinite(lam).any():
        return None
    phi, comp = _pair(angle, force)
    t = _time(time, phi.size)
    i = int(np.argmax(lam))
    return AnkleLoad(float(phi[i]), float(comp[i]), float(t[i]))


def ankle_loading(
    angle: Channel,
    force: Channel,
    *,
    cfc_angle: int | None = CFC_ANKLE_ANGLE,
    cfc_force: int | None = CFC_ANKLE_FORCE,
    pairing: str = "peak_angle",
) -> AnkleLoad | None:
    """Ankle (angle, force) pair from an xversion angle channel (rad) and an axial force channel (N).

    Parameters
    ----------
    angle, force : Channel
        ``ankle_xversion_angle_<side>`` and ``ankle_force_z_<side>``, on one time base.
    cfc_angle, cfc_force : int or None
        SAE J211/1 classes of the angle (default 180) and the force (default 600); None: no filter.
    pairing : {"peak_angle", "funk"}
        ``"peak_angle"``: at the peak |angle| (the metrics); ``"funk"``: at the maximum of the
        Funk predictor.
    """
    fa = _filtered(angle, cfc_angle)
    ff = _filtered(force, cfc_force)
    _same_time(fa, ff)
    if pairing == "peak_angle":
        return ankle_load_at_peak_angle(fa.values, ff.values, fa.time)
    if pairing == "funk":
        return ankle_load_at_peak_funk(fa.values, ff.values, fa.time)
    raise InputError("pairing", pairing, "one of 'peak_angle', 'funk'")


def ankle_xversion_angle(ch: Channel, *, cfc: int | None = CFC_ANKLE_ANGLE) -> float:
    """Peak |xversion angle| of an ankle angle channel (rad) after CFC filtering, rad."""
    return peak_magnitude(_filtered(ch, cfc).values)
