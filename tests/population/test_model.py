"""PopulationModel: defaults from their sources, reproducible sampling, moments within error."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import optimize, stats

from pedsafe.errors import InputError
from pedsafe.population import SCENARIO_COLUMNS, PopulationModel
from pedsafe.population import model as pm

N = 20_000


@pytest.fixture(scope="module")
def draws():
    return PopulationModel().sample(N, np.random.default_rng(7))


def test_sample_is_reproducible_from_a_seed():
    m = PopulationModel()
    a = m.sample(50, np.random.default_rng(3))
    b = m.sample(50, np.random.default_rng(3))
    c = m.sample(50, np.random.default_rng(4))
    pd.testing.assert_frame_equal(a, b)
    assert not a["stature_m"].equals(c["stature_m"])
    assert tuple(a.columns) == SCENARIO_COLUMNS


def test_stature_defaults_reproduce_the_preset_percentiles():
    # 50M = 1.76 m is the male mean, 95M = 1.88 m the male 95th, 5F = 1.51 m the female 5th
    m = PopulationModel()
    mu, sd = m.stature_m["male"]
    assert mu == pytest.approx(1.76)
    assert mu + 1.6448536 * sd == pytest.approx(1.88, abs=1e-6)
    fmu, fsd = m.stature_m["female"]
    assert fmu - 1.6448536 * fsd == pytest.approx(1.51, abs=1e-6)
    assert fmu == pytest.approx(1.6205, abs=5e-4)  # 1.51 / (1 - 1.645 * 0.0730 / 1.76)


def test_mass_passes_through_the_presets():
    m = PopulationModel()
    got = m.mass_kg([1.76, 1.88, 1.51], ["male", "male", "female"])
    np.testing.assert_allclose(got, [75.0, 101.0, 49.0], rtol=1e-12)


def test_a_mass_outside_the_anthropometry_range_is_refused_not_clipped():
    from pedsafe.pedestrian.anthropometry import MASS_RANGE_KG

    steep = PopulationModel(mass_stature_exponent=10.0)
    tall = 1.76 * (MASS_RANGE_KG[1] / 75.0) ** (1 / 10.0) + 0.01  # 10 mm past the upper bound
    with pytest.raises(InputError, match="mass_stature_exponent"):
        steep.mass_kg([1.76, tall], ["male", "male"])
    assert steep.mass_kg([1.76], ["male"])[0] == pytest.approx(75.0)


def test_default_age_median_matches_seed():
    # seed ch. 3: median age of hospitalized adult pedestrians 47 y
    m = PopulationModel()
    median = optimize.brentq(lambda a: m.age_cdf(a) - 0.5, 20.0, 80.0)
    assert median == pytest.approx(47.0, abs=0.5)


def _within(sample_mean, mean, sd, n, k=4.0):
    return abs(sample_mean - mean) < k * sd / math.sqrt(n)


def test_sample_moments_match_the_distributions(draws):
    m = PopulationModel()
    male = draws["sex"] == "male"
    p = male.mean()
    assert _within(p, 0.5, 0.5, N)
    for sex, mask in (("male", male), ("female", ~male)):
        d = m.stature_distribution(sex)
        x = draws.loc[mask, "stature_m"]
        assert _within(x.mean(), d.mean(), d.std(), len(x))
        assert x.std() == pytest.approx(d.std(), rel=0.03)
    # speed 25:40 = 4:1
    assert _within((draws["speed_kph"] == 25.0).mean(), 0.8, 0.4, N)
    assert set(draws["speed_kph"]) == {25.0, 40.0}
    # gait phase 1/2, lateral uniform on [-0.6, 0.6] m (mean 0, sd 1.2 / sqrt 12)
    assert _within(draws["struck_leg_posterior"].mean(), 0.5, 0.5, N)
    lat = draws["lateral_offset_m"]
    assert _within(lat.mean(), 0.0, 1.2 / math.sqrt(12), N)
    assert lat.min() >= -0.6 and lat.max() <= 0.6
    # age: mean of the truncated mixture
    mean_age = sum(w * d.mean() for w, d in m.age_distribution())
    sd_age = math.sqrt(sum(w * (d.var() + d.mean() ** 2) for w, d in m.age_distribution()) - mean_age**2)
    assert _within(draws["age_years"].mean(), mean_age, sd_age, N)
    assert draws["age_years"].between(16.0, 95.0).all()
    # the age sample follows the mixture CDF (Kolmogorov-Smirnov)
    assert stats.kstest(draws["age_years"], m.age_cdf).pvalue > 1e-3
    # mass is the deterministic preset relation of stature
    np.testing.assert_allclose(draws["mass_kg"], m.mass_kg(draws["stature_m"], draws["sex"]))


def test_speed_weights_are_normalized():
    m = PopulationModel(speeds_kph={25: 4, 40: 1})
    assert m.speeds_kph == {25.0: 0.8, 40.0: 0.2}
    assert pm.DEFAULT_SPEEDS_KPH == {25.0: 0.8, 40.0: 0.2}


@pytest.mark.parametrize("kwargs, field", [
    ({"p_male": 1.5}, "p_male"),
    ({"speeds_kph": {100.0: 1.0}}, "speeds_kph"),
    ({"lateral_band_m": (-1.0, 0.0)}, "lateral_band_m"),
    ({"age_mixture": ((1.0, 40.0, -1.0),)}, "age_mixture"),
    ({"stature_m": {"male": (1.76, 0.07)}}, "stature_m"),
])
def test_bad_inputs_name_the_field(kwargs, field):
    with pytest.raises(InputError) as e:
        PopulationModel(**kwargs)
    assert e.value.field == field


def test_sample_rejects_bad_n_and_rng():
    m = PopulationModel()
    with pytest.raises(InputError):
        m.sample(0, np.random.default_rng(0))
    with pytest.raises(InputError):
        m.sample(3, 0)
