"""Anthropometry of a pedestrian: stature, mass and sex, with the three standard presets.

Lengths of every segment scale with stature, masses with body mass and inertias with
``m L^2`` (segment mass times segment length squared), see :mod:`pedsafe.pedestrian.segments`
and the model README. Joint stiffnesses that come from a gravity (posture) rule scale with
``m g L``; literature stiffnesses are used as published (not scaled).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError, finite_float

__all__ = [
    "Anthropometry",
    "FIFTY_MALE",
    "FIFTH_FEMALE",
    "NINETY_FIFTH_MALE",
    "PRESETS",
    "STATURE_RANGE_M",
    "MASS_RANGE_KG",
    "SEXES",
]

#: Allowed stature range [m]. An adult-model range (the de Leva proportions are adult); a
#: labelled pedsafe bound, not a population limit.
STATURE_RANGE_M = (1.40, 2.10)
#: Allowed body mass range [kg] (labelled pedsafe bound, adult BMI roughly 15..45 over the
#: stature range).
MASS_RANGE_KG = (35.0, 160.0)
#: Allowed sexes: selects the de Leva (1996) male or female mass / COM / gyration columns.
SEXES = ("male", "female")


@dataclass(frozen=True)
class Anthropometry:
    """Stature, body mass and sex of a pedestrian.

    Parameters
    ----------
    stature_m : float
        Standing height [m], in ``STATURE_RANGE_M``.
    mass_kg : float
        Body mass [kg], in ``MASS_RANGE_KG``.
    sex : str
        ``"male"`` or ``"female"`` (de Leva 1996 column set).
    name : str, optional
        Label used in model names (letters, digits and ``_``).

    Raises
    ------
    InputError
        If a value is not finite or out of range, or ``sex`` is unknown.
    """

    stature_m: float
    mass_kg: float
    sex: str = "male"
    name: str = "custom"

    def __post_init__(self):
        for field, value, (lo, hi) in (
            ("stature_m", self.stature_m, STATURE_RANGE_M),
            ("mass_kg", self.mass_kg, MASS_RANGE_KG),
        ):
            v = finite_float(value, field, f"a finite number in [{lo}, {hi}]", within=(lo, hi))
            object.__setattr__(self, field, v)
        if self.sex not in SEXES:
            raise InputError("sex", self.sex, "one of: " + ", ".join(SEXES))
        if not isinstance(self.name, str) or not self.name.replace("_", "").isalnum():
            raise InputError("name", self.name, "letters, digits and '_'")

    @property
    def bmi(self) -> float:
        """Body mass index [kg/m^2]."""
        return self.mass_kg / self.stature_m**2


#: 50th percentile male: 1.76 m, 75 kg -- the seed's 50th male (Bollapragada 2019 §6.3:
#: "the 50th percentile male, which are 75kg, 176cm"); the UVAPED baseline (ch. 6).
FIFTY_MALE = Anthropometry(1.76, 75.0, "male", "50M")
#: 5th percentile female: 1.51 m, 49 kg -- Hybrid III 5th female target anthropometry
#: (Schneider et al. 1983, UMTRI-83-53); labelled: quoted from the dummy specification, the
#: report itself was not readable in our sources.
FIFTH_FEMALE = Anthropometry(1.51, 49.0, "female", "5F")
#: 95th percentile male: 1.88 m, 101 kg -- Hybrid III 95th male target anthropometry
#: (Schneider et al. 1983); labelled as for FIFTH_FEMALE.
NINETY_FIFTH_MALE = Anthropometry(1.88, 101.0, "male", "95M")

#: Presets by their short name (the ``--pedestrian`` values of ``pedsafe simulate``).
PRESETS = {a.name: a for a in (FIFTY_MALE, FIFTH_FEMALE, NINETY_FIFTH_MALE)}
