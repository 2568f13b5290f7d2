"""Benchmark of `pedsafe optimize`: wall time and evaluations of a single-objective and a Pareto run.

Usage::

    python benchmarks/optimize.py [--workers 2] [--evaluations 400] [--samples 50000]
                                  [--rescore-samples 200000] [--seed 0]
                                  [--simulator synthetic|mujoco] [--mujoco-evaluations 26] [--json]
                                  [--quick]

``--quick`` (CI): 1 worker, 20 evaluations, M = 1000, re-scoring M = 2000.

With ``--simulator synthetic`` (default; the test double, instant) it measures what the
optimization machinery costs around the simulator -- pymoo's ask and tell, dispatch to the
workers, ledger commits, Monte Carlo scoring with common random numbers, re-scoring the final
designs and the outputs -- for

1. LYLC exposure-weighted over 25 and 40 km/h (4 : 1) with CMA-ES, ``--evaluations`` designs;
2. the LYLF-vs-LYLD Pareto front with NSGA-II, ``--evaluations`` designs;
3. a resume of run 2 (everything answered from the ledger: the replay cost).

With ``--simulator mujoco`` a small real run (``--mujoco-evaluations`` designs, LYLC, CMA-ES)
is timed too, where the simulation dominates.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from pedsafe.optimize import Algorithm, DesignProblem, Termination, run_optimization
from pedsafe.study import LocalExecutor, resolve_simulator

#: Sizes of ``--quick`` (CI: seconds; its timings are not a measurement).
QUICK = {"workers": 1, "evaluations": 20, "samples": 1000, "rescore_samples": 2000, "mujoco_evaluations": 2}


def _one(path: Path, problem: DesignProblem, algorithm: Algorithm, evaluations: int, args, simulator: str) -> dict:
    sim = resolve_simulator(simulator, args.seed)
    with LocalExecutor(args.workers, "processes") as ex:
        t = time.perf_counter()
        r = run_optimization(path, problem, algorithm=algorithm, termination=Termination(max_evaluations=evaluations),
                             seed=args.seed, simulator=sim, loss_samples=args.samples,
                             rescore_samples=args.rescore_samples, executor=ex)
        wall = time.perf_counter() - t
    return {
        "objective": problem.objective,
        "algorithm": algorithm.name,
        "simulator": simulator,
        "evaluations": r.n_evaluations,
        "generations": r.n_generations,
        "new_runs": r.new_runs,
        "cached_runs": r.cached_runs,
        "wall_s": round(wall, 3),
        "ms_per_evaluation": round(1000 * wall / max(1, r.n_evaluations), 2),
        "optima": {k: {n: v["weighted"][n] for n in ("LYLF", "LYLD", "LYLC")} for k, v in r.optima.items()},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--evaluations", type=int, default=400)
    ap.add_argument("--samples", type=int, default=50_000)
    ap.add_argument("--rescore-samples", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--simulator", choices=("synthetic", "mujoco"), default="synthetic")
    ap.add_argument("--mujoco-evaluations", type=int, default=26)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that it runs and what it reports, not its timings")
    args = ap.parse_args(argv)
    if args.quick:  # the quick sizes become the defaults; options given still win
        args = ap.parse_args(argv, argparse.Namespace(**QUICK))
    out = {"workers": args.workers, "samples": args.samples, "rescore_samples": args.rescore_samples, "runs": []}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        out["runs"].append(_one(root / "single", DesignProblem("LYLC"), Algorithm("cmaes"), args.evaluations, args, "synthetic"))
        out["runs"].append(_one(root / "pareto", DesignProblem("pareto"), Algorithm("nsga2"), args.evaluations, args, "synthetic"))
        resumed = _one(root / "pareto", DesignProblem("pareto"), Algorithm("nsga2"), args.evaluations, args, "synthetic")
        resumed["note"] = "resume of the finished Pareto run: every run answered from the ledger"
        out["runs"].append(resumed)
        if args.simulator == "mujoco":
            out["runs"].append(_one(root / "mujoco", DesignProblem("LYLC"), Algorithm("cmaes"), args.mujoco_evaluations,
                                    args, "mujoco"))
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"workers {args.workers}, M = {args.samples} per evaluation, re-scoring M = {args.rescore_samples}")
        for r in out["runs"]:
            print(f"{r['objective']:7s} {r['algorithm']:6s} {r['simulator']:9s} evaluations {r['evaluations']:4d} "
                  f"generations {r['generations']:3d} new runs {r['new_runs']:4d} cached {r['cached_runs']:4d} "
                  f"wall {r['wall_s']:7.2f} s ({r['ms_per_evaluation']:.1f} ms/evaluation)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
