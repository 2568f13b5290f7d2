"""pedsafe: pedestrian-protection design of vehicle front ends, scored by life years lost.

Stages (each usable on its own):

- :mod:`pedsafe.signals`  -- channels (time histories, SI units), readers, SAE J211 filters
- :mod:`pedsafe.criteria` -- injury metrics from channels (HIC, BrIC, UBrIC, Nij, Cmax, ...)
- :mod:`pedsafe.risk`     -- injury risk functions and P(MAIS = k) for the 17 body regions
- :mod:`pedsafe.loss`     -- Monte Carlo poly-trauma loss: NISS, WBFCI, P(death), LYLF/LYLD/LYLC
- :mod:`pedsafe.vehicle`, :mod:`pedsafe.pedestrian` -> :mod:`pedsafe.impact` -- the MuJoCo impact
- :mod:`pedsafe.study`, :mod:`pedsafe.optimize`, :mod:`pedsafe.population`,
  :mod:`pedsafe.sensitivity`, :mod:`pedsafe.validation` -- on top of one impact

The front door: ``pedsafe.simulate(design, scenario)`` (one impact), ``pedsafe.assess(channels)``
(metrics, risks and loss of one impact), ``pedsafe.baseline()`` (the mid-point design) and
``pedsafe.Scenario``. Everything is imported on first use, so ``import pedsafe`` stays cheap
(no MuJoCo, SciPy or pandas until a stage is touched).
"""

from importlib import import_module

from ._version import __version__

#: Stage sub-packages reachable as attributes (imported on first use).
_STAGES = ("signals", "criteria", "risk", "loss", "vehicle", "pedestrian", "impact", "study",
           "optimize", "population", "sensitivity", "validation", "assessment", "provenance")
#: Front-door names and the module that defines each.
_NAMES = {"simulate": "impact", "Scenario": "impact", "assess": "assessment",
          "baseline": "vehicle", "VehicleDesign": "vehicle"}

__all__ = ["__version__", "simulate", "Scenario", "assess", "baseline", "VehicleDesign", *_STAGES]


def __getattr__(name: str):
    if name in _NAMES:
        value = getattr(import_module(f".{_NAMES[name]}", __name__), name)
    elif name in _STAGES:
        value = import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'pedsafe' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
