"""pedsafe.sensitivity.blockwise and .crosscheck: the direct route's block-wise analysis, the
exposure weighting, the sample size for a target interval, and the surrogate and regression
cross-checks, on closed-form models."""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pedsafe.sensitivity import (
    MIN_CV_R2,
    analyze,
    design_problem,
    fit_surrogate,
    linear_indices,
    sample,
)
from pedsafe.sensitivity.blockwise import (
    KEY_METRICS,
    OUTPUTS,
    blockwise_analyze,
    direct_outputs,
    direct_sample,
    needed_n,
)
from pedsafe.sensitivity.crosscheck import (
    Agreement,
    agreement,
    comparisons,
    fit_surrogates,
    regressions,
    standardized_slopes,
    surrogate_indices,
)
from pedsafe.sensitivity.sobol import SobolSample

D = 21


# -- the pieces ----------------------------------------------------------------------------------


def test_blockwise_analysis_drops_whole_base_rows_and_keeps_the_indices():
    """A linear model y = u1 + 2 u2 + 3 u3 (closed form S1 = ST = 1/14, 4/14, 9/14, 0 ...) with
    NaN in one row of each of 10 base blocks: those blocks (23 rows each) are dropped, the rest
    is exactly SALib on the remaining blocks, and the indices stay on the closed form."""
    smp = sample(design_problem(), 256, seed=1)
    c = np.zeros(D)
    c[:3] = (1.0, 2.0, 3.0)
    y = smp.x @ c
    bad_blocks = np.arange(3, 256, 25)[:10]
    y_nan = y.copy()
    y_nan[bad_blocks * (D + 2) + 5] = np.nan  # one A_B^(i) row of each of these blocks
    res, kept = blockwise_analyze(smp, pd.DataFrame({"y": y_nan}), seed=7, num_resamples=20)
    assert kept == {"y": 246}
    keep = np.repeat(~np.isin(np.arange(256), bad_blocks), D + 2)
    sub = SobolSample(smp.problem, smp.x[keep], 246, False, smp.seed)
    ref = analyze(sub, pd.DataFrame({"y": y[keep]}), seed=np.random.default_rng(7), num_resamples=20)
    pd.testing.assert_frame_equal(res.indices, ref.indices)
    exact = linear_indices(c)
    t = res.table("y")
    for i, name in enumerate(design_problem().names[:4]):
        assert t.loc[name, "ST"] == pytest.approx(exact.iloc[i]["ST"], abs=0.03)
        assert t.loc[name, "S1"] == pytest.approx(exact.iloc[i]["S1"], abs=0.05)


def test_blockwise_analysis_skips_an_output_without_two_complete_rows():
    smp = sample(design_problem(), 4, seed=0)
    y = pd.DataFrame({"a": np.arange(smp.n_rows, dtype=float), "b": np.nan})
    y.loc[0, "b"] = 1.0
    res, kept = blockwise_analyze(smp, y, seed=0, num_resamples=10)
    assert kept == {"a": 4, "b": 0} and res.outputs == ("a",)


def test_exposure_weighting_is_four_to_one_normalized():
    f25 = pd.DataFrame({"LYLC": [1.0, 2.0], "LYLF": [0.0, 5.0], "LYLD": [1.0, np.nan]})
    f40 = pd.DataFrame({m: [6.0, 7.0] for m in ("LYLC", "LYLF", "LYLD", *KEY_METRICS)})
    out = direct_outputs({25.0: f25, 40.0: f40})
    assert list(out.columns) == list(OUTPUTS)
    np.testing.assert_allclose(out["LYLC_weighted"], [(4 * 1 + 6) / 5, (4 * 2 + 7) / 5])  # 2.0, 3.0
    np.testing.assert_allclose(out["LYLF_weighted"], [1.2, 5.4])
    assert out["LYLD_weighted"].isna().tolist() == [False, True]
    np.testing.assert_array_equal(out["HIC15_40kph"], [6.0, 7.0])


@pytest.mark.parametrize(("hw", "n", "target", "expected"), [
    (0.4, 16, 0.1, 256),    # (0.4 / 0.1)^2 = 16 x 16 = 256
    (0.4, 16, 0.05, 1024),  # 64 x 16
    (0.3, 16, 0.1, 256),    # 16 x 9 = 144 -> next power of 2
    (0.05, 16, 0.1, 4),     # already narrower: 4
])
def test_needed_base_sample_size_scales_as_one_over_root_n(hw, n, target, expected):
    assert needed_n(hw, n, target) == expected


def test_standardized_slope_is_the_centre_derivative():
    """y = 1 + 2 v1 + 4 v3 + 6 v1:v3 (hand): slope at u = 1/2 of v1 = 2 + 3 = 5, of v3 = 4 + 3 = 7."""
    coef = pd.DataFrame({"estimate": [1.0, 2.0, 4.0, 6.0]}, index=["(Intercept)", "v1", "v3", "v1:v3"])
    reg = SimpleNamespace(coefficients=coef)
    sd_u = np.full(D, 0.25)
    s = standardized_slopes(reg, 2.0, sd_u)
    assert s["bumper_bottom_depth"] == pytest.approx(5 * 0.25 / 2.0)
    assert s["ubrl_height"] == pytest.approx(7 * 0.25 / 2.0)
    assert s.drop(["bumper_bottom_depth", "ubrl_height"]).eq(0.0).all()


def test_surrogate_indices_only_for_outputs_that_pass_the_threshold():
    """An exact quadratic passes (CV R^2 ~ 1, indices on the closed form); pure noise is refused."""
    rng = np.random.default_rng(0)
    u = pd.DataFrame(rng.random((120, D)), columns=design_problem().names)
    t = u.to_numpy() - 0.5
    y = pd.DataFrame({"good": 3 * t[:, 0] + 2 * t[:, 1] * t[:, 2], "noise": rng.normal(size=120)})
    sur = fit_surrogates(u, y, seed=0)
    res, accepted, refused = surrogate_indices(sur, 1024, seed=np.random.default_rng(1), num_resamples=20)
    assert accepted == ["good"] and list(refused) == ["noise"] and refused["noise"] < MIN_CV_R2
    assert res.outputs == ("good",)
    exact = sur.surfaces["good"].indices()  # closed form of the fitted polynomial
    tb = res.table("good")
    assert exact.loc["bumper_bottom_depth", "ST"] == pytest.approx(9 / 12 / (9 / 12 + 4 / 144), abs=0.01)
    assert tb.loc["bumper_bottom_depth", "ST"] == pytest.approx(exact.loc["bumper_bottom_depth", "ST"], abs=0.05)
    # the surrogate fitted per output equals fit_surrogate on that output alone
    alone = fit_surrogate(u, y[["good"]], seed=0).surfaces["good"]
    assert sur.surfaces["good"].cv == alone.cv



def test_independent_scatter_raises_every_total_index_to_its_share():
    """The page's "smallest ST" note: y = u1 + e, e ~ N(0, s^2) independent per row, s^2 = V(u1)
    = 1/12, gives ST_i = (V_Ti + s^2) / (V + s^2) = 1/2 for every variable without effect, and
    ST_1 = 1."""
    smp = sample(design_problem(), 1024, seed=2)
    rng = np.random.default_rng(3)
    y = smp.x[:, 0] + rng.normal(scale=np.sqrt(1 / 12), size=smp.n_rows)
    res, _ = blockwise_analyze(smp, pd.DataFrame({"y": y}), seed=0, num_resamples=10)
    t = res.table("y")
    assert t.loc["bumper_bottom_depth", "ST"] == pytest.approx(1.0, abs=0.08)
    others = t.drop("bumper_bottom_depth")["ST"]
    assert others.min() == pytest.approx(0.5, abs=0.08) and others.max() == pytest.approx(0.5, abs=0.08)


def test_direct_sample_is_the_seeded_saltelli_sample_and_its_generator_continues():
    smp, rng = direct_sample(4, 5)
    again, rng2 = direct_sample(4, 5)
    np.testing.assert_array_equal(smp.x, again.x)
    assert smp.x.shape == (4 * (D + 2), D) and smp.n_base == 4
    ref_rng = np.random.default_rng(5)
    np.testing.assert_array_equal(sample(design_problem(), 4, seed=ref_rng).x, smp.x)
    assert rng.random() == rng2.random() == ref_rng.random()  # the bootstrap draws after the sample


def test_regression_comparison_and_agreement_on_a_linear_doe():
    """y = 3 u1 + 2 u2 (+ 1 % noise) on 200 random designs, one failed run: the stepwise model has
    v1 and v2, the slopes are 3 sd(u1) / sd(y) and 2 sd(u2) / sd(y), both methods call v1, v2
    influential and v1 the most important."""
    rng = np.random.default_rng(4)
    names = list(design_problem().names)
    u = pd.DataFrame(rng.random((200, D)), columns=names)
    y = pd.DataFrame({"y": 3.0 * u[names[0]] + 2.0 * u[names[1]] + rng.normal(scale=0.01, size=200)})
    y.loc[7, "y"] = np.nan
    regs = regressions(u, y)
    reg = regs["y"]
    assert reg.result.n == 199 and {"v1", "v2"} <= set(reg.result.terms)
    assert reg.sd_y == pytest.approx(float(y["y"].std(ddof=1)))
    np.testing.assert_allclose(reg.sd_u, u.drop(index=7).std(ddof=1).to_numpy())
    smp = sample(design_problem(), 256, seed=0)
    c = np.zeros(D)
    c[:2] = (3.0, 2.0)
    res = analyze(smp, pd.DataFrame({"y": smp.x @ c}), seed=np.random.default_rng(0), num_resamples=20)
    (cmp,) = comparisons(res, regs).values()
    for i, coef in enumerate((3.0, 2.0)):
        assert cmp.loc[names[i], "regression_slope_std"] == pytest.approx(coef * reg.sd_u[i] / reg.sd_y, rel=0.02)
    a = agreement(cmp)
    assert isinstance(a, Agreement) and a.n == D
    assert a.top_sobol == a.top_regression == names[0]
    assert {names[0], names[1]} <= set(a.both) and a.agree == int(cmp["agree"].sum())
    assert a.neither == D - len(set(a.sobol) | set(a.regression))
    assert comparisons(None, regs) == {}


def test_standardized_slopes_are_nan_for_a_constant_output():
    coef = pd.DataFrame({"estimate": [1.0, 2.0]}, index=["(Intercept)", "v1"])
    s = standardized_slopes(SimpleNamespace(coefficients=coef), 0.0, np.full(D, 0.25))
    assert s.isna().all() and len(s) == D
