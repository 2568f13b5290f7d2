"""Neck injury criteria: Nij (standard four-quadrant and the seed's six-region scheme) and peaks.

Sign convention (SAE J211/1, ``docs`` channel table): axial force ``Fz`` positive in tension,
moment ``My`` positive in flexion. Forces in N, moments in N m. Array-level functions take filtered
arrays; :func:`neck_from_channels` filters the upper-neck load cell channels at CFC 600 (SAE J211/1
Table 1 / FMVSS 208 S6.6) and returns the metric values by name. The equation record is
``docs/equations/criteria_head_neck.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..signals.channel import Channel
from .limbs import _check_unit, _one_time_base, _require, _require_finite

__all__ = [
    "NECK_CFC",
    "NijLimits",
    "NIJ_LIMITS",
    "CONDYLE_OFFSET_M",
    "NijResult",
    "NeckPeaks",
    "condyle_moment",
    "nij",
    "neck_peaks",
    "neck_from_channels",
]

#: Filter class for upper-neck forces and moments (SAE J211/1 Table 1; FMVSS 208 S6.6: CFC 600).
NECK_CFC = 600


@dataclass(frozen=True)
class NijLimits:
    """Nij critical intercepts and axial peak limits of one dummy size."""

    #: Dummy size label.
    dummy: str
    #: Tension force intercept F_int, N.
    tension_intercept: float
    #: Compression force intercept F_int, N.
    compression_intercept: float
    #: Flexion moment intercept M_int, N m.
    flexion_intercept: float
    #: Extension moment intercept M_int, N m.
    extension_intercept: float
    #: Tension peak limit F_peak, N (used by the six-region scheme, seed Eq 4.7).
    tension_peak: float
    #: Compression peak limit F_peak, N (used by the six-region scheme, seed Eq 4.7).
    compression_peak: float


#: Seed Table 4.1 (Bollapragada 2019, "Peak Limits and Nij Intercepts"), which reproduces Eppinger
#: et al. 2000 (NHTSA, "Supplement: Development of improved injury criteria for the assessment of
#: advanced automotive restraint systems - II"). The 50M row equals the FMVSS 208 in-position values
#: (6806 / 6160 N, 310 / 135 N m; peaks 4170 / 4000 N; docs/research/equations-check.md section 3, High);
#: the 5F and 95M rows match Eppinger's proposal. The CRABI, 3YO and 6YO rows are Eppinger's scaled
#: values and differ from the out-of-position values FMVSS 208 finally adopted (equations-check
#: section 3, Medium) -- use them as the seed did.
NIJ_LIMITS: Mapping[str, NijLimits] = {
    row.dummy: row
    for row in (
        #        dummy    T_int   C_int  flex   ext   T_peak  C_peak
        NijLimits("CRABI", 1460.0, 1460.0, 43.0, 17.0, 780.0, 960.0),
        NijLimits("3YO", 2340.0, 2120.0, 68.0, 30.0, 1430.0, 1380.0),
        NijLimits("6YO", 3096.0, 2800.0, 93.0, 42.0, 1890.0, 1820.0),
        NijLimits("5F", 4287.0, 3880.0, 155.0, 67.0, 2620.0, 2520.0),
        NijLimits("50M", 6806.0, 6160.0, 310.0, 135.0, 4170.0, 4000.0),
        NijLimits("95M", 8216.0, 7440.0, 415.0, 179.0, 5030.0, 4830.0),
    )
}

#: Distance from the upper-neck load cell's sensing axis to the occipital condyles, m, for the
#: Hybrid III 50th male: My_oc = My - 0.01778 Fx (0.7 in; SAE J1733 / FMVSS 208 Nij calculation,
#: as cited in docs/research/equations-check.md section 3). Only the 50M offset is tabulated here; for
#: other dummies pass ``condyle_offset_m`` explicitly.
CONDYLE_OFFSET_M: Mapping[str, float] = {"50M": 0.01778}


@dataclass(frozen=True)
class NijResult:
    """Nij over a record."""

    #: Six-region Nij (seed Eq 4.6/4.7): max over time of ``max(|F|/F_int + |M|/M_int,
    #: |F|/F_peak)``; the stable metric ``Nij``.
    value: float
    #: Standard Nij (Eppinger 2000): max(NTF, NTE, NCF, NCE).
    standard: float
    #: Max over time of ``|F|/F_int + |M|/M_int`` in the tension-flexion quadrant (0 if never
    #: entered); likewise ``nte`` (tension-extension), ``ncf`` (compression-flexion) and ``nce``
    #: (compression-extension).
    ntf: float
    #: Tension-extension quadrant, as ``ntf``.
    nte: float
    #: Compression-flexion quadrant, as ``ntf``.
    ncf: float
    #: Compression-extension quadrant, as ``ntf``.
    nce: float
    #: Sample index at which ``value`` occurs.
    index: int
    #: Dummy size whose limits were used.
    dummy: str


@dataclass(frozen=True)
class NeckPeaks:
    """Peak upper-neck loads, N: tension max(Fz, 0), compression max(-Fz, 0), shear |(Fx, Fy)|."""

    tension: float
    compression: float
    shear: float


def _as_load(values, field: str, unit: str, n: int | None = None) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 1 or (n is not None and v.size != n):
        want = f"({n},)" if n is not None else "(n,), n >= 1"
        raise InputError(field, f"shape {v.shape}", f"a 1-D array of shape {want} in {unit}")
    return _require_finite(v, field, f"finite numbers ({unit})")


def _limits(dummy) -> NijLimits:
    if isinstance(dummy, NijLimits):
        return dummy
    if not isinstance(dummy, str) or dummy not in NIJ_LIMITS:
        raise InputError("dummy", dummy, "one of " + ", ".join(NIJ_LIMITS) + " (seed Table 4.1) or a NijLimits")
    return NIJ_LIMITS[dummy]


def condyle_moment(moment_y, force_x, offset_m: float) -> np.ndarray:
    """Moment about the occipital condyles from an upper-neck load cell, N m.

    ``My_oc = My - offset * Fx`` (Hybrid III 50M: offset 0.01778 m, :data:`CONDYLE_OFFSET_M`).

    Parameters
    ----------
    moment_y : array_like
        Load-cell moment about y, N m (flexion +).
    force_x : array_like
        Load-cell shear force along x, N.
    offset_m : float
        Load-cell-to-condyle distance, m.
    """
    my = _as_load(moment_y, "moment_y", "N m")
    fx = _as_load(force_x, "force_x", "N", my.size)
    if isinstance(offset_m, bool) or not isinstance(offset_m, int | float | np.integer | np.floating) or not math.isfinite(offset_m):
        raise InputError("condyle_offset_m", offset_m, "a finite distance in m (Hybrid III 50M: 0.01778)")
    return my - float(offset_m) * fx


def nij(
    force_z,
    moment_y,
    dummy: str | NijLimits = "50M",
    *,
    force_x=None,
    condyle_offset_m: float | None = None,
) -> NijResult:
    """Neck injury criterion Nij, standard and six-region (seed Eq 4.6/4.7, Table 4.1).

    Parameters
    ----------
    force_z : array_like, shape (n,)
        Upper-neck axial force, N, tension positive (filtered at CFC 600).
    moment_y : array_like, shape (n,)
        Upper-neck moment about y, N m, flexion positive (filtered at CFC 600).
    dummy : str or NijLimits
        Dummy size of :data:`NIJ_LIMITS` (default ``"50M"``) or a custom limit set.
    force_x : array_like, shape (n,), optional
        Shear force along x, N; needed only with ``condyle_offset_m``.
    condyle_offset_m : float, optional
        Load-cell-to-occipital-condyle distance, m; when given the moment is moved to the condyles
        with :func:`condyle_moment`. Default None: the load cell already sits at the condyles (as in
        the pedsafe pedestrian model).

    Returns
    -------
    NijResult

    Notes
    -----
    At each time the load state falls in one quadrant: tension if ``Fz >= 0`` else compression,
    flexion if ``My >= 0`` else extension (a sample exactly on an axis counts for both sides; the
    value is continuous there). In that quadrant ``N = |Fz|/F_int + |My|/M_int`` (Eq 4.6). The
    six-region scheme adds regions V and VI around the force axis where ``|Fz|/F_peak`` exceeds
    that sum, i.e. ``|My| < M_int |Fz| (1/F_peak - 1/F_int)``; there N = |Fz|/F_peak (Eq 4.7). Its
    continuous form is ``max(|Fz|/F_int + |My|/M_int, |Fz|/F_peak)``.

    Examples
    --------
    Three samples (N, tension positive; N m, flexion positive), 50th-male limits of Table 4.1:

    >>> from pedsafe.criteria.neck import nij
    >>> r = nij([0.0, 1400.0, 2000.0], [0.0, 30.0, -20.0])
    >>> round(r.ntf, 4), round(r.nte, 4)
    (0.3025, 0.442)
    >>> round(r.value, 4), round(2000.0 / 4170.0, 4), r.index  # the tension peak limit governs
    (0.4796, 0.4796, 2)
    """
    lim = _limits(dummy)
    fz = _as_load(force_z, "force_z", "N")
    my = _as_load(moment_y, "moment_y", "N m", fz.size)
    if condyle_offset_m is not None:
        if force_x is None:
            raise InputError("force_x", None, "the shear force Fx (N) when condyle_offset_m is given")
        my = condyle_moment(my, force_x, condyle_offset_m)
    tension = fz >= 0.0
    flexion = my >= 0.0
    f_int = np.where(tension, lim.tension_intercept, lim.compression_intercept)
    m_int = np.where(flexion, lim.flexion_intercept, lim.extension_intercept)
    f_peak = np.where(tension, lim.tension_peak, lim.compression_peak)
    n_std = np.abs(fz) / f_int + np.abs(my) / m_int
    n_six = np.maximum(n_std, np.abs(fz) / f_peak)

    def quadrant(f_sign: float, m_sign: float, fi: float, mi: float) -> float:
        mask = (f_sign * fz >= 0.0) & (m_sign * my >= 0.0)
        if not mask.any():
            return 0.0
        return float(np.max(np.abs(fz[mask]) / fi + np.abs(my[mask]) / mi))

    ntf = quadrant(1.0, 1.0, lim.tension_intercept, lim.flexion_intercept)
    nte = quadrant(1.0, -1.0, lim.tension_intercept, lim.extension_intercept)
    ncf = quadrant(-1.0, 1.0, lim.compression_intercept, lim.flexion_intercept)
    nce = quadrant(-1.0, -1.0, lim.compression_intercept, lim.extension_intercept)
    k = int(np.argmax(n_six))
    return NijResult(
        value=float(n_six[k]),
        standard=max(ntf, nte, ncf, nce),
        ntf=ntf,
        nte=nte,
        ncf=ncf,
        nce=nce,
        index=k,
        dummy=lim.dummy,
    )


def neck_peaks(force_x, force_y, force_z) -> NeckPeaks:
    """Peak upper-neck tension, compression and resultant shear, N.

    Parameters
    ----------
    force_x, force_y, force_z : array_like, shape (n,)
        Upper-neck forces, N (z tension positive; filtered at CFC 600).
    """
    fz = _as_load(force_z, "force_z", "N")
    fx = _as_load(force_x, "force_x", "N", fz.size)
    fy = _as_load(force_y, "force_y", "N", fz.size)
    return NeckPeaks(
        tension=max(0.0, float(fz.max())),
        compression=max(0.0, float(-fz.min())),
        shear=float(np.hypot(fx, fy).max()),
    )


def _require_unit(channels: Mapping[str, Channel], name: str, unit: str, needed_for: str) -> Channel:
    ch = _require(channels, name, needed_for)
    _check_unit(ch, unit)
    return ch


def neck_from_channels(
    channels: Mapping[str, Channel],
    dummy: str | NijLimits = "50M",
    condyle_correction: bool = False,
    cfc: int | None = NECK_CFC,
) -> dict[str, float]:
    """Neck metrics from upper-neck load cell channels.

    Parameters
    ----------
    channels : ChannelSet or mapping of name -> Channel
        ``upper_neck_force_{x,y,z}`` (N) and ``upper_neck_moment_y`` (N m) on one time base.
    dummy : str or NijLimits
        Nij limit set (default ``"50M"``, the seed's pedestrian model).
    condyle_correction : bool
        Move the moment to the occipital condyles with :data:`CONDYLE_OFFSET_M` (default False:
        the pedsafe model's load cell is at the condyles). Only the 50M offset is tabulated.
    cfc : int or None
        Filter class (default CFC 600); None skips filtering.

    Returns
    -------
    dict of str -> float
        ``Nij`` (six-region), ``NTF``, ``NTE``, ``NCF``, ``NCE``, ``upper_neck_tension``,
        ``upper_neck_compression``, ``upper_neck_shear_force``.
    """
    lim = _limits(dummy)
    need = "Nij and neck force peaks"
    chans = [
        _require_unit(channels, "upper_neck_force_x", "N", need),
        _require_unit(channels, "upper_neck_force_y", "N", need),
        _require_unit(channels, "upper_neck_force_z", "N", need),
        _require_unit(channels, "upper_neck_moment_y", "N m", need),
    ]
    chans = _one_time_base(chans, cfc)
    fx, fy, fz, my = (ch.values for ch in chans)
    offset = None
    if condyle_correction:
        if lim.dummy not in CONDYLE_OFFSET_M:
            raise InputError(
                "condyle_correction", True,
                f"False for dummy {lim.dummy!r}: a condyle offset is tabulated only for "
                + ", ".join(CONDYLE_OFFSET_M) + "; call nij(..., condyle_offset_m=...) instead",
            )
        offset = CONDYLE_OFFSET_M[lim.dummy]
    res = nij(fz, my, lim, force_x=fx, condyle_offset_m=offset)
    peaks = neck_peaks(fx, fy, fz)
    return {
        "Nij": res.value,
        "NTF": res.ntf,
        "NTE": res.nte,
        "NCF": res.ncf,
        "NCE": res.nce,
        "upper_neck_tension": peaks.tension,
        "upper_neck_compression": peaks.compression,
        "upper_neck_shear_force": peaks.shear,
    }
