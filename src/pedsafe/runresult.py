"""The simulator contract: what a simulator returns for one run (:class:`RunResult`).

A simulator is a picklable callable ``simulator(design, speed_kph, end_time_s) -> RunResult``:
:func:`pedsafe.impact.simulate_run` (MuJoCo) and the study's test double
:class:`pedsafe.study.synthetic.SyntheticSimulator` return one; :mod:`pedsafe.study` and the
layers above it consume it. It depends only on :mod:`pedsafe.metrics`, so the result type costs
nothing to import and sits below both the impact model and the study.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from .errors import InputError, finite_float
from .metrics import Metrics

__all__ = ["STATUSES", "RunResult"]

#: Run statuses.
STATUSES = ("ok", "failed")


@dataclass(frozen=True)
class RunResult:
    """What a simulator returns for one run.

    Attributes
    ----------
    status : {"ok", "failed"}
    reason : str
        ``""`` when ok; otherwise why (e.g. ``"NaN in qpos at t = 0.0712 s"``).
    metrics : mapping of str to float
        :mod:`pedsafe.metrics` names, SI units; empty when failed. Validated on construction
        (known names, finite, non-negative where physical).
    summary : mapping of str to float
        Finite run facts, e.g. ``head_impact_time_s``, ``head_impact_speed_mps``, ``wall_s``.
    """

    status: str
    reason: str
    metrics: Mapping[str, float] = field(default_factory=dict)
    summary: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise InputError("status", self.status, "ok, failed")
        if not isinstance(self.reason, str):
            raise InputError("reason", self.reason, "a string")
        if self.status == "ok" and self.reason:
            raise InputError("reason", self.reason, '"" for an ok run')
        if self.status == "failed" and not self.reason.strip():
            raise InputError("reason", self.reason, "a non-empty reason for a failed run")
        if self.status == "failed" and self.metrics:
            raise InputError("metrics", dict(self.metrics), "no metrics for a failed run")
        metrics = dict(Metrics(dict(self.metrics)).values)
        summary = {}
        for key, value in dict(self.summary).items():
            summary[str(key)] = finite_float(value, f"summary[{key}]")
        object.__setattr__(self, "metrics", metrics)
        object.__setattr__(self, "summary", summary)
