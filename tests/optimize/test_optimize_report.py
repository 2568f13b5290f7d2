"""scripts/optimize_report.py run as a program on tiny budgets: the page, the warm starts it
stored, resume, bad options.

The fast test uses the synthetic test double (the page then says so); the MuJoCo one (the real
problem, 0.05 s end time) is marked slow. The warm starts themselves are tested in
``test_warmstart.py``.
"""

import json
import re

import numpy as np
import pandas as pd
import pytest

from pedsafe.optimize import DesignProblem
from pedsafe.optimize.warmstart import start_point

SCRIPT = "scripts/optimize_report.py"
#: The script's defaults of the full run (its DEFAULT_DOE, DEFAULT_BUDGET), which the page states.
DEFAULT_DOE, DEFAULT_BUDGET = 100, 160



def _args(tmp, *extra):
    return ["--doe", "4", "--budget", "6", "--pop-size", "4", "--samples", "2000", "--rescore-samples", "4000",
            "--workers", "1", "--work", str(tmp / "work"), "--page", str(tmp / "optimization.md"),
            "--figures", str(tmp / "figures"), *extra]


@pytest.fixture(scope="module")
def synthetic_run(run_script, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("optrep")
    assert run_script(SCRIPT, *_args(tmp, "--simulator", "synthetic")).returncode == 0
    return tmp


def test_page_states_every_run_and_a_verdict_per_optimum(synthetic_run):
    page = (synthetic_run / "optimization.md").read_text()
    assert "TEST DOUBLE" in page
    assert f"--doe {DEFAULT_DOE} --budget {DEFAULT_BUDGET} --workers 2" in page  # defaults stated
    rows = re.findall(r"^\| (fatality|disability|combined|pareto) \((LYLF|LYLD|LYLC|pareto)\) \| (cmaes|nsga2) \| (\d+) \((\d+)\)",
                      page, flags=re.M)
    assert [r[0] for r in rows] == ["fatality", "disability", "combined", "pareto"]
    for name, _, _, n_eval, _ in rows:  # the evaluation counts are those of the run directories
        ev = pd.read_csv(synthetic_run / "work" / name / "evaluations.csv")
        assert int(n_eval) == len(ev) >= 6
    # one verdict per optimum: 3 single-objective runs + 3 picks of the Pareto front
    verdicts = re.findall(r"^- \w+ run: \w+_optimal (beats|does not beat) the best DOE design", page, flags=re.M)
    assert len(verdicts) == 6
    for name in ("optimization_pareto.png", "optimization_convergence.png"):
        assert (synthetic_run / "figures" / name).stat().st_size > 10_000
        assert f"](figures/{name})" in page
    links = re.findall(r"\[(\w+\.json)\]\((optimization_designs/\w+\.json)\)", page)
    assert len(links) == 6  # one design file per optimum, beside the page
    from pedsafe.vehicle import VehicleDesign

    for _, rel in links:
        VehicleDesign.read_json(synthetic_run / rel)


def test_verdicts_follow_the_rescored_numbers(synthetic_run):
    for name in ("fatality", "disability", "combined", "pareto"):
        opt = json.loads((synthetic_run / "work" / name / "optimum.json").read_text())
        assert opt["rescore_samples"] == 4000 and opt["rescore_seed"] == 1
        for c in opt["comparison"]:
            a, b = c["optimum_loss"], c["study_best_loss"]
            assert c["difference"] == pytest.approx(b["mean"] - a["mean"])
            assert c["combined_se"] == pytest.approx(np.hypot(a["se"], b["se"]))
            assert c["beats_study_best"] == (c["difference"] > c["combined_se"])
            assert c["study"] == str(synthetic_run / "work" / "doe")


def test_the_stored_plans_start_from_the_doe(synthetic_run):
    """CMA-ES's x0 is the best DOE design of its objective; NSGA-II's first population (--pop-size
    4) is the whole 4-design DOE."""
    work = synthetic_run / "work"
    for name, objective in (("fatality", "LYLF"), ("disability", "LYLD"), ("combined", "LYLC")):
        plan = json.loads((work / name / "optimize.json").read_text())
        assert plan["algorithm"]["x0"] == list(start_point(work / "doe", DesignProblem(objective), "synthetic"))
    plan = json.loads((work / "pareto" / "optimize.json").read_text())
    assert len(plan["algorithm"]["initial"]) == 4


def test_rerun_resumes_from_the_ledgers(run_script, synthetic_run):
    before = {n: pd.read_csv(synthetic_run / "work" / n / "evaluations.csv") for n in ("combined", "pareto")}
    assert run_script(SCRIPT, *_args(synthetic_run, "--simulator", "synthetic")).returncode == 0
    timings = json.loads((synthetic_run / "work" / "timings.json").read_text())
    assert [e["new_runs"] for e in timings["doe"]] == [8, 0]
    for n in ("fatality", "disability", "combined", "pareto"):
        assert timings[n][-1]["new_runs"] == 0 and timings[n][0]["new_runs"] > 0
    for n, ev in before.items():
        pd.testing.assert_frame_equal(pd.read_csv(synthetic_run / "work" / n / "evaluations.csv"), ev)


@pytest.mark.parametrize(("args", "field"), [(("--doe", "0"), "--doe"), (("--end-time", "25=0.2"), "--end-time"),
                                             (("--budget", "0"), "--budget")])
def test_bad_options_are_named(run_script, tmp_path, args, field):
    done = run_script(SCRIPT, *_args(tmp_path, *args))
    assert done.returncode == 2
    assert done.stderr.startswith(f"optimize_report: error: {field}: got ")
    assert not (tmp_path / "work").exists()  # refused before anything is written


@pytest.mark.slow
def test_real_mujoco_problem_on_a_tiny_budget(run_script, tmp_path):
    assert run_script(SCRIPT, *_args(tmp_path, "--end-time", "25=0.05,40=0.05", "--workers", "2")).returncode == 0
    page = (tmp_path / "optimization.md").read_text()
    assert "TEST DOUBLE" not in page and "`pedsafe.impact.simulate_run`" in page
    assert len(re.findall(r"^- \w+ run: \w+_optimal (beats|does not beat)", page, flags=re.M)) == 6
