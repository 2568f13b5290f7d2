"""Benchmark of `pedsafe study run`: the full 250 x 2 study, store/scoring overhead, parallel efficiency.

Usage::

    python benchmarks/study.py [--designs 250] [--speeds 25,40] [--workers 2] [--simulator synthetic]
                               [--samples 50000] [--cost-s 0.05] [--efficiency-runs 80] [--json] [--quick]

``--quick`` (CI): 4 designs on 1 worker (so the efficiency is 1 -> 1, trivially 100 %), M = 1000,
2 efficiency runs of 0.01 CPU s.

With the default simulator ``synthetic``, a test double that is instant:

1. the full study (designs x speeds, then scoring every ok run with 50,000 virtual pedestrians)
   measures what the study machinery costs around the simulator: dispatch, ledger commits,
   Monte Carlo scoring and the Parquet export;
2. the ledger commit is also timed alone (one transaction per run, as in a study);
3. parallel efficiency 1 -> N workers is measured on synthetic runs that burn ``--cost-s`` CPU
   seconds each (a CPU-bound stand-in for a simulation): efficiency = T(1) / (N T(N)).
   With a real simulator, pass ``--simulator mujoco --cost-s 0``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from pedsafe.study import LocalExecutor, SyntheticSimulator, resolve_simulator, run_study
from pedsafe.study.store import StudyConfig, create_study
from pedsafe.study.synthetic import TERMS
from pedsafe.vehicle import VehicleDesign

#: Runs committed in the ledger-only timing.
_COMMIT_RUNS = 500
#: Sizes of ``--quick`` (CI: seconds; its timings are not a measurement).
QUICK = {"designs": 4, "workers": 1, "samples": 1000, "cost_s": 0.01, "efficiency_runs": 2}


def _full_study(root: Path, args, speeds) -> dict:
    sim = resolve_simulator(args.simulator, args.seed)
    with LocalExecutor(args.workers, "processes") as ex:
        s = run_study(root / "full", designs=args.designs, speeds_kph=speeds, seed=args.seed, simulator=sim,
                      loss_samples=args.samples, executor=ex)
    n = s.runs_this_call
    return {
        "runs": n,
        "runs_ok": s.runs_ok,
        "runs_failed": s.runs_failed,
        "wall_s": s.wall_s,
        "runs_per_minute_whole_study": 60.0 * n / s.wall_s,
        "run_phase_s": s.run_phase_s,
        "score_phase_s": s.score_phase_s,
        "export_s": s.export_s,
        "run_phase_overhead_ms_per_run": 1e3 * s.run_phase_s / n if n else 0.0,
        "scoring_ms_per_ok_run": 1e3 * s.score_phase_s / s.runs_ok if s.runs_ok else 0.0,
    }


def _commit_only(root: Path, seed: int) -> dict:
    cfg = StudyConfig(n_designs=_COMMIT_RUNS, speeds_kph=(40.0,), end_times_s=(0.2,), seed=seed, simulator="synthetic")
    study = create_study(root / "commit", cfg)
    _, x = study.design_values()
    sim = SyntheticSimulator(seed)
    results = [sim(VehicleDesign(x[d]), 40.0, 0.2) for d in range(_COMMIT_RUNS)]
    t0 = time.perf_counter()
    for d, r in enumerate(results):
        study.commit_run(d, 40.0, r.status, r.reason, r.metrics, r.summary)
    dt = time.perf_counter() - t0
    study.close()
    return {"runs": _COMMIT_RUNS, "commit_ms_per_run": 1e3 * dt / _COMMIT_RUNS, "metrics_per_run": len(TERMS) + 2}


def _efficiency(root: Path, args) -> dict:
    # the real simulator when one is named, else synthetic runs burning --cost-s CPU seconds each
    sim = SyntheticSimulator(args.seed, cost_s=args.cost_s) if args.simulator == "synthetic" else args.simulator
    times = {}
    for n in sorted({1, args.workers}):
        with LocalExecutor(n, "processes") as ex:
            # warm the pool: worker start-up, imports and the per-process settled pedestrian are
            # one-time costs, not part of a run (they are in the full-study wall time above)
            list(ex.map_unordered(_warm, range(n)))
            s = run_study(root / f"eff{n}", designs=args.efficiency_runs, speeds_kph=(40.0,), seed=args.seed,
                          simulator=sim, executor=ex, score=False)
        times[n] = s.run_phase_s
    t1, tn = times[1], times[args.workers]
    return {
        "simulator": args.simulator,
        "cost_s_per_run": args.cost_s if args.simulator == "synthetic" else None,
        "runs": args.efficiency_runs,
        "run_phase_s_1_worker": t1,
        f"run_phase_s_{args.workers}_workers": tn,
        "parallel_efficiency": t1 / (args.workers * tn),
    }


def _warm(i):
    import time as _t

    try:
        from pedsafe.impact import ImpactRun, Scenario
        from pedsafe.vehicle import baseline

        ImpactRun(baseline(), Scenario()).setup()  # settle the pedestrian, build the contact library
    except ImportError:
        pass
    _t.sleep(0.5)  # keep this worker busy so the next warm-up item lands on the other one
    return i


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--designs", type=int, default=250)
    p.add_argument("--speeds", default="25,40")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--simulator", default="synthetic")
    p.add_argument("--samples", type=int, default=50_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cost-s", type=float, default=0.05, help="CPU s per emulated run (efficiency part)")
    p.add_argument("--efficiency-runs", type=int, default=80)
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that it runs and what it reports, not its timings")
    args = p.parse_args(argv)
    if args.quick:  # the quick sizes become the defaults; options given still win
        args = p.parse_args(argv, argparse.Namespace(**QUICK))
    speeds = tuple(float(v) for v in args.speeds.split(","))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        out = {
            "simulator": args.simulator,
            "note": (
                "synthetic is a TEST DOUBLE (instant); the full-study numbers measure the study machinery "
                "(dispatch, ledger, scoring, export), not physics. Rerun with --simulator mujoco for the physics."
                if args.simulator == "synthetic" else ""
            ),
            "workers": args.workers,
            "designs": args.designs,
            "speeds_kph": list(speeds),
            "samples": args.samples,
            "full_study": _full_study(root, args, speeds),
            "ledger_commit": _commit_only(root, args.seed),
            "efficiency": _efficiency(root, args),
        }
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    f, c, e = out["full_study"], out["ledger_commit"], out["efficiency"]
    print(f"simulator: {out['simulator']}  {out['note']}")
    print(f"full study {args.designs} x {len(speeds)} on {args.workers} workers: {f['wall_s']:.1f} s wall, "
          f"{f['runs_per_minute_whole_study']:.0f} runs/min incl. scoring ({f['runs_ok']} ok, {f['runs_failed']} failed)")
    print(f"  run phase {f['run_phase_s']:.2f} s ({f['run_phase_overhead_ms_per_run']:.2f} ms/run dispatch + commit), "
          f"scoring {f['score_phase_s']:.2f} s ({f['scoring_ms_per_ok_run']:.1f} ms/ok run, M = {args.samples}), "
          f"export {f['export_s']:.2f} s")
    print(f"ledger commit alone: {c['commit_ms_per_run']:.3f} ms/run ({c['runs']} runs, one transaction each)")
    what = (f"{e['cost_s_per_run']} CPU s synthetic" if e["cost_s_per_run"] is not None
            else f"{e['simulator']}")
    print(f"parallel efficiency 1 -> {args.workers} workers ({e['runs']} runs, {what}): "
          f"{100 * e['parallel_efficiency']:.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
