"""Benchmark of `pedsafe.sensitivity`: the Ishigami check and a surrogate Sobol' on a 250 x 2 study.

Usage::

    python benchmarks/sensitivity.py [--n-base 4096] [--resamples 100] [--designs 250]
                                     [--workers 2] [--samples 50000] [--degree quadratic] [--json]
                                     [--quick]

``--quick`` (CI): N = 64, 10 resamples, a 30 x 2 study on 1 worker, M = 1000.

1. Ishigami (a = 7, b = 0.1): Saltelli sample of N base rows (N (D + 2) = 5 N evaluations),
   evaluation, SALib analysis with bootstrap intervals; wall time of each step and the largest
   |estimate - closed form| of the six indices.
2. A synthetic (TEST DOUBLE, not physics) study of ``--designs`` designs x 25 and 40 km/h, run
   and scored like ``pedsafe study run`` (its wall time is reported, not part of the Sobol'
   cost); then per speed: fit the response surface to the 8 default outputs with nested 5-fold
   CV, and Sobol' indices on it (N (21 + 2) evaluations, forced where the CV R^2 is below the
   threshold, which the report says), and the stepwise regression of LYLC for comparison.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from pedsafe.sensitivity import (
    DEFAULT_RESAMPLES,
    MIN_CV_R2,
    SurrogateRejectedError,
    analyze,
    compare_with_regression,
    design_problem,
    ishigami,
    ishigami_indices,
    ishigami_problem,
    sample,
    study_outputs,
    study_surrogate,
    surrogate_sobol,
)
from pedsafe.study import LocalExecutor, run_study
from pedsafe.study.regression import stepwise_lm
from pedsafe.vehicle import design_space

#: Sizes of ``--quick`` (CI: seconds; its timings are not a measurement).
QUICK = {"n_base": 64, "resamples": 10, "designs": 30, "workers": 1, "samples": 1000}


def _ishigami(n_base: int, resamples: int) -> dict:
    t0 = time.perf_counter()
    smp = sample(ishigami_problem(), n_base, seed=0)
    t1 = time.perf_counter()
    y = ishigami(smp.x)
    t2 = time.perf_counter()
    res = analyze(smp, pd.DataFrame({"y": y}), seed=0, num_resamples=resamples)
    t3 = time.perf_counter()
    err = (res.table("y").loc[["x1", "x2", "x3"], ["S1", "ST"]] - ishigami_indices()).abs()
    return {"n_base": n_base, "evaluations": smp.n_rows, "resamples": resamples, "sample_s": t1 - t0,
            "evaluate_s": t2 - t1, "analyze_s": t3 - t2, "total_s": t3 - t0, "max_abs_error": float(err.max().max())}


def _surrogate(root: Path, args) -> dict:
    t0 = time.perf_counter()
    with LocalExecutor(args.workers, "processes") as ex:
        s = run_study(root / "doe", designs=args.designs, speeds_kph=(25, 40), seed=0, simulator="synthetic",
                      loss_samples=args.samples, executor=ex)
    out = {"study": {"designs": args.designs, "runs_ok": s.runs_ok, "runs_failed": s.runs_failed,
                     "loss_samples": args.samples, "workers": args.workers, "wall_s": time.perf_counter() - t0}}
    prob = design_problem()
    symbols = [v.symbol for v in design_space().variables]
    for speed in (25.0, 40.0):
        t1 = time.perf_counter()
        sur = study_surrogate(root / "doe", speed, degree=args.degree, seed=0)
        t2 = time.perf_counter()
        forced = False
        try:
            res = surrogate_sobol(sur, prob, args.n_base, seed=0, num_resamples=args.resamples)
        except SurrogateRejectedError as exc:
            forced = sorted(exc.scores)
            res = surrogate_sobol(sur, prob, args.n_base, seed=0, num_resamples=args.resamples, force=True)
        t3 = time.perf_counter()
        u, y = study_outputs(root / "doe", speed, ("LYLC",))
        keep = y["LYLC"].notna()
        reg = stepwise_lm(pd.DataFrame(u[keep].to_numpy(), columns=symbols), y.loc[keep, "LYLC"].to_numpy())
        t4 = time.perf_counter()
        cmp = compare_with_regression(res, "LYLC", reg)
        out[f"{speed:g}kph"] = {
            "designs_fitted": int(sur.cv_table()["n"].iloc[0]),
            "fit_and_cv_s": t2 - t1,
            "sobol_evaluations": res.n_evaluations,
            "sobol_outputs": len(res.outputs),
            "sobol_s": t3 - t2,
            "stepwise_s": t4 - t3,
            "forced_outputs_below_threshold": forced,
            "cv": sur.cv_table()[["output", "cv_r2", "cv_rmse"]].round(4).to_dict(orient="records"),
            "LYLC_top5": cmp.head(5)[["ST", "ST_conf", "sobol_rank", "regression_rank", "regression_terms"]]
            .round(3).reset_index().to_dict(orient="records"),
            "LYLC_stepwise_r2": reg.r_squared,
        }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-base", type=int, default=2**12)
    ap.add_argument("--resamples", type=int, default=DEFAULT_RESAMPLES)
    ap.add_argument("--designs", type=int, default=250)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--samples", type=int, default=50_000)
    ap.add_argument("--degree", default="quadratic")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that it runs and what it reports, not its timings")
    args = ap.parse_args(argv)
    if args.quick:  # the quick sizes become the defaults; options given still win
        args = ap.parse_args(argv, argparse.Namespace(**QUICK))
    result = {"ishigami": _ishigami(args.n_base, args.resamples), "min_cv_r2": MIN_CV_R2}
    with tempfile.TemporaryDirectory() as tmp:
        result["surrogate"] = _surrogate(Path(tmp), args)
    if args.json:
        json.dump(result, sys.stdout, indent=2, default=float)
        print()
        return 0
    ish = result["ishigami"]
    print(f"Ishigami N = {ish['n_base']} ({ish['evaluations']} evaluations, {ish['resamples']} resamples): "
          f"{ish['total_s']:.2f} s (sample {ish['sample_s']:.3f}, evaluate {ish['evaluate_s']:.4f}, "
          f"analyze {ish['analyze_s']:.2f}); max |error| {ish['max_abs_error']:.4f}")
    st = result["surrogate"]["study"]
    print(f"synthetic study {st['designs']} x 2 (TEST DOUBLE): {st['wall_s']:.1f} s, {st['runs_ok']} ok, "
          f"{st['runs_failed']} failed, M = {st['loss_samples']}, {st['workers']} workers")
    for speed in ("25kph", "40kph"):
        r = result["surrogate"][speed]
        print(f"{speed}: fit+CV {r['fit_and_cv_s']:.2f} s on {r['designs_fitted']} designs; Sobol' "
              f"{r['sobol_evaluations']} evaluations x {r['sobol_outputs']} outputs {r['sobol_s']:.2f} s; "
              f"stepwise {r['stepwise_s']:.2f} s; forced (CV R^2 < {MIN_CV_R2}): {r['forced_outputs_below_threshold']}")
        print(pd.DataFrame(r["cv"]).to_string(index=False))
        print(pd.DataFrame(r["LYLC_top5"]).to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
