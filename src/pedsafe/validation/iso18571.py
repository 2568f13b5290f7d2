"""ISO/TS 18571:2014 objective rating of a test (model) signal against a reference signal.

The rating compares two non-ambiguous time histories with four sub-scores, each in [0, 1]:

- **corridor** C: the share of samples inside a corridor around the reference, the inner/outer
  half-widths being fractions of the reference's absolute maximum;
- **phase** P: the time shift that maximizes the cross-correlation (within 20 % of the interval),
  scored linearly against that maximum allowable shift;
- **magnitude** M: the L1 error of the phase-shifted signals after dynamic time warping (DTW),
  relative to the reference;
- **slope** S: the L1 error of the smoothed derivatives of the phase-shifted signals, relative to
  the reference's;

and their weighted total ``R = 0.4 C + 0.2 P + 0.2 M + 0.2 S`` with a grade (excellent, good, fair,
poor). The standard itself is not openly published; the definitions and constants here are taken
from the open descriptions and reference implementations cited on each constant, and are recorded,
with what was checked and the tests that pin each one, in ``docs/equations/iso18571.md``.

Units: times in s, the signals in any one unit (the same for both); every score is dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal as _sps

from ..errors import InputError

__all__ = [
    "CORRIDOR_INNER_FRACTION",
    "CORRIDOR_OUTER_FRACTION",
    "CORRIDOR_EXPONENT",
    "PHASE_MAX_SHIFT_FRACTION",
    "PHASE_EXPONENT",
    "MAGNITUDE_MAX_ERROR",
    "MAGNITUDE_EXPONENT",
    "SLOPE_MAX_ERROR",
    "SLOPE_EXPONENT",
    "DTW_BAND_FRACTION",
    "SLOPE_SMOOTHING_HALF_WIDTH",
    "WEIGHT_CORRIDOR",
    "WEIGHT_PHASE",
    "WEIGHT_MAGNITUDE",
    "WEIGHT_SLOPE",
    "GRADE_BOUNDS",
    "MIN_SAMPLES",
    "ISO_SAMPLE_INTERVAL_S",
    "Rating",
    "grade_of",
    "iso18571",
]

# --- constants -------------------------------------------------------------------------------
# Sources (ISO/TS 18571:2014 itself is paywalled and was not read):
#   [TUG]  TU Graz / OpenVT "Objective Rating Metric ISO18571" reference implementation (the
#          ``objective_rating_metrics`` package used by Dynasaur and pyisomme), constructor defaults;
#          read at github.com/yeonsoo-p/ISO18571, file rating_original.py.
#   [ANX]  yeonsoo-p/ISO18571 docs/iso18571-dtw-backends.md and tests/iso18571_annex.py: the same
#          parameters reproduce all 42 worked examples of ISO/TS 18571 ed. 2 Annex C to 0.001.
#   [ISO]  the parameter table of ISO/TS 18571:2014 (clause 6, Table 1) as quoted in the
#          literature (Barbat et al. 2013, ESV 13-0407, "Objective rating metric for dynamic systems").

#: Inner corridor half-width as a fraction of max|reference| (a0 = 0.05) [ISO], [TUG] ``a_0``.
CORRIDOR_INNER_FRACTION = 0.05
#: Outer corridor half-width as a fraction of max|reference| (b0 = 0.50) [ISO], [TUG] ``b_0``.
CORRIDOR_OUTER_FRACTION = 0.50
#: Progression exponent of the corridor score between the corridors (kz = 2) [ISO], [TUG] ``k_z``.
CORRIDOR_EXPONENT = 2.0
#: Maximum allowable time shift as a fraction of the interval (epsilon_P* = 0.2) [ISO];
#: [TUG] writes it as ``1 - init_min`` with ``init_min = 0.8``.
PHASE_MAX_SHIFT_FRACTION = 0.2
#: Progression exponent of the phase score (kP = 1) [ISO], [TUG] ``k_p``.
PHASE_EXPONENT = 1.0
#: Maximum allowable magnitude error (epsilon_M* = 0.5) [ISO], [TUG] ``eps_m``.
MAGNITUDE_MAX_ERROR = 0.5
#: Progression exponent of the magnitude score (kM = 1) [ISO], [TUG] ``k_m``.
MAGNITUDE_EXPONENT = 1.0
#: Maximum allowable slope error (epsilon_S* = 2.0) [ISO], [TUG] ``e_s``.
SLOPE_MAX_ERROR = 2.0
#: Progression exponent of the slope score (kS = 1) [ISO]; [TUG] applies the linear form.
SLOPE_EXPONENT = 1.0
#: Sakoe-Chiba band of the DTW as a fraction of the signal length: cells with |i - j| < ceil(0.1 n)
#: [TUG] ``window_size=0.1``; [ANX] "ISO 10% band", radius ``min(n, max(1, ceil(0.1 n)))``.
DTW_BAND_FRACTION = 0.1
#: Half-width (samples) of the centred moving average applied to the derivatives: 9 points inside,
#: 1, 3, 5, 7 points at the ends [TUG] ``slope_rating``.
SLOPE_SMOOTHING_HALF_WIDTH = 4
#: Weights of the total R = 0.4 C + 0.2 P + 0.2 M + 0.2 S [ISO], [TUG] ``w_z, w_p, w_m, w_s``.
WEIGHT_CORRIDOR = 0.4
WEIGHT_PHASE = 0.2
WEIGHT_MAGNITUDE = 0.2
WEIGHT_SLOPE = 0.2
#: Grade bands of the total, (lower bound exclusive, grade) from best to worst [ISO] rating
#: classification: excellent R > 0.94, good 0.80 < R <= 0.94, fair 0.58 < R <= 0.80, else poor.
GRADE_BOUNDS = ((0.94, "excellent"), (0.80, "good"), (0.58, "fair"))
#: Fewest samples in the evaluation interval: after the largest allowed shift (20 %) the shifted
#: signals must still hold the 9 points of the slope smoothing, 0.8 * 12 >= 9 (derived, not ISO).
MIN_SAMPLES = 12

#: Sample interval the standard's data requirements ask for, s (10 kHz): [TUG] docstring ("time
#: vector ... with sampling frequency of 10 kHz") and pyisomme ("Time resolution of 10 kHz
#: required"). Not the default: pedsafe resamples to the reference's own interval unless
#: ``sample_interval_s`` is given; pass this constant for ISO-conforming sampling.
ISO_SAMPLE_INTERVAL_S = 1e-4

# Correlations equal to this many decimals count as ties; a tie goes to the smallest shift, a lag of
# the test before a lead ([TUG]: the left shift is tried first and only a strictly greater value
# replaces the best). Rounding makes the tie rule immune to the last-bit noise of the vectorized sums.
_RHO_TIE_DECIMALS = 12
# Relative tolerance for "uniformly sampled" and for matching the interval ends to samples.
_UNIFORM_RTOL = 1e-6
# A segment whose variance is below this fraction of the whole signal's energy has no variation:
# its correlation is taken as 0 (undefined in the standard).
_ZERO_VARIANCE_RTOL = 1e-12


@dataclass(frozen=True)
class Rating:
    """ISO/TS 18571 rating of a test signal against a reference.

    Attributes
    ----------
    total : float
        Weighted total R = 0.4 corridor + 0.2 phase + 0.2 magnitude + 0.2 slope, in [0, 1].
    corridor, phase, magnitude, slope : float
        The four sub-scores, each in [0, 1].
    grade : str
        ``"excellent"`` (R > 0.94), ``"good"`` (> 0.80), ``"fair"`` (> 0.58) or ``"poor"``.
    time_shift_s : float
        Time shift found by the phase search, s; positive when the test lags (is later than) the
        reference. It is a whole number of reference sample intervals.
    """

    total: float
    corridor: float
    phase: float
    magnitude: float
    slope: float
    grade: str
    time_shift_s: float


def grade_of(total: float) -> str:
    """Grade of an ISO/TS 18571 total rating.

    Parameters
    ----------
    total : float
        Total rating R in [0, 1].

    Returns
    -------
    str
        ``"excellent"`` if R > 0.94, ``"good"`` if R > 0.80, ``"fair"`` if R > 0.58, else ``"poor"``.
    """
    r = float(total)
    if not math.isfinite(r) or r < 0.0 or r > 1.0:
        raise InputError("total", total, "a finite number in [0, 1]")
    for bound, grade in GRADE_BOUNDS:
        if r > bound:
            return grade
    return "poor"


def iso18571(t_ref, y_ref, t_test, y_test, *, interval=None, sample_interval_s=None) -> Rating:
    """Rate a test (model) signal against a reference (test-rig) signal per ISO/TS 18571:2014.

    Preprocessing: both signals are linearly interpolated to a common time base with the
    reference's sampling interval over the evaluation interval (the reference's own samples
    when the reference is uniformly sampled). The corridor score uses these signals; the phase
    search shifts the test by whole samples (at most 20 % of the interval) to the largest
    correlation, and the magnitude and slope scores use the shifted, overlapping parts.

    Parameters
    ----------
    t_ref, y_ref : array_like
        Reference times (s, strictly increasing) and values, 1-D, same length.
    t_test, y_test : array_like
        Test times (s, strictly increasing) and values, 1-D, same length, same unit as ``y_ref``.
    interval : tuple of float, optional
        Evaluation interval ``(t_start, t_end)`` in s. It must lie inside both time ranges.
        Default: the overlap of the two time ranges.
    sample_interval_s : float, optional
        Interval of the common time base, s. Default: the reference's (median) sample interval.
        ``ISO_SAMPLE_INTERVAL_S`` (1e-4 s, 10 kHz) gives the sampling the standard asks for.
        The phase step and the slope score depend on it.

    Returns
    -------
    Rating
        Total, the four sub-scores, the grade and the time shift (s).

    Raises
    ------
    InputError
        For non-finite values, non-increasing time, mismatched lengths, time ranges that do not
        overlap, an interval outside them, fewer than ``MIN_SAMPLES`` samples in the interval, or
        a reference that is zero or constant over the interval (its norms are the denominators).
    """
    tr, yr = _validated_pair(t_ref, y_ref, "t_ref", "y_ref")
    tt, yt = _validated_pair(t_test, y_test, "t_test", "y_test")
    t0, t1 = _evaluation_interval(tr, tt, interval)
    grid, dt = _common_time_base(tr, t0, t1, sample_interval_s)
    if grid.size < MIN_SAMPLES:
        raise InputError(
            "interval",
            (t0, t1),
            f"at least {MIN_SAMPLES} reference sample intervals (got {grid.size} samples)",
        )
    ref = np.interp(grid, tr, yr)
    test = np.interp(grid, tt, yt)
    peak = float(np.max(np.abs(ref)))
    if peak == 0.0:
        raise InputError("y_ref", "all zero over the interval", "a reference that is not zero")
    if float(np.ptp(ref)) == 0.0:
        raise InputError("y_ref", "constant over the interval", "a reference that varies")
    return _rating(ref, test, dt)


# --- validation ------------------------------------------------------------------------------


def _validated_pair(t, y, t_name: str, y_name: str) -> tuple[np.ndarray, np.ndarray]:
    t_arr = np.asarray(t, dtype=float)
    y_arr = np.asarray(y, dtype=float)
    if t_arr.ndim != 1:
        raise InputError(t_name, f"array of shape {t_arr.shape}", "a 1-D array")
    if y_arr.shape != t_arr.shape:
        raise InputError(
            y_name, f"array of shape {y_arr.shape}", f"the shape of {t_name}, {t_arr.shape}"
        )
    if t_arr.size < 2:
        raise InputError(t_name, f"{t_arr.size} samples", "at least 2 samples")
    if not np.all(np.isfinite(t_arr)):
        raise InputError(t_name, "non-finite values", "finite times in s")
    if not np.all(np.isfinite(y_arr)):
        raise InputError(y_name, "non-finite values", "finite numbers")
    steps = np.diff(t_arr)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise InputError(
            t_name, f"t[{k}]={t_arr[k]!r}, t[{k + 1}]={t_arr[k + 1]!r}", "strictly increasing times"
        )
    return t_arr, y_arr


def _evaluation_interval(tr: np.ndarray, tt: np.ndarray, interval) -> tuple[float, float]:
    lo = max(tr[0], tt[0])
    hi = min(tr[-1], tt[-1])
    if lo >= hi:
        raise InputError(
            "t_test",
            f"[{tt[0]!r}, {tt[-1]!r}] s",
            f"a time range that overlaps the reference's [{tr[0]!r}, {tr[-1]!r}] s",
        )
    if interval is None:
        return float(lo), float(hi)
    try:
        t0, t1 = (float(v) for v in interval)
    except (TypeError, ValueError):
        raise InputError("interval", interval, "a pair (t_start, t_end) in s") from None
    if not (math.isfinite(t0) and math.isfinite(t1)) or t0 >= t1:
        raise InputError("interval", interval, "finite (t_start, t_end) with t_start < t_end")
    tol = _UNIFORM_RTOL * float(np.median(np.diff(tr)))
    if t0 < lo - tol or t1 > hi + tol:
        raise InputError("interval", interval, f"inside the common time range [{lo!r}, {hi!r}] s")
    return max(t0, float(lo)), min(t1, float(hi))


def _common_time_base(
    tr: np.ndarray, t0: float, t1: float, sample_interval_s
) -> tuple[np.ndarray, float]:
    """Sample times over [t0, t1] at the reference's (or the given) interval, and that interval (s)."""
    steps = np.diff(tr)
    dt = float(np.median(steps))
    uniform = bool(np.all(np.abs(steps - dt) <= _UNIFORM_RTOL * dt))
    if sample_interval_s is not None:
        try:
            given = float(sample_interval_s)
        except (TypeError, ValueError):
            raise InputError(
                "sample_interval_s", sample_interval_s, "a positive number of s"
            ) from None
        if not math.isfinite(given) or given <= 0.0:
            raise InputError("sample_interval_s", sample_interval_s, "a positive number of s")
        uniform = uniform and abs(given - dt) <= _UNIFORM_RTOL * dt
        dt = given
    tol = _UNIFORM_RTOL * dt
    if uniform:
        inside = (tr >= t0 - tol) & (tr <= t1 + tol)
        grid = tr[inside]
        if grid.size and abs(grid[0] - t0) <= tol:
            return np.clip(grid, tr[0], tr[-1]), dt
    # Non-uniform reference, or an interval that starts between samples: a uniform grid from t0.
    n = int(math.floor((t1 - t0) / dt * (1.0 + _UNIFORM_RTOL))) + 1
    grid = t0 + dt * np.arange(n)
    return np.clip(grid, tr[0], tr[-1]), dt


# --- scores ----------------------------------------------------------------------------------


def _rating(ref: np.ndarray, test: np.ndarray, dt: float) -> Rating:
    corridor = _corridor_score(ref, test)
    shift = _phase_shift(ref, test)
    phase = _phase_score(shift, ref.size)
    ref_s, test_s = _shifted(ref, test, shift)
    magnitude = _magnitude_score(ref_s, test_s)
    slope = _slope_score(ref_s, test_s, dt)
    total = (
        WEIGHT_CORRIDOR * corridor
        + WEIGHT_PHASE * phase
        + WEIGHT_MAGNITUDE * magnitude
        + WEIGHT_SLOPE * slope
    )
    total = min(1.0, max(0.0, total))
    return Rating(
        total=total,
        corridor=corridor,
        phase=phase,
        magnitude=magnitude,
        slope=slope,
        grade=grade_of(total),
        time_shift_s=shift * dt,
    )


def _progression(error: float, max_error: float, exponent: float) -> float:
    """Score ((max - e) / max)^k for 0 <= e < max, 0 beyond: the P, M and S progression."""
    if error >= max_error:
        return 0.0
    return float(((max_error - error) / max_error) ** exponent)


def _corridor_score(ref: np.ndarray, test: np.ndarray) -> float:
    """Mean over samples of 1 inside the inner corridor, 0 outside the outer, kz-power between."""
    peak = np.max(np.abs(ref))
    inner = CORRIDOR_INNER_FRACTION * peak
    outer = CORRIDOR_OUTER_FRACTION * peak
    diff = np.abs(ref - test)
    between = np.clip((outer - diff) / (outer - inner), 0.0, 1.0) ** CORRIDOR_EXPONENT
    per_sample = np.where(diff < inner, 1.0, np.where(diff > outer, 0.0, between))
    return float(np.mean(per_sample))


def _shift_correlations(
    ref: np.ndarray, test: np.ndarray, max_shift: int
) -> tuple[np.ndarray, np.ndarray]:
    """Pearson correlation of the overlapping parts for every shift m in [-max_shift, max_shift].

    Shift m > 0 pairs ref[:n-m] with test[m:] (the test lags); m < 0 pairs ref[-m:] with
    test[:n+m] (the test leads). Returns (shifts, correlations).
    """
    n = ref.size
    x = ref - ref.mean()
    y = test - test.mean()
    shifts = np.arange(-max_shift, max_shift + 1)
    length = (n - np.abs(shifts)).astype(float)
    # Lagged products: full correlation z[k] = sum_l y[l] x[l - (k - n + 1)].
    lagged = _sps.correlate(y, x, mode="full", method="auto")
    sxy = lagged[shifts + n - 1]
    cx = np.concatenate(([0.0], np.cumsum(x)))
    cx2 = np.concatenate(([0.0], np.cumsum(x * x)))
    cy = np.concatenate(([0.0], np.cumsum(y)))
    cy2 = np.concatenate(([0.0], np.cumsum(y * y)))
    pos = shifts >= 0
    m = np.abs(shifts)
    # Segment bounds [a, b) of ref and of test for each shift.
    ra = np.where(pos, 0, m)
    rb = np.where(pos, n - m, n)
    ta = np.where(pos, m, 0)
    tb = np.where(pos, n, n - m)
    sx, sx2 = cx[rb] - cx[ra], cx2[rb] - cx2[ra]
    sy, sy2 = cy[tb] - cy[ta], cy2[tb] - cy2[ta]
    var_x = sx2 - sx * sx / length
    var_y = sy2 - sy * sy / length
    cov = sxy - sx * sy / length
    flat = (var_x <= _ZERO_VARIANCE_RTOL * cx2[-1]) | (
        var_y <= _ZERO_VARIANCE_RTOL * max(cy2[-1], 1e-300)
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(flat, 0.0, cov / np.sqrt(np.where(flat, 1.0, var_x * var_y)))
    return shifts, np.clip(rho, -1.0, 1.0)


def _phase_shift(ref: np.ndarray, test: np.ndarray) -> int:
    """Shift (samples, + = test lags) of largest correlation within the allowed 20 % of the interval."""
    max_shift = int(math.floor(PHASE_MAX_SHIFT_FRACTION * ref.size))
    shifts, rho = _shift_correlations(ref, test, max_shift)
    # Search order 0, +1, -1, +2, -2, ...: the first maximum is the smallest shift, a lag first.
    order = np.argsort(2 * np.abs(shifts) - (shifts > 0), kind="stable")
    ranked = np.round(rho[order], _RHO_TIE_DECIMALS)
    return int(shifts[order][int(np.argmax(ranked))])


def _phase_score(shift: int, n: int) -> float:
    """E_P = ((eps_P* N - |shift|) / (eps_P* N))^kP, 1 for no shift, 0 at or beyond eps_P* N."""
    if shift == 0:
        return 1.0
    limit = PHASE_MAX_SHIFT_FRACTION * n
    return _progression(abs(shift), limit, PHASE_EXPONENT)


def _shifted(ref: np.ndarray, test: np.ndarray, shift: int) -> tuple[np.ndarray, np.ndarray]:
    """The overlapping parts of ref and test after moving the test back by ``shift`` samples."""
    n = ref.size
    if shift >= 0:
        return ref[: n - shift], test[shift:]
    return ref[-shift:], test[: n + shift]


def _dtw_radius(n: int) -> int:
    return min(n, max(1, int(math.ceil(DTW_BAND_FRACTION * n))))


def _dtw_path(x: np.ndarray, y: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost warping path between equal-length x (rows i) and y (columns j).

    Local cost (x_i - y_j)^2, steps (i-1, j), (i, j-1), (i-1, j-1) of weight 1, cells with
    |i - j| < radius. Ties go to the first of vertical (i-1, j), horizontal (i, j-1), diagonal,
    as in [ANX]. The accumulated cost is swept one anti-diagonal at a time (vectorized, exact:
    each cell is the same ``cost + min(three)`` as the textbook double loop).
    """
    n = x.size
    width = 2 * radius - 1
    choice = np.zeros((n, width), dtype=np.int8)
    # Accumulated cost of the last two anti-diagonals, indexed by row i + 1 (index 0 is a guard).
    prev2 = np.full(n + 1, np.inf)
    prev1 = np.full(n + 1, np.inf)
    prev1[1] = (x[0] - y[0]) ** 2
    for k in range(1, 2 * n - 1):
        lo = max(0, k - (n - 1), (k - radius) // 2 + 1)
        hi = min(n - 1, k, (k + radius - 1) // 2)
        i = np.arange(lo, hi + 1)
        j = k - i
        cost = (x[i] - y[j]) ** 2
        candidates = np.stack((prev1[i], prev1[i + 1], prev2[i]))  # vertical, horizontal, diagonal
        step = np.argmin(candidates, axis=0)
        cur = np.full(n + 1, np.inf)
        cur[i + 1] = cost + candidates[step, np.arange(i.size)]
        choice[i, j - i + radius - 1] = step
        prev2, prev1 = prev1, cur
    rows = [n - 1]
    cols = [n - 1]
    r, c = n - 1, n - 1
    while r > 0 or c > 0:
        s = choice[r, c - r + radius - 1]
        if s == 0:
            r -= 1
        elif s == 1:
            c -= 1
        else:
            r -= 1
            c -= 1
        rows.append(r)
        cols.append(c)
    return np.asarray(rows[::-1]), np.asarray(cols[::-1])


def _relative_l1(test: np.ndarray, ref: np.ndarray) -> float:
    """sum|test - ref| / sum|ref|; 0 if both sums are 0, infinite if only the reference's is."""
    num = float(np.sum(np.abs(test - ref)))
    den = float(np.sum(np.abs(ref)))
    if den == 0.0:
        return 0.0 if num == 0.0 else math.inf
    return num / den


def _magnitude_score(ref_s: np.ndarray, test_s: np.ndarray) -> float:
    """E_M from the relative L1 error of the DTW-warped, phase-shifted signals."""
    rows, cols = _dtw_path(test_s, ref_s, _dtw_radius(ref_s.size))
    error = _relative_l1(test_s[rows], ref_s[cols])
    return _progression(error, MAGNITUDE_MAX_ERROR, MAGNITUDE_EXPONENT)


def _smoothed_derivative(values: np.ndarray, dt: float) -> np.ndarray:
    """Central-difference derivative, then a centred moving average of up to 9 points.

    The window at sample i has half-width min(4, i, n-1-i): 1, 3, 5, 7 points at the ends.
    """
    d = np.gradient(values, dt)
    n = d.size
    idx = np.arange(n)
    half = np.minimum(SLOPE_SMOOTHING_HALF_WIDTH, np.minimum(idx, n - 1 - idx))
    csum = np.concatenate(([0.0], np.cumsum(d)))
    return (csum[idx + half + 1] - csum[idx - half]) / (2 * half + 1)


def _slope_score(ref_s: np.ndarray, test_s: np.ndarray, dt: float) -> float:
    """E_S from the relative L1 error of the smoothed derivatives of the phase-shifted signals."""
    error = _relative_l1(_smoothed_derivative(test_s, dt), _smoothed_derivative(ref_s, dt))
    return _progression(error, SLOPE_MAX_ERROR, SLOPE_EXPONENT)
