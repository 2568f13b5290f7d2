"""Regenerate ``docs/validation/optimization.md``: optimized front ends vs the best DOE design.

Usage (the full run; about 15 minutes on 2 cores with 2 workers at the measured run cost)::

    python scripts/optimize_report.py [--doe 100] [--budget 160] [--workers 2] [--seed 0]
        [--samples 50000] [--rescore-samples 200000] [--start doe|centre] [--pop-size N]
        [--end-time 25=0.25,40=0.2] [--simulator mujoco|synthetic] [--work out/optimize_report]
        [--page docs/validation/optimization.md] [--figures docs/validation/figures]

On the real problem of :mod:`pedsafe.optimize` (``pedsafe.impact.simulate_run`` at 25 and
40 km/h, exposure-weighted 4 : 1, seed §9.3), in order:

1. a DOE study (``pedsafe.study.run_study``: ``--doe`` Latin hypercube designs,
   both speeds, the seed's end times, loss seed ``--seed`` and ``--samples`` virtual pedestrians);
2. CMA-ES for the fatality-optimal (LYLF), disability-optimal (LYLD) and combined-optimal (LYLC)
   designs, and NSGA-II for the LYLF-vs-LYLD Pareto front, ``--budget`` design evaluations each
   (``pedsafe.optimize.run_optimization``; the same loss seed and samples as the study, so the
   optimizer's objective is the study's loss: common random numbers). CMA-ES starts at the best
   DOE design of its objective (``--start doe``, default) or at the centre of the box;
3. the final designs re-scored with ``--rescore-samples`` virtual pedestrians on the independent
   seed ``seed + 1``, each compared with the best DOE design of the same objective, re-simulated
   and re-scored on the same seed (``compare_study``): the verdict says whether the optimum beats
   it by more than the combined standard error, or that it does not;
4. the page, a Pareto plot and a convergence plot, with wall time and evaluation counts per run.

Resumable like a study: every run lives in its own directory under ``--work`` (the study's and
the optimization's ledgers); run the same command again after an interruption and it continues
(finished runs are answered from the ledgers). Wall times are summed over invocations
(``--work/timings.json``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from pedsafe import __version__
from pedsafe.cli.study import parse_end_times
from pedsafe.errors import InputError
from pedsafe.optimize import Algorithm, DesignProblem, Termination, run_optimization
from pedsafe.optimize.algorithms import DEFAULT_POP_SIZE
from pedsafe.optimize.run import doe_candidates
from pedsafe.optimize.warmstart import start_point, start_population
from pedsafe.study import LocalExecutor, run_study
from pedsafe.study.run import DEFAULT_END_TIMES_S
from pedsafe.study.store import simulator_provenance
from pedsafe.study.timings import add_timing, git_commit, total
from pedsafe.vehicle import design_space

ROOT = Path(__file__).resolve().parents[1]

#: Defaults of the full run, sized for about 15 min on 2 cores with 2 workers. Measured on the
#: shared 2-core development machine: `--doe 10 --budget 13` (184 MuJoCo runs at the seed's end
#: times, with re-scoring and the DOE comparisons) took 82 s, 0.45 s of wall time per run. The
#: defaults make 200 DOE runs + 2 x (3 x 170 + 160) optimization runs (CMA-ES stops at the first
#: generation past the budget: 1 + 13 x 13 = 170; NSGA-II 4 x 40 = 160) ~ 1540 runs ~ 12 min.
DEFAULT_DOE = 100
DEFAULT_BUDGET = 160
DEFAULT_WORKERS = 2
#: The four optimization runs: (directory, objective, algorithm).
RUNS = (("fatality", "LYLF", "cmaes"), ("disability", "LYLD", "cmaes"), ("combined", "LYLC", "cmaes"),
        ("pareto", "pareto", "nsga2"))
#: Metrics shown per optimum (the key metrics of the seed's chapter 9: HIC, UBrIC, femur / tibia moments, knee angle).
KEY_METRICS = ("HIC15", "UBrIC_MPS", "femur_moment_mid", "tibia_moment_mid", "knee_bending_angle")




# ---------------------------------------------------------------------------------------------
# the pieces


def run_doe(work: Path, args, executor) -> dict:
    """Step 1: the DOE study (resumable). Returns its summary dict."""
    t = time.perf_counter()
    s = run_study(work / "doe", designs=args.doe, speeds_kph=tuple(args.end_times), end_times_s=args.end_times,
                  seed=args.seed, simulator=args.simulator, loss_samples=args.samples, executor=executor)
    wall = time.perf_counter() - t
    add_timing(work, "doe", {"wall_s": wall, "new_runs": s.runs_this_call})
    return s.to_json_dict()


def run_one(work: Path, name: str, objective: str, algorithm: str, args, executor):
    """Step 2-3 for one run: optimize, re-score the optima, compare with the DOE (resumable)."""
    problem = DesignProblem(objective, speeds_kph=tuple(args.end_times), weights=args.weights)
    x0 = start_point(work / "doe", problem, args.simulator) if (algorithm == "cmaes" and args.start == "doe") else None
    initial = None
    if algorithm == "nsga2" and args.start == "doe":
        initial = start_population(work / "doe", problem, args.simulator, args.pop_size or DEFAULT_POP_SIZE)
    algo = Algorithm(algorithm, pop_size=args.pop_size, x0=x0, initial=initial)
    t = time.perf_counter()
    r = run_optimization(work / name, problem, algorithm=algo, termination=Termination(max_evaluations=args.budget),
                         seed=args.seed, simulator=args.simulator, end_times_s=args.end_times,
                         loss_samples=args.samples, rescore_samples=args.rescore_samples, executor=executor,
                         compare_study=work / "doe")  # fmt: skip
    wall = time.perf_counter() - t
    add_timing(work, name, {"wall_s": wall, "new_runs": r.new_runs, "cached_runs": r.cached_runs,
                             "n_evaluations": r.n_evaluations})  # fmt: skip
    return problem, algo, r


def _evaluations(path: Path):
    import pandas as pd

    return pd.read_csv(path / "evaluations.csv")


def pareto_plot(work: Path, results: dict, problem: DesignProblem, simulator: str):
    """LYLF vs LYLD (exposure-weighted): DOE designs, NSGA-II evaluations and non-dominated set,
    every optimum re-scored (±1 se) and the best DOE designs re-scored. A Figure (Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    doe = doe_candidates(work / "doe", problem, simulator)
    fig = Figure(figsize=(7.0, 5.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.scatter(doe.weighted["LYLF"], doe.weighted["LYLD"], s=12, marker="x", color="tab:gray",
               label=f"DOE designs (n = {len(doe.design_ids)})")
    ev = _evaluations(work / "pareto")
    ok = np.isfinite(ev["LYLF_weighted"]) & np.isfinite(ev["LYLD_weighted"])
    F = ev.loc[ok, ["LYLF_weighted", "LYLD_weighted"]].to_numpy(float)
    ax.scatter(F[:, 0], F[:, 1], s=8, alpha=0.35, color="tab:blue", label=f"NSGA-II evaluations (n = {len(F)})")
    if len(F):
        front = np.asarray(NonDominatedSorting().do(F, only_non_dominated_front=True))
        front = front[np.argsort(F[front, 0])]
        ax.plot(F[front, 0], F[front, 1], "-o", ms=3, color="tab:red", label="NSGA-II non-dominated set")
    colours = {"fatality": "tab:purple", "disability": "tab:green", "combined": "tab:orange", "pareto": "black"}
    markers = {"fatality_optimal": "s", "disability_optimal": "^", "combined_optimal": "*"}
    for name, res in results.items():
        colour = colours[name]
        for label, opt in res.optima.items():
            marker = markers[label]
            w = opt["weighted"]
            ax.errorbar(w["LYLF"]["mean"], w["LYLD"]["mean"], xerr=w["LYLF"]["se"], yerr=w["LYLD"]["se"],
                        fmt=marker, ms=8, color=colour, label=f"{name} run: {label.replace('_', ' ')} (re-scored)")
        for c in res.comparison:
            w = c["study_best_design"]["weighted"]
            ax.plot(w["LYLF"]["mean"], w["LYLD"]["mean"], "o", ms=11, mfc="none", color="tab:gray")
    ax.plot([], [], "o", ms=10, mfc="none", color="tab:gray", label="best DOE designs (re-scored)")
    ax.set_xlabel("LYLF, years (exposure-weighted 25 : 40 km/h = 4 : 1)")
    ax.set_ylabel("LYLD, years")
    ax.set_title("Optimized front ends vs the DOE" + ("  [TEST DOUBLE simulator]" if simulator == "synthetic" else ""))
    ax.legend(fontsize=6.5, loc="best")
    fig.tight_layout()
    return fig


def convergence_plot(work: Path, results: dict, problem: DesignProblem, simulator: str):
    """Best objective so far vs evaluation for the three CMA-ES runs, with the best DOE value
    (the study's own scoring: the same loss seed and samples, so the same objective)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    doe = doe_candidates(work / "doe", problem, simulator)
    fig = Figure(figsize=(9.0, 3.2))
    FigureCanvasAgg(fig)
    names = [n for n, obj, _ in RUNS if obj != "pareto" and n in results]
    for k, name in enumerate(names):
        obj = dict((n, o) for n, o, _ in RUNS)[name]
        ax = fig.add_subplot(1, len(names), k + 1)
        f = _evaluations(work / name)[f"F_{obj}"].to_numpy(float)
        f = np.where(np.isfinite(f), f, np.inf)
        ax.plot(np.arange(1, len(f) + 1), np.minimum.accumulate(f), color="tab:blue", label="best so far")
        ax.axhline(float(np.min(doe.weighted[obj])), color="tab:gray", ls="--", label="best DOE design")
        ax.set_title(f"{obj} (CMA-ES)", fontsize=9)
        ax.set_xlabel("evaluation")
        if k == 0:
            ax.set_ylabel("objective, years (optimization scoring)")
            ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------
# the page


def _pm(d: dict, digits: int = 3) -> str:
    return f"{d['mean']:.{digits}f} ± {d['se']:.{digits}f}"


def _rel(path: Path, page: Path) -> str:
    return os.path.relpath(path, page.parent)


def write_page(page: Path, work: Path, args, doe_summary: dict, runs: dict, figures: dict, command: str) -> str:
    """The markdown of ``optimization.md`` (also written to ``page``)."""
    sp = design_space()
    lines = [
        "# Optimized front ends vs the DOE",
        "",
        f"Generated by `{command}` on {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} "
        f"(pedsafe {__version__}, commit {git_commit(ROOT)}, {os.cpu_count()} CPUs, {args.workers} workers). "
        f"Do not edit by hand: rerun the script. Made with: {args.made_with}.",
        "",
    ]
    if args.simulator == "synthetic":
        lines += ["**TEST DOUBLE simulator (`--simulator synthetic`): these numbers are not physics.**", ""]
    speeds = " and ".join(f"{v:g}" for v in args.end_times)
    ends = ", ".join(f"{t:g} s at {v:g} km/h" for v, t in args.end_times.items())
    lines += [
        "## Setup",
        "",
        f"- Problem: `pedsafe.optimize.DesignProblem` over the 21 normalized variables of seed Table 9.1, "
        f"simulated with `{args.simulator}`{' (`pedsafe.impact.simulate_run`)' if args.simulator == 'mujoco' else ''} "
        f"at {speeds} km/h (end times {ends}), losses exposure-weighted "
        + ":".join(f"{w:g}" for w in args.weights) + " (seed §9.3).",
        f"- DOE: a study (`pedsafe study run`), {args.doe} Latin hypercube designs, seed {args.seed}, "
        f"{args.samples:,} virtual pedestrians per run.",
        "- Optimizations: CMA-ES (pymoo) for LYLF, LYLD and LYLC, started at "
        + ("the best DOE design of the same objective" if args.start == "doe" else "the centre of the box")
        + ", sigma 0.2; NSGA-II for LYLF vs LYLD"
        + (", its first population the DOE designs first in non-dominated order of (LYLF, LYLD) (their runs "
           "come from the ledger)" if args.start == "doe" else ", its first population random")
        + f"; population {args.pop_size or 'pymoo default (CMA-ES 4 + 3 ln 21 = 13, NSGA-II 40)'}; "
        f"budget {args.budget} design evaluations each (checked after each generation, so a run may exceed it by "
        "up to one population). Scored with the study's loss seed and samples (common random numbers: the "
        "optimizer's objective of a DOE design is the study's loss of it).",
        f"- Final designs re-scored with {args.rescore_samples:,} virtual pedestrians on the independent seed "
        f"{args.seed + 1}; each compared with the best DOE design of the same objective (by the study's scoring), "
        "re-simulated and re-scored on the same seed. Exposure-weighted se = sum_s w_s se_s (an upper bound); "
        "combined se of a difference = sqrt(se_opt² + se_DOE²) (conservative: common random numbers correlate the two "
        "positively).",
        f"- Defaults of the script: `--doe {DEFAULT_DOE} --budget {DEFAULT_BUDGET} --workers {DEFAULT_WORKERS} --seed 0 "
        "--samples 50000 --rescore-samples 200000 --start doe`, sized for about 15 minutes on 2 cores.",
        "",
        "## Runs: wall time and evaluations",
        "",
        "| run | algorithm | design evaluations (generations) | simulator runs new / from ledger (last call) | wall (all calls) |",
        "| --- | --- | --- | --- | --- |",
        f"| DOE | Latin hypercube | {args.doe} | {doe_summary['runs_total']} ({doe_summary['runs_failed']} failed) | "
        f"{total(work, 'doe'):.1f} s |",
    ]
    for name, (problem, algo, r) in runs.items():
        lines.append(f"| {name} ({problem.objective}) | {algo.name} | {r.n_evaluations} ({r.n_generations}) | "
                     f"{r.new_runs} / {r.cached_runs} | {total(work, name):.1f} s |")
    wall = total(work, "doe") + sum(total(work, n) for n in runs)
    lines += ["", f"Total wall time {wall:.1f} s ({wall / 60:.1f} min). Each run's wall time includes re-scoring its "
              "optima and re-simulating the DOE designs it is compared with.", ""]
    lines += ["## Do the optima beat the best DOE design?", "",
              "| run | optimum | objective | optimum (re-scored, y) | best DOE design (re-scored, y) | difference (y) | combined se (y) | beats DOE by > se |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    verdicts = []
    for name, (_, _, r) in runs.items():
        for c in r.comparison:
            lines.append(f"| {name} | {c['optimum'].replace('_', ' ')} | {c['objective']} | {_pm(c['optimum_loss'])} "
                         f"| #{c['study_design_id']}: {_pm(c['study_best_loss'])} | {c['difference']:.3f} "
                         f"| {c['combined_se']:.3f} | {'yes' if c['beats_study_best'] else 'no'} |")
            verdicts.append(f"- {name} run: {c['verdict']}.")
    lines += ["", *verdicts, ""]
    lines += ["## The optimal designs", "",
              "Losses re-scored (exposure-weighted, years, ± se):", "",
              "| run | design | LYLF | LYLD | LYLC |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
    designs = []
    for name, (_, _, r) in runs.items():
        for label, opt in r.optima.items():
            w = opt["weighted"]
            lines.append(f"| {name} | {label.replace('_', ' ')} | {_pm(w['LYLF'])} | {_pm(w['LYLD'])} | {_pm(w['LYLC'])} |")
            designs.append((f"{name}: {label.replace('_', ' ')}", opt))
    lines += ["", "Variables (seed Table 9.1 units; bounds in brackets):", "",
              "| variable | " + " | ".join(d for d, _ in designs) + " |",
              "| --- | " + " | ".join("---" for _ in designs) + " |"]  # fmt: skip
    for var in sp.variables:
        key = f"{var.name}_{var.unit_printed}"
        vals = " | ".join(f"{opt['variables'][key]:.4g}" for _, opt in designs)
        lines.append(f"| {key} [{var.lower_printed:g}, {var.upper_printed:g}] | {vals} |")
    lines += ["", "Key metrics per speed (SI: HIC15 g^2.5 s, UBrIC dimensionless, moments N m, knee angle rad):", "",
              "| metric | " + " | ".join(d for d, _ in designs) + " |", "| --- | " + " | ".join("---" for _ in designs) + " |"]
    for v in args.end_times:
        for m in KEY_METRICS:
            vals = []
            for _, opt in designs:
                met = (opt["metrics"] or {}).get(f"{v:g}") or {}
                vals.append(f"{met[m]:.4g}" if m in met else "n/a")
            lines.append(f"| {m} at {v:g} km/h | " + " | ".join(vals) + " |")
    ddir = page.parent / "optimization_designs"
    ddir.mkdir(parents=True, exist_ok=True)
    links = []
    for name, (_, _, r) in runs.items():
        for k, src in r.files.items():
            if k.startswith("design_"):
                dst = ddir / f"{name}_{Path(src).name}"
                shutil.copyfile(src, dst)
                links.append(f"[{dst.name}]({_rel(dst, page)})")
    lines += ["", "Design files (`pedsafe simulate --design FILE`): " + ", ".join(links) + ".", ""]
    lines += ["## Figures", "", f"![Pareto plot]({_rel(figures['pareto'], page)})", "",
              "LYLF vs LYLD, exposure-weighted: DOE designs (x, the study's scoring), NSGA-II evaluations and their "
              "non-dominated set (optimization scoring), every optimum re-scored with ±1 se, and the best DOE designs "
              "re-scored (open markers).", "",
              f"![Convergence]({_rel(figures['convergence'], page)})", "",
              "Best objective so far per evaluation of the CMA-ES runs vs the best DOE design (both on the optimization's "
              "scoring, which is the study's).", ""]  # fmt: skip
    lines += ["## Reading the result", "",
              "- The optimizer selects on one sample of virtual pedestrians (common random numbers); the re-scored numbers "
              "on an independent sample carry no selection bias, and the verdicts above rest on them.",
              "- The budgets are small next to the 21-variable space; a `no` verdict means the search did not find a "
              "better design within the budget, not that none exists. Rerun with a larger `--budget` (resumable: the "
              "evaluations done are kept).",
              "- The result is as good as the impact model's calibration (docs/validation/baseline.md).", ""]  # fmt: skip
    text = "\n".join(lines)
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text(text, encoding="utf-8")
    return text


# ---------------------------------------------------------------------------------------------


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doe", type=int, default=DEFAULT_DOE, help="DOE designs (study of #5)")
    ap.add_argument("--budget", type=int, default=DEFAULT_BUDGET, help="design evaluations per optimization")
    ap.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--samples", type=int, default=50_000, help="virtual pedestrians per run (DOE and optimization)")
    ap.add_argument("--rescore-samples", type=int, default=200_000)
    ap.add_argument("--start", choices=("doe", "centre"), default="doe",
                    help="doe: CMA-ES starts at the best DOE design, NSGA-II from the DOE's best front; centre: box centre / random")
    ap.add_argument("--pop-size", type=int, default=None, help="population size (default pymoo's)")
    ap.add_argument("--end-time", default="25=0.25,40=0.2", help="SPEED=SECONDS,... (seed §9.2)")
    ap.add_argument("--simulator", choices=("mujoco", "synthetic"), default="mujoco")
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "optimize_report")
    ap.add_argument("--page", type=Path, default=ROOT / "docs" / "validation" / "optimization.md")
    ap.add_argument("--figures", type=Path, default=ROOT / "docs" / "validation" / "figures")
    args = ap.parse_args(argv)
    for name in ("doe", "budget", "workers"):
        if getattr(args, name) < 1:
            raise InputError(f"--{name.replace('_', '-')}", getattr(args, name), "an integer >= 1")
    args.end_times = dict(sorted(parse_end_times(args.end_time).items()))
    if set(args.end_times) != set(DEFAULT_END_TIMES_S):
        raise InputError("--end-time", args.end_time, "an end time for each of 25 and 40 km/h (the problem's speeds)")
    args.weights = (4.0, 1.0)  # 25 : 40 km/h exposure, seed §9.3
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    args.made_with = simulator_provenance(args.simulator).markdown()  # before anything is written
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    command = "python scripts/optimize_report.py " + " ".join(sys.argv[1:] if argv is None else argv)
    runs = {}
    with LocalExecutor(args.workers, "processes") as ex:
        print(f"DOE: {args.doe} designs x {len(args.end_times)} speeds ...", flush=True)
        doe_summary = run_doe(work, args, ex)
        print(f"  {doe_summary['runs_ok']} ok / {doe_summary['runs_failed']} failed, {doe_summary['wall_s']:.1f} s", flush=True)
        for name, objective, algorithm in RUNS:
            print(f"{name}: {objective} with {algorithm}, budget {args.budget} ...", flush=True)
            problem, algo, r = run_one(work, name, objective, algorithm, args, ex)
            runs[name] = (problem, algo, r)
            print(f"  {r.n_evaluations} evaluations, {r.new_runs} new runs, {r.wall_s:.1f} s"
                  + "".join(f"\n  {c['verdict']}" for c in r.comparison), flush=True)  # fmt: skip
    args.figures.mkdir(parents=True, exist_ok=True)
    problem = runs["combined"][0]
    results = {n: r for n, (_, _, r) in runs.items()}
    figures = {"pareto": args.figures / "optimization_pareto.png", "convergence": args.figures / "optimization_convergence.png"}
    pareto_plot(work, results, problem, args.simulator).savefig(figures["pareto"], dpi=120)
    convergence_plot(work, results, problem, args.simulator).savefig(figures["convergence"], dpi=120)
    write_page(args.page, work, args, doe_summary, runs, figures, command)
    print(f"wrote {args.page} and {', '.join(str(p) for p in figures.values())}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as exc:
        print(f"optimize_report: error: {exc}", file=sys.stderr)
        sys.exit(2)
