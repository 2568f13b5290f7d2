"""Poly-trauma metrics of one injured pedestrian: NISS, P(death), WBFCI and life years lost.

Equations (Bollapragada 2019, the seed; see ``docs/equations/loss.md``):

- NISS: sum of squares of the three most severe AIS scores over all injuries, regardless of body
  region; any AIS 6 gives 75 (Osler et al. 1997, J Trauma 43:922-926; seed section 5.7).
- P(death) = 1 / (1 + exp(4.746 - 0.0934 NISS)), seed Eq 8.2 with the printed slope 0.934
  corrected to 0.0934 (Meredith et al. 2002); the corrected slope reproduces all ten rows of seed
  Table D.3, the printed one gives P >= 0.70 for any NISS >= 6.
- WBFCI = 60 + 40 prod_d ((FCI_d - 60) / 40), seed Eq 5.3 (McMurry et al. 2015), where FCI_d is
  the worst (minimum) FCI over the pedestrian's injuries in dimension d.
- LYLF = X P(F), LYLD = X (1 - P(F)) (1 - WBFCI / 100), LYLC = LYLF + LYLD with X = LE - Age, the
  remaining life expectancy in years (seed Eq 8.3-8.5; the caption of Eq 8.5 says "disability"
  but the equation defines the cumulative loss).

Public functions validate their input and raise :class:`~pedsafe.errors.InputError`; the private
``_`` functions compute on arrays already known to be valid (used by the Monte Carlo kernel).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..regions import MAX_AIS

__all__ = [
    "MEREDITH_INTERCEPT",
    "MEREDITH_SLOPE",
    "NISS_MAX",
    "NISS_INJURIES",
    "FCI_MIN",
    "FCI_MAX",
    "N_FCI_DIMENSIONS",
    "LifeYearsLost",
    "probability_of_death",
    "niss",
    "wbfci",
    "life_years_lost",
]

#: Intercept of the NISS mortality logistic, seed Eq 8.2 (Meredith et al. 2002, J Trauma 53:621).
MEREDITH_INTERCEPT = 4.746
#: Slope per NISS point. The seed prints 0.934; 0.0934 reproduces seed Table D.3 (all 10 rows to
#: the printed 2 decimals within 1e-4) -- see docs/equations/loss.md and docs/research/equations-check.md §7.
MEREDITH_SLOPE = 0.0934
#: NISS of any pedestrian with an AIS 6 injury, and the largest NISS (3 x 5^2) (Osler et al. 1997).
NISS_MAX = 75
#: Number of most-severe injuries summed in NISS (Osler et al. 1997).
NISS_INJURIES = 3
#: FCI of survivors ranges 60..100 (standard gamble, seed section 5.6; McMurry et al. 2015).
FCI_MIN = 60.0
FCI_MAX = 100.0
#: Ten FCI dimensions (eating ... cognitive; seed section 5.6, Table D.4).
N_FCI_DIMENSIONS = 10
#: Width of the FCI survivor range (FCI_MAX - FCI_MIN), the divisor of seed Eq 5.3.
_FCI_SPAN = FCI_MAX - FCI_MIN


class LifeYearsLost(NamedTuple):
    """Life years lost (years): to fatality, to disability, and cumulative (seed Eq 8.3-8.5)."""

    LYLF: np.ndarray | float
    LYLD: np.ndarray | float
    LYLC: np.ndarray | float


def _as_float_array(values, field: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, values, "an array of finite numbers") from None
    if not np.all(np.isfinite(arr)):
        raise InputError(field, values, "finite numbers")
    return arr


def _check_range(arr: np.ndarray, field: str, lo: float, hi: float, unit: str = "") -> None:
    bad = (arr < lo) | (arr > hi)
    if np.any(bad):
        value = arr[bad].flat[0]
        raise InputError(field, float(value), f"values in [{lo:g}, {hi:g}]{unit}")


def _scalar_or_array(arr: np.ndarray):
    return float(arr) if arr.ndim == 0 else arr


# ---------------------------------------------------------------------------------------------
# NISS -> P(death), seed Eq 8.2 (corrected)


def _p_death(niss_values: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(MEREDITH_INTERCEPT - MEREDITH_SLOPE * niss_values))


def probability_of_death(niss_values):
    """Probability of death from NISS (seed Eq 8.2, slope corrected to 0.0934).

    Parameters
    ----------
    niss_values : float or array_like
        New Injury Severity Score, in [0, 75] (dimensionless). Non-integer values (e.g. expected
        NISS) are accepted.

    Returns
    -------
    float or ndarray
        P(death) in (0, 1), same shape as the input.

    Raises
    ------
    InputError
        If a value is not finite or lies outside [0, 75].
    """
    arr = _as_float_array(niss_values, "niss")
    _check_range(arr, "niss", 0.0, float(NISS_MAX))
    return _scalar_or_array(_p_death(arr))


# ---------------------------------------------------------------------------------------------
# NISS from AIS severities (Osler 1997)


def _niss_from_top3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """NISS from the three largest severities a >= b >= c (integer arrays)."""
    a = a.astype(np.int64)
    b = b.astype(np.int64)
    c = c.astype(np.int64)
    total = a * a + b * b + c * c
    return np.where(a >= MAX_AIS, NISS_MAX, total)


def niss(severities):
    """New Injury Severity Score of each pedestrian (Osler et al. 1997).

    Parameters
    ----------
    severities : array_like of int, shape (..., n_injuries)
        AIS severity (0 = no injury, 1..6) of every injury of a pedestrian, on the last axis,
        regardless of body region. Fewer than three injuries are padded with 0.

    Returns
    -------
    int or ndarray of int, shape (...)
        Sum of the squares of the three largest severities; 75 if any severity is 6.

    Raises
    ------
    InputError
        If a severity is not an integer in 0..6, or the input has no injury axis.
    """
    arr = _as_float_array(severities, "severities")
    if arr.ndim == 0:
        raise InputError("severities", severities, "an array with the injuries on the last axis")
    if np.any(arr != np.round(arr)):
        raise InputError("severities", arr[arr != np.round(arr)].flat[0], "integers 0..6 (AIS)")
    _check_range(arr, "severities", 0, MAX_AIS, " (AIS)")
    sev = arr.astype(np.int64)
    n = sev.shape[-1]
    if n < NISS_INJURIES:
        pad = np.zeros(sev.shape[:-1] + (NISS_INJURIES - n,), dtype=np.int64)
        sev = np.concatenate([sev, pad], axis=-1)
    top = np.sort(sev, axis=-1)[..., -NISS_INJURIES:]
    out = _niss_from_top3(top[..., 2], top[..., 1], top[..., 0])
    return int(out) if out.ndim == 0 else out


# ---------------------------------------------------------------------------------------------
# WBFCI, seed Eq 5.3


def _wbfci_from_worst(worst: np.ndarray) -> np.ndarray:
    """Eq 5.3 on per-dimension worst FCI, dimensions on the last axis."""
    return FCI_MIN + _FCI_SPAN * np.prod((worst - FCI_MIN) / _FCI_SPAN, axis=-1)


def wbfci(fci_by_dimension, *, injury_axis: int | None = None):
    """Whole-body Functional Capacity Index (seed Eq 5.3, McMurry et al. 2015).

    ``WBFCI = 60 + 40 * prod_d ((FCI_d - 60) / 40)`` where ``FCI_d`` is the worst (lowest) FCI
    in dimension ``d`` over all of the pedestrian's injuries (seed section 5.6 and 9.4.3: "the
    worst FCI is picked").

    Where the minimum lives: by default the input is already the per-dimension worst level (one
    row of seed Table D.4). Pass ``injury_axis`` when the input holds one FCI vector per injury;
    the minimum over that axis is then taken first. (The Monte Carlo kernel keeps a running
    per-dimension minimum over body regions and calls the private form.)

    Parameters
    ----------
    fci_by_dimension : array_like, shape (..., 10)
        FCI score per dimension (dimensionless, 60..100; 100 = no impairment), dimensions in the
        order of :data:`pedsafe.loss.tables.FCI_DIMENSIONS` on the last axis.
    injury_axis : int, optional
        Axis holding the injuries, reduced by the minimum before Eq 5.3 (must not be the last).

    Returns
    -------
    float or ndarray
        WBFCI in [60, 100], shape of the input without the dimension (and injury) axes.

    Raises
    ------
    InputError
        If the last axis does not have 10 entries, or a score is outside [60, 100].
    """
    arr = _as_float_array(fci_by_dimension, "fci")
    if arr.ndim == 0 or arr.shape[-1] != N_FCI_DIMENSIONS:
        raise InputError("fci", arr.shape, f"an array with {N_FCI_DIMENSIONS} FCI dimensions on the last axis")
    _check_range(arr, "fci", FCI_MIN, FCI_MAX, " (FCI of survivors)")
    if injury_axis is not None:
        ax = injury_axis % arr.ndim
        if ax == arr.ndim - 1:
            raise InputError("injury_axis", injury_axis, "an axis other than the last (FCI dimensions)")
        if arr.shape[ax] == 0:
            arr = np.full(arr.shape[:ax] + arr.shape[ax + 1 :], FCI_MAX)
        else:
            arr = arr.min(axis=ax)
    return _scalar_or_array(_wbfci_from_worst(arr))


# ---------------------------------------------------------------------------------------------
# Life years lost, seed Eq 8.3-8.5


def _lyl(p_death: np.ndarray, wbfci_values: np.ndarray, remaining_years) -> tuple:
    lylf = remaining_years * p_death
    lyld = remaining_years * (1.0 - p_death) * (1.0 - wbfci_values / FCI_MAX)
    return lylf, lyld, lylf + lyld


def life_years_lost(p_death, wbfci_values, remaining_years) -> LifeYearsLost:
    """Life years lost to fatality, to disability and in total (seed Eq 8.3-8.5).

    ``LYLF = X P``, ``LYLD = X (1 - P) (1 - WBFCI / 100)``, ``LYLC = LYLF + LYLD`` with
    ``X = LE - Age``. Inputs broadcast against each other.

    Parameters
    ----------
    p_death : float or array_like
        Probability of death, in [0, 1].
    wbfci_values : float or array_like
        Whole-body FCI, in [60, 100] (dimensionless).
    remaining_years : float or array_like
        Remaining life expectancy ``LE - Age``, years, >= 0.

    Returns
    -------
    LifeYearsLost
        ``(LYLF, LYLD, LYLC)`` in years.

    Raises
    ------
    InputError
        If a probability is outside [0, 1], a WBFCI outside [60, 100], or the remaining years
        negative (or any value not finite).
    """
    p = _as_float_array(p_death, "p_death")
    _check_range(p, "p_death", 0.0, 1.0)
    w = _as_float_array(wbfci_values, "wbfci")
    _check_range(w, "wbfci", FCI_MIN, FCI_MAX)
    x = _as_float_array(remaining_years, "remaining_years")
    if np.any(x < 0):
        raise InputError("remaining_years", float(x[x < 0].flat[0]), "years >= 0 (LE - Age)")
    try:
        np.broadcast_shapes(p.shape, w.shape, x.shape)
    except ValueError:
        raise InputError(
            "p_death, wbfci, remaining_years", (p.shape, w.shape, x.shape), "shapes that broadcast"
        ) from None
    lylf, lyld, lylc = (np.array(v) for v in np.broadcast_arrays(*_lyl(p, w, x)))
    return LifeYearsLost(_scalar_or_array(lylf), _scalar_or_array(lyld), _scalar_or_array(lylc))
