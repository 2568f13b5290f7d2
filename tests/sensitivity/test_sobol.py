"""Sobol' indices: closed-form checks (Ishigami, linear), seeds, the design problem, the study route."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from pedsafe.errors import InputError
from pedsafe.sensitivity import (
    DEFAULT_OUTPUTS,
    StudyEvaluator,
    analyze,
    compare_with_regression,
    design_problem,
    ishigami,
    ishigami_indices,
    ishigami_problem,
    linear_indices,
    sample,
    sobol_indices,
)
from pedsafe.sensitivity.sobol import SobolProblem
from pedsafe.study import LocalExecutor, SyntheticSimulator, open_study
from pedsafe.study.regression import stepwise_lm
from pedsafe.vehicle import VehicleDesign, design_space

#: Tolerance on |estimate - closed form| at N = 2^12 base samples (docs/sensitivity.md: the
#: largest error over seeds 0-4 was 0.006).
TOL = 0.02


# -- closed forms -------------------------------------------------------------------------------
def test_ishigami_closed_form_gives_the_published_indices():
    # the published Ishigami values for a = 7, b = 0.1, to 4 decimals (derivation: docs/sensitivity.md)
    t = ishigami_indices()
    np.testing.assert_allclose(t["S1"], [0.3139, 0.4424, 0.0], atol=5e-5)
    np.testing.assert_allclose(t["ST"], [0.5576, 0.4424, 0.2437], atol=5e-5)


def test_ishigami_closed_form_variance_matches_monte_carlo():
    # V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2 = 13.8446; V1 = (1 + b pi^4/5)^2/2 = 4.3459
    a, b = 7.0, 0.1
    v = a**2 / 8 + b * math.pi**4 / 5 + b**2 * math.pi**8 / 18 + 0.5
    assert v == pytest.approx(13.8446, abs=1e-4)
    x = np.random.default_rng(3).uniform(-math.pi, math.pi, size=(400_000, 3))
    assert np.var(ishigami(x)) == pytest.approx(v, rel=0.01)
    # first-order part of x1: E[f | x1] - f0 = (1 + b E[x3^4]) sin x1, E[x3^4] = pi^4 / 5
    assert np.mean(x[:, 2] ** 4) == pytest.approx(math.pi**4 / 5, rel=0.01)
    # S1 of x1 from the samples alone: variance of the conditional means over 200 bins of x1
    f = ishigami(x)
    bins = np.minimum(((x[:, 0] + math.pi) / (2 * math.pi) * 200).astype(int), 199)
    cond = np.bincount(bins, weights=f, minlength=200) / np.bincount(bins, minlength=200)
    assert ishigami_indices(a, b).loc["x1", "S1"] == pytest.approx(np.var(cond) / np.var(f), abs=0.01)


def test_ishigami_indices_recovered_within_tolerance():
    r = sobol_indices(ishigami_problem(), ishigami, 2**12, seed=0, num_resamples=300)
    assert r.n_evaluations == 2**12 * 5
    t = r.table("y").loc[["x1", "x2", "x3"]]
    exact = ishigami_indices()
    err = (t[["S1", "ST"]] - exact).abs()
    assert (err < TOL).all().all(), err
    # the bootstrap intervals are of the size of the error, not vacuous
    assert (t["S1_conf"] < 0.06).all() and (t["ST_conf"] < 0.06).all()
    assert (err["ST"] < 3 * t["ST_conf"]).all()


def test_ishigami_second_order_s13():
    r = sobol_indices(ishigami_problem(), ishigami, 2**11, seed=1, calc_second_order=True, num_resamples=100)
    s2 = r.second_order.set_index(["variable_1", "variable_2"])["S2"]
    v = 7.0**2 / 8 + 0.1 * math.pi**4 / 5 + 0.01 * math.pi**8 / 18 + 0.5
    assert s2[("x1", "x3")] == pytest.approx(8 * 0.01 * math.pi**8 / 225 / v, abs=0.05)
    assert abs(s2[("x1", "x2")]) < 0.05 and abs(s2[("x2", "x3")]) < 0.05


def test_linear_model_variance_shares():
    coef = np.array([1.0, 2.0, 3.0, 0.0])
    prob = SobolProblem(("x1", "x2", "x3", "x4"), (0.0,) * 4, (1.0,) * 4, ("1",) * 4)
    r = sobol_indices(prob, lambda x: pd.DataFrame({"y": x @ coef}), 2**10, seed=2, num_resamples=100)
    t = r.table("y").loc[["x1", "x2", "x3", "x4"]]
    exact = linear_indices(coef)
    np.testing.assert_allclose(exact["S1"], [1 / 14, 4 / 14, 9 / 14, 0.0])
    np.testing.assert_allclose(t["S1"], exact["S1"], atol=TOL)
    np.testing.assert_allclose(t["ST"], exact["ST"], atol=TOL)
    assert r.influential("y") == ("x3", "x2", "x1")


# -- seeds ----------------------------------------------------------------------------------------
def test_same_seed_same_indices_and_generator_accepted():
    p = ishigami_problem()
    a = sobol_indices(p, ishigami, 2**6, seed=11, num_resamples=50)
    b = sobol_indices(p, ishigami, 2**6, seed=11, num_resamples=50)
    c = sobol_indices(p, ishigami, 2**6, seed=np.random.default_rng(11), num_resamples=50)
    d = sobol_indices(p, ishigami, 2**6, seed=12, num_resamples=50)
    pd.testing.assert_frame_equal(a.indices, b.indices)
    pd.testing.assert_frame_equal(a.indices, c.indices)
    assert not np.allclose(a.indices["S1"], d.indices["S1"])


# -- the design problem -----------------------------------------------------------------------------
def test_design_problem_uses_the_design_space_and_fixed_variables():
    sp = design_space()
    angle = sp.variables[sp.index("bonnet_angle")]
    value = angle.lower + 0.25 * (angle.upper - angle.lower)
    prob = design_problem(fixed={"bonnet_angle": value})
    assert prob.names == sp.names and len(prob.free) == 20
    tab = prob.table()
    np.testing.assert_allclose(tab["si_lower"], sp.lower)
    assert tuple(tab["si_unit"]) == sp.si_units
    smp = sample(prob, 8, seed=0)
    assert smp.x.shape == (8 * (20 + 2), 21)
    assert np.all((smp.x >= 0) & (smp.x <= 1))
    np.testing.assert_allclose(smp.x[:, sp.index("bonnet_angle")], 0.25)
    # the evaluator gets designs that map to SI inside the Table 9.1 box
    x = sp.to_physical(smp.x)
    assert np.all(x >= sp.lower - 1e-12) and np.all(x <= sp.upper + 1e-12)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: sample(ishigami_problem(), 12, seed=0), "n_base"),
        (lambda: sample(ishigami_problem(), 8, seed=-1), "seed"),
        (lambda: design_problem(fixed={"bonnet_angle": 10.0}), "fixed[bonnet_angle]"),
        (lambda: design_problem(fixed={"no_such": 1.0}), "design variable"),
        (lambda: analyze(sample(ishigami_problem(), 8, seed=0), np.ones(39), seed=0), "outputs"),
    ],
)
def test_bad_inputs_raise_named_errors(call, field):
    with pytest.raises(InputError) as info:
        call()
    assert info.value.field == field


def test_non_finite_output_names_output_and_rows():
    smp = sample(ishigami_problem(), 8, seed=0)
    y = ishigami(smp.x)
    y[[3, 7]] = np.nan
    with pytest.raises(InputError) as info:
        analyze(smp, pd.DataFrame({"HIC15": y}), seed=0)
    assert info.value.field == "outputs[HIC15]" and "rows 3, 7" in str(info.value)


def test_constant_output_gives_nan_not_zero():
    smp = sample(ishigami_problem(), 8, seed=0)
    r = analyze(smp, pd.DataFrame({"flat": np.full(smp.n_rows, 2.0), "y": ishigami(smp.x)}), seed=0, num_resamples=20)
    assert r.constant_outputs == ("flat",)
    assert r.table("flat")["ST"].isna().all() and r.table("y")["ST"].notna().all()


# -- the direct route through a study ---------------------------------------------------------------
def test_study_evaluator_runs_the_sample_as_a_resumable_study(tmp_path):
    sp = design_space()
    free = ("bonnet_angle", "bumper_lead", "windscreen_peak_force")
    fixed = {v.name: v.lower + 0.5 * (v.upper - v.lower) for v in sp.variables if v.name not in free}
    prob = design_problem(fixed=fixed)
    smp = sample(prob, 4, seed=5)
    with LocalExecutor(2, "threads") as ex:
        ev = StudyEvaluator(str(tmp_path / "sobol"), simulator="synthetic", speed_kph=25.0, seed=3,
                            loss_samples=200, executor=ex)
        y = ev(smp.x)
        assert list(y.columns) == list(DEFAULT_OUTPUTS) and len(y) == smp.n_rows == 20
        assert np.isfinite(y.to_numpy()).all()
        # each row is the simulator at that design (hand: the test double called directly)
        sim = SyntheticSimulator(seed=3)
        for i in (0, 7, 19):
            m = sim(VehicleDesign.from_normalized(smp.x[i]), 25.0, 0.25).metrics
            assert y.loc[i, "HIC15"] == m["HIC15"]
            assert y.loc[i, "knee_bending_angle"] == m["knee_bending_angle"]
        study = open_study(tmp_path / "sobol")
        np.testing.assert_array_equal(study.design_values()[0], smp.x)
        assert study.counts()["ok"] == 20 and study.counts()["scored"] == 20
        # resumed: nothing re-run, same outputs
        y2 = ev(smp.x)
        summary = json.loads((tmp_path / "sobol" / "summary.json").read_text())
        assert summary["runs_this_call"] == 0
        pd.testing.assert_frame_equal(y, y2)
        # another sample on the same directory is refused
        with pytest.raises(InputError) as info:
            ev(sample(prob, 4, seed=6).x)
        assert info.value.field == "designs_u"
    r = analyze(smp, y, seed=0, num_resamples=20)
    assert set(r.indices["variable"]) == set(free) and set(r.outputs) == set(DEFAULT_OUTPUTS) - set(r.constant_outputs)


# -- comparison with the stepwise regression -----------------------------------------------------------
def test_comparison_with_regression_names_the_same_variables():
    sp = design_space()
    rng = np.random.default_rng(0)
    u = rng.random((120, 21))
    i, j = sp.index("bonnet_angle"), sp.index("bumper_lead")

    def truth(x):
        return pd.DataFrame({"LYLC": 3.0 * x[:, i] + 2.0 * x[:, j]})

    y = truth(u)["LYLC"].to_numpy() + rng.normal(0, 0.01, 120)
    reg = stepwise_lm(pd.DataFrame(u, columns=[v.symbol for v in sp.variables]), y, penter=0.001, premove=0.002)
    r = sobol_indices(design_problem(), truth, 2**9, seed=0, num_resamples=50)
    cmp = compare_with_regression(r, "LYLC", reg)
    infl = cmp[cmp["sobol_influential"]].index.tolist()
    assert infl == ["bonnet_angle", "bumper_lead"]
    assert cmp.loc["bonnet_angle", "regression_terms"].split()[0] == sp.variables[i].symbol
    assert cmp["regression_influential"].sum() == 2 and cmp["agree"].all()
    # the regression polynomial's own total index: shares 9/13 and 4/13 (linear_indices)
    assert cmp.loc["bonnet_angle", "regression_ST"] == pytest.approx(9 / 13, abs=0.01)
    assert cmp.loc["bumper_lead", "regression_rank"] == 2 and cmp.loc["bonnet_length", "regression_rank"] == 3
