"""Global sensitivity: Sobol' first-order and total indices with confidence intervals (SALib).

- :mod:`pedsafe.sensitivity.sobol` -- problems over the design space (:func:`design_problem`),
  Saltelli sampling (:func:`sample`), bootstrap-interval indices (:func:`analyze`), the direct
  route (:func:`sobol_indices`, :class:`StudyEvaluator`), the Ishigami and linear checks, and
  the comparison with the study's stepwise regression (:func:`compare_with_regression`)
- :mod:`pedsafe.sensitivity.surrogate` -- cross-validated quadratic response surfaces and
  :func:`surrogate_sobol`, which refuses a surrogate whose CV R^2 is too low

Derivations, checks and decisions: ``docs/sensitivity.md``.
"""

from . import sobol, surrogate
from .sobol import *  # noqa: F403
from .surrogate import *  # noqa: F403

#: The public names of :mod:`~pedsafe.sensitivity.sobol` and :mod:`~pedsafe.sensitivity.surrogate`.
__all__ = [*sobol.__all__, *surrogate.__all__]
