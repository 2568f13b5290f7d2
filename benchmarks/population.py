"""Benchmark of :func:`pedsafe.population.population_loss`: a population of the baseline design.

Usage::

    python benchmarks/population.py [--n 1000] [--workers 2] [--seed 0] [--loss-samples 10000] [--json]
                                    [--quick]

``--quick`` (CI): 2 scenarios on 1 worker, M = 1000.

Runs the default :class:`pedsafe.population.PopulationModel` (scaled pedestrians, SSA ages,
25:40 = 4:1 speeds, both gait phases, lateral band) against ``pedsafe.vehicle.baseline()`` with
the default end-time rule and time step, and reports wall time, scenarios per minute, failed runs
and the population-expected LYLF / LYLD / LYLC with their standard errors.
"""

from __future__ import annotations

import argparse
import json
import os

from pedsafe.population import population_loss
from pedsafe.vehicle import baseline

#: Sizes of ``--quick`` (CI: seconds; its timings are not a measurement).
QUICK = {"n": 2, "workers": 1, "loss_samples": 1000}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--loss-samples", type=int, default=10_000)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that it runs and what it reports, not its timings")
    args = ap.parse_args(argv)
    if args.quick:  # the quick sizes become the defaults; options given still win
        args = ap.parse_args(argv, argparse.Namespace(**QUICK))
    res = population_loss(baseline(), n=args.n, seed=args.seed, workers=args.workers,
                          loss_samples=args.loss_samples)  # fmt: skip
    out = {
        "n": res.n, "n_ok": res.n_ok, "n_failed": res.n_failed, "workers": args.workers,
        "cpu_count": os.cpu_count(), "loss_samples": args.loss_samples, "wall_s": res.wall_s,
        "scenarios_per_minute": 60.0 * res.n / res.wall_s,
        "losses": {k: res.to_json_dict()[k] for k in ("LYLF", "LYLD", "LYLC", "P_death")},
        "failure_reasons": sorted({r["reason"] for r in res.failures.to_dict("records")})[:10],
    }  # fmt: skip
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{res.n} scenarios on {args.workers} workers: {res.wall_s:.1f} s wall, "
              f"{out['scenarios_per_minute']:.0f} scenarios/min, {res.n_failed} failed")
        for k in ("LYLF", "LYLD", "LYLC"):
            row = res.summary.loc[k]
            print(f"  {k} = {row['mean']:.3f} y  (se {row['se']:.3f}: between {row['se_between']:.3f},"
                  f" MC {row['se_mc']:.4f})")
    return out


if __name__ == "__main__":
    main()
