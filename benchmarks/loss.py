"""Benchmark of the Monte Carlo poly-trauma loss (pedsafe.loss).

Times, in one process on the bundled tables:

1. one design, 50,000 virtual pedestrians (``estimate_from_risks``, tables loaded and compiled
   inside the call, as a user calls it);
2. the pipeline design from metrics under the seed reading (default) and the Table F.1 reading,
   and their ratio (same process);
3. 500 designs x 50,000 in one ``estimate_batch`` call (common random numbers);
4. a straightforward per-sample Python reference (a loop over samples and regions) on fewer
   samples, scaled linearly to 50,000, and the speed-up of 1 over it.

The synthetic designs put no mass above a region's top level (the risk stage's "k and above"
convention, ``designs_within_top_levels``); the loss refuses such mass.

The kernel is element-wise numpy on length-M arrays (no BLAS), so it runs on one core whatever
the thread settings. Run: ``python benchmarks/loss.py [--designs 500] [--samples 50000] [--quick]``
(``--quick``, what CI runs: 5 designs, M = 2000, one repeat).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pedsafe.loss import (
    estimate_batch,
    estimate_from_risks,
    life_years_lost,
    niss,
    probability_of_death,
    wbfci,
)
from pedsafe.loss.montecarlo import RISK_TOP_LEVELS
from pedsafe.loss.tables import default_fci_table, default_injury_table
from pedsafe.regions import REGIONS

#: Dirichlet concentration of the benchmark designs' P(MAIS = k), k = 0..6: mostly uninjured
#: regions with some AIS 2-3, like a 25-40 km/h impact (illustrative, not from the seed).
TYPICAL_ALPHA = (4.0, 0.2, 1.0, 0.6, 0.3, 0.1, 0.03)
#: A severe design: every level equally likely a priori (worst case for the kernel).
SEVERE_ALPHA = (0.5,) * 7
REMAINING_YEARS = 33.97  # US male e(45), SSA 2012 (pedsafe.loss.tables)
#: Injury metrics of an illustrative 40 km/h impact (SI units), run through pedsafe.risk.
PIPELINE_METRICS = {"HIC15": 800.0, "UBrIC_CSDM": 0.4, "Nij": 0.5, "knee_bending_angle": 0.25,
                    "tibia_moment_mid": 280.0, "femur_moment_mid": 300.0, "pelvis_force": 6000.0}
#: Sizes of ``--quick`` (CI: seconds; its timings are not a measurement).
QUICK = {"designs": 5, "samples": 2000, "reference_samples": 200, "repeat": 1}


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def designs_within_top_levels(rng: np.random.Generator, alpha, n: int) -> np.ndarray:
    """(n, 17, 7) P(MAIS = k) drawn from a Dirichlet, with no mass above each region's top level.

    The default reading's top level k of a region (``RISK_TOP_LEVELS``) is "k and above": the
    Dirichlet mass drawn for higher levels is added to k, as the risk stage does.
    """
    p = rng.dirichlet(alpha, size=(n, len(REGIONS)))
    for r, name in enumerate(REGIONS):
        top = RISK_TOP_LEVELS.get(name, 0)
        p[:, r, top] += p[:, r, top + 1:].sum(axis=-1)
        p[:, r, top + 1:] = 0.0
    return p


def reference_loss(p_exact: np.ndarray, samples: int, seed: int, injuries, fci) -> dict:
    """Plain per-sample loop: MC I and II, NISS, WBFCI, P(death), LYL, one pedestrian at a time.

    Default (seed) reading: a region's top bin holds its codes at or above the top level, and a
    region's NISS severity is the larger of the sampled MAIS and the drawn code's digit.
    """
    rng = np.random.default_rng(seed)
    scores = fci.lookup(injuries.ais_code)
    bins = {}
    for name in REGIONS:
        top = RISK_TOP_LEVELS.get(name, 0)
        for s in range(1, 7):
            eff = next((e for e in range(s, 0, -1) if injuries.bin(name, e).size or e == top), 0)
            if eff and eff == top:
                rows = np.flatnonzero((injuries.region == name) & (injuries.severity >= top))
            else:
                rows = injuries.bin(name, eff) if eff else np.array([], dtype=int)
            w = injuries.frequency[rows] / injuries.frequency[rows].sum() if rows.size else None
            bins[name, s] = (rows, None if w is None else np.cumsum(w))
    cdf = np.cumsum(p_exact, axis=1)
    out = {k: [] for k in ("NISS", "WBFCI", "P_death", "LYLF", "LYLD", "LYLC")}
    for _ in range(samples):
        sev, worst = [], np.full(10, 100.0)
        for r, name in enumerate(REGIONS):
            k = int(np.searchsorted(cdf[r], rng.random(), side="right"))
            k = min(k, 6)
            u2 = rng.random()
            if k:
                rows, cw = bins[name, k]
                if rows.size:
                    code = rows[min(int(np.searchsorted(cw, u2, side="right")), rows.size - 1)]
                    worst = np.minimum(worst, scores[code])
                    k = max(k, int(injuries.severity[code]))
            sev.append(k)
        n = niss(sev)
        w = wbfci(worst)
        pd_ = probability_of_death(n)
        lylf, lyld, lylc = life_years_lost(pd_, w, REMAINING_YEARS)
        for key, v in zip(out, (n, w, pd_, lylf, lyld, lylc), strict=True):
            out[key].append(v)
    return {k: float(np.mean(v)) for k, v in out.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=500)
    parser.add_argument("--samples", type=int, default=50_000)
    parser.add_argument("--reference-samples", type=int, default=2_000)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that it runs and what it reports, not its timings")
    args = parser.parse_args(argv)
    if args.quick:  # the quick sizes become the defaults; options given still win
        args = parser.parse_args(argv, argparse.Namespace(**QUICK))

    rng = np.random.default_rng(20190101)
    typical = designs_within_top_levels(rng, TYPICAL_ALPHA, args.designs)
    severe = designs_within_top_levels(rng, SEVERE_ALPHA, 1)[0]
    injuries, fci = default_injury_table(), default_fci_table()
    m = args.samples

    print(f"pedsafe.loss benchmark: M = {m} virtual pedestrians, bundled Table F.1 / default FCI table")
    one = {}
    from pedsafe.risk import evaluate

    pipeline = evaluate(PIPELINE_METRICS).p_exact
    for label, p in (("pipeline", pipeline), ("typical", typical[0]), ("severe", severe)):
        t = best_of(lambda p=p: estimate_from_risks(p, samples=m, seed=0, remaining_years=REMAINING_YEARS), args.repeat)
        one[label] = t
        print(f"one design ({label:8s}), {m} samples, incl. table load + compile: {t * 1e3:8.2f} ms")
    t_f1 = best_of(lambda: estimate_from_risks(evaluate(PIPELINE_METRICS, reading="table_f1").p_exact, samples=m,
                                               seed=0, remaining_years=REMAINING_YEARS, reading="table_f1"),
                   args.repeat)
    t_seed = best_of(lambda: estimate_from_risks(evaluate(PIPELINE_METRICS).p_exact, samples=m, seed=0,
                                                 remaining_years=REMAINING_YEARS), args.repeat)
    print(f"one design (pipeline), risk + loss, seed reading / table_f1 reading: {t_seed * 1e3:.2f} / "
          f"{t_f1 * 1e3:.2f} ms (ratio {t_seed / t_f1:.2f}; NISS from the drawn code, AIS5+ levels)")
    t_tab = best_of(
        lambda: estimate_from_risks(typical[0], samples=m, seed=0, remaining_years=REMAINING_YEARS,
                                    injury_table=injuries, fci_table=fci),
        args.repeat,
    )
    print(f"one design (typical ), tables passed in (compile only):        {t_tab * 1e3:8.2f} ms")

    t0 = time.perf_counter()
    frame = estimate_batch(typical, samples=m, seed=0, remaining_years=REMAINING_YEARS,
                           injury_table=injuries, fci_table=fci)
    t_batch = time.perf_counter() - t0
    print(f"batch: {args.designs} designs x {m} samples: {t_batch:8.2f} s "
          f"({t_batch / args.designs * 1e3:.2f} ms per design); mean LYLC {frame['LYLC'].mean():.3f} y")

    n_ref = args.reference_samples
    t0 = time.perf_counter()
    ref = reference_loss(typical[0], n_ref, 0, injuries, fci)
    t_ref = (time.perf_counter() - t0) * m / n_ref
    vec = estimate_from_risks(typical[0], samples=m, seed=0, remaining_years=REMAINING_YEARS)
    print(f"per-sample Python reference: {n_ref} samples scaled to {m}: {t_ref:8.2f} s")
    print(f"speed-up of the vectorized call over the reference: {t_ref / one['typical']:8.0f} x")
    print(f"reference vs vectorized means (M_ref = {n_ref}): "
          + ", ".join(f"{k} {ref[k]:.3f} / {getattr(vec, k):.3f}" for k in ("NISS", "WBFCI", "LYLC")))
    print("targets: one design <= 20 ms, 500 x 50,000 <= 15 s (single core)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
