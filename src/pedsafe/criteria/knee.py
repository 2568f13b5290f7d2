"""Knee criteria: lateral bending (varus/valgus) angle and lateral shear displacement.

Seed §4.9 and Table 8.1 read the knee's varus/valgus angle for ligament rupture (Eq 4.24,
Ivarsson et al. 2004) and Appendix A.7 names the model's two knee failure thresholds (16.2 deg
bending, 25.2 mm lateromedial shear). Either direction loads a collateral ligament, so both
metrics are peak magnitudes:

- ``knee_bending_angle = max_t |phi(t)|`` (rad), ``phi`` the varus(+)/valgus(-) angle;
- ``knee_shear_displacement = max_t |s(t)|`` (m).

Filtering: CFC 180 (:data:`CFC_KNEE`), the class of the EEVC WG17 (2002) legform for its knee
bending angle and shear displacement, as the channel vocabulary
(:mod:`pedsafe.signals.vocabulary`) records. (SAE J211/1's dummy table lists CFC 600 for femur and
lower-leg displacements, e.g. the Hybrid III knee slider, as summarized at dadisp.com/cfc1.htm; the
knee angle of a pedestrian body model is the legform's quantity, so the legform class is used.)

The axial knee forces (femoral condyle, tibial plateau) are compressive peaks computed with
:func:`pedsafe.criteria.limbs.compressive_force`.
"""

from __future__ import annotations

from ..signals.channel import Channel
from .limbs import _filtered, peak_magnitude

__all__ = ["CFC_KNEE", "knee_bending_angle", "knee_shear_displacement"]

#: EEVC WG17 (2002) legform: knee bending angle and shear displacement, CFC 180 (as the vocabulary).
CFC_KNEE = 180


def knee_bending_angle(ch: Channel, *, cfc: int | None = CFC_KNEE) -> float:
    """Peak |varus/valgus angle| of a knee angle channel (rad) after CFC filtering, rad."""
    return peak_magnitude(_filtered(ch, cfc).values)


def knee_shear_displacement(ch: Channel, *, cfc: int | None = CFC_KNEE) -> float:
    """Peak |lateral shear displacement| of a knee shear channel (m) after CFC filtering, m."""
    return peak_magnitude(_filtered(ch, cfc).values)
