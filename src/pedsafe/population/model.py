"""A population of struck pedestrians and impacts: :class:`PopulationModel` and its sampler.

One draw is one impact scenario: sex, stature and mass (a scaled pedestrian), age (risk
covariate and remaining life expectancy), impact speed (exposure distribution), gait phase
(which leg is struck-side forward) and lateral impact position. Every default names its source
or is a labelled default with its derivation; ``docs/population.md`` gives the full record.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

from ..errors import InputError
from ..impact.scenario import MAX_LATERAL_OFFSET_M, MAX_SPEED_KPH, MIN_SPEED_KPH
from ..pedestrian import FIFTH_FEMALE, FIFTY_MALE, NINETY_FIFTH_MALE
from ..pedestrian.anthropometry import MASS_RANGE_KG, STATURE_RANGE_M

__all__ = [
    "PopulationModel",
    "SCENARIO_COLUMNS",
    "Z95",
    "MALE_STATURE_MEAN_M",
    "MALE_STATURE_SD_M",
    "STATURE_CV",
    "FEMALE_STATURE_MEAN_M",
    "FEMALE_STATURE_SD_M",
    "MASS_STATURE_EXPONENT",
    "DEFAULT_SPEEDS_KPH",
    "DEFAULT_AGE_MIXTURE",
    "DEFAULT_AGE_RANGE_Y",
    "DEFAULT_LATERAL_BAND_M",
    "DEFAULT_P_MALE",
    "DEFAULT_P_STRUCK_LEG_POSTERIOR",
    "STATURE_TRUNCATION_SD",
]

#: Standard normal 95th percentile (z such that Phi(z) = 0.95).
Z95 = float(stats.norm.ppf(0.95))

# --- stature -----------------------------------------------------------------------------------
#: Male stature mean, m: the 50th male preset (seed §6.3, "75kg, 176cm"); for a normal stature
#: the 50th percentile is the mean.
MALE_STATURE_MEAN_M = FIFTY_MALE.stature_m
#: Male stature SD, m: from the 50th and 95th male presets (1.76 m, 1.88 m; Hybrid III 95th
#: target, Schneider et al. 1983): (1.88 - 1.76) / z_0.95 = 0.0730 m.
MALE_STATURE_SD_M = (NINETY_FIFTH_MALE.stature_m - FIFTY_MALE.stature_m) / Z95
#: Coefficient of variation of stature, used for both sexes (labelled: only one female preset
#: exists, so the female SD is taken at the male CV, 0.0730 / 1.76 = 4.15 %).
STATURE_CV = MALE_STATURE_SD_M / MALE_STATURE_MEAN_M
#: Female stature mean, m: the 5th female preset (1.51 m) is mean (1 - z_0.95 CV), so the mean is
#: 1.51 / (1 - 1.645 x 0.0415) = 1.620 m (derived, labelled). Check: NHANES 2003-2006 adult
#: women (McDowell et al. 2008, the survey the seed's Table D.1 footnote uses) are about 1.62 m.
FEMALE_STATURE_MEAN_M = FIFTH_FEMALE.stature_m / (1.0 - Z95 * STATURE_CV)
#: Female stature SD, m (derived as above: mean x CV = 1.6205 x 0.04145 = 0.0672 m).
FEMALE_STATURE_SD_M = FEMALE_STATURE_MEAN_M * STATURE_CV
#: Stature draws are truncated at this many SD about the sex mean (labelled: keeps the scaled
#: model inside the adult range the de Leva proportions cover, STATURE_RANGE_M).
STATURE_TRUNCATION_SD = 3.0

# --- mass ----------------------------------------------------------------------------------
#: Mass-stature exponent b of m = m_ref (s / s_ref)^b, through the 50th and 95th male presets:
#: ln(101 / 75) / ln(1.88 / 1.76) = 4.51 (derived, labelled). Mass is a deterministic function of
#: stature and sex (correlation 1 with stature, the percentile-matched preset relation); females
#: use the same b through the 5th female preset (1.51 m, 49 kg).
MASS_STATURE_EXPONENT = math.log(NINETY_FIFTH_MALE.mass_kg / FIFTY_MALE.mass_kg) / math.log(
    NINETY_FIFTH_MALE.stature_m / FIFTY_MALE.stature_m
)

# --- sex, gait, position -----------------------------------------------------------------------
#: Probability that a struck pedestrian is male (labelled default 0.5: the seed gives no sex
#: split of its casualty data; set it from the casualty data at hand).
DEFAULT_P_MALE = 0.5
#: Probability that the struck-side leg is the rear leg of the gait stance (labelled default 0.5:
#: a walking pedestrian is equally likely in either half of the gait cycle; seed silent).
DEFAULT_P_STRUCK_LEG_POSTERIOR = 0.5
#: Lateral impact position band, m: pedestrian y relative to the vehicle centre line, uniform
#: (labelled default: the full band the impact model accepts, +-MAX_LATERAL_OFFSET_M = 0.60 m,
#: the 0.85 m half width less the side edge and a half-body margin; the seed strikes at 0).
DEFAULT_LATERAL_BAND_M = (-MAX_LATERAL_OFFSET_M, MAX_LATERAL_OFFSET_M)

# --- speed -----------------------------------------------------------------------------------
#: Impact speed distribution, km/h -> weight: the seed's exposure weighting 25 : 40 km/h = 4 : 1
#: (seed §9.2, the two DOE speeds and their relative frequency).
DEFAULT_SPEEDS_KPH = {25.0: 0.8, 40.0: 0.2}

# --- age ---------------------------------------------------------------------------------------
#: Age mixture (weight, mean y, SD y) of two normals (labelled default, fitted by hand to the
#: seed's description of its hospitalized adult pedestrians, ch. 3: "bimodal distribution with
#: peaks around 22 and 54 years", "median age of adults (> 15 years) was 47 years"). The modes
#: are the seed's; the weights and SDs are pedsafe's choice, set so that the truncated mixture's
#: median is 47 y (tests/population/test_model.py::test_default_age_median_matches_seed).
DEFAULT_AGE_MIXTURE = ((0.27, 22.0, 4.0), (0.73, 54.0, 15.0))
#: Age support, y (labelled: adults above the seed's 15 y cut, to the life table's useful range).
DEFAULT_AGE_RANGE_Y = (16.0, 95.0)

#: Columns of :meth:`PopulationModel.sample`.
SCENARIO_COLUMNS = ("scenario", "sex", "stature_m", "mass_kg", "age_years", "speed_kph",
                    "struck_leg_posterior", "lateral_offset_m")  # fmt: skip


def _mixture_ok(mix) -> tuple[tuple[float, float, float], ...]:
    try:
        out = tuple((float(w), float(m), float(s)) for w, m, s in mix)
    except (TypeError, ValueError):
        raise InputError("age_mixture", mix, "a sequence of (weight, mean_y, sd_y)") from None
    if not out or any(not (w > 0 and s > 0 and math.isfinite(m)) for w, m, s in out):
        raise InputError("age_mixture", mix, "(weight > 0, finite mean_y, sd_y > 0) triples")
    return out


def _band(name, band, lo, hi) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in band)
    except (TypeError, ValueError):
        raise InputError(name, band, f"a pair (low, high) within [{lo:g}, {hi:g}]") from None
    if not (lo <= a <= b <= hi):
        raise InputError(name, band, f"a pair low <= high within [{lo:g}, {hi:g}]")
    return a, b


def _prob(name, p) -> float:
    if isinstance(p, bool) or not isinstance(p, int | float) or not 0.0 <= p <= 1.0:
        raise InputError(name, p, "a probability in [0, 1]")
    return float(p)


@dataclass(frozen=True)
class PopulationModel:
    """Distributions of the struck pedestrian and the impact (frozen; defaults sourced above).

    Parameters
    ----------
    p_male : float
        Probability the pedestrian is male (labelled default 0.5).
    stature_m : mapping {"male", "female"} -> (mean, sd)
        Normal stature per sex, m, truncated at ``STATURE_TRUNCATION_SD`` and to
        ``STATURE_RANGE_M``. Default from the 5F/50M/95M presets' percentiles.
    mass_stature_exponent : float
        b in ``m = m_ref (s / s_ref)^b`` (reference: 50M for males, 5F for females); a draw outside
        ``MASS_RANGE_KG`` is an error, not clipped.
    age_mixture : sequence of (weight, mean_y, sd_y)
        Normal mixture of age, years, truncated to ``age_range_y``.
    age_range_y : (float, float)
        Age support, years.
    speeds_kph : mapping km/h -> weight
        Discrete impact speed distribution (weights are normalized). Default 25:40 = 4:1.
    p_struck_leg_posterior : float
        Probability that the struck-side leg is the rear leg (gait phase).
    lateral_band_m : (float, float)
        Uniform band of the lateral impact position, m (pedestrian y from the centre line).
    """

    p_male: float = DEFAULT_P_MALE
    stature_m: Mapping[str, tuple[float, float]] = field(default_factory=lambda: {
        "male": (MALE_STATURE_MEAN_M, MALE_STATURE_SD_M),
        "female": (FEMALE_STATURE_MEAN_M, FEMALE_STATURE_SD_M)})  # fmt: skip
    mass_stature_exponent: float = MASS_STATURE_EXPONENT
    age_mixture: tuple = DEFAULT_AGE_MIXTURE
    age_range_y: tuple[float, float] = DEFAULT_AGE_RANGE_Y
    speeds_kph: Mapping[float, float] = field(default_factory=lambda: dict(DEFAULT_SPEEDS_KPH))
    p_struck_leg_posterior: float = DEFAULT_P_STRUCK_LEG_POSTERIOR
    lateral_band_m: tuple[float, float] = DEFAULT_LATERAL_BAND_M

    def __post_init__(self):
        _prob("p_male", self.p_male)
        _prob("p_struck_leg_posterior", self.p_struck_leg_posterior)
        st = {}
        for sex in ("male", "female"):
            try:
                mu, sd = (float(x) for x in self.stature_m[sex])
            except (KeyError, TypeError, ValueError):
                raise InputError("stature_m", self.stature_m,
                                 "{'male': (mean, sd), 'female': (mean, sd)} in m") from None
            if not (STATURE_RANGE_M[0] <= mu <= STATURE_RANGE_M[1] and 0.0 < sd < 0.5):
                raise InputError("stature_m", self.stature_m,
                                 f"means in {STATURE_RANGE_M} m and 0 < sd < 0.5 m")
            st[sex] = (mu, sd)
        object.__setattr__(self, "stature_m", st)
        b = self.mass_stature_exponent
        if isinstance(b, bool) or not isinstance(b, int | float) or not 0.0 <= b <= 10.0:
            raise InputError("mass_stature_exponent", b, "a number in [0, 10]")
        object.__setattr__(self, "age_mixture", _mixture_ok(self.age_mixture))
        object.__setattr__(self, "age_range_y", _band("age_range_y", self.age_range_y, 0.0, 119.0))
        try:
            sp = {float(k): float(w) for k, w in dict(self.speeds_kph).items()}
        except (TypeError, ValueError):
            raise InputError("speeds_kph", self.speeds_kph, "a mapping km/h -> weight") from None
        if not sp or any(not (MIN_SPEED_KPH <= k <= MAX_SPEED_KPH) or not w > 0 for k, w in sp.items()):
            raise InputError("speeds_kph", self.speeds_kph,
                             f"speeds in [{MIN_SPEED_KPH:g}, {MAX_SPEED_KPH:g}] km/h with weights > 0")
        total = sum(sp.values())
        object.__setattr__(self, "speeds_kph", {k: w / total for k, w in sorted(sp.items())})
        object.__setattr__(self, "lateral_band_m", _band(
            "lateral_band_m", self.lateral_band_m, -MAX_LATERAL_OFFSET_M, MAX_LATERAL_OFFSET_M))

    # -- pieces -------------------------------------------------------------------------------
    def mass_kg(self, stature_m, sex) -> np.ndarray:
        """Body mass for stature (m) and sex: ``m_ref (s / s_ref)^b``, kg.

        Raises
        ------
        InputError
            If a mass falls outside MASS_RANGE_KG (not clipped: with the default exponent and
            statures it never does; a steeper exponent or other stature means can push it out).
        """
        s = np.asarray(stature_m, dtype=float)
        male = np.asarray(sex) == "male"
        ref_m = np.where(male, FIFTY_MALE.mass_kg, FIFTH_FEMALE.mass_kg)
        ref_s = np.where(male, FIFTY_MALE.stature_m, FIFTH_FEMALE.stature_m)
        m = ref_m * (s / ref_s) ** self.mass_stature_exponent
        out = (m < MASS_RANGE_KG[0]) | (m > MASS_RANGE_KG[1])
        if np.any(out):
            i = int(np.flatnonzero(np.ravel(out))[0])
            raise InputError(
                "mass_stature_exponent", self.mass_stature_exponent,
                f"an exponent (and statures) giving masses in [{MASS_RANGE_KG[0]:g}, "
                f"{MASS_RANGE_KG[1]:g}] kg; a stature of {np.ravel(s)[i]:.3f} m gives "
                f"{np.ravel(m)[i]:.1f} kg")
        return m

    def _stature_bounds(self, sex: str) -> tuple[float, float]:
        mu, sd = self.stature_m[sex]
        k = STATURE_TRUNCATION_SD
        return max(mu - k * sd, STATURE_RANGE_M[0]), min(mu + k * sd, STATURE_RANGE_M[1])

    def age_distribution(self) -> list[tuple[float, stats.rv_continuous]]:
        """(normalized weight, frozen truncated normal) components of the age mixture, years."""
        lo, hi = self.age_range_y
        tot = sum(w for w, _, _ in self.age_mixture)
        return [(w / tot, stats.truncnorm((lo - m) / s, (hi - m) / s, loc=m, scale=s))
                for w, m, s in self.age_mixture]  # fmt: skip

    def age_cdf(self, age_years) -> np.ndarray:
        """CDF of the truncated age mixture (each component truncated to age_range_y)."""
        a = np.asarray(age_years, dtype=float)
        return sum(w * d.cdf(a) for w, d in self.age_distribution())

    def stature_distribution(self, sex: str) -> stats.rv_continuous:
        """Frozen truncated normal stature of ``sex``, m."""
        mu, sd = self.stature_m[sex]
        lo, hi = self._stature_bounds(sex)
        return stats.truncnorm((lo - mu) / sd, (hi - mu) / sd, loc=mu, scale=sd)

    # -- sampling -----------------------------------------------------------------------------
    def sample(self, n: int, rng: np.random.Generator) -> pd.DataFrame:
        """Draw ``n`` scenarios.

        Parameters
        ----------
        n : int
            Number of scenarios (>= 1).
        rng : numpy.random.Generator
            Source of every draw (reproducible from its seed).

        Returns
        -------
        pandas.DataFrame
            One row per scenario, columns :data:`SCENARIO_COLUMNS`: ``scenario`` (0..n-1),
            ``sex``, ``stature_m`` (m), ``mass_kg`` (kg), ``age_years`` (y), ``speed_kph``
            (km/h), ``struck_leg_posterior`` (bool), ``lateral_offset_m`` (m).
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InputError("n", n, "an integer >= 1 (number of scenarios)")
        if not isinstance(rng, np.random.Generator):
            raise InputError("rng", type(rng).__name__, "a numpy.random.Generator")
        n = int(n)
        male = rng.random(n) < self.p_male
        sex = np.where(male, "male", "female")
        stature = np.empty(n)
        for s, mask in (("male", male), ("female", ~male)):
            k = int(mask.sum())
            if k:
                stature[mask] = self.stature_distribution(s).rvs(size=k, random_state=rng)
        comps = self.age_distribution()
        which = rng.choice(len(comps), size=n, p=[w for w, _ in comps])
        age = np.empty(n)
        for j, (_, d) in enumerate(comps):
            mask = which == j
            if mask.any():
                age[mask] = d.rvs(size=int(mask.sum()), random_state=rng)
        speeds = np.array(list(self.speeds_kph))
        speed = rng.choice(speeds, size=n, p=list(self.speeds_kph.values()))
        posterior = rng.random(n) < self.p_struck_leg_posterior
        lateral = rng.uniform(*self.lateral_band_m, size=n)
        return pd.DataFrame({
            "scenario": np.arange(n), "sex": sex, "stature_m": stature,
            "mass_kg": self.mass_kg(stature, sex), "age_years": age, "speed_kph": speed,
            "struck_leg_posterior": posterior, "lateral_offset_m": lateral,
        })  # fmt: skip
