"""population_loss and rank_designs: SE formula, end-to-end run, common random numbers."""

import math

import numpy as np
import pandas as pd
import pytest

from pedsafe.errors import InputError
from pedsafe.impact import Scenario
from pedsafe.population import (
    LOSS_NAMES,
    PopulationModel,
    combined_se,
    population_loss,
    rank_designs,
)
from pedsafe.vehicle import VehicleDesign, baseline

FAST = {"loss_samples": 2000, "end_time_s": 0.06}


def test_combined_se_constructed_case():
    # y = (1, 2, 3, 6): S^2 = 14/3, S^2/n = 7/6; s = (0.1, 0.2, 0.2, 0.4): sum s^2 = 0.25,
    # se_mc^2 = 0.25 / 16; se_between^2 = 7/6 - 0.25/16; se^2 = 7/6
    se, between, mc = combined_se([1.0, 2.0, 3.0, 6.0], [0.1, 0.2, 0.2, 0.4])
    assert mc == pytest.approx(math.sqrt(0.25) / 4)
    assert between == pytest.approx(math.sqrt(7 / 6 - 0.25 / 16))
    assert se == pytest.approx(math.sqrt(7 / 6))


def test_combined_se_clips_between_at_zero_and_is_nan_for_one():
    se, between, mc = combined_se([1.0, 1.0], [0.5, 0.5])
    assert between == 0.0 and se == pytest.approx(mc) and mc == pytest.approx(math.sqrt(0.5) / 2)
    assert all(math.isnan(v) for v in combined_se([1.0], [0.1]))


@pytest.mark.parametrize("values, mc_se", [([1.0, 2.0], [-0.1, 0.1]), ([1.0, 2.0], [math.nan, 0.1]),
                                           ([1.0, math.inf], [0.1, 0.1])])
def test_combined_se_refuses_negative_or_non_finite_input(values, mc_se):
    with pytest.raises(InputError, match="mc_se"):
        combined_se(values, mc_se)


def test_combined_se_is_calibrated_by_simulation():
    # scenario losses L ~ N(5, 1); MC errors e_i ~ N(0, s_i); the se of the mean of n estimates
    rng = np.random.default_rng(0)
    n, reps = 20, 4000
    s = np.linspace(0.2, 1.0, n)
    means, ses = [], []
    for _ in range(reps):
        y = rng.normal(5.0, 1.0, n) + rng.normal(0.0, s)
        means.append(y.mean())
        ses.append(combined_se(y, s)[0])
    true_sd = math.sqrt((1.0 + np.mean(s**2)) / n)
    assert np.std(means) == pytest.approx(true_sd, rel=0.05)
    assert np.sqrt(np.mean(np.square(ses))) == pytest.approx(true_sd, rel=0.05)


@pytest.fixture(scope="module")
def two_designs():
    b = baseline()
    other = VehicleDesign.from_mapping({**b.to_mapping(), "bonnet_angle_deg": 12.0})
    return [b, other]


@pytest.fixture(scope="module")
def ranking(two_designs):
    return rank_designs(two_designs, n=4, seed=2, **FAST)


def test_population_loss_end_to_end(two_designs):
    res = population_loss(two_designs[0], n=4, seed=2, **FAST)
    assert res.n == 4 and res.n_ok + res.n_failed == 4
    assert list(res.summary.index) == list(LOSS_NAMES)
    assert list(res.summary.columns) == ["mean", "se", "se_between", "se_mc"]
    assert res.n_ok >= 2
    assert np.isfinite(res.summary.to_numpy()).all()
    ok = res.scenarios[res.scenarios["status"] == "ok"]
    # the mean is the plain mean of the ok scenarios, and LYLC = LYLF + LYLD per scenario
    assert res.summary.loc["LYLC", "mean"] == pytest.approx(ok["LYLC"].mean())
    np.testing.assert_allclose(ok["LYLC"], ok["LYLF"] + ok["LYLD"], rtol=1e-9)
    assert (res.summary["se"] >= res.summary["se_mc"]).all()
    assert len(res.failures) == res.n_failed
    assert res.to_json_dict()["n"] == 4


def test_same_design_twice_gives_identical_results(two_designs):
    a = population_loss(two_designs[0], n=3, seed=5, **FAST)
    b = population_loss(two_designs[0], n=3, seed=5, **FAST)
    pd.testing.assert_frame_equal(a.summary, b.summary)
    pd.testing.assert_frame_equal(a.scenarios, b.scenarios)


def test_rank_designs_uses_common_random_numbers(two_designs, ranking):
    # rank_designs' population columns are population_loss of each design on the same seed
    for d, design in enumerate(two_designs):
        single = population_loss(design, n=4, seed=2, **FAST)
        assert ranking.loc[d, "LYLC_pop"] == single.summary.loc["LYLC", "mean"]
    assert list(ranking.columns) == ["LYLC_pop", "LYLC_pop_se", "rank_pop", "LYLC_50M",
                                     "LYLC_50M_se", "rank_50M", "n_ok", "n_failed"]
    assert np.isfinite(ranking[["LYLC_pop", "LYLC_pop_se", "LYLC_50M", "LYLC_50M_se"]].to_numpy(float)).all()
    assert sorted(ranking["rank_pop"]) in ([1, 2], [1, 1])


def test_lateral_offset_moves_the_vehicle_centre_line():
    from pedsafe.impact import ImpactRun

    with pytest.raises(InputError) as e:
        Scenario(lateral_offset_m=0.7)
    assert e.value.field == "lateral_offset_m"
    assert Scenario().lateral_offset_m == 0.0
    run = ImpactRun(baseline(), Scenario(speed_kph=25.0, end_time_s=0.02, lateral_offset_m=0.3)).setup()
    assert run.contact.y_centre == -0.3  # pedestrian at +0.3 m from the centre line


def test_bad_arguments_raise_input_error(two_designs):
    with pytest.raises(InputError):
        population_loss("baseline", n=2)
    with pytest.raises(InputError):
        population_loss(two_designs[0], model=PopulationModel, n=2)
    with pytest.raises(InputError):
        rank_designs([], n=2)


def test_worker_processes_give_the_serial_result(two_designs):
    serial = population_loss(two_designs[0], n=3, seed=9, **FAST)
    pooled = population_loss(two_designs[0], n=3, seed=9, workers=2, **FAST)
    pd.testing.assert_frame_equal(serial.summary, pooled.summary)
