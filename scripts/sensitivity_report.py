"""Regenerate ``docs/validation/sensitivity.md``: Sobol' indices of the losses and key metrics.

Usage (the full run; about 10 minutes on 2 cores with 2 workers at the measured run cost)::

    python scripts/sensitivity_report.py [--n 16] [--doe 250] [--doe-study PATH] [--workers 2]
        [--seed 0] [--samples 50000] [--resamples 100] [--surrogate-n 4096]
        [--end-time 25=0.25,40=0.2] [--simulator mujoco|synthetic] [--max-runs K]
        [--work out/sensitivity_report] [--page docs/validation/sensitivity.md]
        [--figures docs/validation/figures]

Issue #7, "Global sensitivity", over the 21 normalized design variables of seed Table 9.1
(:func:`pedsafe.sensitivity.design_problem`), in order:

1. **Direct** Sobol' on the simulator: one Saltelli sample of ``--n`` base rows
   (:func:`pedsafe.sensitivity.sample`, N (D + 2) = 23 N rows, first-order and total indices, no
   second order), each row run at 25 and 40 km/h as a resumable study
   (:class:`pedsafe.sensitivity.StudyEvaluator`). Outputs: LYLC, LYLF and LYLD exposure-weighted
   25 : 40 km/h = 4 : 1 (``pedsafe.study.analysis.EXPOSURE_WEIGHTS``, seed §9.3, normalized
   weights) and, at 40 km/h, LYLC and the key metrics (HIC15, UBrIC_CSDM, femur / tibia maximum
   bending moment, knee bending angle). Indices with bootstrap intervals
   (:func:`pedsafe.sensitivity.analyze`); a base row with a failed run (or a missing metric) is
   dropped whole (its A, A_B^(i) and B rows), which Saltelli's estimators allow (they are means
   over base rows), and the page counts the rows dropped.
2. **Surrogate**: a DOE study (``--doe`` Latin hypercube designs at both speeds, or
   an existing study given by ``--doe-study``), a ridge quadratic response surface per output with
   nested 5-fold CV (:func:`pedsafe.sensitivity.fit_surrogate`); Sobol' on it
   (:func:`pedsafe.sensitivity.surrogate_sobol`, ``--surrogate-n`` base rows) only for the outputs
   whose CV R^2 reaches :data:`pedsafe.sensitivity.MIN_CV_R2`; the others are listed as refused
   with their R^2. The surrogate is also checked on the direct rows (designs it never saw).
3. **Comparison** with the stepwise regression of #5 (:func:`pedsafe.study.regression.stepwise_lm`,
   MATLAB ``stepwiselm`` defaults) of each output on the same DOE
   (:func:`pedsafe.sensitivity.compare_with_regression`), plus the regression's standardized
   slope at the centre of the box.
4. The page, three figures, wall time and evaluation counts per part.

Resumable: every study lives under ``--work`` (git-ignored); run the same command again after an
interruption and it continues (finished runs are answered from the ledgers). ``--max-runs K``
stops after K new simulator runs (a partial call, no page), so the full run can be done in
slices. Wall times are summed over invocations (``--work/timings.json``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

from pedsafe import __version__
from pedsafe.cli.study import parse_end_times
from pedsafe.errors import InputError
from pedsafe.sensitivity import (
    CONF_LEVEL,
    DEFAULT_FOLDS,
    INFLUENTIAL_ST,
    MIN_CV_R2,
    SURROGATE_N_BASE,
    SobolResult,
    SobolSample,
    StudyEvaluator,
    design_problem,
)
from pedsafe.sensitivity.blockwise import (
    KEY_METRICS,
    LOSSES,
    METRIC_SPEED_KPH,
    OUTPUT_UNITS,
    OUTPUTS,
    blockwise_analyze,
    direct_outputs,
    direct_sample,
    doe_outputs,
    needed_n,
)
from pedsafe.sensitivity.crosscheck import (
    agreement,
    comparisons,
    external_check,
    fit_surrogates,
    regressions,
    surrogate_indices,
)
from pedsafe.study import LocalExecutor, open_study, run_study
from pedsafe.study.analysis import EXPOSURE_WEIGHTS, variable_symbols
from pedsafe.study.run import DEFAULT_END_TIMES_S
from pedsafe.study.store import simulator_provenance
from pedsafe.study.timings import add_timing, git_commit, load_timings, total

ROOT = Path(__file__).resolve().parents[1]

#: Defaults of the full run, sized for about 10 min on 2 cores with 2 workers. Measured on the
#: shared 2-core development machine (load ~3 from other work) with ``--n 2 --doe 10`` at the
#: seed's end times: 112 MuJoCo runs in 56.7 s, 0.41-0.45 s of wall time per run with 2 workers
#: once the pool is up (0.61 s in the first study, which pays the worker start-up), scoring at
#: 50,000 samples included (~2 % of it). N = 16 gives 2 x 16 x 23 = 736 direct runs and the
#: seed's 250-design DOE 500 more: 1,236 runs, ~9 min, plus < 1 min of analysis.
DEFAULT_N = 16
#: The seed's DOE size (§9.2, 250 designs); the quadratic surface has 253 coefficients.
DEFAULT_DOE = 250
DEFAULT_WORKERS = 2
#: Interval half-widths the page states the base sample size for (the CI scales as 1/sqrt(N)).
TARGET_HALF_WIDTHS = (0.1, 0.05)
#: SALib's first-order estimates can be negative at small N (sampling error); they are shown as
#: they are, with the y axis of the index plots cut at this floor.
_PLOT_FLOOR = -0.2
#: Indices lie in [0, 1]; intervals reaching beyond this are cut in the plots (the tables give them).
_PLOT_CEILING = 1.5
_CV_COLUMNS = ["output", "degree", "terms", "n", "folds", "cv_r2", "cv_rmse", "ridge"]




def _done_runs(path: Path) -> int:
    if not (path / "study.json").is_file():
        return 0
    st = open_study(path)
    try:
        return st.counts()["done"]
    finally:
        st.close()


def failures(path: Path) -> tuple[int, int, str]:
    """``(runs done, runs failed, most common failure reason)`` of a study."""
    st = open_study(path)
    try:
        runs = st.runs()
    finally:
        st.close()
    bad = runs[runs["status"] != "ok"]
    reason = str(bad["reason"].value_counts().index[0]) if len(bad) else ""
    return len(runs), len(bad), reason


def _complete(path: Path) -> bool:
    if not (path / "study.json").is_file():
        return False
    st = open_study(path)
    try:
        c = st.counts()
        return c["done"] == c["total"] and c["scored"] == c["ok"]
    finally:
        st.close()


# ---------------------------------------------------------------------------------------------
# 1. direct Sobol' on the simulator


def _direct_path(work: Path, speed: float) -> Path:
    return work / f"direct_{speed:g}kph"


def run_direct(work: Path, args, smp: SobolSample, executor, budget: list[int]) -> dict[float, pd.DataFrame]:
    """Step 1a: every Saltelli row at every speed (resumable studies). ``budget`` is the list
    ``[runs left]`` of ``--max-runs`` (None: unlimited), decremented in place."""
    out = {}
    for speed in sorted(args.end_times):
        path = _direct_path(work, speed)
        outputs = LOSSES + (KEY_METRICS if speed == METRIC_SPEED_KPH else ())
        before = _done_runs(path)
        t = time.perf_counter()
        ev = StudyEvaluator(str(path), simulator=args.simulator, speed_kph=speed, end_time_s=args.end_times[speed],
                            seed=args.seed, loss_samples=args.samples, executor=executor, outputs=outputs,
                            max_runs=budget[0])  # fmt: skip
        y = ev(smp.x)
        new = _done_runs(path) - before
        add_timing(work, f"direct_{speed:g}kph", {"wall_s": time.perf_counter() - t, "new_runs": new})
        if budget[0] is not None:
            budget[0] = max(budget[0] - new, 0)
        out[speed] = y
    return out


# ---------------------------------------------------------------------------------------------
# 2. DOE and surrogate


def run_doe(work: Path, args, executor, budget: list[int]) -> Path:
    """Step 2a: the DOE study of #5 (resumable), or the study given by ``--doe-study``."""
    if args.doe_study is not None:
        return args.doe_study
    path = work / "doe"
    before = _done_runs(path)
    t = time.perf_counter()
    run_study(path, designs=args.doe, speeds_kph=tuple(sorted(args.end_times)), end_times_s=args.end_times,
              seed=args.seed, simulator=args.simulator, loss_samples=args.samples, executor=executor,
              max_runs=budget[0])  # fmt: skip
    new = _done_runs(path) - before
    add_timing(work, "doe", {"wall_s": time.perf_counter() - t, "new_runs": new})
    if budget[0] is not None:
        budget[0] = max(budget[0] - new, 0)
    return path


# ---------------------------------------------------------------------------------------------
# figures


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig


def _short(names) -> list[str]:
    sym = variable_symbols()
    return [sym.get(n, n) for n in names]


def indices_figure(result: SobolResult, title: str, simulator: str):
    """S1 and ST with their intervals, one panel per output, variables v1..v21."""
    outs = list(result.outputs)
    ncol = 3
    nrow = max(1, math.ceil(len(outs) / ncol))
    fig = _figure(12.0, 2.6 * nrow + 0.6)
    names = list(design_problem().free)
    x = np.arange(len(names))
    for k, out in enumerate(outs):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        t = result.table(out).reindex(names)
        ax.bar(x - 0.2, t["S1"], 0.4, yerr=t["S1_conf"], color="tab:blue", ecolor="0.4", capsize=1.5, label="S1")
        ax.bar(x + 0.2, t["ST"], 0.4, yerr=t["ST_conf"], color="tab:orange", ecolor="0.4", capsize=1.5, label="ST")
        ax.axhline(INFLUENTIAL_ST, color="0.5", lw=0.7, ls="--")
        hi = (t[["S1", "ST"]].to_numpy() + t[["S1_conf", "ST_conf"]].to_numpy()).ravel()
        lo = (t["S1"] - t["S1_conf"]).to_numpy()
        if np.isfinite(hi).any():
            ax.set_ylim(max(_PLOT_FLOOR, float(np.nanmin(lo)) - 0.05), min(max(1.05, float(np.nanmax(hi)) + 0.05), _PLOT_CEILING))
        else:
            ax.text(0.5, 0.5, "constant output: no indices", transform=ax.transAxes, ha="center", fontsize=8)
        ax.set_xticks(x, _short(names), rotation=90, fontsize=6)
        ax.set_title(out, fontsize=9)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle(title + ("  [TEST DOUBLE simulator]" if simulator == "synthetic" else ""), fontsize=10)
    fig.tight_layout()
    return fig


def cv_figure(cv: pd.DataFrame, ext: pd.DataFrame, simulator: str):
    """Nested-CV R^2 per output and R^2 on the direct rows, with the acceptance threshold."""
    fig = _figure(8.0, 3.6)
    ax = fig.add_subplot()
    x = np.arange(len(cv))
    ax.bar(x - 0.2, cv["cv_r2"], 0.4, color="tab:blue", label="nested 5-fold CV R^2 (DOE)")
    e = ext.set_index("output").reindex(cv["output"])["r2"]
    ax.bar(x + 0.2, e, 0.4, color="tab:green", label="R^2 on the direct Saltelli rows (unseen designs)")
    ax.axhline(MIN_CV_R2, color="tab:red", ls="--", label=f"acceptance threshold {MIN_CV_R2:g}")
    ax.set_xticks(x, list(cv["output"]), rotation=30, ha="right", fontsize=7)
    low = np.r_[cv["cv_r2"].to_numpy(float), e.to_numpy(float), 0.0]
    ax.set_ylim(max(-0.5, min(0.0, float(np.nanmin(low)) - 0.05)), 1.0)
    ax.set_ylabel("R^2")
    ax.set_title("Quadratic surrogate: cross-validated error" + ("  [TEST DOUBLE]" if simulator == "synthetic" else ""), fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def comparison_figure(cmps: dict[str, pd.DataFrame], simulator: str):
    """Direct Sobol' ST (± interval) vs the regression polynomial's ST, one panel per output."""
    outs = list(cmps)
    ncol = 3
    nrow = max(1, math.ceil(len(outs) / ncol))
    fig = _figure(11.0, 3.0 * nrow + 0.6)
    for k, out in enumerate(outs):
        c = cmps[out]
        ax = fig.add_subplot(nrow, ncol, k + 1)
        inm = c["regression_influential"].to_numpy()
        ax.errorbar(c["regression_ST"][inm], c["ST"][inm], yerr=c["ST_conf"][inm], fmt="o", ms=3, color="tab:red",
                    label="in the stepwise model")  # fmt: skip
        ax.errorbar(c["regression_ST"][~inm], c["ST"][~inm], yerr=c["ST_conf"][~inm], fmt="o", ms=3, color="0.5",
                    label="not in the model")  # fmt: skip
        for v in c.index[: 3]:
            ax.annotate(variable_symbols().get(v, v), (c.loc[v, "regression_ST"], c.loc[v, "ST"]), fontsize=6)
        ax.plot([0, 1], [0, 1], color="0.7", lw=0.7)
        ax.set_title(out, fontsize=9)
        ax.set_xlabel("regression ST (closed form)", fontsize=7)
        ax.set_ylabel("direct Sobol' ST", fontsize=7)
        if k == 0:
            ax.legend(fontsize=6)
    fig.suptitle("Direct Sobol' vs stepwise regression of #5" + ("  [TEST DOUBLE simulator]" if simulator == "synthetic" else ""), fontsize=10)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# the page


def _rel(path: Path, page: Path) -> str:
    return os.path.relpath(path, page.parent)


def _f(v, digits: int = 3) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def _g(v) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.4g}"


def _wide(result: SobolResult, key: str) -> list[str]:
    """A variables x outputs table of ``key`` ± its interval."""
    outs = list(result.outputs)
    if not outs:
        return ["(no output has indices)"]
    names = list(design_problem().free)
    sym = variable_symbols()
    lines = ["| variable | " + " | ".join(outs) + " |", "| --- |" + " --- |" * len(outs)]
    tables = {o: result.table(o) for o in outs}
    for n in names:
        cells = []
        for o in outs:
            t = tables[o]
            val, conf = t.loc[n, key], t.loc[n, f"{key}_conf"]
            mark = "**" if key == "ST" and val - conf > INFLUENTIAL_ST else ""
            cells.append(f"{mark}{_f(val, 2)} ± {_f(conf, 2)}{mark}")
        lines.append(f"| {sym[n]} {n} | " + " | ".join(cells) + " |")
    return lines


def _comparison_table(output: str, cmp: pd.DataFrame, label: str) -> list[str]:
    """Per variable: S1, ST, Sobol' rank, the regression's terms, ST, rank, standardized slope."""
    sym = variable_symbols()
    lines = [f"Per variable, {output} ({label} Sobol' indices), sorted by Sobol' rank:", "",
             "| variable | S1 | ST ± half-width | Sobol' rank | regression terms | regression ST | regression rank | standardized slope | agree |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for v, r in cmp.iterrows():
        rank = str(r["regression_rank"]) if r["regression_influential"] else "-"
        lines.append(f"| {sym[v]} {v} | {_f(r['S1'], 2)} | {_f(r['ST'], 2)} ± {_f(r['ST_conf'], 2)} | {r['sobol_rank']} | "
                     f"{r['regression_terms'] or '-'} | {_f(r['regression_ST'], 3)} | {rank} | {_f(r['regression_slope_std'], 3)} | "
                     f"{'yes' if r['agree'] else 'no'} |")
    return [*lines, ""]


def write_page(page: Path, work: Path, args, parts: dict, figures: dict, command: str) -> str:
    """The markdown of ``sensitivity.md`` (also written to ``page``)."""
    smp, direct, kept = parts["sample"], parts["direct"], parts["kept"]
    sur, cv, ext = parts["surrogate"], parts["cv"], parts["external"]
    sres, accepted, refused = parts["surrogate_result"], parts["accepted"], parts["refused"]
    regs, cmps, cmps_sur = parts["regressions"], parts["comparisons"], parts["comparisons_surrogate"]
    d = len(smp.problem.free)
    lines = [
        "# Global sensitivity: Sobol' indices of the losses and key metrics",
        "",
        f"Generated by `{command}` on {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} "
        f"(pedsafe {__version__}, commit {git_commit(ROOT)}, {os.cpu_count()} CPUs, {args.workers} workers). "
        f"Do not edit by hand: rerun the script. Made with: {args.made_with}. Method and checks: "
        f"[docs/sensitivity.md]({_rel(ROOT / 'docs' / 'sensitivity.md', page)}).",
        "",
    ]
    if args.simulator == "synthetic":
        lines += ["**TEST DOUBLE simulator (`--simulator synthetic`): these numbers are not physics.**", ""]
    ends = ", ".join(f"{t:g} s at {v:g} km/h" for v, t in sorted(args.end_times.items()))
    wts = " : ".join(f"{w:g}" for w in EXPOSURE_WEIGHTS.values())
    lines += [
        "## Setup",
        "",
        f"- Problem: the {d} normalized design variables of seed Table 9.1 (`design_problem()`), independent "
        "and uniform on [0, 1]; simulator "
        + ("MuJoCo (`pedsafe.impact.simulate_run`)" if args.simulator == "mujoco" else f"`{args.simulator}`")
        + f", end times {ends}; losses by the study's Monte Carlo ({args.samples:,} virtual pedestrians per run, "
        f"seed {args.seed}, common random numbers).",
        f"- Outputs: LYLC, LYLF, LYLD exposure-weighted 25 : 40 km/h = {wts} (normalized weights, seed §9.3, "
        "`pedsafe.study.analysis.EXPOSURE_WEIGHTS`); at 40 km/h LYLC and the key metrics "
        + ", ".join(KEY_METRICS) + " (SI: "
        + "; ".join(f"{k} {v}" for k, v in OUTPUT_UNITS.items() if k in KEY_METRICS) + ").",
        f"- Direct route: one Saltelli sample (`pedsafe.sensitivity.sample`, scrambled Sobol' sequence), "
        f"N = {smp.n_base} base rows, N (D + 2) = {smp.n_rows} rows, each run at both speeds "
        f"({len(args.end_times) * smp.n_rows} runs); first-order (Saltelli 2010) and total (Jansen 1999) "
        f"indices, {args.resamples} bootstrap resamples, {CONF_LEVEL:.0%} intervals shown as ± half-width.",
        f"- Surrogate route: the DOE study of #5 ({'`' + str(args.doe_study) + '`' if args.doe_study else f'{args.doe} Latin hypercube designs'}, "
        f"both speeds), a ridge quadratic surface per output (253 coefficients), nested {DEFAULT_FOLDS}-fold CV; "
        f"Sobol' on it (N = {args.surrogate_n}) only where the CV R^2 >= {MIN_CV_R2:g} (`MIN_CV_R2`).",
        f"- Defaults of the script: `--n {DEFAULT_N} --doe {DEFAULT_DOE} --workers {DEFAULT_WORKERS} --seed 0 "
        f"--samples 50000 --resamples 100 --surrogate-n {SURROGATE_N_BASE}`, sized for about 10 minutes on 2 cores.",
        "",
        "## Wall time and evaluations per part",
        "",
        "| part | evaluations | simulator runs new (all calls) | wall (all calls) | failed runs |",
        "| --- | --- | --- | --- | --- |",
    ]
    fails = parts["failures"]
    for v in sorted(args.end_times):
        name = f"direct_{v:g}kph"
        lines.append(f"| direct Saltelli rows at {v:g} km/h | {smp.n_rows} simulator runs | {int(total(work, name, 'new_runs'))} "
                     f"| {total(work, name):.1f} s | {fails[name][1]} |")
    if args.doe_study is None:
        lines.append(f"| DOE (#5), {args.doe} designs x {len(args.end_times)} speeds | {args.doe * len(args.end_times)} simulator runs "
                     f"| {int(total(work, 'doe', 'new_runs'))} | {total(work, 'doe'):.1f} s | {fails['doe'][1]} |")
    else:
        lines.append(f"| DOE (#5) from `{args.doe_study}` | {len(parts['doe_u'])} designs (not run here) | 0 | 0 s | {fails['doe'][1]} |")
    t = parts["times"]
    lines += [
        f"| direct analysis (SALib, {len(direct.outputs)} outputs) | {smp.n_rows} rows per output | - | {t['direct_analysis']:.1f} s | - |",
        f"| surrogate fit + nested CV ({len(sur.outputs)} outputs) | {len(parts['doe_u'])} designs | - | {t['surrogate_fit']:.1f} s | - |",
        f"| Sobol' on the surrogate ({len(accepted)} accepted outputs) | "
        f"{(sres.n_evaluations if sres is not None else 0):,} surrogate evaluations per output | - | {t['surrogate_sobol']:.1f} s | - |",
        f"| stepwise regressions ({len(regs)} outputs) + comparison | {len(parts['doe_u'])} designs | - | {t['regression']:.1f} s | - |",
        "",
    ]
    for name, (done, bad, reason) in fails.items():
        if bad:
            lines += [f"Failed runs in {name}: {bad} of {done}; most common reason: `{reason[:200]}`.", ""]
    sim_wall = sum(total(work, n) for n in load_timings(work) if n.startswith("direct_") or n == "doe")
    sim_runs = sum(total(work, n, "new_runs") for n in load_timings(work) if n.startswith("direct_") or n == "doe")
    per_run = sim_wall / sim_runs if sim_runs else float("nan")
    lines += [f"Simulator parts: {int(sim_runs)} runs in {sim_wall:.1f} s ({_f(per_run, 3)} s of wall time per run, "
              f"scoring included, {args.workers} workers); analysis parts {sum(t.values()):.1f} s.", ""]

    # -- direct
    lines += ["## 1. Direct Sobol' indices on the simulator", ""]
    drop = {o: smp.n_base - k for o, k in kept.items() if k < smp.n_base}
    if drop:
        lines += ["Base rows dropped (a failed run or a missing metric in the block A, A_B^(i), B): "
                  + ", ".join(f"{o} {n} of {smp.n_base}" for o, n in drop.items())
                  + ". The indices of those outputs are over the base rows whose runs all succeeded.", ""]
    else:
        lines += [f"Every run of the {smp.n_rows} rows succeeded at both speeds; no base row dropped.", ""]
    missing = [o for o in OUTPUTS if o not in direct.outputs]
    if missing:
        lines += ["No indices (fewer than 2 complete base rows): " + ", ".join(missing) + ".", ""]
    if direct.constant_outputs:
        lines += ["Constant over the sample (indices undefined): " + ", ".join(direct.constant_outputs) + ".", ""]
    lines += [f"Total indices ST ± {CONF_LEVEL:.0%} half-width (bold: influential, ST - half-width > {INFLUENTIAL_ST:g}):", ""]
    lines += _wide(direct, "ST") + ["", "First-order indices S1 ± half-width:", ""] + _wide(direct, "S1") + [""]
    lines += [f"![Direct Sobol' indices]({_rel(figures['direct'], page)})", "",
              "S1 (blue) and ST (orange) with their bootstrap intervals; dashed: the influence threshold; "
              f"y axes cut at [{_PLOT_FLOOR:g}, {_PLOT_CEILING:g}].", ""]
    # CI statement
    lines += ["### How wide the intervals are", "",
              "| output | base rows | smallest ST | median ST half-width | largest ST half-width | largest S1 half-width | "
              + " | ".join(f"N for ±{h:g} (runs, est. time)" for h in TARGET_HALF_WIDTHS) + " |",
              "| --- | --- | --- | --- | --- | --- |" + " --- |" * len(TARGET_HALF_WIDTHS)]  # fmt: skip
    worst = 0.0
    for o in (o for o in direct.outputs if o not in direct.constant_outputs):
        tb = direct.table(o)
        hw = float(max(tb["ST_conf"].max(), tb["S1_conf"].max()))
        worst = max(worst, hw)
        cells = []
        for h in TARGET_HALF_WIDTHS:
            n = needed_n(hw, kept[o], h)
            runs = n * (d + 2) * len(args.end_times)
            est = runs * per_run / 3600.0 if np.isfinite(per_run) else float("nan")
            cells.append(f"{n:,} ({runs:,} runs, {_f(est, 1)} h)")
        lines.append(f"| {o} | {kept[o]} | {_f(float(tb['ST'].min()), 2)} | {_f(float(tb['ST_conf'].median()), 2)} | "
                     f"{_f(float(tb['ST_conf'].max()), 2)} | "
                     f"{_f(float(tb['S1_conf'].max()), 2)} | " + " | ".join(cells) + " |")
    lines += ["",
              f"**At N = {smp.n_base} the intervals are wide** (largest half-width {worst:.2f} on indices that lie in "
              "[0, 1]): the direct indices separate at most the few dominant variables from the rest and do not rank "
              "the others. The half-width shrinks as 1/sqrt(N); the table gives the N (a power of 2) at which the "
              "largest half-width of each output would reach ±0.1 and ±0.05, with the runs it takes at both speeds "
              f"and the time at this run's measured cost ({_f(per_run, 3)} s per run with {args.workers} workers). "
              "That is why the surrogate route below exists.",
              "",
              "*Smallest ST*: run-to-run scatter that no design variable explains (the test double's scatter, or a "
              "response rough on the scale of the sample) enters Jansen's estimator as an interaction with every "
              "variable: with y = f(u) + e, E[(y_A - y_AB)^2] / 2 = V_Ti + s^2, so every ST is raised to at least "
              "about s^2 / (V + s^2). The smallest ST of an output is thus a rough upper estimate of that share; where "
              "it is large, many variables pass the influence rule only through it.", ""]

    # -- surrogate
    lines += ["## 2. Surrogate route: quadratic response surface on the DOE", "",
              f"{sur.description}. Nested {DEFAULT_FOLDS}-fold CV (penalty re-chosen inside each training fold); "
              "R^2 and RMSE over the pooled held-out predictions, in the output's units. Also shown: the surrogate's "
              "error on the direct Saltelli rows, designs it was not fitted to (an independent check).", "",
              "| output | designs | CV R^2 | CV RMSE | R^2 on direct rows (n) | RMSE on direct rows | ridge | verdict |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    exti = ext.set_index("output")
    for _, r in cv.iterrows():
        o = r["output"]
        verdict = "accepted" if o in accepted else f"**refused** (CV R^2 {r['cv_r2']:.3f} < {MIN_CV_R2:g})"
        lines.append(f"| {o} | {int(r['n'])} | {_f(r['cv_r2'])} | {_g(r['cv_rmse'])} | {_f(exti.loc[o, 'r2'])} "
                     f"({int(exti.loc[o, 'n'])}) | {_g(exti.loc[o, 'rmse'])} | {r['ridge']:.3g} | {verdict} |")
    unfitted = [o for o in parts["doe_y"].columns if o not in sur.outputs]
    if unfitted:
        lines += ["", "No surrogate (fewer than " f"{2 * DEFAULT_FOLDS} DOE designs with a finite value, or constant over "
                  "them): " + ", ".join(unfitted) + "."]
    lines += ["", f"![Surrogate CV error]({_rel(figures['cv'], page)})", ""]
    if refused:
        lines += [f"Refused ({len(refused)} of {len(sur.outputs)} outputs): "
                  + ", ".join(f"{k} (CV R^2 {v:.3f})" for k, v in refused.items())
                  + f". Below {MIN_CV_R2:g} the surface explains too little of the output's variance over the box for "
                  "its Sobol' indices to describe the model rather than the surface (`SurrogateRejectedError`); "
                  "they are not computed. The direct indices above stand for these outputs.", ""]
    if sres is not None:
        lines += [f"Sobol' indices of the accepted surrogates (N = {sres.n_base}, {sres.n_evaluations:,} evaluations "
                  "per output; the intervals cover the Sobol' sampling error only, not the surrogate's error). "
                  "Total indices ST ± half-width:", ""]
        lines += _wide(sres, "ST") + ["", "First-order S1 ± half-width:", ""] + _wide(sres, "S1") + [""]
        skip = set(sres.constant_outputs) | set(direct.constant_outputs)
        if sres.constant_outputs:
            lines += ["Constant on the surrogate (indices undefined): " + ", ".join(sres.constant_outputs) + ".", ""]
        both = [o for o in sres.outputs if o in direct.outputs and o not in skip]
        if both:
            lines += ["Surrogate vs direct (same outputs): variables whose direct ST interval covers the surrogate ST:", ""]
            for o in both:
                a, b = sres.table(o), direct.table(o).reindex(sres.table(o).index)
                cover = int(((a["ST"] - b["ST"]).abs() <= b["ST_conf"]).sum())
                lines.append(f"- {o}: {cover} of {len(a)}; top variable surrogate {a['ST'].idxmax()}, direct {b['ST'].idxmax()}.")
            lines.append("")
    else:
        lines += ["No surrogate passed the threshold, so no surrogate Sobol' indices are reported.", ""]

    # -- regression
    lines += ["## 3. Comparison with the stepwise regression of #5", "",
              "Stepwise regression of each output on the same DOE designs (`pedsafe.study.regression.stepwise_lm`, "
              "MATLAB `stepwiselm` defaults: constant start, upper model all linear terms and two-way products of "
              "v1..v21, PEnter 0.05, PRemove 0.10; the study report fits LYLC per speed, Tables 9.4 / 9.5). "
              "`compare_with_regression` sets the direct Sobol' indices beside the regression: its terms, the total "
              "index of the fitted regression polynomial itself (closed form on uniform inputs, so both are on the "
              "variance scale), whether the variable is in the model; and the standardized slope at the centre of "
              "the box, b_i sd(u_i) / sd(y) with b_i = a_i + (1/2) sum_j A_ij. A variable *agrees* when both call it "
              f"influential (Sobol': ST - half-width > {INFLUENTIAL_ST:g}; regression: in the model) or neither does.", "",
              "| output | model terms | R^2 (in sample) | Sobol'-influential | in the regression | both | agree (of 21) | Spearman(ST, regression ST) | top Sobol' / regression |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    summaries = {}
    for o, c in cmps.items():
        reg = regs[o][0]
        a = agreement(c)
        summaries[o] = a
        lines.append(f"| {o} | {len(reg.terms)} | {reg.r_squared:.3f} | {', '.join(_short(a.sobol)) or 'none'} | "
                     f"{', '.join(_short(a.regression)) or 'none'} | {', '.join(_short(a.both)) or 'none'} | "
                     f"{a.agree} | {_f(a.spearman, 2)} | {_short([a.top_sobol])[0]} / {_short([a.top_regression])[0]} |")
    lines += ["", f"![Direct Sobol' vs regression]({_rel(figures['comparison'], page)})", ""]
    lead = OUTPUTS[0]
    for o, c, label in ((lead, cmps.get(lead), "direct"), (lead, cmps_sur.get(lead), "surrogate")):
        if c is not None:
            lines += _comparison_table(o, c, label)
    lines += ["Where they agree (generated from the tables; every output's per-variable table is in the appendix):", ""]
    for o, a in summaries.items():
        same_top = a.top_sobol == a.top_regression
        lines.append(f"- {o}: {a.agree} of {a.n} variables agree ({len(a.both)} influential by both, "
                     f"{a.neither} by neither); the two methods "
                     + ("name the same most important variable" if same_top else "name different most important variables")
                     + f" ({_short([a.top_sobol])[0]} / {_short([a.top_regression])[0]}); influential by both: "
                     + (", ".join(_short(a.both)) or "none") + "; Sobol' only: "
                     + (", ".join(_short([v for v in a.sobol if v not in a.both])) or "none") + "; regression only: "
                     + (", ".join(_short([v for v in a.regression if v not in a.both])) or "none") + ".")
    if cmps_sur:
        lines += ["", "With the accepted surrogates' indices instead of the direct ones:", ""]
        for o, c in cmps_sur.items():
            a = agreement(c)
            lines.append(f"- {o}: {a.agree} of {a.n} agree, Spearman {_f(a.spearman, 2)}, influential by both: "
                         + (", ".join(_short(a.both)) or "none") + ".")
    others = [(o, c, "direct") for o, c in cmps.items() if o != lead] + [(o, c, "surrogate") for o, c in cmps_sur.items() if o != lead]
    if others:
        lines += ["", "## Appendix: per-variable comparison of the other outputs", ""]
        for o, c, label in others:
            lines += _comparison_table(o, c, label)
    lines += ["",
              "## Reading the result", "",
              "- Disagreement is expected where the direct intervals are wide: a variable whose ST interval straddles "
              f"{INFLUENTIAL_ST:g} is called non-influential by the Sobol' rule however large its estimate; and the "
              "stepwise regression with PEnter 0.05 over 231 candidate terms admits some terms by chance.",
              "- The Sobol' indices are of the model as calibrated at the commit above (docs/validation/baseline.md); "
              "they describe this model's response over the Table 9.1 box, not pedestrians.",
              "- Monte Carlo noise of the losses (common random numbers, one sample of virtual pedestrians per run) "
              "is part of the output variance here; it counts as unexplained variance for the surrogate and adds a "
              "small spread to the Sobol' estimates.",
              ""]  # fmt: skip
    text = "\n".join(lines)
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text(text, encoding="utf-8")
    return text


# ---------------------------------------------------------------------------------------------


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=DEFAULT_N, help="direct Sobol' base samples N (a power of 2)")
    ap.add_argument("--doe", type=int, default=DEFAULT_DOE, help="DOE designs (study of #5)")
    ap.add_argument("--doe-study", type=Path, default=None, help="use this existing study (25 and 40 km/h) as the DOE")
    ap.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--samples", type=int, default=50_000, help="virtual pedestrians per run")
    ap.add_argument("--resamples", type=int, default=100, help="bootstrap resamples of the intervals")
    ap.add_argument("--surrogate-n", type=int, default=SURROGATE_N_BASE, help="base samples of Sobol' on the surrogate")
    ap.add_argument("--end-time", default="25=0.25,40=0.2", help="SPEED=SECONDS,... (seed §9.2)")
    ap.add_argument("--simulator", choices=("mujoco", "synthetic"), default="mujoco")
    ap.add_argument("--max-runs", type=int, default=None, help="stop after this many new simulator runs (partial call)")
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "sensitivity_report")
    ap.add_argument("--page", type=Path, default=ROOT / "docs" / "validation" / "sensitivity.md")
    ap.add_argument("--figures", type=Path, default=ROOT / "docs" / "validation" / "figures")
    args = ap.parse_args(argv)
    for name in ("n", "surrogate_n"):
        v = getattr(args, name)
        if v < 2 or v & (v - 1):
            raise InputError(f"--{name.replace('_', '-')}", v, "a power of 2 >= 2")
    for name, low in (("doe", 2 * DEFAULT_FOLDS), ("workers", 1), ("samples", 1), ("resamples", 10)):
        if getattr(args, name) < low:
            raise InputError(f"--{name}", getattr(args, name), f"an integer >= {low}")
    if args.max_runs is not None and args.max_runs < 0:
        raise InputError("--max-runs", args.max_runs, "an integer >= 0")
    if args.doe_study is not None and not (args.doe_study / "study.json").is_file():
        raise InputError("--doe-study", str(args.doe_study), "a study directory (with study.json)")
    args.end_times = dict(sorted(parse_end_times(args.end_time).items()))
    if set(args.end_times) != set(DEFAULT_END_TIMES_S):
        raise InputError("--end-time", args.end_time, "an end time for each of 25 and 40 km/h (the weighted speeds)")
    return args


def analyze(work: Path, args, smp: SobolSample, rng, per_speed: dict, doe: Path) -> dict:
    """Steps 1b-3 on finished studies: the numbers of the page (no simulator runs)."""
    times = {}
    t = time.perf_counter()
    y_direct = direct_outputs(per_speed)
    direct, kept = blockwise_analyze(smp, y_direct, seed=rng, num_resamples=args.resamples)
    times["direct_analysis"] = time.perf_counter() - t
    t = time.perf_counter()
    u, y = doe_outputs(doe, field="--doe-study")
    sur = fit_surrogates(u, y, args.seed)
    cv = sur.cv_table() if sur.outputs else pd.DataFrame(columns=_CV_COLUMNS)
    ext = external_check(sur, smp.x, y_direct)
    times["surrogate_fit"] = time.perf_counter() - t
    t = time.perf_counter()
    sres, accepted, refused = surrogate_indices(sur, args.surrogate_n, seed=np.random.default_rng(args.seed + 1),
                                                num_resamples=args.resamples)
    times["surrogate_sobol"] = time.perf_counter() - t
    t = time.perf_counter()
    regs = regressions(u, y)
    cmps = comparisons(direct, regs)
    cmps_sur = comparisons(sres, regs)
    times["regression"] = time.perf_counter() - t
    return {"sample": smp, "direct": direct, "kept": kept, "y_direct": y_direct, "doe_u": u, "doe_y": y,
            "surrogate": sur, "cv": cv, "external": ext, "surrogate_result": sres, "accepted": accepted,
            "refused": refused, "regressions": regs, "comparisons": cmps, "comparisons_surrogate": cmps_sur,
            "times": times}


def save_tables(work: Path, parts: dict) -> None:
    """The indices and comparisons as CSV under ``--work`` (for checks and reuse)."""
    parts["direct"].indices.to_csv(work / "direct_indices.csv", index=False)
    parts["y_direct"].to_csv(work / "direct_outputs.csv", index=False)
    parts["cv"].to_csv(work / "surrogate_cv.csv", index=False)
    parts["external"].to_csv(work / "surrogate_external.csv", index=False)
    if parts["surrogate_result"] is not None:
        parts["surrogate_result"].indices.to_csv(work / "surrogate_indices.csv", index=False)
    rows = [c.assign(output=o).reset_index() for o, c in parts["comparisons"].items()]
    if rows:
        pd.concat(rows, ignore_index=True).to_csv(work / "comparison.csv", index=False)


def main(argv=None) -> int:
    args = parse_args(argv)
    args.made_with = simulator_provenance(args.simulator).markdown()  # before anything is written
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    command = "python scripts/sensitivity_report.py " + " ".join(sys.argv[1:] if argv is None else argv)
    smp, rng = direct_sample(args.n, args.seed)
    budget = [args.max_runs]
    with LocalExecutor(args.workers, "processes") as ex:
        print(f"direct: N = {args.n}, {smp.n_rows} rows x {len(args.end_times)} speeds ...", flush=True)
        per_speed = run_direct(work, args, smp, ex, budget)
        print(f"DOE: {args.doe_study or f'{args.doe} designs x {len(args.end_times)} speeds'} ...", flush=True)
        doe = run_doe(work, args, ex, budget)
    if args.doe_study is not None and not _complete(doe):
        raise InputError("--doe-study", str(doe), "a complete study (every run done and every ok run scored)")
    studies = [_direct_path(work, v) for v in args.end_times] + [doe]
    if not all(_complete(p) for p in studies):
        print(f"partial: stopped at --max-runs {args.max_runs}; runs still pending (or unscored) in "
              f"{', '.join(str(p) for p in studies if not _complete(p))}. "
              "Run the same command again to continue; no page written.", flush=True)
        return 0
    parts = analyze(work, args, smp, rng, per_speed, doe)
    parts["failures"] = {f"direct_{v:g}kph": failures(_direct_path(work, v)) for v in sorted(args.end_times)}
    parts["failures"]["doe"] = failures(doe)
    save_tables(work, parts)
    args.figures.mkdir(parents=True, exist_ok=True)
    figures = {"direct": args.figures / "sensitivity_direct.png", "cv": args.figures / "sensitivity_surrogate_cv.png",
               "comparison": args.figures / "sensitivity_comparison.png"}
    indices_figure(parts["direct"], f"Direct Sobol' indices, N = {args.n} ({smp.n_rows} rows per speed)",
                   args.simulator).savefig(figures["direct"], dpi=110)  # fmt: skip
    cv_figure(parts["cv"], parts["external"], args.simulator).savefig(figures["cv"], dpi=110)
    comparison_figure(parts["comparisons"], args.simulator).savefig(figures["comparison"], dpi=110)
    write_page(args.page, work, args, parts, figures, command)
    print(f"wrote {args.page} and {', '.join(str(p) for p in figures.values())}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as exc:
        print(f"sensitivity_report: error: {exc}", file=sys.stderr)
        sys.exit(2)
