"""End to end on test-double simulators: known optimum, CRN, resume, fixed/bounds, DOE comparison, CLI."""

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from pedsafe.errors import InputError
from pedsafe.loss import estimate_batch
from pedsafe.optimize import (
    DesignProblem,
    Evaluator,
    OptimizationStore,
    Termination,
    run_optimization,
)
from pedsafe.study import RunResult, SyntheticSimulator, open_study, run_study
from pedsafe.vehicle import VehicleDesign, baseline, design_space

SAMPLES = 2000
RESCORE = 4000
#: Optimum of the bowl simulator (normalized), inside the box.
CENTRE = np.linspace(0.25, 0.75, 21)


class BowlSimulator:
    """Test double with a known optimum: every metric of a fixed synthetic run scaled by
    0.4 + 1.6 d2 / d2_max, d2 = |u - CENTRE|^2, so every metric (and therefore every loss, the
    injury risk functions being increasing) is least at u = CENTRE. (The span was 0.4-1.0 until
    the loss pooled the codes above each region's top level: that flattened this bowl's LYLC to
    0.13 y over the box, within the Monte Carlo steps; 0.4-2.0 spans 0.40 y.)"""

    name = "bowl"

    def __init__(self):
        self.base = SyntheticSimulator(seed=0)(baseline(), 40.0, 0.2).metrics
        self.d2_max = float((np.maximum(CENTRE, 1 - CENTRE) ** 2).sum())

    def __call__(self, design, speed_kph, end_time_s):
        d2 = float(((design.normalized - CENTRE) ** 2).sum())
        f = 0.4 + 1.6 * d2 / self.d2_max
        return RunResult("ok", "", {k: v * f for k, v in self.base.items()}, {})


class CountingSynthetic(SyntheticSimulator):
    """The synthetic simulator, counting its calls (in-process runs only: workers=0)."""

    name = "synthetic-counting"
    calls = 0

    def __call__(self, design, speed_kph, end_time_s):
        type(self).calls += 1
        return super().__call__(design, speed_kph, end_time_s)


def test_end_to_end_finds_the_known_optimum(tmp_path):
    p = DesignProblem("LYLC", speeds_kph=(40,))
    sim = BowlSimulator()
    r = run_optimization(tmp_path / "o", p, simulator=sim, termination=Termination(max_evaluations=300), workers=0,
                         loss_samples=10_000, rescore_samples=RESCORE, plot=False)
    assert r.complete and set(r.optima) == {"combined_optimal"}
    u = np.array(r.optima["combined_optimal"]["normalized"])
    with OptimizationStore(tmp_path / "o", {}, plan_keys=()) as store:
        ev = Evaluator(store, p, sim, (0.2,), 10_000, 0)
        f_opt, f_found, f_start = (float(ev(p.to_free(x))[0][0, 0]) for x in (CENTRE, u, np.full(21, 0.5)))
    start_distance = np.linalg.norm(0.5 - CENTRE)  # CMA-ES starts at the centre of the box
    assert np.linalg.norm(u - CENTRE) < 0.5 * start_distance
    assert (f_start - f_found) >= 0.8 * (f_start - f_opt)  # >= 80 % of the attainable gain
    assert f_found >= f_opt - 1e-3 * f_opt  # nothing beats the true optimum (up to CRN steps)


def test_crn_makes_the_objective_a_deterministic_function_of_the_design(tmp_path):
    p = DesignProblem("LYLC")
    sim = SyntheticSimulator(seed=3)
    z = np.random.default_rng(0).random((3, 21))
    values = []
    for k in range(2):
        with OptimizationStore(tmp_path / f"s{k}", {}) as store:
            values.append(Evaluator(store, p, sim, (0.25, 0.2), SAMPLES, 7)(z)[0])
    np.testing.assert_array_equal(values[0], values[1])
    # equals the loss of the run's metrics scored alone with the same seed (hand-composed)
    d = VehicleDesign.from_normalized(p.to_full(z[0]))
    per_speed = [estimate_batch([dict(sim(d, v, t).metrics)], samples=SAMPLES, seed=7)["LYLC"].iloc[0]
                 for v, t in ((25.0, 0.25), (40.0, 0.2))]
    assert values[0][0, 0] == pytest.approx(0.8 * per_speed[0] + 0.2 * per_speed[1], rel=1e-12)
    # another loss seed gives another Monte Carlo estimate (the objective is not noise-free by luck)
    with OptimizationStore(tmp_path / "s9", {}) as store:
        other = Evaluator(store, p, sim, (0.25, 0.2), SAMPLES, 8)(z)[0]
    assert not np.array_equal(other, values[0])


def _run(path, **kw):
    opts = dict(simulator=CountingSynthetic(seed=5), seed=5, termination=Termination(max_evaluations=60),
                workers=0, loss_samples=SAMPLES, rescore_samples=RESCORE, plot=False)
    opts.update(kw)
    return run_optimization(path, DesignProblem("pareto"), **opts)


def test_interrupted_optimization_resumes_without_resimulating(tmp_path):
    CountingSynthetic.calls = 0
    ref = _run(tmp_path / "ref")
    ref_calls = CountingSynthetic.calls
    assert ref.complete and ref_calls == ref.new_runs
    CountingSynthetic.calls = 0
    part = _run(tmp_path / "resumed", max_new_runs=37)
    assert not part.complete and part.new_runs == 37 and CountingSynthetic.calls == 37
    assert not (tmp_path / "resumed" / "optimum.json").exists()
    done = _run(tmp_path / "resumed")
    assert done.complete
    assert CountingSynthetic.calls == ref_calls  # nothing simulated twice
    assert done.cached_runs >= 37
    a = pd.read_csv(tmp_path / "ref" / "evaluations.csv").drop(columns="design_id")
    b = pd.read_csv(tmp_path / "resumed" / "evaluations.csv").drop(columns="design_id")
    pd.testing.assert_frame_equal(a, b)
    ra = json.loads((tmp_path / "ref" / "optimum.json").read_text())["optima"]
    rb = json.loads((tmp_path / "resumed" / "optimum.json").read_text())["optima"]
    for label in ("fatality_optimal", "disability_optimal", "combined_optimal"):
        assert ra[label]["normalized"] == rb[label]["normalized"]
        assert ra[label]["weighted"] == rb[label]["weighted"]
    # a third call is answered from the ledger alone
    CountingSynthetic.calls = 0
    again = _run(tmp_path / "resumed")
    assert CountingSynthetic.calls == 0 and again.new_runs == 0


def test_pareto_optima_are_ordered_and_rescored(tmp_path):
    r = _run(tmp_path / "p")
    o = r.optima
    f = {k: v["weighted"] for k, v in o.items()}
    # selected on the front with the CRN objective: the fatality optimum has the least LYLF, etc.
    crn = {k: (v["weighted"]["LYLF_optimization_crn"], v["weighted"]["LYLD_optimization_crn"]) for k, v in o.items()}
    assert crn["fatality_optimal"][0] <= min(c[0] for c in crn.values())
    assert crn["disability_optimal"][1] <= min(c[1] for c in crn.values())
    assert sum(crn["combined_optimal"]) <= min(sum(c) for c in crn.values()) + 1e-12
    for v in f.values():  # re-scored: LYLC = LYLF + LYLD (seed Eq 8.5), standard errors > 0
        assert v["LYLC"]["mean"] == pytest.approx(v["LYLF"]["mean"] + v["LYLD"]["mean"], rel=1e-9)
        assert all(v[n]["se"] > 0 for n in ("LYLF", "LYLD", "LYLC"))
    front = pd.read_csv(tmp_path / "p" / "front.csv")
    F = front[["F_LYLF", "F_LYLD"]].to_numpy()
    dominated = [(np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)).any() for i in range(len(F))]
    assert not any(dominated)
    design = VehicleDesign.read_json(tmp_path / "p" / "designs" / "combined_optimal.json")
    np.testing.assert_allclose(design.normalized, o["combined_optimal"]["normalized"], atol=1e-9)


def test_fixed_variables_stay_fixed_and_bounds_hold_in_every_run(tmp_path):
    sp = design_space()
    lead = sp.variables[sp.index("bumper_lead")]
    angle = sp.variables[sp.index("bonnet_angle")]
    lo, hi = angle.lower_printed + 1.0, angle.lower_printed + 3.0
    p = DesignProblem.from_physical("LYLD", fixed={"bumper_lead_mm": 100.0}, bounds={"bonnet_angle_deg": (lo, hi)})
    run_optimization(tmp_path / "f", p, simulator="synthetic", termination=Termination(max_evaluations=40), workers=0,
                     loss_samples=SAMPLES, rescore_samples=RESCORE, plot=False)
    ev = pd.read_csv(tmp_path / "f" / "evaluations.csv")
    x = sp.to_physical(ev[[f"u_{n}" for n in sp.names]].to_numpy())
    np.testing.assert_allclose(x[:, sp.index("bumper_lead")], 0.100, rtol=1e-12)
    a = np.rad2deg(x[:, sp.index("bonnet_angle")])
    assert np.all((a >= lo - 1e-9) & (a <= hi + 1e-9)) and lead.lower < 0.1 < lead.upper


def test_comparison_with_a_doe_study(tmp_path):
    run_study(tmp_path / "doe", designs=12, speeds_kph=(25, 40), seed=5, simulator="synthetic",
              loss_samples=SAMPLES, workers=1)
    r = run_optimization(tmp_path / "o", DesignProblem("LYLC"), simulator="synthetic", seed=5,
                         termination=Termination(max_evaluations=60), workers=0, loss_samples=SAMPLES,
                         rescore_samples=RESCORE, compare_study=tmp_path / "doe")
    (c,) = r.comparison
    loss = open_study(tmp_path / "doe").losses()
    piv = loss.pivot(index="design_id", columns="speed_kph", values="LYLC").dropna()
    weighted = 0.8 * piv[25.0] + 0.2 * piv[40.0]
    assert c["study_design_id"] == int(weighted.idxmin())  # the DOE's best by its own scoring
    assert c["study_loss_own_scoring"] == pytest.approx(float(weighted.min()), rel=1e-12)
    se = np.hypot(c["optimum_loss"]["se"], c["study_best_loss"]["se"])
    assert c["combined_se"] == pytest.approx(se)
    assert c["beats_study_best"] == (c["difference"] > se)
    assert ("does not beat" in c["verdict"]) != c["beats_study_best"]
    assert (tmp_path / "o" / "pareto.png").stat().st_size > 10_000


def test_resume_with_another_plan_is_a_named_error(tmp_path):
    _run(tmp_path / "x", termination=Termination(max_evaluations=20))
    with pytest.raises(InputError, match="problem"):
        run_optimization(tmp_path / "x", DesignProblem("LYLC"), simulator=CountingSynthetic(seed=5), seed=5,
                         workers=0, loss_samples=SAMPLES, rescore_samples=RESCORE, plot=False)


def test_cli(tmp_path):
    from pedsafe.cli import app, register_commands

    register_commands()
    runner = CliRunner()
    res = runner.invoke(app, ["optimize", str(tmp_path / "c"), "--objective", "LYLF", "--simulator", "synthetic",
                              "--evaluations", "30", "--samples", "1000", "--rescore-samples", "2000", "--workers", "0",
                              "--fix", "bumper_lead_mm=100", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["complete"] and "fatality_optimal" in out["optima"]
    assert out["optima"]["fatality_optimal"]["variables"]["bumper_lead_mm"] == pytest.approx(100.0)
    res = runner.invoke(app, ["optimize", str(tmp_path / "d"), "--simulator", "synthetic", "--bound", "bonnet_angle_deg=0:90"])
    assert res.exit_code == 2 and "bonnet_angle_deg" in res.output
    res = runner.invoke(app, ["optimize", str(tmp_path / "e"), "--simulator", "synthetic", "--bound", "bonnet_angle_deg=10"])
    assert res.exit_code == 2 and "NAME=LO:HI" in res.output
