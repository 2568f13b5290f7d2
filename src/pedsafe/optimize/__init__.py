"""Optimal front ends: single- and multi-objective optimization of the 21 design variables.

Issue #7 ("Optimization"); the seed (§10.2, chapter 2) named the minimum-fatality,
minimum-disability and combined designs but only picked the best of 250 DOE samples. Problem,
algorithm and termination are separate objects:

- :class:`DesignProblem` (``problem.py``) -- objectives LYLC / LYLF / LYLD at one speed or
  exposure-weighted over speeds, or the LYLF-vs-LYLD Pareto problem; fixed variables and user
  bounds over the normalized Table 9.1 box. Pure.
- :class:`Algorithm`, :class:`Termination`, :func:`minimize` (``algorithms.py``) -- pymoo 0.6.2
  CMA-ES / GA / DE / NSGA-II through ask and tell.
- :class:`OptimizationStore`, :class:`Evaluator` (``store.py``) -- simulate + score with common
  random numbers, every run committed to an SQLite ledger; resume by replay.
- :func:`run_optimization` (``run.py``) -- the whole workflow with re-scoring, the DOE
  comparison and the outputs (``pedsafe optimize``).

Layout, API and decisions: ``docs/optimize.md``.
"""

from .algorithms import (
    ALGORITHMS,
    Algorithm,
    StopOptimization,
    Termination,
    Trace,
    default_algorithm,
    minimize,
)
from .problem import OBJECTIVES, PARETO, DesignProblem, parse_variable_value
from .run import DEFAULT_RESCORE_SAMPLES, OptimizationResult, pareto_figure, run_optimization
from .store import EvaluationBatch, Evaluator, OptimizationStore, design_key, read_plan

__all__ = [
    "DesignProblem",
    "OBJECTIVES",
    "PARETO",
    "parse_variable_value",
    "Algorithm",
    "ALGORITHMS",
    "Termination",
    "Trace",
    "StopOptimization",
    "minimize",
    "default_algorithm",
    "OptimizationStore",
    "Evaluator",
    "EvaluationBatch",
    "design_key",
    "read_plan",
    "run_optimization",
    "OptimizationResult",
    "pareto_figure",
    "DEFAULT_RESCORE_SAMPLES",
]
