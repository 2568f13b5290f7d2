"""The simulator contract, the synthetic test double and run_study end to end (threads)."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from pedsafe.errors import InputError
from pedsafe.loss import estimate_batch
from pedsafe.study import LocalExecutor, RunResult, SyntheticSimulator, open_study, run_study
from pedsafe.study.run import RunTask, execute_run, plan_config, resolve_simulator
from pedsafe.study.synthetic import FAIL_SUM, HIC36_RATIO, NOISE_SIGMA, TERMS, _scatter
from pedsafe.vehicle import VehicleDesign, baseline, design_space

SAMPLES = 1000


def _design(**u):
    """A design at the centre of the box except the given normalized coordinates."""
    sp = design_space()
    vec = np.full(len(sp), 0.5)
    for name, value in u.items():
        vec[sp.index(name)] = value
    return VehicleDesign.from_normalized(vec)


# -- RunResult ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("done", "", {}, {}), "status"),
        (("ok", "why", {}, {}), "reason"),
        (("failed", " ", {}, {}), "reason"),
        (("failed", "x", {"HIC15": 1.0}, {}), "metrics"),
        (("ok", "", {"HIC99": 1.0}, {}), "metric"),
        (("ok", "", {"HIC15": -1.0}, {}), "HIC15"),
        (("ok", "", {}, {"wall_s": math.nan}), "summary[wall_s]"),
    ],
)
def test_run_result_validates(args, field):
    with pytest.raises(InputError) as exc:
        RunResult(*args)
    assert exc.value.field == field


# -- synthetic simulator ------------------------------------------------------------------------
def test_synthetic_metrics_follow_the_documented_formula():
    d = baseline()  # u = 1/2 everywhere: every linear and quadratic term vanishes
    for speed in (25.0, 40.0):
        r = SyntheticSimulator(seed=7)(d, speed, 0.3)
        z = _scatter(7, d, speed, len(TERMS))
        for term, zi in zip(TERMS, z, strict=True):
            expected = term.base * (speed / 40.0) ** term.speed_exp * math.exp(NOISE_SIGMA * zi)
            assert r.metrics[term.name] == pytest.approx(expected, rel=1e-12)
        assert r.metrics["HIC36"] == HIC36_RATIO * r.metrics["HIC15"]
        assert r.metrics["Nij"] == max(r.metrics["NTF"], r.metrics["NTE"])
        assert r.summary["head_impact_speed_mps"] == pytest.approx(0.9 * speed / 3.6)


def test_synthetic_sensitivity_signs_and_determinism():
    sim = SyntheticSimulator(seed=1)
    lo, hi = _design(bumper_lead=0.1), _design(bumper_lead=0.9)
    # femur moment coefficient -0.6 on bumper lead: ratio exp(-0.6 * 0.8) apart from the scatter
    r_lo, r_hi = sim(lo, 40.0, 0.2), sim(hi, 40.0, 0.2)
    z_lo = _scatter(1, lo, 40.0, len(TERMS))[[t.name for t in TERMS].index("femur_moment_mid")]
    z_hi = _scatter(1, hi, 40.0, len(TERMS))[[t.name for t in TERMS].index("femur_moment_mid")]
    ratio = r_hi.metrics["femur_moment_mid"] / r_lo.metrics["femur_moment_mid"]
    assert ratio == pytest.approx(math.exp(-0.6 * 0.8 + NOISE_SIGMA * (z_hi - z_lo)), rel=1e-12)
    assert sim(lo, 40.0, 0.2).metrics == r_lo.metrics  # deterministic (wall_s aside)
    assert SyntheticSimulator(seed=2)(lo, 40.0, 0.2).metrics != r_lo.metrics  # seed matters


def test_synthetic_failure_rule_and_head_contact():
    sim = SyntheticSimulator(seed=0)
    bad = _design(bonnet_angle=0.95, windscreen_peak_force=0.95)
    assert 0.95 + 0.95 > FAIL_SUM
    r40 = sim(bad, 40.0, 0.2)
    assert r40.status == "failed" and "bonnet_angle" in r40.reason and r40.metrics == {}
    assert sim(bad, 25.0, 0.25).status == "ok"  # failures only at 40 km/h, as in the seed
    assert sim(_design(bonnet_angle=0.9, windscreen_peak_force=0.9), 40.0, 0.2).status == "ok"
    t_head = SyntheticSimulator.head_impact_time(baseline(), 40.0)
    assert t_head == pytest.approx(0.13)
    early = sim(baseline(), 40.0, 0.5 * t_head)
    assert early.metrics["HIC15"] == 0.0 and "head_impact_time_s" not in early.summary
    assert sim(baseline(), 40.0, 0.2).summary["head_impact_time_s"] == pytest.approx(0.13)


def test_synthetic_rejects_bad_input():
    with pytest.raises(InputError):
        SyntheticSimulator(seed=-1)
    with pytest.raises(InputError):
        SyntheticSimulator()(baseline(), 0.0, 0.2)


def test_execute_run_turns_an_exception_into_a_failed_run():
    def broken(design, speed, end):
        raise FloatingPointError("NaN in qpos at t = 0.0712 s")

    task = RunTask(0, 40.0, 0.2, tuple(baseline().values))
    rec = execute_run(task, broken)
    assert rec.result.status == "failed"
    assert rec.result.reason.startswith("exception FloatingPointError: NaN in qpos at t = 0.0712 s at ")
    rec = execute_run(task, lambda d, v, t: {"HIC15": 1.0})
    assert rec.result.status == "failed" and "not RunResult" in rec.result.reason


def test_mujoco_is_never_silently_replaced_by_the_test_double():
    from pedsafe import impact

    if hasattr(impact, "simulate_run"):
        assert resolve_simulator("mujoco") is impact.simulate_run
    else:
        with pytest.raises(InputError) as exc:
            resolve_simulator("mujoco")
        assert exc.value.field == "--simulator" and "has no simulate_run" in exc.value.allowed
    with pytest.raises(InputError):
        resolve_simulator("madymo")


def test_plan_defaults_are_the_seeds():
    cfg = plan_config("/nonexistent/study", simulator="synthetic")
    assert (cfg.n_designs, cfg.speeds_kph, cfg.end_times_s, cfg.loss_samples) == (250, (25.0, 40.0), (0.25, 0.2), 50_000)
    with pytest.raises(InputError) as exc:
        plan_config("/nonexistent/study", speeds_kph=(30.0,))
    assert exc.value.field == "--end-time"


# -- run_study ----------------------------------------------------------------------------------
class _HalfFails:
    """Fails every design with u[bumper_bottom_depth] < 1/2: exactly half of an even LHS."""

    name = "synthetic"

    def __init__(self):
        self.inner = SyntheticSimulator(seed=5)

    def __call__(self, design, speed, end):
        if design.normalized[0] < 0.5:
            return RunResult("failed", f"test: u[bumper_bottom_depth] = {design.normalized[0]:.3f} < 0.5")
        return self.inner(design, speed, end)


def test_run_study_end_to_end_with_failures(tmp_path):
    with LocalExecutor(2, "threads") as ex:
        s = run_study(tmp_path, designs=6, speeds_kph=(40,), seed=5, simulator=_HalfFails(),
                      loss_samples=SAMPLES, executor=ex, score_chunk_size=2)
    assert (s.runs_total, s.runs_ok, s.runs_failed, s.runs_scored, s.complete) == (6, 3, 3, 3, True)
    study = open_study(tmp_path)
    runs = study.runs()
    failed = runs[runs.status == "failed"]
    assert failed["reason"].str.startswith("test: u[bumper_bottom_depth]").all()
    assert failed["HIC15"].isna().all()
    ok = runs[runs.status == "ok"]
    losses = study.losses()
    assert list(losses.design_id) == list(ok.design_id)
    metric_cols = [c for c in runs.columns if c in {t.name for t in TERMS} | {"HIC36", "Nij"}]
    ref = estimate_batch([r.dropna().to_dict() for _, r in ok[metric_cols].iterrows()], samples=SAMPLES, seed=5)
    np.testing.assert_array_equal(losses["LYLC"].to_numpy(), ref["LYLC"].to_numpy())
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["runs_failed"] == 3 and summary["simulator"] == "synthetic"
    for name in ("designs", "runs", "loss"):
        assert (tmp_path / "results" / f"{name}.parquet").is_file()
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "results" / "loss.parquet"), losses)
    cfg = json.loads((tmp_path / "study.json").read_text())
    assert cfg["n_designs"] == 6 and cfg["seed"] == 5 and cfg["format"] == "pedsafe.study"


def test_run_study_rerun_does_nothing_and_other_plans_are_refused(tmp_path):
    with LocalExecutor(1, "threads") as ex:
        first = run_study(tmp_path, designs=3, speeds_kph=(25, 40), simulator="synthetic", loss_samples=SAMPLES, executor=ex)
        again = run_study(tmp_path, simulator="synthetic", executor=ex)
        assert first.runs_this_call == 6 and again.runs_this_call == 0 and again.scored_this_call == 0
        with pytest.raises(InputError) as exc:
            run_study(tmp_path, designs=4, executor=ex)
        assert exc.value.field == "--designs"
        with pytest.raises(InputError) as exc:
            run_study(tmp_path, end_times_s={40: 0.26}, executor=ex)
        assert exc.value.field == "--end-time"


def _blas_threads(_):
    from threadpoolctl import threadpool_info

    return sorted({int(i["num_threads"]) for i in threadpool_info()})


def test_local_worker_processes_run_single_threaded_blas():
    from pedsafe.study.executors import LocalExecutor

    with LocalExecutor(2, "processes") as ex:
        seen = list(ex.map_unordered(_blas_threads, range(2)))
    assert all(s in ([], [1]) for s in seen), seen
