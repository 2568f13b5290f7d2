"""Population-level life years lost: pedestrians and impacts drawn from distributions.

- :class:`PopulationModel` -- stature, mass, sex, age, speed, gait phase, lateral position
- :func:`population_loss` -- population-expected LYLF / LYLD / LYLC of one design, with SEs
- :func:`rank_designs` -- designs ranked by population loss and by the 50th-male loss
- :func:`combined_se` -- standard error of a mean of Monte Carlo estimates

Sources and decisions: ``docs/population.md``.
"""

from . import run
from .model import SCENARIO_COLUMNS, PopulationModel
from .run import *  # noqa: F403

__all__ = ["PopulationModel", "SCENARIO_COLUMNS", *run.__all__]
