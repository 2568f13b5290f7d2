"""The struck pedestrian's covariates that enter the risk functions (age, mass)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import finite_float

__all__ = ["Subject", "DEFAULT_SUBJECT", "DEFAULT_AGE_YEARS", "DEFAULT_MASS_KG"]

#: Default age, years. The seed never states the age it used. 45 y is consistent with the
#: remaining life expectancy the seed's own tables imply (LE - Age ~ 34 y, shared research note
#: equations-check.md section 7, from seed Tables 8.2 and 9.6) against the SSA 2012 period life
#: table for US males, e(45) = 33.97 y; it also sits near the seed's field data (ch. 3: mean age of
#: pedestrian fatalities 46.5 y, median hospitalized adult 47 y).
DEFAULT_AGE_YEARS = 45.0

#: Default body mass, kg: the seed's own figure for the 50th percentile male ("75kg, 176cm",
#: seed ch. 6, shoulder validation after Compigne et al. 2004), which its UVAPED model represents.
#: (The Hybrid III 50M dummy is 77.7 kg; only Eq 4.22 reads mass.)
DEFAULT_MASS_KG = 75.0

_AGE_RANGE = (0.0, 120.0)
_MASS_RANGE = (1.0, 400.0)


@dataclass(frozen=True)
class Subject:
    """Covariates of the struck pedestrian.

    Parameters
    ----------
    age_years : float
        Age in years (0 to 120). The risk functions with an age term were fitted on adult
        cadavers; ages below about 18 y are extrapolation.
    mass_kg : float
        Whole-body mass in kg (1 to 400).
    """

    age_years: float = DEFAULT_AGE_YEARS
    mass_kg: float = DEFAULT_MASS_KG

    def __post_init__(self):
        for name, value, (lo, hi) in (
            ("age_years", self.age_years, _AGE_RANGE),
            ("mass_kg", self.mass_kg, _MASS_RANGE),
        ):
            v = finite_float(value, name, f"a number in [{lo:g}, {hi:g}]", within=(lo, hi))
            object.__setattr__(self, name, v)

    def to_json_dict(self) -> dict:
        """``{"age_years": .., "mass_kg": ..}``."""
        return {"age_years": self.age_years, "mass_kg": self.mass_kg}


#: The seed's pedestrian: a 50th percentile male (see DEFAULT_AGE_YEARS, DEFAULT_MASS_KG).
DEFAULT_SUBJECT = Subject()
