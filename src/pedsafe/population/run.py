"""Population-expected life years lost of a design, and designs ranked by it.

:func:`population_loss` simulates every scenario of a :class:`PopulationModel` sample against one
design, scores each impact with the scenario's age and mass (risk covariates; LYL uses that age's
remaining life expectancy from the bundled SSA 2012 table) and averages over the scenarios.
:func:`rank_designs` ranks designs by that expectation and by the 50th-male loss side by side.

Standard error of a population mean (``docs/population.md``). Scenario i has the Monte Carlo
estimate y_i with MC standard error s_i; the loss seeds of different scenarios are independent
streams, so y_i = L(theta_i) + e_i with independent e_i. Then

    Var(mean y) = Var_theta(L) / n + mean(s_i^2) / n,

and the sample variance S^2 of the y_i estimates Var_theta(L) + mean(s_i^2). The reported split:

    se_mc^2      = sum(s_i^2) / n^2                       (Monte Carlo part)
    se_between^2 = max(S^2 / n - se_mc^2, 0)               (between-scenario part)
    se^2         = se_between^2 + se_mc^2  (= S^2 / n unless clipped)

Adding S^2 / n and sum(s_i^2) / n^2 would count the Monte Carlo error twice.

Common random numbers: the scenarios come from ``default_rng([seed, 0])`` and scenario i's loss
seed from ``SeedSequence([seed, 1, i])``, whatever the design, so two designs see the same
pedestrians, impacts and virtual-pedestrian draws.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..criteria import evaluate
from ..errors import InputError
from ..impact import Scenario, simulate
from ..loss import estimate
from ..pedestrian import DEFAULT_STANCE, Anthropometry, Stance
from ..risk import DEFAULT_SUBJECT, Subject
from ..study.executors import LocalExecutor
from ..vehicle import VehicleDesign
from .model import PopulationModel

__all__ = [
    "PopulationLoss",
    "population_loss",
    "rank_designs",
    "combined_se",
    "LOSS_NAMES",
    "DEFAULT_LOSS_SAMPLES",
]

#: Losses averaged over the population.
LOSS_NAMES = ("LYLF", "LYLD", "LYLC", "P_death", "NISS", "WBFCI")
#: Virtual pedestrians per scenario (labelled default: 10,000, a fifth of the seed's converged
#: 50,000 (§8.7, Table 8.2); with n scenarios the population mean averages n x 10,000 draws and
#: the reported se_mc shows the Monte Carlo share of the error).
DEFAULT_LOSS_SAMPLES = 10_000
#: Nij intercept set used for every scenario (the seed's 50M set, Table 4.1; labelled: the
#: scaled pedestrians carry no dummy-size Nij set, and one set keeps designs comparable).
NIJ_DUMMY = "50M"


def combined_se(values, mc_se) -> tuple[float, float, float]:
    """Standard error of the mean of Monte Carlo estimates over independent scenarios.

    Parameters
    ----------
    values : array_like, (n,)
        Per-scenario estimates y_i.
    mc_se : array_like, (n,)
        Their Monte Carlo standard errors s_i (independent across scenarios).

    Returns
    -------
    (se, se_between, se_mc) : tuple of float
        ``se_mc = sqrt(sum s_i^2) / n``, ``se_between = sqrt(max(S^2/n - se_mc^2, 0))`` and
        ``se = sqrt(se_between^2 + se_mc^2)`` (module docstring). NaN for n < 2.
    """
    y = np.asarray(values, dtype=float)
    s = np.asarray(mc_se, dtype=float)
    if y.ndim != 1 or s.shape != y.shape:
        raise InputError("mc_se", s.shape, f"an array of the shape of values {y.shape}")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(s)) and np.all(s >= 0)):
        raise InputError("values / mc_se", "non-finite or negative",
                         "finite values and finite standard errors >= 0")
    n = y.size
    if n < 2:
        return math.nan, math.nan, math.nan
    se_mc2 = float(np.sum(s**2)) / n**2
    between2 = max(float(np.var(y, ddof=1)) / n - se_mc2, 0.0)
    return math.sqrt(between2 + se_mc2), math.sqrt(between2), math.sqrt(se_mc2)


@dataclass(frozen=True, eq=False)
class PopulationLoss:
    """Population-expected loss of one design.

    Attributes
    ----------
    summary : pandas.DataFrame
        Index :data:`LOSS_NAMES`; columns ``mean``, ``se``, ``se_between``, ``se_mc`` (years for
        LYL*, probability for P_death, dimensionless NISS and WBFCI), over the ok scenarios.
    scenarios : pandas.DataFrame
        The sampled scenarios with ``status``, ``reason`` and each loss and its ``_se``.
    n : int
        Scenarios drawn.
    n_ok, n_failed : int
        Scenarios scored, and scenarios whose run failed (excluded from the means).
    seed : int
        Seed of the scenarios and of the loss draws.
    loss_samples : int
        Virtual pedestrians per scenario.
    wall_s : float
        Wall time, s.
    """

    summary: pd.DataFrame
    scenarios: pd.DataFrame
    n: int
    n_ok: int
    n_failed: int
    seed: int
    loss_samples: int
    wall_s: float

    @property
    def failures(self) -> pd.DataFrame:
        """``scenario`` and ``reason`` of every failed run."""
        f = self.scenarios[self.scenarios["status"] != "ok"]
        return f[["scenario", "reason"]].reset_index(drop=True)

    def to_json_dict(self) -> dict:
        """``{"LYLC": {"mean", "se", "se_between", "se_mc"}, ..., "n", "n_ok", "n_failed", ...}``."""
        out: dict = {k: {c: float(v) for c, v in row.items()} for k, row in self.summary.iterrows()}
        out.update(n=self.n, n_ok=self.n_ok, n_failed=self.n_failed, seed=self.seed,
                   loss_samples=self.loss_samples, wall_s=self.wall_s,
                   failures=self.failures.to_dict("records"))  # fmt: skip
        return out


# ---------------------------------------------------------------------------------------------
# validation


def _int(name, v, lo):
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
        raise InputError(name, v, f"an integer >= {lo}")
    return int(v)


def _check_common(model, n, seed, workers, loss_samples):
    if model is None:
        model = PopulationModel()
    if not isinstance(model, PopulationModel):
        raise InputError("model", type(model).__name__, "a pedsafe.population.PopulationModel")
    return (model, _int("n", n, 1), _int("seed", seed, 0), _int("workers", workers, 1),
            _int("loss_samples", loss_samples, 2))  # fmt: skip


def _check_design(design, field="design"):
    if not isinstance(design, VehicleDesign):
        raise InputError(field, type(design).__name__, "a pedsafe.vehicle.VehicleDesign")
    return design


# ---------------------------------------------------------------------------------------------
# one task (top level: picklable for worker processes)


def _loss_seed(seed: int, i: int) -> int:
    return int(np.random.SeedSequence([seed, 1, i]).generate_state(1)[0])


def _scenario_of(row: dict, end_time_s, time_step_s) -> tuple[Scenario, float, float]:
    """(Scenario, age_years, mass_kg) of one sampled row; a preset row keeps its key."""
    if row.get("preset"):
        ped = row["preset"]
    else:
        ped = Anthropometry(float(row["stature_m"]), float(row["mass_kg"]), str(row["sex"]),
                            "population")  # fmt: skip
    stance = Stance(struck_side=DEFAULT_STANCE.struck_side,
                    struck_leg_posterior=bool(row["struck_leg_posterior"]))  # fmt: skip
    sc = Scenario(speed_kph=float(row["speed_kph"]), end_time_s=end_time_s,
                  time_step_s=time_step_s, pedestrian=ped, stance=stance,
                  lateral_offset_m=float(row["lateral_offset_m"]))  # fmt: skip
    return sc, float(row["age_years"]), float(row["mass_kg"])


def _task(item) -> dict:
    """Simulate and score one (design, scenario); never raises for a bad run."""
    key, design, row, end_time_s, time_step_s, loss_samples, loss_seed = item
    out = {"key": key, "status": "failed", "reason": ""}
    try:
        sc, age, mass = _scenario_of(row, end_time_s, time_step_s)
        res = simulate(design, sc)
        if not res.ok:
            out["reason"] = res.reason
            return out
        metrics = evaluate(res.channels, dummy=NIJ_DUMMY)
        loss = estimate(metrics, samples=loss_samples, seed=loss_seed,
                        subject=Subject(age_years=age, mass_kg=mass))  # fmt: skip
    except Exception as exc:  # noqa: BLE001 -- any error of one run is that run's failure,
        # reported by type and message and counted in n_failed, never silently dropped
        out["reason"] = f"{type(exc).__name__}: {exc}"
        return out
    out["status"] = "ok"
    for name in LOSS_NAMES:
        out[name] = getattr(loss, name)
        out[f"{name}_se"] = getattr(loss, f"{name}_se")
    return out


def _run_tasks(items, workers: int) -> dict:
    if workers == 1:
        return {r["key"]: r for r in map(_task, items)}
    with LocalExecutor(workers, "processes") as ex:
        return {r["key"]: r for r in ex.map_unordered(_task, items)}


def _summarize(frame: pd.DataFrame) -> pd.DataFrame:
    ok = frame[frame["status"] == "ok"]
    rows = {}
    for name in LOSS_NAMES:
        y = ok[name].to_numpy(float) if len(ok) else np.zeros(0)
        s = ok[f"{name}_se"].to_numpy(float) if len(ok) else np.zeros(0)
        se, between, mc = combined_se(y, s)
        rows[name] = {"mean": float(y.mean()) if y.size else math.nan, "se": se,
                      "se_between": between, "se_mc": mc}  # fmt: skip
    return pd.DataFrame.from_dict(rows, orient="index")[["mean", "se", "se_between", "se_mc"]]


def _frame(scen: pd.DataFrame, results: dict, d: int) -> pd.DataFrame:
    cols = ["status", "reason"] + [c for n in LOSS_NAMES for c in (n, f"{n}_se")]
    recs = []
    for i in scen["scenario"]:
        r = results[(d, int(i))]
        recs.append({c: r.get(c, math.nan if c not in ("status", "reason") else "") for c in cols})
    return pd.concat([scen.reset_index(drop=True), pd.DataFrame(recs)], axis=1)


def _population_items(designs, scen, seed, end_time_s, time_step_s, loss_samples):
    rows = scen.to_dict("records")
    # scenario-major order: consecutive tasks share a pedestrian (its settled pose is cached)
    return [((d, int(r["scenario"])), design, r, end_time_s, time_step_s, loss_samples,
             _loss_seed(seed, int(r["scenario"])))
            for r in rows for d, design in enumerate(designs)]  # fmt: skip


def _build(scen, results, d, seed, loss_samples, wall_s) -> PopulationLoss:
    frame = _frame(scen, results, d)
    n_ok = int((frame["status"] == "ok").sum())
    return PopulationLoss(_summarize(frame), frame, len(frame), n_ok, len(frame) - n_ok, seed,
                          loss_samples, wall_s)  # fmt: skip


def _reference_frame(model: PopulationModel) -> pd.DataFrame:
    """The 50th-male reference rows of :func:`rank_designs`, one per speed of ``model``."""
    return pd.DataFrame({
        "scenario": np.arange(len(model.speeds_kph)), "preset": "50M", "sex": "male",
        "stature_m": math.nan, "mass_kg": DEFAULT_SUBJECT.mass_kg,
        "age_years": DEFAULT_SUBJECT.age_years, "speed_kph": list(model.speeds_kph),
        "struck_leg_posterior": DEFAULT_STANCE.struck_leg_posterior, "lateral_offset_m": 0.0})  # fmt: skip


def _reference_loss(refs, weights, name: str) -> tuple[float, float]:
    """Speed-weighted loss ``sum w_k L_k`` and se ``sqrt(sum w_k^2 se_k^2)`` of the reference
    runs ``refs`` (task results, one per speed); NaN unless every run is ok."""
    if not all(r["status"] == "ok" for r in refs):
        return math.nan, math.nan
    w = np.asarray(weights, dtype=float)
    return (float(np.dot(w, [r[name] for r in refs])),
            float(np.sqrt(np.dot(w**2, [r[f"{name}_se"] ** 2 for r in refs]))))  # fmt: skip


# ---------------------------------------------------------------------------------------------
# public


def population_loss(
    design: VehicleDesign,
    model: PopulationModel | None = None,
    n: int = 1000,
    seed: int = 0,
    workers: int = 1,
    *,
    loss_samples: int = DEFAULT_LOSS_SAMPLES,
    end_time_s: float | None = None,
    time_step_s: float = 1e-4,
) -> PopulationLoss:
    """Population-expected LYLF, LYLD, LYLC (and P(death), NISS, WBFCI) of one design.

    Parameters
    ----------
    design : VehicleDesign
    model : PopulationModel, optional
        Default ``PopulationModel()``.
    n : int
        Scenarios drawn (>= 1; standard errors need >= 2 ok runs).
    seed : int
        Seed of the scenarios and of the loss draws (common random numbers across designs).
    workers : int
        Worker processes (1: in this process).
    loss_samples : int, keyword
        Virtual pedestrians per scenario (``DEFAULT_LOSS_SAMPLES``).
    end_time_s : float, optional, keyword
        Simulated duration of every run, s; default the speed rule of
        :func:`pedsafe.impact.scenario.default_end_time_s` (seed §9.2).
    time_step_s : float, keyword
        Integration step, s.

    Returns
    -------
    PopulationLoss
        Means and standard errors (``se`` combines the between-scenario and Monte Carlo parts,
        module docstring) over the ok runs; failed runs counted in ``n_failed`` and listed in
        ``failures``.
    """
    _check_design(design)
    model, n, seed, workers, loss_samples = _check_common(model, n, seed, workers, loss_samples)
    t0 = time.perf_counter()
    scen = model.sample(n, np.random.default_rng([seed, 0]))
    items = _population_items([design], scen, seed, end_time_s, time_step_s, loss_samples)
    results = _run_tasks(items, workers)
    return _build(scen, results, 0, seed, loss_samples, time.perf_counter() - t0)


def rank_designs(
    designs: Sequence[VehicleDesign],
    model: PopulationModel | None = None,
    n: int = 1000,
    seed: int = 0,
    workers: int = 1,
    *,
    loss_samples: int = DEFAULT_LOSS_SAMPLES,
    end_time_s: float | None = None,
    time_step_s: float = 1e-4,
) -> pd.DataFrame:
    """Designs ranked by population-expected LYLC and by the 50th-male LYLC, side by side.

    The 50th-male reference is the seed's point: the 50M preset in the default stance, struck at
    the centre, age and mass ``DEFAULT_SUBJECT`` (45 y, 75 kg), one run per speed of
    ``model.speeds_kph``, weighted by that distribution (default 25:40 = 4:1); its standard
    error is ``sqrt(sum w_k^2 se_k^2)``. All designs share the scenarios and loss seeds.

    Returns
    -------
    pandas.DataFrame
        One row per design (index = position in ``designs``): ``LYLC_pop``, ``LYLC_pop_se``,
        ``rank_pop``, ``LYLC_50M``, ``LYLC_50M_se``, ``rank_50M``, ``n_ok``, ``n_failed``
        (rank 1 = least loss; ties share the lower rank).
    """
    if isinstance(designs, VehicleDesign) or not isinstance(designs, Sequence) or not designs:
        raise InputError("designs", type(designs).__name__, "a non-empty sequence of VehicleDesign")
    designs = [_check_design(d, f"designs[{i}]") for i, d in enumerate(designs)]
    model, n, seed, workers, loss_samples = _check_common(model, n, seed, workers, loss_samples)
    t0 = time.perf_counter()
    scen = model.sample(n, np.random.default_rng([seed, 0]))
    items = _population_items(designs, scen, seed, end_time_s, time_step_s, loss_samples)
    ref = _reference_frame(model)
    # reference keys are (design + len(designs), speed index): disjoint from the population keys
    ref_items = [((len(designs) + d, int(r["scenario"])), design, r, end_time_s, time_step_s,
                  loss_samples, _loss_seed(seed, int(r["scenario"])))
                 for r in ref.to_dict("records") for d, design in enumerate(designs)]  # fmt: skip
    results = _run_tasks(items + ref_items, workers)
    weights = np.array(list(model.speeds_kph.values()))
    rows = []
    for d in range(len(designs)):
        pop = _build(scen, results, d, seed, loss_samples, time.perf_counter() - t0)
        refs = [results[(len(designs) + d, k)] for k in range(len(weights))]
        lylc, lylc_se = _reference_loss(refs, weights, "LYLC")
        rows.append({"LYLC_pop": pop.summary.loc["LYLC", "mean"],
                     "LYLC_pop_se": pop.summary.loc["LYLC", "se"], "LYLC_50M": lylc,
                     "LYLC_50M_se": lylc_se, "n_ok": pop.n_ok, "n_failed": pop.n_failed})  # fmt: skip
    out = pd.DataFrame(rows)
    out["rank_pop"] = out["LYLC_pop"].rank(method="min").astype("Int64")
    out["rank_50M"] = out["LYLC_50M"].rank(method="min").astype("Int64")
    return out[["LYLC_pop", "LYLC_pop_se", "rank_pop", "LYLC_50M", "LYLC_50M_se", "rank_50M",
                "n_ok", "n_failed"]]  # fmt: skip
