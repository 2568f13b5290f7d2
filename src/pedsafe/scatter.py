"""Scatter as a reported quantity: perturbed copies of one impact and the spread of every output.

A simulated impact is one sample of a response that moves with things no design controls: the
exact speed and where on the front end the pedestrian stands. :func:`jitter_offsets` draws N
perturbed copies of a scenario (speed within +-0.2 m/s, lateral position within +-10 mm),
:func:`jitter_scenarios` applies them, and :func:`spread` / :func:`spread_table` give the median
and spread of every metric and loss over the copies, so a difference between two designs can be
read against the scatter of each (``pedsafe simulate --jitter N``,
``benchmarks/robustness.py``).

The offsets are a Latin hypercube on the box (scipy ``qmc.LatinHypercube``, seeded from a
``numpy.random.Generator``): each of the N strata of each offset holds one copy, so even a
small N covers the whole range. The nominal run is not one of the copies.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from .errors import InputError

__all__ = [
    "JITTER_SPEED_MPS",
    "JITTER_LATERAL_M",
    "MAX_JITTER_COPIES",
    "SUMMARY_QUANTITIES",
    "JitterOffset",
    "CopyResult",
    "JitterResult",
    "Spread",
    "jitter_offsets",
    "jitter_scenarios",
    "impact_values",
    "run_copies",
    "run_jitter",
    "spread",
    "spread_table",
]

#: Half range of the speed perturbation, m/s (labelled: the +-0.2 m/s over which a robust model
#: should barely move; about the speed resolution of a reconstructed crash or a test's
#: +-0.72 km/h).
JITTER_SPEED_MPS = 0.2
#: Half range of the lateral-position perturbation, m (labelled: +-10 mm, the
#: placement tolerance of a test dummy or a reconstruction).
JITTER_LATERAL_M = 0.010
#: Most perturbed copies accepted (labelled: 1000 impacts are hours of simulation; a larger N
#: is a study, ``pedsafe study``).
MAX_JITTER_COPIES = 1000


@dataclass(frozen=True)
class JitterOffset:
    """One perturbed copy: speed and lateral-position offsets from the nominal scenario.

    Attributes
    ----------
    speed_mps : float
        Added to the vehicle speed, m/s.
    lateral_m : float
        Added to ``Scenario.lateral_offset_m``, m.
    """

    speed_mps: float
    lateral_m: float


def jitter_offsets(n: int, rng: np.random.Generator, *, speed_mps: float = JITTER_SPEED_MPS,
                   lateral_m: float = JITTER_LATERAL_M) -> tuple[JitterOffset, ...]:
    """N perturbed copies: a Latin hypercube on [-speed_mps, speed_mps] x [-lateral_m, lateral_m].

    Parameters
    ----------
    n : int
        Number of copies, 1 to :data:`MAX_JITTER_COPIES`.
    rng : numpy.random.Generator
        Source of the hypercube (``numpy.random.default_rng(seed)``).
    speed_mps, lateral_m : float
        Half ranges, m/s and m (>= 0).

    Returns
    -------
    tuple of JitterOffset
    """
    from scipy.stats import qmc

    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_JITTER_COPIES:
        raise InputError("jitter", n, f"an integer from 1 to {MAX_JITTER_COPIES}")
    if not isinstance(rng, np.random.Generator):
        raise InputError("rng", type(rng).__name__, "a numpy.random.Generator")
    for name, v in (("speed_mps", speed_mps), ("lateral_m", lateral_m)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise InputError(name, v, "a finite half range >= 0")
    u = qmc.LatinHypercube(d=2, seed=rng).random(int(n))
    half = np.array([speed_mps, lateral_m], dtype=float)
    x = (2.0 * u - 1.0) * half
    return tuple(JitterOffset(float(a), float(b)) for a, b in x)


def jitter_scenarios(scenario, offsets: Iterable[JitterOffset]) -> tuple:
    """The scenario of each copy (speed in km/h += 3.6 x speed offset; lateral offset added).

    Raises
    ------
    InputError
        If a copy leaves the accepted speed or lateral range (``pedsafe.impact.Scenario``).
    """
    from .impact import Scenario

    if not isinstance(scenario, Scenario):
        raise InputError("scenario", type(scenario).__name__, "a pedsafe.impact.Scenario")
    out = []
    for o in offsets:
        out.append(replace(scenario, speed_kph=scenario.speed_kph + 3.6 * o.speed_mps,
                           lateral_offset_m=scenario.lateral_offset_m + o.lateral_m))
    return tuple(out)


@dataclass(frozen=True)
class Spread:
    """Median and spread of one quantity over perturbed copies.

    Attributes
    ----------
    n : int
        Finite values used (failed copies and undefined values are left out).
    median, minimum, maximum, q25, q75 : float
        Order statistics (``numpy.quantile``, linear interpolation).
    cv : float
        Coefficient of variation: sample standard deviation (ddof = 1) / |mean|; NaN for n < 2
        or a zero mean.
    ratio : float
        max / min; NaN unless every value is > 0 (a ratio of a quantity that reaches 0 says
        nothing).
    """

    n: int
    median: float
    minimum: float
    maximum: float
    q25: float
    q75: float
    cv: float
    ratio: float

    def to_json_dict(self) -> dict:
        """Plain JSON (non-finite numbers as ``null``)."""
        return {k: (v if isinstance(v, int) or math.isfinite(v) else None) for k, v in asdict(self).items()}


def spread(values: Sequence[float]) -> Spread:
    """:class:`Spread` of the finite entries of ``values``.

    Examples
    --------
    >>> from pedsafe.scatter import spread
    >>> s = spread([610.0, 655.0, float("nan"), 700.0])  # a failed copy (NaN) is left out
    >>> s.n, s.median, round(s.ratio, 4), round(s.cv, 4)
    (3, 655.0, 1.1475, 0.0687)
    """
    x = np.asarray(values, dtype=float).ravel()
    x = x[np.isfinite(x)]
    nan = math.nan
    if x.size == 0:
        return Spread(0, nan, nan, nan, nan, nan, nan, nan)
    q25, med, q75 = np.quantile(x, [0.25, 0.5, 0.75])
    mean = float(np.mean(x))
    cv = float(np.std(x, ddof=1) / abs(mean)) if x.size >= 2 and mean != 0 else nan
    lo, hi = float(x.min()), float(x.max())
    ratio = hi / lo if lo > 0 else nan
    return Spread(int(x.size), float(med), lo, hi, float(q25), float(q75), cv, ratio)


def spread_table(samples: Sequence[Mapping[str, float]], names: Iterable[str] | None = None) -> dict[str, Spread]:
    """Spread of each named quantity over samples (one mapping per copy).

    Parameters
    ----------
    samples : sequence of mapping
        ``{name: value}`` per copy (a copy without a name counts as missing).
    names : iterable of str, optional
        Quantities, in output order; default: every name in any sample, first seen first.
    """
    if names is None:
        seen: dict[str, None] = {}
        for s in samples:
            seen.update(dict.fromkeys(s))
        names = list(seen)
    return {n: spread([s.get(n, math.nan) for s in samples]) for n in names}


#: Impact summary entries given a spread beside the metrics and losses (s, m/s, m).
SUMMARY_QUANTITIES = ("head_impact_time_s", "head_impact_speed_mps", "head_wrap_around_distance_m")


@dataclass(frozen=True)
class CopyResult:
    """One perturbed copy: its scenario offsets, status and every number it gave.

    Attributes
    ----------
    offset : JitterOffset
    speed_kph, lateral_offset_m : float
        The copy's scenario values, km/h and m.
    status, reason : str
        As :class:`pedsafe.impact.ImpactResult`.
    values : mapping of str to float
        Every metric (SI, :mod:`pedsafe.metrics` names), every loss mean
        (:data:`pedsafe.loss.METRIC_NAMES`) and :data:`SUMMARY_QUANTITIES`; empty when failed.
    wall_s : float
        Simulation and scoring time, s.
    """

    offset: JitterOffset
    speed_kph: float
    lateral_offset_m: float
    status: str
    reason: str
    values: Mapping[str, float]
    wall_s: float


@dataclass(frozen=True)
class JitterResult:
    """N perturbed copies of one impact and the spread of every output over them.

    Attributes
    ----------
    seed : int
        Seed of the offsets (``numpy.random.default_rng(seed)``) and of each copy's Monte Carlo
        loss (common random numbers: the spread is the physics', not the sampling's).
    speed_half_range_mps, lateral_half_range_m : float
    copies : tuple of CopyResult
    spreads : mapping of str to Spread
        Over the copies that ran (``n`` says how many gave a finite value).
    """

    seed: int
    speed_half_range_mps: float
    lateral_half_range_m: float
    copies: tuple[CopyResult, ...]
    spreads: Mapping[str, Spread]

    @property
    def n_failed(self) -> int:
        return sum(c.status != "ok" for c in self.copies)

    def to_json_dict(self) -> dict:
        """The ``jitter`` entry of ``summary.json``."""
        def num(v):
            return v if math.isfinite(v) else None

        return {"copies": len(self.copies), "failed": self.n_failed, "seed": self.seed,
                "design": "Latin hypercube (scipy.stats.qmc) on speed +- "
                          f"{self.speed_half_range_mps:g} m/s x lateral position +- "
                          f"{self.lateral_half_range_m * 1e3:g} mm; nominal run not included",
                "speed_half_range_mps": self.speed_half_range_mps,
                "lateral_half_range_m": self.lateral_half_range_m,
                "runs": [{"speed_offset_mps": c.offset.speed_mps, "lateral_offset_m": c.offset.lateral_m,
                          "status": c.status, "reason": c.reason, "wall_s": c.wall_s} for c in self.copies],
                "spread": {k: s.to_json_dict() for k, s in self.spreads.items()},
                "values": [{k: num(v) for k, v in c.values.items()} for c in self.copies]}  # fmt: skip

    def csv_text(self) -> str:
        """One row per copy: offsets, status, then every quantity (``jitter.csv``)."""
        names = list(self.spreads)
        head = ["speed_offset_mps", "lateral_offset_m", "speed_kph", "lateral_offset_m_total", "status",
                *names]
        rows = [",".join(head)]
        for c in self.copies:
            vals = [repr(c.values[n]) if n in c.values and math.isfinite(c.values[n]) else "" for n in names]
            rows.append(",".join([repr(c.offset.speed_mps), repr(c.offset.lateral_m), repr(c.speed_kph),
                                  repr(c.lateral_offset_m), c.status, *vals]))
        return "\n".join(rows) + "\n"


def impact_values(result, assessment) -> dict[str, float]:
    """Every metric, loss mean and :data:`SUMMARY_QUANTITIES` of one scored impact."""
    from .loss import METRIC_NAMES

    out = {name: float(v) for name, v in assessment.metrics.values.items()}
    out.update({name: float(getattr(assessment.loss, name)) for name in METRIC_NAMES})
    for key in SUMMARY_QUANTITIES:
        v = result.summary.get(key)
        out[key] = math.nan if v is None else float(v)
    return out


def run_copies(design, scenarios: Sequence, offsets: Sequence[JitterOffset], *, samples: int, seed: int,
               age: float | None = None, mass: float | None = None) -> tuple[CopyResult, ...]:
    """Simulate and score each scenario (:func:`pedsafe.impact.simulate`,
    :func:`pedsafe.assessment.assess` with ``samples``, ``seed``, ``age``, ``mass``)."""
    import time

    from .assessment import assess
    from .impact import simulate

    out = []
    for sc, off in zip(scenarios, offsets, strict=True):
        t0 = time.perf_counter()
        res = simulate(design, sc)
        values: dict[str, float] = {}
        if res.ok:
            a = assess(res.channels, samples=samples, seed=seed, age=age, mass=mass)
            values = impact_values(res, a)
        out.append(CopyResult(off, sc.speed_kph, sc.lateral_offset_m, res.status, res.reason, values,
                              time.perf_counter() - t0))
    return tuple(out)


def run_jitter(design, scenario, n: int, *, seed: int = 0, samples: int = 50_000, age: float | None = None,
               mass: float | None = None, speed_mps: float = JITTER_SPEED_MPS,
               lateral_m: float = JITTER_LATERAL_M) -> JitterResult:
    """N perturbed copies of ``design`` struck in ``scenario``, each simulated and scored.

    Parameters
    ----------
    design : VehicleDesign
    scenario : Scenario
        The nominal scenario; the copies differ in speed and lateral position only.
    n : int
        Number of copies (:func:`jitter_offsets`).
    seed : int
        Seeds the offsets and every copy's loss Monte Carlo.
    samples, age, mass
        As :func:`pedsafe.assessment.assess`.
    speed_mps, lateral_m : float
        Half ranges of the offsets, m/s and m.

    Returns
    -------
    JitterResult
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError("seed", seed, "an integer >= 0")
    offsets = jitter_offsets(n, np.random.default_rng(int(seed)), speed_mps=speed_mps, lateral_m=lateral_m)
    scenarios = jitter_scenarios(scenario, offsets)
    copies = run_copies(design, scenarios, offsets, samples=samples, seed=int(seed), age=age, mass=mass)
    table = spread_table([c.values for c in copies if c.status == "ok"])
    return JitterResult(int(seed), float(speed_mps), float(lateral_m), copies, table)
