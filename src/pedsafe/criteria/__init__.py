"""Injury criteria: one metric value per body region from channels (seed chapter 4, Table 8.1).

:func:`evaluate` computes every metric whose channels are present. The criteria functions are also
usable alone, at two levels: array functions on plain samples (no filtering) and Channel functions
that apply the SAE J211/1 filter class first.

Modules: :mod:`~pedsafe.criteria.head` (HIC, BrIC, UBrIC), :mod:`~pedsafe.criteria.neck` (Nij),
:mod:`~pedsafe.criteria.thorax` (Cmax, VC), :mod:`~pedsafe.criteria.abdomen` (VCmaxCmax),
:mod:`~pedsafe.criteria.limbs` (peak forces and bending moments), :mod:`~pedsafe.criteria.knee`,
:mod:`~pedsafe.criteria.ankle`, :mod:`~pedsafe.criteria.contact` (head impact time and speed).
"""

from . import abdomen, ankle, contact, head, knee, limbs, neck, thorax
from .abdomen import *  # noqa: F403
from .ankle import *  # noqa: F403
from .contact import *  # noqa: F403
from .evaluate import evaluate
from .head import *  # noqa: F403
from .knee import *  # noqa: F403
from .limbs import *  # noqa: F403
from .neck import *  # noqa: F403
from .thorax import *  # noqa: F403

#: Every submodule's public names, and :func:`evaluate`.
__all__ = [
    "evaluate",
    *head.__all__,
    *neck.__all__,
    *thorax.__all__,
    *abdomen.__all__,
    *limbs.__all__,
    *knee.__all__,
    *ankle.__all__,
    *contact.__all__,
]
