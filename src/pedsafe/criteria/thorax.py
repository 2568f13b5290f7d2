"""Deflection criteria of the trunk: normalized compression Cmax and the viscous criterion VC.

The pedestrian model reports breadths of the trunk, ``L(t)`` (m): three lateral chest levels, an
a-p chest depth, a lateral and an a-p abdominal breadth and a lateral lumbar breadth (seed
Appendix A.4; channel names in ``docs/channels.md``). From a breadth:

- deflection ``D(t) = L0 - L(t)`` (m), with ``L0`` the initial breadth ``L(t0)``;
- compression ``C(t) = D(t) / L0`` (dimensionless) and its peak ``Cmax = max(0, max_t C(t))``
  (seed §4.5.4: "the Cmax was calculated by normalizing the deflection amount using its initial
  length");
- the viscous response ``VC(t) = SF * V(t) * C(t)`` with ``V = dD/dt`` (Lau & Viano 1986, SAE 861882)
  and ``VCmax = max(0, max_t VC(t))`` (m/s); ``C`` is clipped at 0 so that an expanding breadth
  (V < 0, C < 0) does not give a positive VC.

Scale factor. Lau & Viano defined VC on human (cadaver) chests without a factor: VCmax = 1.0 m/s
is their 25 % risk of AIS 4+ thoracic injury. SAE J1727 uses SF = 1.3 with the Hybrid III (to map
the dummy's chest to the human response) and SF = 1.0 for side-impact dummies (EuroSID, SID-IIs).
pedsafe's channels come from a human body model, so :data:`VC_SCALE_FACTOR_HUMAN` = 1.0.

Differentiation. ``V(t)`` is taken with the equidistant 5-point (4th-order) central difference
used for the viscous criterion in UN R94 / R95 and described in SAE J1727:
``V_i = (8 (D_{i+1} - D_{i-1}) - (D_{i+2} - D_{i-2})) / (12 dt)``, exact for polynomials up to
degree 4; the two samples at each end, where the stencil does not fit, use 2nd-order one-sided
(first/last) and central (second/second-to-last) differences.

Filtering. Breadths are filtered at CFC 180 before C and V are formed (:data:`CFC_DEFLECTION`), the
class the project's channel standard and UN R94/R95 use for chest deflection. Note that the SAE
J211/1 Appendix E table (as summarized by DADiSP, dadisp.com/cfc1.htm) and a summary of SAE J1727's
VC procedure (staging-docs.websat.io, "Viscous Criterion (VC)") give CFC 600 for dummy chest
deflection; for trunk pulses of 10 ms or longer the two classes change Cmax and VCmax by well under
1 % (``tests/criteria/test_thorax.py::test_cfc_class_changes_haversine_little``).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..signals.channel import Channel
from .limbs import _filtered, _positive, _same_time, _signal

__all__ = [
    "CFC_DEFLECTION",
    "VC_SCALE_FACTOR_HUMAN",
    "deflection",
    "compression",
    "peak_compression_ratio",
    "deflection_velocity",
    "viscous_response",
    "vc_max",
    "cmax_average",
    "cmax",
    "vcmax",
    "cmax_lateral",
    "vcmax_levels",
]

#: Channel class for trunk breadths (chest, abdomen, lumbar deflection): CFC 180, as the project's
#: channel standard and UN R94/R95 for chest deflection (J211/1's dummy table lists 600; see above).
CFC_DEFLECTION = 180

#: Viscous-criterion scale factor for a human (body-model) trunk. Lau & Viano 1986 (SAE 861882)
#: define VC = V(t) C(t) on human subjects, i.e. SF = 1; the SF = 1.3 of SAE J1727 belongs to the
#: Hybrid III dummy only.
VC_SCALE_FACTOR_HUMAN = 1.0

# Minimum samples for the 5-point stencil of deflection_velocity.
_MIN_SAMPLES_VELOCITY = 5


def _initial_breadth(breadth: np.ndarray, initial) -> float:
    l0 = float(breadth[0]) if initial is None else float(initial)
    if not np.isfinite(l0) or l0 <= 0.0:
        raise InputError("initial_breadth", initial if initial is not None else l0,
                         "a positive breadth L0 (m)")
    return l0


def deflection(breadth, *, initial_breadth: float | None = None) -> np.ndarray:
    """Deflection ``D(t) = L0 - L(t)``, m (positive in compression).

    Parameters
    ----------
    breadth : array_like
        Breadth (width or depth) samples ``L(t)``, m.
    initial_breadth : float, optional
        ``L0``, m; default the first sample ``L(t0)``.
    """
    b = _signal(breadth, "breadth")
    return _initial_breadth(b, initial_breadth) - b


def compression(breadth, *, initial_breadth: float | None = None) -> np.ndarray:
    """Normalized compression ``C(t) = (L0 - L(t)) / L0`` (dimensionless)."""
    b = _signal(breadth, "breadth")
    l0 = _initial_breadth(b, initial_breadth)
    return (l0 - b) / l0


def peak_compression_ratio(breadth, *, initial_breadth: float | None = None) -> float:
    """``Cmax = max(0, max_t C(t))`` (dimensionless); 0 if the breadth never shrinks below L0."""
    return float(max(0.0, np.max(compression(breadth, initial_breadth=initial_breadth))))


def deflection_velocity(d, dt: float) -> np.ndarray:
    """Deflection velocity ``V = dD/dt`` (m/s) by the 5-point central difference.

    Parameters
    ----------
    d : array_like
        Deflection samples on a uniform time base, m (at least 5).
    dt : float
        Sample interval, s.

    Returns
    -------
    ndarray
        ``V`` at every sample, m/s. Interior: ``(8 (D[i+1] - D[i-1]) - (D[i+2] - D[i-2])) / (12 dt)``;
        samples 1 and n-2: central difference; samples 0 and n-1: 2nd-order one-sided difference.
    """
    x = _signal(d, "deflection")
    h = _positive(dt, "dt", "a positive sample interval (s)")
    n = x.size
    if n < _MIN_SAMPLES_VELOCITY:
        raise InputError("deflection", f"{n} samples", f">= {_MIN_SAMPLES_VELOCITY} samples")
    v = np.empty(n)
    v[2:-2] = (8.0 * (x[3:-1] - x[1:-3]) - (x[4:] - x[:-4])) / (12.0 * h)
    v[1] = (x[2] - x[0]) / (2.0 * h)
    v[-2] = (x[-1] - x[-3]) / (2.0 * h)
    v[0] = (-3.0 * x[0] + 4.0 * x[1] - x[2]) / (2.0 * h)
    v[-1] = (3.0 * x[-1] - 4.0 * x[-2] + x[-3]) / (2.0 * h)
    return v


def viscous_response(
    breadth,
    dt: float,
    *,
    initial_breadth: float | None = None,
    scale_factor: float = VC_SCALE_FACTOR_HUMAN,
) -> np.ndarray:
    """Viscous response ``VC(t) = SF * V(t) * max(C(t), 0)``, m/s.

    The compression is clipped at 0: when the breadth grows beyond ``L0`` (C < 0) while it keeps
    growing (V < 0), the raw product V C would be positive although nothing is compressed.

    Parameters
    ----------
    breadth : array_like
        Breadth samples ``L(t)`` on a uniform time base, m.
    dt : float
        Sample interval, s.
    initial_breadth : float, optional
        ``L0``, m; default ``L(t0)``.
    scale_factor : float
        ``SF`` (default 1.0, human; see :data:`VC_SCALE_FACTOR_HUMAN`).
    """
    b = _signal(breadth, "breadth")
    l0 = _initial_breadth(b, initial_breadth)
    sf = float(scale_factor)
    if not np.isfinite(sf) or sf <= 0.0:
        raise InputError("scale_factor", scale_factor, "a positive number (1.0 human, 1.3 Hybrid III)")
    d = l0 - b
    # compression only: where the breadth exceeds L0 (C < 0) a negative V would make V*C > 0
    return sf * deflection_velocity(d, dt) * np.maximum(d / l0, 0.0)


def vc_max(
    breadth,
    dt: float,
    *,
    initial_breadth: float | None = None,
    scale_factor: float = VC_SCALE_FACTOR_HUMAN,
) -> float:
    """``VCmax = max(0, max_t VC(t))``, m/s (see :func:`viscous_response`)."""
    vc = viscous_response(breadth, dt, initial_breadth=initial_breadth, scale_factor=scale_factor)
    return float(max(0.0, np.max(vc)))


def cmax_average(*breadths) -> float:
    """Average over levels of each level's peak compression (seed §4.5.4, Fig 4.2).

    ``Cmax_avg = mean_k max(0, max_t C_k(t))``: each level is normalized by its own initial breadth
    and peaks at its own time, as the seed's "normalized average" of the Cmax values of the three
    thoracic levels.

    Parameters
    ----------
    *breadths : array_like
        One breadth history per level, m.
    """
    if not breadths:
        raise InputError("breadths", 0, "at least one breadth history")
    return float(np.mean([peak_compression_ratio(b) for b in breadths]))


# ---------------------------------------------------------------------------------------------
# channel level


def cmax(ch: Channel, *, cfc: int | None = CFC_DEFLECTION) -> float:
    """Peak normalized compression of a breadth channel (m) after CFC filtering, dimensionless.

    ``L0`` is the first sample of the filtered breadth.
    """
    return peak_compression_ratio(_filtered(ch, cfc).values)


def vcmax(
    ch: Channel,
    *,
    cfc: int | None = CFC_DEFLECTION,
    scale_factor: float = VC_SCALE_FACTOR_HUMAN,
) -> float:
    """VCmax of a breadth channel (m) after CFC filtering, m/s. Requires a uniform time base."""
    f = _filtered_uniform(ch, cfc)
    return vc_max(f.values, f.dt, scale_factor=scale_factor)


def _filtered_uniform(ch: Channel, cfc: int | None) -> Channel:
    """The filtered channel, which must be uniformly sampled (the VC derivative assumes constant dt)."""
    f = _filtered(ch, cfc)
    if not f.is_uniform:
        raise InputError(f"{ch.name}.time", "non-uniform sampling",
                         "a uniform time base (the VC derivative assumes constant dt)")
    return f


def cmax_lateral(*levels: Channel, cfc: int | None = CFC_DEFLECTION) -> float:
    """Average peak lateral compression of the thoracic levels (metric ``Cmax_lateral``).

    Parameters
    ----------
    *levels : Channel
        Lateral breadth channels (m), e.g. ``thorax_halfbreadth_lateral_{upper,middle,lower}``.
    """
    if not levels:
        raise InputError("levels", 0, "at least one lateral breadth channel")
    filtered = [_filtered(ch, cfc) for ch in levels]
    for other in filtered[1:]:
        _same_time(filtered[0], other)
    return cmax_average(*(f.values for f in filtered))


def vcmax_levels(
    *levels: Channel,
    cfc: int | None = CFC_DEFLECTION,
    scale_factor: float = VC_SCALE_FACTOR_HUMAN,
) -> float:
    """Largest VCmax over several breadth channels, m/s (metric ``VCmax_thorax`` over the levels).

    As UN R95 takes the largest VC of the three instrumented ribs, the thorax VCmax is the largest
    of the per-level values.
    """
    if not levels:
        raise InputError("levels", 0, "at least one breadth channel")
    return float(max(vcmax(ch, cfc=cfc, scale_factor=scale_factor) for ch in levels))
