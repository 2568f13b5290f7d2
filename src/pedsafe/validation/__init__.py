"""Biofidelity evidence: objective rating of model signals against test signals.

:func:`iso18571` rates a test (model) time history against a reference (test-rig) time history
with the ISO/TS 18571:2014 corridor, phase, magnitude and slope scores and their weighted total;
the equation record is ``docs/equations/iso18571.md``. :data:`MODES` is the table of validation
modes and :func:`run_mode` runs any of them (``pedsafe.validation.modes``).
"""

from .iso18571 import Rating, grade_of, iso18571

__all__ = ["Rating", "grade_of", "iso18571",
           "FAMILIES", "MODES", "ModeSpec", "mode", "run_mode"]

# the table imports every rig (MuJoCo, the pedestrian, the impact pipeline): read on first use
_FROM_MODES = frozenset({"FAMILIES", "MODES", "ModeSpec", "mode", "run_mode"})


def __getattr__(name):
    if name in _FROM_MODES:
        from . import modes

        return getattr(modes, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
