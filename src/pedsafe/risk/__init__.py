"""Injury risk: published risk functions (seed Eq 4.1 - 4.25) and P(MAIS = k) for 17 body regions.

- :class:`Subject`, :data:`DEFAULT_SUBJECT` -- covariates (age, mass) of the struck pedestrian
- :func:`evaluate` -- one pedestrian's metrics -> :class:`RegionRisks`
- :func:`evaluate_many` -- many rows of metrics -> ndarray (n, 17, 7) of P(MAIS = k)
- :func:`catalogue` -- every risk function as a frozen object (``.cdf``, ``.sf``)
- :data:`REGION_SPECS` -- which functions feed each region, at which AIS levels (default reading)
- :data:`READINGS`, :func:`region_specs` -- the seed's chapter-9 reading (default) and Table F.1's
"""

from . import catalogue as _catalogue
from . import evaluate as _evaluate
from . import functions, regions, subject
from .catalogue import *  # noqa: F403
from .evaluate import *  # noqa: F403
from .functions import *  # noqa: F403
from .regions import *  # noqa: F403
from .subject import *  # noqa: F403

#: The public names of the submodules.
__all__ = [
    *subject.__all__,
    *_evaluate.__all__,
    *_catalogue.__all__,
    *regions.__all__,
    *functions.__all__,
]
