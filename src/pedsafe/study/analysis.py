"""Chapter 9 analysis of a design-of-experiments study, as pure functions on DataFrames.

The functions take the frames that :mod:`pedsafe.study.store` documents and return new frames;
nothing is read from disk and nothing is drawn here (see :mod:`pedsafe.study.figures`).

- ``designs``: index ``design_id``; one SI column per design variable name
  (:func:`pedsafe.vehicle.design_space`) and ``u_<name>`` normalized to 0..1.
- ``runs``: one row per run: ``design_id, speed_kph, status, reason`` and one column per injury
  metric (SI, NaN if absent).
- ``losses``: one row per ok run: ``design_id, speed_kph`` and ``NISS, WBFCI, P_death, LYLF,
  LYLD, LYLC``, each with its Monte Carlo standard error ``<name>_se``.

Monte Carlo errors. A study's losses share common random numbers (one set of uniforms from the
study seed), so the MC errors of different runs are correlated with an unknown sign-definite
structure. Wherever runs are combined (a mean over designs, an exposure-weighted sum of two
speeds, a quantile) this module reports the **triangle-inequality bound**
``se(sum w_i X_i) <= sum |w_i| se_i``, which holds for any correlation. For a quantile the MC
error is propagated to first order through the interpolating quantile (its value is
``(1 - f) x_(k) + f x_(k+1)``, so its bound is ``(1 - f) se_(k) + f se_(k+1)``). Separately, the
spread over designs (which designs the Latin hypercube happened to draw) is given by a design
bootstrap (``*_boot_se``). Decisions and sources: ``docs/study_report.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
import pandas as pd

from ..errors import InputError
from ..regions import REGIONS
from ..vehicle import design_space

__all__ = [
    "LOSS_METRICS",
    "ALL_METRICS",
    "EXPOSURE_WEIGHTS",
    "QUANTILE_METHOD",
    "TABLE_9_8_METRICS",
    "SENSITIVITY_PAIRS",
    "END_TIME_N_BEST",
    "BOOTSTRAP_SAMPLES",
    "variable_symbols",
    "add_derived_metrics",
    "complete_designs",
    "run_counts",
    "analysis_losses",
    "per_design",
    "quantile_with_se",
    "spread_summary",
    "default_bin_edges",
    "assign_bins",
    "bin_counts",
    "binned_variables",
    "exposure_weighted",
    "omission_ranking",
    "extreme_designs",
    "loss_table",
    "design_table",
    "metric_table",
    "no_head_comparison",
    "end_time_candidates",
    "end_time_check",
]

#: The three life-years-lost objectives of seed §9.1 (fatal, disabling, cumulative).
LOSS_METRICS: tuple[str, ...] = ("LYLF", "LYLD", "LYLC")
#: Every loss metric of ``Study.losses()`` (pedsafe.loss.METRIC_NAMES order).
ALL_METRICS: tuple[str, ...] = ("NISS", "WBFCI", "P_death", "LYLF", "LYLD", "LYLC")

#: Exposure of the two DOE speeds, seed §9.3: low-speed (25 km/h) crashes are four times as likely
#: as 40 km/h crashes in NHTSA GES (Leaf and Preusser 1999); weights are normalized to sum to 1
#: (evidence, by magnitude: the weighted IQRs of seed Table 9.9, LYLF 1.21, LYLD 0.51, LYLC 1.34,
#: are of the size of the per-speed IQRs of Table 9.3, e.g. LYLF 0.85 and 3.34; the unnormalized
#: 4 L25 + L40 would give IQRs about five times larger. An IQR of a weighted sum need not lie
#: between its parts' IQRs: the seed's own LYLC, 1.34, is below both 1.42 and 3.38).
EXPOSURE_WEIGHTS: Mapping[float, float] = {25.0: 4.0, 40.0: 1.0}

#: Quantile definition of MATLAB's ``prctile``/``median``/``iqr`` (sorted values at (i - 0.5)/n,
#: linear in between, clamped at the ends), which the seed used; numpy calls it "hazen".
QUANTILE_METHOD = "hazen"

#: Injury metrics of seed Table 9.8 (HIC36, UBrIC, Nij, thorax a-p Cmax, pelvis contact force,
#: femur and tibia maximum bending moment). UBrIC is the CSDM-calibrated value, the predictor of
#: seed Eq 4.4 in pedsafe.risk; the two moment maxima come from :func:`add_derived_metrics`.
TABLE_9_8_METRICS: tuple[str, ...] = (
    "HIC36", "UBrIC_CSDM", "Nij", "Cmax_ap", "pelvis_force", "femur_moment_max", "tibia_moment_max",
)

#: Sensitivity plots of seed §9.4.1, Figs 9.17-9.26: (figure, injury metric, design variable);
#: ``None`` as the variable is Fig 9.21, the range of Nij over the designs.
SENSITIVITY_PAIRS: tuple[tuple[str, str, str | None], ...] = (
    ("9.17", "HIC36", "windscreen_peak_force"),
    ("9.18", "UBrIC_CSDM", "bonnet_length"),
    ("9.19", "UBrIC_CSDM", "bonnet_angle"),
    ("9.20", "UBrIC_CSDM", "windscreen_peak_force"),
    ("9.21", "Nij", None),
    ("9.22", "Cmax_ap", "bonnet_angle"),
    ("9.23", "pelvis_force", "blerl_height"),
    ("9.24", "femur_moment_max", "bumper_lead"),
    ("9.25", "tibia_moment_max", "bumper_force2"),
    ("9.26", "tibia_moment_max", "bumper_def2"),
)

#: Number of best designs re-run at a later end time in seed §9.4.6 / Table 9.10 (nine designs,
#: those with LYLC < 12 years at 40 km/h).
END_TIME_N_BEST = 9

#: Design-bootstrap replicates for the spread of medians and IQRs over designs.
BOOTSTRAP_SAMPLES = 1000

_MOMENT_POSITIONS = ("proximal", "mid", "distal")
_SIDES = ("", "_left", "_right")


# -- validation helpers ------------------------------------------------------------------------
def _need_columns(frame, columns: Iterable[str], field: str) -> None:
    if not isinstance(frame, pd.DataFrame):
        raise InputError(field, type(frame).__name__, "a pandas DataFrame")
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise InputError(f"{field} columns", missing, "columns " + ", ".join(columns))


def _loss_columns(metrics: Iterable[str]) -> list[str]:
    cols = []
    for m in metrics:
        if m not in ALL_METRICS:
            raise InputError("metric", m, "one of: " + ", ".join(ALL_METRICS))
        cols += [m, f"{m}_se"]
    return cols


def _check_losses(losses, metrics: Iterable[str], field: str = "losses") -> None:
    _need_columns(losses, ["design_id", "speed_kph", *_loss_columns(metrics)], field)


def _speed_label(speed_kph: float) -> str:
    return f"{float(speed_kph):g}kph"


def variable_symbols() -> dict[str, str]:
    """Design variable name -> seed symbol (``bumper_bottom_depth`` -> ``v1``), Table 9.1 order."""
    return {v.name: v.symbol for v in design_space().variables}


# -- runs --------------------------------------------------------------------------------------
def add_derived_metrics(runs: pd.DataFrame) -> pd.DataFrame:
    """Add ``femur_moment_max`` and ``tibia_moment_max``: the largest bending moment of the bone.

    Seed Table 8.1 / 9.8 report one "maximum bending moment" per bone; pedsafe measures it at
    1/3, 1/2 and 2/3 of the shaft (and per side), so the maximum is over every such column
    present (NaN where none is).

    Parameters
    ----------
    runs : pandas.DataFrame
        Runs with metric columns (N m).

    Returns
    -------
    pandas.DataFrame
        A copy with the two columns added (N m).
    """
    if not isinstance(runs, pd.DataFrame):
        raise InputError("runs", type(runs).__name__, "a pandas DataFrame")
    out = runs.copy()
    for bone in ("femur", "tibia"):
        cols = [f"{bone}_moment_{p}{s}" for p in _MOMENT_POSITIONS for s in _SIDES]
        cols = [c for c in cols if c in out.columns]
        out[f"{bone}_moment_max"] = out[cols].max(axis=1, skipna=True) if cols else np.nan
    return out


def complete_designs(runs: pd.DataFrame, speeds_kph: Iterable[float] | None = None) -> pd.Index:
    """Designs whose runs are ok at every speed.

    Seed §9.3 left the 4 designs that failed at 40 km/h out of the analysis at both speeds; this
    is that rule for any set of speeds.

    Parameters
    ----------
    runs : pandas.DataFrame
        With ``design_id, speed_kph, status``.
    speeds_kph : iterable of float, optional
        The study's speeds (km/h); default: every speed in ``runs``.

    Returns
    -------
    pandas.Index
        Sorted design ids.
    """
    _need_columns(runs, ["design_id", "speed_kph", "status"], "runs")
    speeds = sorted(set(runs["speed_kph"])) if speeds_kph is None else [float(s) for s in speeds_kph]
    ok = runs[runs["status"] == "ok"]
    ok_speeds = ok.groupby("design_id")["speed_kph"].agg(lambda s: set(map(float, s)))
    need = set(speeds)
    ids = [d for d, got in ok_speeds.items() if need <= got]
    return pd.Index(sorted(ids), name="design_id")


def run_counts(runs: pd.DataFrame) -> pd.DataFrame:
    """Runs per speed: total, ok, failed, and designs complete at every speed.

    Returns
    -------
    pandas.DataFrame
        Index ``speed_kph``; columns ``runs, ok, failed, complete_designs``.
    """
    _need_columns(runs, ["design_id", "speed_kph", "status"], "runs")
    complete = complete_designs(runs)
    g = runs.groupby("speed_kph")
    out = pd.DataFrame({
        "runs": g.size(),
        "ok": g["status"].agg(lambda s: int((s == "ok").sum())),
        "failed": g["status"].agg(lambda s: int((s != "ok").sum())),
    })
    out["complete_designs"] = len(complete)
    return out


def analysis_losses(losses: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """The losses the analysis rests on: only designs ok at every speed (:func:`complete_designs`)."""
    _need_columns(losses, ["design_id", "speed_kph"], "losses")
    keep = complete_designs(runs)
    return losses[losses["design_id"].isin(keep)].reset_index(drop=True)


# -- per design and spread (Figs 9.3-9.5, Table 9.3) -------------------------------------------
def per_design(losses: pd.DataFrame, speed_kph: float, metrics: Iterable[str] = LOSS_METRICS) -> pd.DataFrame:
    """Losses of every design at one speed, with their MC standard errors (Figs 9.3 / 9.4).

    Returns
    -------
    pandas.DataFrame
        Index ``design_id`` (sorted); columns ``<metric>, <metric>_se``.
    """
    metrics = tuple(metrics)
    _check_losses(losses, metrics)
    sel = losses[losses["speed_kph"] == float(speed_kph)]
    if sel.empty:
        raise InputError("speed_kph", speed_kph, "a speed of the study: " + ", ".join(f"{s:g}" for s in sorted(set(losses["speed_kph"]))))
    return sel.set_index("design_id")[_loss_columns(metrics)].sort_index()


def _quantile_weights(n: int, q: float) -> tuple[int, int, float]:
    """Indices (0-based, into the sorted sample) and weight f of the Hazen quantile q."""
    h = n * q + 0.5  # 1-based position of the quantile among the sorted values
    if h <= 1.0:
        return 0, 0, 0.0
    if h >= n:
        return n - 1, n - 1, 0.0
    lo = int(np.floor(h))
    return lo - 1, lo, h - lo


def quantile_with_se(values, se, q: float) -> tuple[float, float]:
    """Quantile of a sample (MATLAB ``prctile`` rule) and the MC standard error bound it carries.

    Parameters
    ----------
    values : array_like, shape (n,)
        One value per design (e.g. LYLC in years).
    se : array_like, shape (n,)
        The Monte Carlo standard error of each value (same unit).
    q : float
        Probability in [0, 1].

    Returns
    -------
    value, mc_se : float
        ``(1 - f) x_(k) + f x_(k+1)`` with ``x`` sorted and positions at ``(i - 0.5)/n``, and
        ``(1 - f) se_(k) + f se_(k+1)`` (first-order propagation, bound valid for any
        correlation of the MC errors).
    """
    x = np.asarray(values, dtype=float)
    s = np.asarray(se, dtype=float)
    if x.ndim != 1 or x.size == 0 or s.shape != x.shape:
        raise InputError("values", x.shape, "a non-empty 1-d sample with one se per value")
    if not np.all(np.isfinite(x)) or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise InputError("values", "non-finite or negative se", "finite values and se >= 0")
    if not 0.0 <= float(q) <= 1.0:
        raise InputError("q", q, "a probability in [0, 1]")
    order = np.argsort(x, kind="stable")
    xs, ss = x[order], s[order]
    lo, hi, f = _quantile_weights(x.size, float(q))
    return float((1 - f) * xs[lo] + f * xs[hi]), float((1 - f) * ss[lo] + f * ss[hi])


def _iqr_with_se(x: np.ndarray, s: np.ndarray) -> tuple[float, float, float, float]:
    order = np.argsort(x, kind="stable")
    xs, ss = x[order], s[order]
    w = np.zeros(x.size)
    for q, sign in ((0.75, 1.0), (0.25, -1.0)):
        lo, hi, f = _quantile_weights(x.size, q)
        w[lo] += sign * (1 - f)
        w[hi] += sign * f
    q1 = quantile_with_se(x, s, 0.25)[0]
    q3 = quantile_with_se(x, s, 0.75)[0]
    return q1, q3, float(w @ xs), float(np.abs(w) @ ss)


def _boot_se(x: np.ndarray, rng: np.random.Generator, n_boot: int) -> tuple[float, float]:
    if x.size < 2 or n_boot < 2:
        return np.nan, np.nan
    idx = rng.integers(0, x.size, size=(n_boot, x.size))
    xb = x[idx]
    med = np.quantile(xb, 0.5, axis=1, method=QUANTILE_METHOD)
    iqr = np.quantile(xb, 0.75, axis=1, method=QUANTILE_METHOD) - np.quantile(xb, 0.25, axis=1, method=QUANTILE_METHOD)
    return float(med.std(ddof=1)), float(iqr.std(ddof=1))


def spread_summary(
    frame: pd.DataFrame,
    metrics: Iterable[str] = LOSS_METRICS,
    by: str | None = "speed_kph",
    *,
    n_boot: int = BOOTSTRAP_SAMPLES,
    seed: int | np.random.Generator = 0,
) -> pd.DataFrame:
    """Median, quartiles, IQR and mean of each metric over the designs (seed Table 9.3 / 9.9).

    Parameters
    ----------
    frame : pandas.DataFrame
        Losses (one row per design, or per design and speed) with ``<metric>`` and
        ``<metric>_se`` columns.
    metrics : iterable of str
        Loss metrics to summarize.
    by : str or None
        Column to group by (default ``speed_kph``); None summarizes the whole frame.
    n_boot : int
        Design-bootstrap replicates (0 to skip).
    seed : int or numpy.random.Generator
        Seed of the design bootstrap.

    Returns
    -------
    pandas.DataFrame
        One row per group and metric: ``n_runs, mean, mean_mc_se, median, median_mc_se, q1, q3,
        iqr, iqr_mc_se, median_boot_se, iqr_boot_se`` (years for LYL). ``*_mc_se`` are the
        first-order MC error bounds; ``*_boot_se`` the design-bootstrap standard errors.
    """
    metrics = tuple(metrics)
    _need_columns(frame, _loss_columns(metrics) + ([by] if by else []), "frame")
    if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 0:
        raise InputError("n_boot", n_boot, "an integer >= 0")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    groups = [(None, frame)] if by is None else list(frame.groupby(by, sort=True))
    rows = []
    for key, sub in groups:
        for m in metrics:
            x = sub[m].to_numpy(float)
            s = sub[f"{m}_se"].to_numpy(float)
            ok = np.isfinite(x) & np.isfinite(s)
            x, s = x[ok], s[ok]
            row = {} if by is None else {by: key}
            row.update(metric=m, n_runs=int(x.size))
            if x.size == 0:
                rows.append(row)
                continue
            med, med_se = quantile_with_se(x, s, 0.5)
            q1, q3, iqr, iqr_se = _iqr_with_se(x, s)
            b_med, b_iqr = _boot_se(x, rng, int(n_boot))
            row.update(
                mean=float(x.mean()), mean_mc_se=float(s.mean()),
                median=med, median_mc_se=med_se, q1=q1, q3=q3, iqr=iqr, iqr_mc_se=iqr_se,
                median_boot_se=b_med, iqr_boot_se=b_iqr,
            )
            rows.append(row)
    return pd.DataFrame(rows)


# -- binning by LYLC (Figs 9.7-9.9, 9.15, 9.16) -------------------------------------------------
_NICE_STEPS = (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0)
#: At most this many inner bin edges by default (the seed's 40 km/h bins have 7 edges:
#: <12, 12-13, ..., 16-17, 17-20, >20, §9.3).
_MAX_INNER_EDGES = 7
#: Default edges span the 10th..90th percentile, leaving open tail bins as the seed's do.
_EDGE_QUANTILES = (0.10, 0.90)


def default_bin_edges(values) -> np.ndarray:
    """Bin edges for designs grouped by a loss (seed §9.3 bins LYLC in whole years, open tails).

    The seed's edges (40 km/h: 12, 13, ..., 17, 20 years) were chosen by hand for its data. The
    default here is the same idea for any data: edges at multiples of the smallest "nice" step
    (0.1, 0.2, 0.25, 0.5, 1, 2, 5, 10 years) that puts at most 7 edges between the 10th and 90th
    percentile, so both tails are open bins. Pass explicit edges to reproduce the seed's.

    Parameters
    ----------
    values : array_like
        Loss per design (years).

    Returns
    -------
    ndarray
        Increasing inner edges (at least one).
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        raise InputError("values", "empty", "at least one finite value")
    lo, hi = np.quantile(x, _EDGE_QUANTILES, method=QUANTILE_METHOD)
    for step in _NICE_STEPS:
        edges = np.arange(np.ceil(lo / step - 1e-9), np.floor(hi / step + 1e-9) + 1) * step
        if 1 <= edges.size <= _MAX_INNER_EDGES:
            return np.round(edges, 10)
    return np.array([float(np.quantile(x, 0.5, method=QUANTILE_METHOD))])


def _check_edges(edges) -> np.ndarray:
    e = np.asarray(edges, dtype=float)
    if e.ndim != 1 or e.size == 0 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
        raise InputError("edges", edges, "a non-empty, strictly increasing sequence of finite numbers")
    return e


def _bin_labels(e: np.ndarray) -> list[str]:
    labels = [f"<{e[0]:g}"]
    labels += [f"{a:g}-{b:g}" for a, b in zip(e[:-1], e[1:], strict=True)]
    labels.append(f">={e[-1]:g}")
    return labels


def assign_bins(values, edges) -> pd.Categorical:
    """Bin each value: ``(-inf, e0)``, ``[e0, e1)``, ..., ``[e_k, inf)``, labelled like the seed.

    Labels read ``"<12"``, ``"12-13"``, ..., ``">=20"``; a value on an edge goes to the bin above.

    Returns
    -------
    pandas.Categorical
        Ordered categories (all bins, even empty ones).
    """
    e = _check_edges(edges)
    x = np.asarray(values, dtype=float)
    labels = _bin_labels(e)
    code = np.searchsorted(e, x, side="right")
    code = np.where(np.isfinite(x), code, -1)
    return pd.Categorical.from_codes(code, categories=labels, ordered=True)


def bin_counts(values, edges) -> pd.DataFrame:
    """Number of designs per bin (seed Fig 9.9 / 9.16).

    Returns
    -------
    pandas.DataFrame
        Columns ``bin, n_designs`` in bin order.
    """
    cat = assign_bins(values, edges)
    counts = pd.Series(cat).value_counts(sort=False).reindex(cat.categories, fill_value=0)
    return pd.DataFrame({"bin": list(cat.categories), "n_designs": counts.to_numpy(int)})


def binned_variables(
    values: pd.Series, designs: pd.DataFrame, edges=None
) -> pd.DataFrame:
    """Normalized design variables of the designs in each loss bin (seed Figs 9.7 / 9.8 / 9.15).

    Parameters
    ----------
    values : pandas.Series
        Loss per design (e.g. LYLC at one speed), indexed by ``design_id``.
    designs : pandas.DataFrame
        Indexed by ``design_id`` with ``u_<name>`` columns.
    edges : array_like, optional
        Inner bin edges (default :func:`default_bin_edges`).

    Returns
    -------
    pandas.DataFrame
        One row per bin and variable: ``bin, variable, symbol, n_designs, median, q1, q3`` of
        the normalized value (MATLAB quantile rule); empty bins have ``n_designs = 0`` and NaN.
    """
    if not isinstance(values, pd.Series):
        raise InputError("values", type(values).__name__, "a pandas Series indexed by design_id")
    symbols = variable_symbols()
    _need_columns(designs, [f"u_{n}" for n in symbols], "designs")
    e = default_bin_edges(values.to_numpy(float)) if edges is None else _check_edges(edges)
    missing = values.index.difference(designs.index)
    if len(missing):
        raise InputError("values index", list(missing[:5]), "design ids present in designs")
    cat = assign_bins(values.to_numpy(float), e)
    u = designs.loc[values.index]
    rows = []
    for label in cat.categories:
        mask = np.asarray(cat == label)
        for name, sym in symbols.items():
            col = u[f"u_{name}"].to_numpy(float)[mask]
            if col.size:
                q1, med, q3 = np.quantile(col, (0.25, 0.5, 0.75), method=QUANTILE_METHOD)
            else:
                q1 = med = q3 = np.nan
            rows.append(dict(bin=label, variable=name, symbol=sym, n_designs=int(mask.sum()),
                             median=float(med), q1=float(q1), q3=float(q3)))
    return pd.DataFrame(rows)


# -- exposure weighting (§9.3, Figs 9.13-9.16) --------------------------------------------------
def exposure_weighted(
    losses: pd.DataFrame,
    weights: Mapping[float, float] = EXPOSURE_WEIGHTS,
    metrics: Iterable[str] = ALL_METRICS,
) -> pd.DataFrame:
    """Exposure-weighted loss of each design: ``sum_s w_s L_s / sum_s w_s`` (seed §9.3, 25:40 = 4:1).

    Parameters
    ----------
    losses : pandas.DataFrame
        Losses at (at least) every speed in ``weights``.
    weights : mapping speed_kph -> weight
        Relative exposure of each speed (default :data:`EXPOSURE_WEIGHTS`).
    metrics : iterable of str
        Metrics to weight.

    Returns
    -------
    pandas.DataFrame
        Index ``design_id`` (designs present at every weighted speed); ``<metric>`` and
        ``<metric>_se`` (bound ``sum_s w_s se_s / sum_s w_s``).
    """
    metrics = tuple(metrics)
    _check_losses(losses, metrics)
    if not weights or any(not np.isfinite(w) or w < 0 for w in weights.values()) or sum(weights.values()) <= 0:
        raise InputError("weights", dict(weights), "non-negative finite weights per speed, not all 0")
    have = set(map(float, losses["speed_kph"]))
    need = {float(s) for s in weights}
    if not need <= have:
        raise InputError("speeds_kph", sorted(have), "all of the weighted speeds " + ", ".join(f"{s:g}" for s in sorted(need)))
    total = float(sum(weights.values()))
    parts = []
    for speed, w in weights.items():
        sub = losses[losses["speed_kph"] == float(speed)].set_index("design_id")
        parts.append((float(w) / total, sub))
    ids = parts[0][1].index
    for _, sub in parts[1:]:
        ids = ids.intersection(sub.index)
    ids = ids.sort_values()
    out = pd.DataFrame(index=pd.Index(ids, name="design_id"))
    for m in metrics:
        out[m] = sum(w * sub.loc[ids, m].to_numpy(float) for w, sub in parts)
        out[f"{m}_se"] = sum(w * sub.loc[ids, f"{m}_se"].to_numpy(float) for w, sub in parts)
    return out


# -- body-region ranking by omission (§9.3, Figs 9.10-9.12) -------------------------------------
def omission_ranking(
    losses: pd.DataFrame,
    omitted: Mapping[str, pd.DataFrame],
    metrics: Iterable[str] = LOSS_METRICS,
) -> pd.DataFrame:
    """Ratio of the mean metric with all injuries to the mean with one region omitted (seed §9.3).

    For each speed, region and metric: ``ratio = mean_d L(all) / mean_d L(region omitted)`` over
    the designs present in both frames. 1 means the region does not affect the metric; larger is
    more influential.

    Parameters
    ----------
    losses : pandas.DataFrame
        Losses with all injuries.
    omitted : mapping region -> pandas.DataFrame
        Losses with that region's injuries omitted (``Study.loss_with_omitted((region,))``).
    metrics : iterable of str
        Metrics to rank by.

    Returns
    -------
    pandas.DataFrame
        ``speed_kph, region, metric, n_runs, mean_all, mean_all_se, mean_omitted,
        mean_omitted_se, ratio, ratio_se``. The mean SEs are the triangle bounds (mean of the
        per-run SEs); ``ratio_se`` is the first-order (delta) error of the ratio with these,
        taking the two means as uncorrelated -- with common random numbers they are positively
        correlated, so this overstates the MC error of the ratio.
    """
    metrics = tuple(metrics)
    _check_losses(losses, metrics)
    rows = []
    for region, frame in omitted.items():
        if region not in REGIONS:
            raise InputError("omitted region", region, "one of: " + ", ".join(REGIONS))
        _check_losses(frame, metrics, field=f"omitted[{region}]")
        for speed, full in losses.groupby("speed_kph", sort=True):
            part = frame[frame["speed_kph"] == speed].set_index("design_id")
            full = full.set_index("design_id")
            ids = full.index.intersection(part.index)
            for m in metrics:
                row = dict(speed_kph=float(speed), region=region, metric=m, n_runs=len(ids))
                if len(ids):
                    a, sa = full.loc[ids, m].mean(), full.loc[ids, f"{m}_se"].mean()
                    b, sb = part.loc[ids, m].mean(), part.loc[ids, f"{m}_se"].mean()
                    ratio = a / b if b > 0 else np.inf
                    rse = abs(ratio) * np.hypot(sa / a, sb / b) if (a > 0 and b > 0) else np.nan
                    row.update(mean_all=a, mean_all_se=sa, mean_omitted=b, mean_omitted_se=sb,
                               ratio=ratio, ratio_se=rse)
                rows.append(row)
    order = {r: i for i, r in enumerate(REGIONS)}
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["_o"] = out["region"].map(order)
    return out.sort_values(["speed_kph", "metric", "_o"]).drop(columns="_o").reset_index(drop=True)


# -- best and worst designs (Tables 9.6-9.8) ----------------------------------------------------
def extreme_designs(losses: pd.DataFrame, metric: str = "LYLC") -> pd.DataFrame:
    """Best (lowest) and worst (highest) design by ``metric`` at each speed (seed §9.4.2).

    Returns
    -------
    pandas.DataFrame
        One row per distinct design: ``design_id, role`` (e.g. ``"best at 25, 40 km/h"``), best
        first, in speed order.
    """
    _check_losses(losses, (metric,))
    roles: dict[object, list[str]] = {}
    order: list = []
    for kind, pick in (("best", "idxmin"), ("worst", "idxmax")):
        for speed, sub in losses.groupby("speed_kph", sort=True):
            d = sub.loc[getattr(sub[metric], pick)(), "design_id"]
            if d not in roles:
                roles[d] = []
                order.append(d)
            roles[d].append((kind, float(speed)))
    rows = []
    for d in order:
        text = []
        for kind in ("best", "worst"):
            sp = [s for k, s in roles[d] if k == kind]
            if sp:
                text.append(f"{kind} at " + ", ".join(f"{s:g}" for s in sp) + " km/h")
        rows.append({"design_id": d, "role": "; ".join(text)})
    return pd.DataFrame(rows)


def loss_table(losses: pd.DataFrame, design_ids, metrics: Iterable[str] = ("LYLC", "LYLF", "LYLD")) -> pd.DataFrame:
    """Losses of chosen designs at every speed, with MC standard errors (seed Table 9.6).

    Returns
    -------
    pandas.DataFrame
        Index ``design_id``; columns ``<metric>_<speed>kph`` and ``<metric>_<speed>kph_se``.
    """
    metrics = tuple(metrics)
    _check_losses(losses, metrics)
    ids = list(design_ids)
    out = pd.DataFrame(index=pd.Index(ids, name="design_id"))
    for speed, sub in losses.groupby("speed_kph", sort=False):
        sub = sub.set_index("design_id").reindex(ids)
        for m in metrics:
            out[f"{m}_{_speed_label(speed)}"] = sub[m].to_numpy(float)
            out[f"{m}_{_speed_label(speed)}_se"] = sub[f"{m}_se"].to_numpy(float)
    return out


def design_table(designs: pd.DataFrame, design_ids) -> pd.DataFrame:
    """Normalized design variables of chosen designs, columns ``v1..v21`` (seed Table 9.7)."""
    symbols = variable_symbols()
    _need_columns(designs, [f"u_{n}" for n in symbols], "designs")
    ids = list(design_ids)
    sub = designs.reindex(ids)[[f"u_{n}" for n in symbols]]
    sub.columns = list(symbols.values())
    sub.index.name = "design_id"
    return sub


def metric_table(runs: pd.DataFrame, design_ids, metrics: Iterable[str] = TABLE_9_8_METRICS) -> pd.DataFrame:
    """Injury metrics (SI) of chosen designs at every speed (seed Table 9.8).

    Returns
    -------
    pandas.DataFrame
        Index ``design_id``; columns ``<metric>_<speed>kph`` (NaN where a metric is absent).
    """
    _need_columns(runs, ["design_id", "speed_kph", "status"], "runs")
    runs = add_derived_metrics(runs)
    ids = list(design_ids)
    out = pd.DataFrame(index=pd.Index(ids, name="design_id"))
    for speed, sub in runs[runs["status"] == "ok"].groupby("speed_kph", sort=True):
        sub = sub.set_index("design_id").reindex(ids)
        for m in metrics:
            out[f"{m}_{_speed_label(speed)}"] = sub[m].to_numpy(float) if m in sub else np.nan
    return out


# -- no head injury (§9.4.5, Table 9.9) ----------------------------------------------------------
def no_head_comparison(
    losses: pd.DataFrame,
    losses_no_head: pd.DataFrame,
    weights: Mapping[float, float] | None = EXPOSURE_WEIGHTS,
    metrics: Iterable[str] = LOSS_METRICS,
) -> pd.DataFrame:
    """Median and IQR with all injuries and without head injuries (seed Table 9.9).

    Seed Table 9.9 compares the exposure-weighted DOE (Fig 9.27 is weighted); this gives each
    speed and, when every weighted speed is present, the weighted case (``speed = "weighted"``).

    Returns
    -------
    pandas.DataFrame
        ``scenario ("all injuries" / "no head injury"), speed, metric, n_runs, median,
        median_mc_se, iqr, iqr_mc_se``.
    """
    metrics = tuple(metrics)
    out = []
    for scenario, frame in (("all injuries", losses), ("no head injury", losses_no_head)):
        _check_losses(frame, metrics, field=scenario)
        per = spread_summary(frame, metrics, n_boot=0)
        per["speed"] = per.pop("speed_kph").map(lambda s: f"{s:g} km/h")
        per["scenario"] = scenario
        out.append(per)
        have = set(map(float, frame["speed_kph"]))
        if weights and {float(s) for s in weights} <= have:
            w = spread_summary(exposure_weighted(frame, weights, metrics), metrics, by=None, n_boot=0)
            w["speed"] = "weighted"
            w["scenario"] = scenario
            out.append(w)
    res = pd.concat(out, ignore_index=True)
    return res[["scenario", "speed", "metric", "n_runs", "median", "median_mc_se", "iqr", "iqr_mc_se"]]


# -- end time (§9.4.6, Table 9.10) ----------------------------------------------------------------
def end_time_candidates(
    losses: pd.DataFrame,
    speed_kph: float = 40.0,
    *,
    lylc_below: float | None = None,
    n_best: int = END_TIME_N_BEST,
) -> pd.Index:
    """Designs to re-run at a later end time (seed §9.4.6: those with LYLC < 12 years at 40 km/h).

    Parameters
    ----------
    losses : pandas.DataFrame
        Losses of the study.
    speed_kph : float
        Speed of the check (seed: 40 km/h, end time 200 -> 260 ms).
    lylc_below : float, optional
        Take every design with LYLC below this (years), the seed's rule; default: the
        ``n_best`` designs of lowest LYLC.
    n_best : int
        Number of best designs when ``lylc_below`` is not given (seed: 9).

    Returns
    -------
    pandas.Index
        Design ids, best first.
    """
    sel = per_design(losses, speed_kph, ("LYLC",)).sort_values("LYLC", kind="stable")
    if lylc_below is not None:
        return sel.index[sel["LYLC"] < float(lylc_below)]
    if isinstance(n_best, bool) or not isinstance(n_best, (int, np.integer)) or n_best < 1:
        raise InputError("n_best", n_best, "an integer >= 1")
    return sel.index[: int(n_best)]


def end_time_check(
    losses: pd.DataFrame,
    extra: pd.DataFrame,
    base_end_time_s: float,
    metrics: Iterable[str] = ("LYLC", "LYLF", "LYLD"),
) -> pd.DataFrame:
    """Losses at the study's end time against re-runs at another end time (seed Table 9.10).

    Parameters
    ----------
    losses : pandas.DataFrame
        The study's losses (at ``base_end_time_s``).
    extra : pandas.DataFrame
        The re-runs, scored the same way: ``design_id, speed_kph, end_time_s`` and the loss
        columns with ``_se``. Only runs that were actually made may be passed -- the report says
        "not run" when there are none.
    base_end_time_s : float
        End time of the study's runs at that speed (s).

    Returns
    -------
    pandas.DataFrame
        One row per re-run and an ``average`` row per (speed, end time): ``design_id, speed_kph,
        base_end_time_s, end_time_s`` and for each metric ``<m>_base, <m>_base_se, <m>_extra,
        <m>_extra_se, <m>_diff, <m>_diff_se`` (diff SE: triangle bound ``se_base + se_extra``;
        for the average, the mean of the bounds).
    """
    metrics = tuple(metrics)
    _check_losses(losses, metrics)
    _check_losses(extra, metrics, field="extra")
    _need_columns(extra, ["end_time_s"], "extra")
    if not np.isfinite(base_end_time_s) or base_end_time_s <= 0:
        raise InputError("base_end_time_s", base_end_time_s, "a positive time in s")
    base = losses.set_index(["design_id", "speed_kph"])
    rows = []
    for _, r in extra.iterrows():
        key = (r["design_id"], float(r["speed_kph"]))
        if key not in base.index:
            raise InputError("extra design_id/speed_kph", key, "a run of the study with an ok result")
        b = base.loc[key]
        row = dict(design_id=r["design_id"], speed_kph=key[1], base_end_time_s=float(base_end_time_s),
                   end_time_s=float(r["end_time_s"]))
        for m in metrics:
            row.update({
                f"{m}_base": float(b[m]), f"{m}_base_se": float(b[f"{m}_se"]),
                f"{m}_extra": float(r[m]), f"{m}_extra_se": float(r[f"{m}_se"]),
                f"{m}_diff": float(r[m]) - float(b[m]),
                f"{m}_diff_se": float(r[f"{m}_se"]) + float(b[f"{m}_se"]),
            })
        rows.append(row)
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    avgs = []
    for (speed, t), sub in table.groupby(["speed_kph", "end_time_s"], sort=True):
        avg = dict(design_id="average", speed_kph=speed, base_end_time_s=float(base_end_time_s), end_time_s=t)
        for c in table.columns:
            if c not in avg:
                avg[c] = float(sub[c].mean())
        avgs.append(avg)
    return pd.concat([table, pd.DataFrame(avgs)], ignore_index=True)
