"""P(MAIS >= k) and P(MAIS = k) for the 17 body regions from injury metrics.

For each region and AIS level k (seed sections 8.3, 8.8, 8.10):

1. raw(k) = max over the region's functions at level k (conservative, section 8.10 item 1);
   a function whose metrics are missing is skipped;
2. crossing fix. Default ``crossing="raise_lower"``, the seed's rule (section 8.8: "the risk for
   the higher level injury was assigned as the risk for the lower severity injury"):
   P(MAIS >= k) = max over j >= k of raw(j), a backward cumulative maximum. Levels with no
   function take the value of the next level up (no mass of their own), levels above the top
   function level are 0 (the top level absorbs the rest, section 8.10 item 4).
   ``crossing="cap_higher"`` instead caps each level by the one below (forward cumulative minimum)
   after the same filling;
3. P(MAIS = k) = P(>= k) - P(>= k+1), P(MAIS = 0) = 1 - P(>= 1) (mutual exclusivity, section 8.3).

A region with no usable metric is "not assessed": P(MAIS = 0) = 1 and it is listed in
``RegionRisks.unassessed`` (with the regions that have no risk function at all).

Sided metrics: a function reads the plain name; when only ``<name>_left`` / ``<name>_right`` are
given the plain value is their maximum. A function of several sided metrics (Eq 4.25, ankle) is
evaluated per side when a side has all of them, and the larger risk is kept.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..metrics import METRICS, SIDES, Metrics, metric_spec
from ..regions import MAX_AIS, REGIONS, region_index
from .catalogue import catalogue
from .regions import DEFAULT_READING, check_reading, no_risk_function, region_specs
from .subject import DEFAULT_SUBJECT, Subject

__all__ = ["RegionRisks", "evaluate", "evaluate_many", "CROSSING_RULES"]

#: Crossing rules: the seed's (default) and the alternative.
CROSSING_RULES = ("raise_lower", "cap_higher")

_NK = MAX_AIS + 1  # columns k = 0..6

# Metrics that are the maximum of others when not given themselves (pedsafe.metrics descriptions).
_DERIVED_MAX = {"VCmax": ("VCmax_thorax", "VCmax_abdomen")}


@dataclass(frozen=True)
class RegionRisks:
    """Risks of the 17 regions for one pedestrian (region order of :data:`pedsafe.regions.REGIONS`).

    Attributes
    ----------
    p_at_least : ndarray, shape (17, 7)
        Column k = P(MAIS >= k), k = 0..6; column 0 is 1; non-increasing along k.
    p_exact : ndarray, shape (17, 7)
        P(MAIS = k); rows sum to 1.
    governing : tuple of 17 tuples of 6 (str or None)
        Per region, for k = 1..6, the id of the function whose value P(MAIS >= k) took
        (after the crossing fix), or None where P(MAIS >= k) = 0 for want of a function.
    unassessed : tuple of str
        Regions not assessed (no usable metric, or no risk function); P(MAIS = 0) = 1 there.
    no_risk_function : tuple of str
        The regions of ``unassessed`` that have no risk function at all (none in the seed
        reading; wrist and lumbar in ``reading="table_f1"``).
    subject : Subject
        Covariates used.
    crossing : str
        Crossing rule used.
    ais1 : bool
        Whether AIS1 functions entered.
    reading : str
        Reading of the region levels (:data:`pedsafe.risk.READINGS`).
    """

    p_at_least: np.ndarray
    p_exact: np.ndarray
    governing: tuple[tuple[str | None, ...], ...]
    unassessed: tuple[str, ...]
    no_risk_function: tuple[str, ...] = ()
    subject: Subject = DEFAULT_SUBJECT
    crossing: str = "raise_lower"
    ais1: bool = False
    reading: str = DEFAULT_READING

    def region(self, name: str) -> dict:
        """Risks of one region: ``{"p_at_least": (7,), "p_exact": (7,), "governing": (6,), "assessed"}``."""
        i = region_index(name)
        return {
            "p_at_least": self.p_at_least[i].copy(),
            "p_exact": self.p_exact[i].copy(),
            "governing": self.governing[i],
            "assessed": name not in self.unassessed,
        }

    def to_json_dict(self) -> dict:
        """The ``--json`` form: per region p_at_least ("1".."6"), p_exact ("0".."6"), governing
        ("1".."6"), assessed, and the reason when not assessed."""
        regions = {}
        for i, name in enumerate(REGIONS):
            entry = {
                "p_at_least": {str(k): float(self.p_at_least[i, k]) for k in range(1, _NK)},
                "p_exact": {str(k): float(self.p_exact[i, k]) for k in range(_NK)},
                "governing": {str(k): self.governing[i][k - 1] for k in range(1, _NK)},
                "assessed": name not in self.unassessed,
            }
            if name in self.no_risk_function:
                entry["reason"] = "no risk function"
            elif name in self.unassessed:
                entry["reason"] = "missing metrics"
            regions[name] = entry
        return {
            "regions": regions,
            "unassessed": list(self.unassessed),
            "no_risk_function": list(self.no_risk_function),
            "subject": self.subject.to_json_dict(),
            "crossing": self.crossing,
            "ais1": self.ais1,
            "reading": self.reading,
        }


# ------------------------------------------------------------------------------------------------
# input handling


def _check_options(subject, crossing, reading):
    if not isinstance(subject, Subject):
        raise InputError("subject", subject, "a pedsafe.risk.Subject(age_years, mass_kg)")
    if crossing not in CROSSING_RULES:
        raise InputError("crossing", crossing, "one of: " + ", ".join(CROSSING_RULES))
    check_reading(reading)


def _columns_from_frame(frame) -> tuple[dict[str, np.ndarray], int]:
    """Validate a DataFrame of metrics (NaN = missing) into float columns."""
    cols = {}
    n = len(frame)
    for name in frame.columns:
        spec = metric_spec(str(name))
        try:
            arr = frame[name].to_numpy(dtype=float, na_value=np.nan)
        except (TypeError, ValueError):
            raise InputError(str(name), frame[name].iloc[0], "numbers (NaN for missing)") from None
        if np.any(np.isinf(arr)):
            raise InputError(spec.name, float(arr[np.isinf(arr)][0]), "finite numbers or NaN")
        if spec.nonnegative and np.any(arr < 0.0):
            raise InputError(spec.name, float(arr[arr < 0.0][0]), f"values >= 0 ({spec.unit})")
        cols[spec.name] = arr
    return cols, n


def _columns_from_rows(rows: Sequence[Mapping[str, float]]) -> tuple[dict[str, np.ndarray], int]:
    validated = [r if isinstance(r, Metrics) else Metrics(dict(r)) for r in rows]
    n = len(validated)
    names = sorted({k for r in validated for k in r})
    cols = {m: np.full(n, np.nan) for m in names}
    for i, r in enumerate(validated):
        for k, v in r.items():
            cols[k][i] = v
    return cols, n


def _plain(cols: Mapping[str, np.ndarray], name: str, n: int) -> np.ndarray:
    """Values of metric ``name`` (NaN = missing), falling back to the max of its parts."""
    out = cols.get(name, np.full(n, np.nan))
    parts = [f"{name}_{s}" for s in SIDES] if METRICS[name].sided else []
    parts += list(_DERIVED_MAX.get(name, ()))
    if parts and np.any(np.isnan(out)):
        with np.errstate(invalid="ignore"):
            alt = np.full(n, np.nan)
            for p in parts:
                if p in cols:
                    alt = np.fmax(alt, cols[p])
        out = np.where(np.isnan(out), alt, out)
    return out


def _function_risk(f, cols, n) -> np.ndarray:
    """P(AIS >= f.ais) per row; NaN where the function's metrics are missing."""
    def risk(values):
        ok = ~np.any(np.isnan(values), axis=0)
        p = np.full(n, np.nan)
        if np.any(ok):
            x = f.to_fit_units(*(v[ok] for v in values))
            p[ok] = f._cdf(*x)
        return p

    plain = risk(np.array([_plain(cols, m, n) for m in f.metrics]))
    if len(f.metrics) > 1 and all(METRICS[m].sided for m in f.metrics):
        nan = np.full(n, np.nan)
        per_side = [
            risk(np.array([cols.get(f"{m}_{s}", nan) for m in f.metrics])) for s in SIDES
        ]
        sided = np.fmax(*per_side)
        plain = np.where(np.isnan(sided), plain, sided)
    return plain


def _risk_arrays(cols, n, subject, ais1, crossing, reading):
    """Core: (p_at_least (n,17,7), governing index (n,17,7) into ids (-1 = none), assessed (n,17), ids)."""
    fns = catalogue(subject)
    ids: list[str] = []
    p_al = np.zeros((n, len(REGIONS), _NK))
    p_al[:, :, 0] = 1.0
    gov = np.full((n, len(REGIONS), _NK), -1, dtype=np.int64)
    assessed = np.zeros((n, len(REGIONS)), dtype=bool)
    cache: dict[str, np.ndarray] = {}
    specs = region_specs(reading)
    for r, name in enumerate(REGIONS):
        spec = specs[name]
        used = spec.functions + (spec.ais1_functions if ais1 else ())
        raw = np.full((n, _NK), np.nan)
        g = np.full((n, _NK), -1, dtype=np.int64)
        for fid in used:
            f = fns[fid]
            if fid not in cache:
                cache[fid] = _function_risk(f, cols, n)
            p = cache[fid]
            if fid not in ids:
                ids.append(fid)
            j = ids.index(fid)
            better = ~np.isnan(p) & ~(p <= raw[:, f.ais])  # larger, or first value at this level
            raw[better, f.ais] = p[better]
            g[better, f.ais] = j
        assessed[:, r] = np.any(~np.isnan(raw[:, 1:]), axis=1)
        # fill levels without a value from the next level up (no mass of their own); top -> 0
        val = raw.copy()
        top = MAX_AIS
        val[:, top] = np.where(np.isnan(val[:, top]), 0.0, val[:, top])
        for k in range(top - 1, 0, -1):
            miss = np.isnan(val[:, k])
            val[miss, k] = val[miss, k + 1]
            g[miss, k] = g[miss, k + 1]
            if crossing == "raise_lower":
                up = val[:, k + 1] > val[:, k]
                val[up, k] = val[up, k + 1]
                g[up, k] = g[up, k + 1]
        if crossing == "cap_higher":
            for k in range(2, _NK):
                down = val[:, k] > val[:, k - 1]
                val[down, k] = val[down, k - 1]
                g[down, k] = g[down, k - 1]
        val[~assessed[:, r], 1:] = 0.0
        g[~assessed[:, r], :] = -1
        p_al[:, r, 1:] = val[:, 1:]
        gov[:, r, :] = g
    return p_al, gov, assessed, ids


def _exact(p_al: np.ndarray) -> np.ndarray:
    p_ex = np.empty_like(p_al)
    p_ex[..., :-1] = p_al[..., :-1] - p_al[..., 1:]
    p_ex[..., -1] = p_al[..., -1]
    return p_ex


# ------------------------------------------------------------------------------------------------
# public


def evaluate(
    metrics: Mapping[str, float],
    subject: Subject = DEFAULT_SUBJECT,
    *,
    ais1: bool = False,
    crossing: str = "raise_lower",
    reading: str = DEFAULT_READING,
) -> RegionRisks:
    """Region risks for one pedestrian.

    Parameters
    ----------
    metrics : Metrics or mapping of str -> float
        Injury metrics by name, SI units (see :mod:`pedsafe.metrics`); validated through
        :class:`~pedsafe.metrics.Metrics`. Regions whose metrics are all missing are "not assessed".
    subject : Subject
        Age and mass for the functions with covariates.
    ais1 : bool, keyword-only
        Include the AIS1 functions (Eq 4.1, 4.9, 4.14 AIS1+). Default False, as the seed
        (section 8.8, Table F.1): then P(MAIS >= 1) = P(MAIS >= 2) and P(MAIS = 1) = 0.
    crossing : {"raise_lower", "cap_higher"}, keyword-only
        Crossing fix (module docstring). Default: the seed's rule.
    reading : {"seed", "table_f1"}, keyword-only
        Region levels (:mod:`pedsafe.risk.regions`): ``"seed"`` (default) assesses skull, brain
        and neck at AIS 2-5 and the wrist and lumbar spine with substitutes; ``"table_f1"`` stops
        at Table F.1's AIS 2-4 and leaves wrist and lumbar unassessed.

    Returns
    -------
    RegionRisks

    Raises
    ------
    InputError
        Unknown metric name, non-finite value, negative magnitude, bad option.
    """
    _check_options(subject, crossing, reading)
    m = metrics if isinstance(metrics, Metrics) else Metrics(dict(metrics))
    cols = {k: np.array([v]) for k, v in m.items()}
    p_al, gov, assessed, ids = _risk_arrays(cols, 1, subject, bool(ais1), crossing, reading)
    p_al, gov, assessed = p_al[0], gov[0], assessed[0]
    governing = tuple(
        tuple(ids[j] if j >= 0 else None for j in gov[r, 1:]) for r in range(len(REGIONS))
    )
    p_ex = _exact(p_al)
    p_al.setflags(write=False)
    p_ex.setflags(write=False)
    unassessed = tuple(name for r, name in enumerate(REGIONS) if not assessed[r])
    return RegionRisks(p_al, p_ex, governing, unassessed, no_risk_function(reading), subject,
                       crossing, bool(ais1), reading)


def evaluate_many(
    metrics_rows,
    subject: Subject = DEFAULT_SUBJECT,
    *,
    ais1: bool = False,
    crossing: str = "raise_lower",
    reading: str = DEFAULT_READING,
) -> np.ndarray:
    """P(MAIS = k) for many pedestrians at once, vectorized.

    Parameters
    ----------
    metrics_rows : sequence of mappings, or pandas.DataFrame
        One row of metrics (SI units) per case. In a DataFrame the columns are metric names and
        NaN marks a missing value; mappings are validated like :func:`evaluate`.
    subject, ais1, crossing, reading
        As :func:`evaluate` (one subject for all rows).

    Returns
    -------
    ndarray, shape (n, 17, 7)
        ``[case, region, k]`` = P(MAIS = k); unassessed regions have P(MAIS = 0) = 1.
    """
    _check_options(subject, crossing, reading)
    if hasattr(metrics_rows, "columns") and hasattr(metrics_rows, "to_numpy"):
        cols, n = _columns_from_frame(metrics_rows)
    elif isinstance(metrics_rows, Mapping):
        raise InputError("metrics_rows", type(metrics_rows).__name__,
                         "a sequence of metric mappings or a pandas.DataFrame (use evaluate for one)")
    else:
        cols, n = _columns_from_rows(list(metrics_rows))
    if n == 0:
        return np.zeros((0, len(REGIONS), _NK))
    p_al, _, _, _ = _risk_arrays(cols, n, subject, bool(ais1), crossing, reading)
    return _exact(p_al)
