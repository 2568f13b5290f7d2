"""Regenerate ``docs/validation/seed_losses.md``: the seed's chapter-9 losses from its own metrics.

The seed (Bollapragada 2019) prints seven injury metrics per design in Table 9.8 (designs 25, 34
and 204 at 40 and 25 km/h) and the losses its Monte Carlo gave them in Table 9.6, with more
values for design 25 in Table 8.2 (convergence, 40 km/h) and Table 9.10 (end time, 40 km/h).
Every other metric the loss reads is not printed. This script feeds the printed metrics to
:func:`pedsafe.loss.estimate_from_risks` (risks from :func:`pedsafe.risk.evaluate`) and sweeps
each unprinted metric from its lowest- to its highest-risk reading, which gives the range of
each loss pedsafe can reach for the design; the seed's number is "inside" when it lies in it.

- NISS, P(death) and LYLF are non-decreasing in every region's risk (common random numbers,
  inverse-CDF draws), so their range is exact at the two corners (every unprinted metric at its
  lowest / highest-risk reading).
- WBFCI, LYLD and LYLC are not monotone (a more severe bin can hold less disabling codes; a
  higher P(death) leaves fewer survivors to be disabled): their range is searched by coordinate
  search over a grid of each unprinted metric, from both corners. The search range is an inner
  bound of the true range.
- A joint fit looks for one set of unprinted metrics that gives the seed's LYLF and LYLD (and
  Table 8.2's NISS, WBFCI, LYLC for design 25) at once.

The comparison is run for the default reading (``"seed"``) and for the components of the
readings (``docs/equations/seed_reading.md``), which is the evidence for the default.

Usage::

    python scripts/seed_losses.py [--out docs/validation/seed_losses.md] [--samples 50000]
        [--search-samples 10000] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from pathlib import Path

from pedsafe.loss import estimate_from_risks
from pedsafe.loss.montecarlo import risk_top_levels
from pedsafe.loss.tables import remaining_life_expectancy
from pedsafe.pedestrian.model import CHEST_DEPTH
from pedsafe.risk import DEFAULT_SUBJECT, catalogue, evaluate
from pedsafe.units import to_si
from pedsafe.validation.seed_designs import TABLE_9_6, TABLE_9_8

#: Stature of the seed's 50th percentile male, m ("75kg, 176cm", seed ch. 6).
SEED_STATURE_M = 1.76
#: Initial a-p chest depth used to turn Table 9.8's Cmax a-p (mm) into the Eq 4.14 fraction, m:
#: pedsafe's chest depth proportion (``pedsafe.pedestrian.model.CHEST_DEPTH``, a labelled
#: default) at the seed's stature. The seed does not print its model's depth.
CHEST_DEPTH_M = CHEST_DEPTH * SEED_STATURE_M
#: Seed Table 8.2 (design 25, 40 km/h), the 50,000-sample row.
TABLE_8_2 = {"NISS": 23.82, "WBFCI": 73.7, "LYLC": 11.2}
#: Seed Table 9.10: (LYLC, LYLF, LYLD) at 200 ms and 260 ms end time, 40 km/h, years.
TABLE_9_10 = {
    25: ((10.8, 3.0, 8.7), (11.2, 3.4, 8.9)),
    59: ((11.2, 3.4, 8.8), (11.6, 3.7, 9.1)),
    62: ((11.1, 3.3, 8.8), (12.0, 4.2, 9.1)),
    105: ((11.3, 3.6, 8.8), (11.7, 4.0, 9.0)),
    142: ((11.3, 3.5, 8.8), (11.6, 3.9, 9.0)),
    152: ((11.7, 3.8, 9.0), (12.1, 4.2, 9.2)),
    162: ((11.1, 3.4, 8.7), (11.5, 3.8, 8.9)),
    184: ((11.5, 3.7, 8.9), (12.0, 4.2, 9.2)),
    223: ((11.6, 3.8, 8.9), (12.0, 4.2, 9.2)),
}
#: Risk quantiles of each unprinted metric's lowest-level function at which it is evaluated
#: (grid of the search; 0 = the lowest-risk reading, the metric at 0).
QUANTILES = (0.0, 0.02, 0.1, 0.25, 0.5, 0.75, 0.9, 0.98)
#: Risk every function on an unprinted metric reaches at its highest-risk reading.
SATURATION = 1.0 - 1e-9
#: Printed precision of the seed's life years (one decimal): half a unit, years.
HALF_UNIT_Y = 0.05

_MM = float(to_si(1.0, "mm")[0])
_CAT = catalogue(DEFAULT_SUBJECT)


@dataclass(frozen=True)
class Variant:
    """One reading of Monte Carlo I / II: risk levels, NISS rule, wrist/lumbar assessed."""

    label: str
    levels: str  # risk reading: "seed" (AIS 2-5 where printed) or "table_f1" (AIS 2-4)
    niss: str  # loss reading: "seed" (NISS from the drawn code) or "table_f1" (sampled MAIS)
    wrist_lumbar: bool


VARIANTS = (
    Variant("seed (default)", "seed", "seed", True),
    Variant("table_f1 (Table F.1 reading)", "table_f1", "table_f1", False),
    Variant("AIS5+ curves only", "seed", "table_f1", False),
    Variant("NISS from the drawn code only", "table_f1", "seed", False),
    Variant("AIS5+ curves + NISS from the code", "seed", "seed", False),
    Variant("AIS5+ curves + substitutes, NISS sampled", "seed", "table_f1", True),
)


@dataclass(frozen=True)
class Free:
    """An unprinted metric swept over a grid from its lowest- to its highest-risk reading."""

    metric: str
    grid: tuple[float, ...]  # SI values, increasing risk
    fixed: tuple[tuple[str, float], ...] = ()  # other metrics set with it


def _quantile(fid: str, q: float, fixed=()) -> float:
    """Metric value (SI) at which function ``fid`` gives risk q (bisection on a monotone cdf)."""
    f = _CAT[fid]
    lo, hi = 0.0, 1.0
    while float(f.cdf(hi, *fixed)) < q:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if float(f.cdf(mid, *fixed)) < q:
            lo = mid
        else:
            hi = mid
    return hi


def _grid(lowest: str, functions: tuple[str, ...], fixed=(), cap: float = math.inf) -> tuple[float, ...]:
    """Grid of one metric: risk quantiles of its lowest-level function, then saturation of all."""
    vals = [0.0] + [_quantile(lowest, q, fixed) for q in QUANTILES[1:]]
    vals.append(max(_quantile(fid, SATURATION, fixed) for fid in functions))
    vals = sorted({min(v, cap) for v in vals})
    return tuple(vals)


def free_metrics(nij: float, wrist_lumbar: bool) -> tuple[Free, ...]:
    """The unprinted metrics of the loss and their grids (Table 9.8 prints seven metrics)."""
    lv = lambda p, ks: tuple(f"{p}_ais{k}" for k in ks)  # noqa: E731
    out = [
        # skull: max(NTF, NTE) <= Nij (Nij is the maximum of its four components)
        Free("NTF", _grid("eq4.5_ntf_ais2", lv("eq4.5_ntf", (2, 3, 4, 5)), cap=nij)),
        Free("face_force", _grid("eq4.9_face_force_ais2", ("eq4.9_face_force_ais2",))),
        Free("clavicle_force", _grid("eq4.10_clavicle_force_ais2", ("eq4.10_clavicle_force_ais2",))),
        Free("humerus_moment", _grid("eq4.11_humerus_moment_ais2", ("eq4.11_humerus_moment_ais2",))),
        Free("forearm_moment", _grid("eq4.12_forearm_moment_ais2", ("eq4.12_forearm_moment_ais2",))),
        Free("Cmax_lateral", _grid("eq4.13_cmax_lateral_ais2", lv("eq4.13_cmax_lateral", (2, 3, 4)))),
        Free("abdomen_force_L2", _grid("eq4.15_viano_force_ais2", lv("eq4.15_viano_force", (2, 3)))),
        Free("abdomen_force_T12", _grid("eq4.15_walfisch_force_ais3", lv("eq4.15_walfisch_force", (3, 4)))),
        Free("VCmax", _grid("eq4.16_vcmax_ais4", ("eq4.16_vcmax_ais4",))),
        Free("VCmaxCmax", _grid("eq4.17_vcmaxcmax_ais2", lv("eq4.17_vcmaxcmax", (2, 3)))),
        Free("femoral_neck_force", _grid("eq4.19_femoral_neck_force_ais3", ("eq4.19_femoral_neck_force_ais3",))),
        Free("femoral_condyle_force", _grid("eq4.22_femoral_condyle_force_ais2", ("eq4.22_femoral_condyle_force_ais2",))),
        Free("tibial_plateau_force", _grid("eq4.23_tibial_plateau_force_ais2", ("eq4.23_tibial_plateau_force_ais2",))),
        Free("knee_bending_angle", _grid("eq4.24_knee_bending_angle_ais2", ("eq4.24_knee_bending_angle_ais2",))),
        # ankle: compression is protective in Eq 4.25, so the highest-risk reading has no force
        Free("ankle_xversion_angle", _grid("eq4.25_ankle_ais2", ("eq4.25_ankle_ais2",), fixed=(0.0,)),
             fixed=(("ankle_axial_force", 0.0),)),
    ]
    if wrist_lumbar:
        out += [Free("wrist_force", _grid("sub_wrist_force_ais2", ("sub_wrist_force_ais2",))),
                Free("lumbar_force", _grid("sub_lumbar_force_ais2", ("sub_lumbar_force_ais2",)))]
    return tuple(out)


#: Femur sites of Table 9.8's one "Femur Bending Moment": the printed maximum is at an unknown
#: site; the 1/3 and 2/3 sites carry the higher risk (Eq 4.20, alpha = 0), mid-shaft the lower.
FEMUR_SITES = ("femur_moment_mid", "femur_moment_proximal")


def printed_metrics(speed: float, design: int) -> dict[str, float]:
    """Table 9.8 metrics of one design in pedsafe's names and SI units."""
    t = TABLE_9_8[speed]
    return {
        "HIC36": t["HIC36"][design],
        "UBrIC_CSDM": t["UBrIC"][design],
        "Nij": t["Nij"][design],
        "Cmax_ap": t["Cmax_ap_mm"][design] * _MM / CHEST_DEPTH_M,
        "pelvis_force": t["pelvis_force"][design],
        "tibia_moment_mid": t["tibia_moment"][design],
    }


class Case:
    """One design at one speed under one variant: loss as a function of the grid indices."""

    def __init__(self, speed, design, variant: Variant, years, samples, search_samples, seed):
        self.speed, self.design, self.variant = speed, design, variant
        self.printed = printed_metrics(speed, design)
        self.femur = TABLE_9_8[speed]["femur_moment"][design]
        self.free = free_metrics(self.printed["Nij"], variant.wrist_lumbar)
        self.years, self.samples, self.search_samples, self.seed = years, samples, search_samples, seed
        self.top = risk_top_levels(variant.levels)
        self.sizes = tuple(len(f.grid) for f in self.free) + (len(FEMUR_SITES),)
        self.evaluations = 0

    def metrics(self, idx) -> dict[str, float]:
        m = dict(self.printed)
        for f, i in zip(self.free, idx, strict=False):
            m[f.metric] = f.grid[i]
            m.update(f.fixed)
        m[FEMUR_SITES[idx[-1]]] = self.femur
        return m

    def loss(self, idx, samples=None) -> dict[str, float]:
        self.evaluations += 1
        p = evaluate(self.metrics(idx), DEFAULT_SUBJECT, reading=self.variant.levels).p_exact
        e = estimate_from_risks(p, samples=samples or self.search_samples, seed=self.seed,
                                remaining_years=self.years, top_levels=self.top,
                                reading=self.variant.niss)
        return {k: getattr(e, k) for k in ("NISS", "WBFCI", "P_death", "LYLF", "LYLD", "LYLC")} | {
            f"{k}_se": getattr(e, f"{k}_se") for k in ("NISS", "WBFCI", "LYLF", "LYLD", "LYLC")}

    @property
    def lowest(self):
        return (0,) * len(self.sizes)

    @property
    def highest(self):
        return tuple(n - 1 for n in self.sizes)

    def search(self, score, starts, sweeps=3):
        """Coordinate search maximizing ``score(loss)`` over the grid from each start."""
        best_idx, best = None, -math.inf
        for start in starts:
            idx, val = list(start), score(self.loss(start))
            for _ in range(sweeps):
                moved = False
                for j, n in enumerate(self.sizes):
                    for g in range(n):
                        if g == idx[j]:
                            continue
                        trial = idx.copy()
                        trial[j] = g
                        v = score(self.loss(tuple(trial)))
                        if v > val + 1e-12:
                            idx, val, moved = trial, v, True
                if not moved:
                    break
            if val > best:
                best_idx, best = tuple(idx), val
        return best_idx


MONOTONE = ("NISS", "P_death", "LYLF")
SEARCHED = ("WBFCI", "LYLD", "LYLC")


def ranges(case: Case, search: bool) -> dict[str, tuple[float, float]]:
    """(min, max) of every loss over the unprinted metrics, at the full sample size."""
    lo, hi = case.loss(case.lowest, case.samples), case.loss(case.highest, case.samples)
    out = {k: (min(lo[k], hi[k]), max(lo[k], hi[k])) for k in MONOTONE + SEARCHED}
    if search:
        for k in SEARCHED:
            starts = (case.lowest, case.highest)
            i_min = case.search(lambda r, k=k: -r[k], starts)
            i_max = case.search(lambda r, k=k: r[k], starts)
            vmin = case.loss(i_min, case.samples)[k]
            vmax = case.loss(i_max, case.samples)[k]
            out[k] = (min(out[k][0], vmin), max(out[k][1], vmax))
    return out


def fit(case: Case, targets: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
    """Unprinted metrics whose losses come closest to ``targets`` (relative squared error)."""
    def score(r):
        return -sum(((r[k] - v) / v) ** 2 for k, v in targets.items())
    idx = case.search(score, (case.lowest, case.highest))
    return case.loss(idx, case.samples), case.metrics(idx)


#: Penalty weight per unit of WBFCI above the target in the constrained NISS search.
WBFCI_PENALTY = 50.0


def least_niss_at_wbfci(case: Case, wbfci: float) -> dict[str, float]:
    """Losses at the smallest NISS the search finds with WBFCI at most ``wbfci`` (penalty)."""
    idx = case.search(lambda r: -r["NISS"] - WBFCI_PENALTY * max(0.0, r["WBFCI"] - wbfci),
                      (case.lowest, case.highest))
    return case.loss(idx, case.samples)


def _inside(value: float, lo: float, hi: float, tol: float = 0.0) -> bool:
    return lo - tol <= value <= hi + tol


def _fmt(x: float, d: int = 2) -> str:
    return f"{x:.{d}f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/validation/seed_losses.md"))
    ap.add_argument("--samples", type=int, default=50_000)
    ap.add_argument("--search-samples", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    years = float(remaining_life_expectancy(DEFAULT_SUBJECT.age_years))
    cases = [(s, d) for s in (40.0, 25.0) for d in (25, 34, 204)]

    results: dict[tuple[str, float, int], dict] = {}
    fits: dict = {}
    evaluations = 0
    default = VARIANTS[0]
    for v in VARIANTS:
        for s, d in cases:
            c = Case(s, d, v, years, args.samples, args.search_samples, args.seed)
            results[v.label, s, d] = ranges(c, search=v is default)
            lylc, lylf, lyld = TABLE_9_6[s][d]
            fits[v.label, "9.6", s, d] = fit(c, {"LYLF": lylf, "LYLD": lyld})
            evaluations += c.evaluations
    c = Case(40.0, 25, default, years, args.samples, args.search_samples, args.seed)
    fits[default.label, "8.2", 40.0, 25] = fit(c, dict(TABLE_8_2))
    least_niss = least_niss_at_wbfci(c, TABLE_8_2["WBFCI"])
    evaluations += c.evaluations
    wall = time.perf_counter() - t0

    L: list[str] = []
    w = L.append
    w("# The seed's chapter-9 losses from its own metrics (Tables 9.8 -> 9.6, 8.2, 9.10)")
    w("")
    w(f"Generated by `python scripts/seed_losses.py` (do not edit by hand); M = {args.samples:,} "
      f"virtual pedestrians, seed {args.seed}, search at M = {args.search_samples:,}; "
      f"{evaluations:,} loss evaluations in {wall:.0f} s.")
    w("")
    w("Inputs:")
    w("")
    w("- The seven metrics of seed Table 9.8 per design and speed: HIC36 (skull), UBrIC (read as "
      "`UBrIC_CSDM`, the Eq 4.4 predictor; brain), Nij (neck), thorax a-p Cmax (printed in mm; "
      f"divided by an initial chest depth of {CHEST_DEPTH_M * 1000:.1f} mm = pedsafe's "
      f"`CHEST_DEPTH` proportion {CHEST_DEPTH} x the seed's 1.76 m stature), pelvis contact force, "
      "femur and tibia bending moment.")
    w("- Every metric Table 9.8 does not print is swept from its lowest-risk reading (0) to its "
      "highest-risk reading (every function on it at risk 1 - 1e-9) over the risk quantiles "
      f"{', '.join(f'{q:g}' for q in QUANTILES)} of its lowest-level function: "
      "max(NTF, NTE) (at most the printed Nij), face force, clavicle force, humerus and forearm "
      "moment, wrist force, lateral thorax Cmax, the abdomen's L2 and T12 forces, VCmax and "
      "VCmaxCmax, lumbar force, femoral neck force, femoral condyle and tibial plateau force, knee "
      "bending angle, ankle xversion angle (at zero axial force, the highest-risk reading of Eq "
      "4.25). The femur moment is put at the 1/3-length site (higher risk) or at mid-shaft (lower "
      "risk). HIC15 is not swept: it cannot exceed HIC36, whose function governs.")
    w(f"- Age 45 y, remaining life expectancy LE - Age = {years:.2f} y (pedsafe's default; the "
      "seed states neither, its tables imply 34 +- 1 y, research/equations-check.md section 7).")
    w("- NISS, P(death) and LYLF ranges are exact (monotone, the two corners); WBFCI, LYLD and LYLC "
      "ranges of the default reading come from a coordinate search from both corners and are inner "
      "bounds; those of the other readings are the two corners only (marked *c*).")
    w("")

    def row_checks(label, s, d):
        r = results[label, s, d]
        lylc, lylf, lyld = TABLE_9_6[s][d]
        return r, (("LYLF", lylf), ("LYLC", lylc), ("LYLD", lyld))

    w("## Table 9.6 against pedsafe's reachable range (default reading)")
    w("")
    w("Each cell: the seed's value, then pedsafe's range [min, max] over the unprinted metrics, "
      "years. P(death) and NISS ranges for reference.")
    w("")
    w("| speed | design | LYLF seed | LYLF range | LYLC seed | LYLC range | LYLD seed | LYLD range | "
      "NISS range | P(death) range | verdict (LYLF, LYLC) |")
    w("|---|---|---|---|---|---|---|---|---|---|---|")
    all_in = True
    for s, d in cases:
        r, checks = row_checks(default.label, s, d)
        ok = [_inside(v, *r[k]) for k, v in checks[:2]]
        all_in &= all(ok)
        cells = []
        for k, v in checks:
            cells += [_fmt(v, 1), f"[{_fmt(r[k][0])}, {_fmt(r[k][1])}]"]
        w(f"| {s:g} km/h | {d} | " + " | ".join(cells)
          + f" | [{_fmt(r['NISS'][0], 1)}, {_fmt(r['NISS'][1], 1)}] | "
          f"[{_fmt(r['P_death'][0], 3)}, {_fmt(r['P_death'][1], 3)}] | "
          + ("inside" if all(ok) else "**outside**") + " |")
    w("")
    r = results[default.label, 40.0, 25]
    in82 = {k: _inside(v, *r[k]) for k, v in TABLE_8_2.items()}
    w("## Table 8.2 (design 25, 40 km/h, 50,000 samples) against the reachable range")
    w("")
    w("| loss | seed | pedsafe range | verdict |")
    w("|---|---|---|---|")
    for k, v in TABLE_8_2.items():
        w(f"| {k} | {v:g} | [{_fmt(r[k][0])}, {_fmt(r[k][1])}] | "
          + ("inside" if in82[k] else "**outside**") + " |")
    w("")
    w(f"**Acceptance: {'every' if all_in else 'not every'} Table 9.6 LYLF and LYLC value lies inside "
      f"its range; Table 8.2's NISS, WBFCI and LYLC: "
      f"{'all inside' if all(in82.values()) else 'not all inside'}.**")
    w("")

    w("## One set of unprinted metrics for each design (joint fit, default reading)")
    w("")
    w("A range per loss does not show that the seed's numbers for one design are reachable "
      "together. The coordinate search below looks for one set of unprinted metrics giving the "
      "seed's LYLF and LYLD at once (Table 8.2: NISS, WBFCI and LYLC at once); the grid is coarse, "
      "so the fit is approximate.")
    w("")
    w("| target | speed | design | seed | pedsafe at the fit (± MC se) | unprinted metrics at risk > 0.5 (lowest-level function) |")
    w("|---|---|---|---|---|---|")
    for key, (loss, met) in fits.items():
        label, table, s, d = key
        if label != default.label:
            continue
        if table == "9.6":
            lylc, lylf, lyld = TABLE_9_6[s][d]
            seed_txt = f"LYLF {lylf:g}, LYLD {lyld:g} (LYLC {lylc:g})"
            ped = (f"LYLF {loss['LYLF']:.2f} ± {loss['LYLF_se']:.2f}, LYLD {loss['LYLD']:.2f} ± "
                   f"{loss['LYLD_se']:.2f} (LYLC {loss['LYLC']:.2f})")
        else:
            seed_txt = ", ".join(f"{k} {v:g}" for k, v in TABLE_8_2.items())
            ped = ", ".join(f"{k} {loss[k]:.2f} ± {loss[k + '_se']:.2f}" for k in TABLE_8_2)
        high = _high_metrics(met, s, d)
        w(f"| Table {table} | {s:g} km/h | {d} | {seed_txt} | {ped} | {high} |")
    w("")
    w(f"Table 8.2's NISS and WBFCI are each reachable but not together: the smallest NISS the "
      f"search finds with WBFCI at most {TABLE_8_2['WBFCI']:g} is {least_niss['NISS']:.2f} "
      f"(WBFCI {least_niss['WBFCI']:.2f}, LYLC {least_niss['LYLC']:.2f} y), against the seed's "
      f"{TABLE_8_2['NISS']:g}. WBFCI rests on pedsafe's labelled default FCI table, not the seed's "
      "licensed FCI dictionary (`docs/equations/fci.md`), and Table 8.2 may come from the 260 ms "
      "run (below), whose metrics are not printed.")
    w("")

    w("## Which reading: every component against the seed's numbers")
    w("")
    w("Number of the seed's values inside pedsafe's reachable range, per reading (components in "
      "`docs/equations/seed_reading.md`). Table 9.6: 6 LYLF + 6 LYLC values; Table 8.2: NISS, "
      "WBFCI, LYLC. *c*: corner bounds.")
    w("")
    w("| reading | risk levels | NISS of a region | wrist, lumbar | Table 9.6 LYLF inside | "
      "Table 9.6 LYLC inside | Table 8.2 inside | joint fit of (LYLF, LYLD): worst miss, y | misses |")
    w("|---|---|---|---|---|---|---|---|---|")
    for v in VARIANTS:
        n_f = n_c = 0
        misses = []
        for s, d in cases:
            rr, checks = row_checks(v.label, s, d)
            for k, val in checks[:2]:
                if _inside(val, *rr[k]):
                    n_f += k == "LYLF"
                    n_c += k == "LYLC"
                else:
                    misses.append(f"{k} {d}@{s:g} ({val:g} vs [{_fmt(rr[k][0])}, {_fmt(rr[k][1])}])")
        rr = results[v.label, 40.0, 25]
        n82 = sum(_inside(val, *rr[k]) for k, val in TABLE_8_2.items())
        misses += [f"8.2 {k} ({val:g} vs [{_fmt(rr[k][0])}, {_fmt(rr[k][1])}])"
                   for k, val in TABLE_8_2.items() if not _inside(val, *rr[k])]
        mark = "" if v is default else " *c*"
        worst = max(max(abs(fits[v.label, "9.6", s, d][0]["LYLF"] - TABLE_9_6[s][d][1]),
                        abs(fits[v.label, "9.6", s, d][0]["LYLD"] - TABLE_9_6[s][d][2]))
                    for s, d in cases)
        w(f"| {v.label} | {'brain, neck AIS 2-5' if v.levels == 'seed' else 'Table F.1 AIS 2-4'} | "
          f"{'max(sampled MAIS, code digit)' if v.niss == 'seed' else 'sampled MAIS'} | "
          f"{'substitutes' if v.wrist_lumbar else 'not assessed'} | {n_f}/6 | {n_c}/6{mark} | "
          f"{n82}/3{mark} | {worst:.2f} | {'; '.join(misses) if misses else 'none'} |")
    w("")

    w("## Seed numbers that disagree with each other")
    w("")
    w("- **Table 9.10's LYLD column** is not LYLC - LYLF (Eq 8.5) in any row:")
    w("")
    w("| design | 200 ms: LYLC - LYLF | 200 ms: LYLD printed | 260 ms: LYLC - LYLF | 260 ms: LYLD printed |")
    w("|---|---|---|---|---|")
    for d, ((c0, f0, d0), (c1, f1, d1)) in TABLE_9_10.items():
        w(f"| {d} | {c0 - f0:.1f} | {d0:g} | {c1 - f1:.1f} | {d1:g} |")
    w("")
    gaps = [dd - (cc - ff) for rows in TABLE_9_10.values() for (cc, ff, dd) in rows]
    w(f"  The printed LYLD is {min(gaps):.1f} to {max(gaps):.1f} y above LYLC - LYLF; Table 9.6 "
      "(design 25: 10.9 = 3.0 + 7.9) and every other Table 9.6 row obey Eq 8.5.")
    r = results[default.label, 40.0, 25]
    w("- **Design 25 at 40 km/h has three LYLC values:** 10.9 (Table 9.6), 11.2 (Table 8.2, 50,000 "
      "samples) and 10.8 (Table 9.10, 200 ms). At 50,000 samples the Monte Carlo standard error of "
      "LYLC is about 0.02 y (pedsafe, same design), so 10.8, 10.9 and 11.2 cannot be one run's "
      "sampling noise. Table 8.2's 11.2 equals Table 9.10's 260 ms value (11.2), so Table 8.2 was "
      "probably run on the 260 ms simulation; the 0.1 y between 10.8 and 10.9 is rounding or a "
      "rerun. pedsafe's reachable LYLC range for Table 9.8's design 25 metrics is "
      f"[{_fmt(r['LYLC'][0])}, {_fmt(r['LYLC'][1])}] y: all three values lie "
      + ("inside" if all(_inside(x, *r["LYLC"]) for x in (10.8, 10.9, 11.2)) else "**not** all inside")
      + "; Table 9.10's design 25 LYLD 8.7 and 8.9 lie "
      + ("inside" if all(_inside(x, *r["LYLD"]) for x in (8.7, 8.9)) else "**outside**")
      + f" pedsafe's LYLD range [{_fmt(r['LYLD'][0])}, {_fmt(r['LYLD'][1])}] y, and its LYLF "
      f"3.0 / 3.4 lie " + ("inside" if all(_inside(x, *r["LYLF"]) for x in (3.0, 3.4)) else "**outside**")
      + f" [{_fmt(r['LYLF'][0])}, {_fmt(r['LYLF'][1])}] y. The other Table 9.10 designs have no "
      "printed metrics.")
    w("- Table 8.2's NISS (23.82) and WBFCI (73.7) belong to the same design 25 run; with "
      "Table 9.8's design 25 metrics they need most unprinted regions injured (joint fit above).")
    w("")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(L) + "\n", encoding="utf-8")
    print(f"wrote {args.out} ({evaluations} evaluations, {wall:.0f} s)")


def _high_metrics(met: dict[str, float], speed: float, design: int) -> str:
    """Names of the unprinted metrics set at a risk above one half (their lowest-level function)."""
    lowest = {"NTF": "eq4.5_ntf_ais2", "face_force": "eq4.9_face_force_ais2",
              "clavicle_force": "eq4.10_clavicle_force_ais2", "humerus_moment": "eq4.11_humerus_moment_ais2",
              "forearm_moment": "eq4.12_forearm_moment_ais2", "Cmax_lateral": "eq4.13_cmax_lateral_ais2",
              "abdomen_force_L2": "eq4.15_viano_force_ais2", "abdomen_force_T12": "eq4.15_walfisch_force_ais3",
              "VCmax": "eq4.16_vcmax_ais4", "VCmaxCmax": "eq4.17_vcmaxcmax_ais2",
              "femoral_neck_force": "eq4.19_femoral_neck_force_ais3",
              "femoral_condyle_force": "eq4.22_femoral_condyle_force_ais2",
              "tibial_plateau_force": "eq4.23_tibial_plateau_force_ais2",
              "knee_bending_angle": "eq4.24_knee_bending_angle_ais2", "wrist_force": "sub_wrist_force_ais2",
              "lumbar_force": "sub_lumbar_force_ais2"}
    names = [m for m, fid in lowest.items() if m in met and float(_CAT[fid].cdf(met[m])) > 0.5]
    if "ankle_xversion_angle" in met and float(_CAT["eq4.25_ankle_ais2"].cdf(met["ankle_xversion_angle"], 0.0)) > 0.5:
        names.append("ankle_xversion_angle")
    if "femur_moment_proximal" in met:
        names.append("femur at 1/3 length")
    return ", ".join(names) if names else "none"


if __name__ == "__main__":
    main()
