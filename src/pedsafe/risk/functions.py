"""Injury risk functions as small frozen objects, in the style of scipy.stats frozen distributions.

Each object maps one or more injury metrics (given in SI units, as named in :mod:`pedsafe.metrics`)
to P(AIS >= k) for one AIS level k. The parameters are those of the published fit, in the units the
function was fitted in (``units``); the SI -> fit-unit conversion happens inside the object
(:meth:`RiskFunction.to_fit_units`), using the factors of :mod:`pedsafe.units`, so that e.g. a knee
angle in rad is read as deg by a function fitted in deg.

Families (``x`` in fit units, one predictor unless stated):

- :class:`NormalRisk`     P = Phi((x - mu) / sigma)
- :class:`LognormalRisk`  P = Phi((ln x - mu) / sigma)
- :class:`LogisticRisk`   P = 1 / (1 + exp(alpha - beta x))
- :class:`WeibullRisk`    P = 1 - exp(-(x / scale) ** shape)
- :class:`GumbelRisk`     P = 1 - exp(-exp(intercept + slope ln x0 + sum_j c_j x_j))
  (the Weibull accelerated-failure-time form; extra predictors enter linearly)

Covariates (age, mass) are bound at construction: the catalogue evaluates the age/mass terms of a
published function for a :class:`~pedsafe.risk.subject.Subject` and stores them in the parameters,
recording the values in ``covariates``.

Public methods (:meth:`~RiskFunction.cdf`, :meth:`~RiskFunction.sf`) validate their input; the
private ``_cdf`` / ``_sf`` compute on arrays already in fit units. ``sf`` is computed directly (not
as ``1 - cdf``) so that it keeps full relative precision in the upper tail.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import expit, ndtr

from ..errors import InputError
from ..metrics import metric_spec
from ..units import to_si

__all__ = [
    "RiskFunction",
    "NormalRisk",
    "LognormalRisk",
    "LogisticRisk",
    "WeibullRisk",
    "GumbelRisk",
    "si_to_fit_factor",
]


def si_to_fit_factor(unit: str) -> float:
    """Factor f such that ``value_in_unit = value_si * f``.

    Uses :func:`pedsafe.units.to_si`, the one table of unit factors: f = 1 / (1 unit in SI).
    E.g. ``si_to_fit_factor("deg") == 180 / pi``, ``"kN" -> 1e-3``, ``"%" -> 100``.
    Units that are not in :mod:`pedsafe.units` (e.g. the HIC unit ``"g^2.5 s"``) must equal the
    metric's own unit and convert with factor 1.
    """
    one_in_si, _ = to_si(1.0, unit, field="unit of fit")
    return 1.0 / float(one_in_si)


def _log(x):
    with np.errstate(divide="ignore"):
        return np.log(x)


@dataclass(frozen=True, kw_only=True)
class RiskFunction:
    """Base class: one published injury risk function at one AIS level.

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``"eq4.3_hic15_ais2"`` (seed equation, predictor, AIS level).
    metrics : tuple of str
        Metric names read (plain names of :mod:`pedsafe.metrics`), in SI units.
    units : tuple of str
        Unit each metric was fitted in (``"deg"``, ``"kN"``, ``"%"``, ...), same order as ``metrics``.
    ais : int
        The function gives P(AIS >= ais).
    source : str
        Where the function and its coefficients come from.
    note : str
        Correction or caveat (empty when implemented as printed).
    covariates : tuple of (str, float)
        Covariate values bound into the parameters, e.g. ``(("age_years", 45.0),)``.

    Examples
    --------
    Frozen, like a ``scipy.stats`` distribution: ``cdf`` and ``sf`` take metric values in SI.

    >>> from pedsafe.risk import catalogue
    >>> f = catalogue()["eq4.3_hic15_ais2"]
    >>> type(f).__name__, f.metrics, f.units, f.ais
    ('LognormalRisk', ('HIC15',), ('g^2.5 s',), 2)
    >>> f.cdf([500.0, 1000.0, 1500.0]).round(4)
    array([0.1876, 0.4737, 0.6606])
    >>> round(float(f.cdf(1000.0) + f.sf(1000.0)), 12)
    1.0
    >>> f.cdf(-5.0)
    Traceback (most recent call last):
    ...
    pedsafe.errors.InputError: HIC15: got -5.0; allowed: values >= 0 (g^2.5 s): a peak magnitude
    """

    id: str
    metrics: tuple[str, ...]
    units: tuple[str, ...]
    ais: int
    source: str
    note: str = ""
    covariates: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        if len(self.metrics) != len(self.units):
            raise InputError("units", self.units, f"one unit per metric ({len(self.metrics)})")
        for m, u in zip(self.metrics, self.units, strict=True):
            spec = metric_spec(m)
            if u != spec.unit:
                si_to_fit_factor(u)  # raises InputError for an unknown unit
        if not 1 <= self.ais <= 6:
            raise InputError("ais", self.ais, "an AIS level 1..6")

    # --- units -----------------------------------------------------------------------------
    def fit_factors(self) -> tuple[float, ...]:
        """Per metric, the factor from SI to the unit of fit (1.0 where they agree)."""
        return tuple(
            1.0 if u == metric_spec(m).unit else si_to_fit_factor(u)
            for m, u in zip(self.metrics, self.units, strict=True)
        )

    def to_fit_units(self, *values_si) -> tuple[np.ndarray, ...]:
        """Convert metric values from SI to the units of fit (no validation)."""
        return tuple(
            np.asarray(v, dtype=float) * f
            for v, f in zip(values_si, self.fit_factors(), strict=True)
        )

    # --- public, validating -------------------------------------------------------------------
    def _validated(self, values) -> tuple[np.ndarray, ...]:
        if len(values) != len(self.metrics):
            raise InputError(
                self.id, len(values), f"{len(self.metrics)} value(s): {', '.join(self.metrics)}"
            )
        out = []
        for name, v in zip(self.metrics, values, strict=True):
            try:
                arr = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                raise InputError(name, v, "a finite number or array of them") from None
            if not np.all(np.isfinite(arr)):
                bad = arr[~np.isfinite(arr)].flat[0]
                raise InputError(name, float(bad), "finite numbers (no NaN or inf)")
            spec = metric_spec(name)
            if spec.nonnegative and np.any(arr < 0.0):
                bad = arr[arr < 0.0].flat[0]
                raise InputError(name, float(bad), f"values >= 0 ({spec.unit}): a peak magnitude")
            out.append(arr)
        return self.to_fit_units(*out)

    def cdf(self, *values):
        """P(AIS >= ais) for metric values in SI units (array_like, broadcast)."""
        return self._cdf(*self._validated(values))

    def sf(self, *values):
        """1 - P(AIS >= ais), computed directly for precision in the upper tail."""
        return self._sf(*self._validated(values))

    def describe(self) -> dict:
        """A JSON-ready description (id, family, parameters, metrics, units, source, note)."""
        params = {k: v for k, v in self.__dict__.items() if k not in _BASE_FIELDS}
        return {
            "id": self.id,
            "family": type(self).__name__,
            "metrics": list(self.metrics),
            "units": list(self.units),
            "ais": self.ais,
            "parameters": params,
            "covariates": dict(self.covariates),
            "source": self.source,
            "note": self.note,
        }

    # --- private, computing (fit units) --------------------------------------------------------
    def _cdf(self, *x):  # pragma: no cover - abstract
        raise NotImplementedError

    def _sf(self, *x):  # pragma: no cover - abstract
        raise NotImplementedError


_BASE_FIELDS = frozenset({"id", "metrics", "units", "ais", "source", "note", "covariates"})


class _ProbitRisk(RiskFunction):
    """P = Phi(z): the shared cdf / sf of :class:`NormalRisk` and :class:`LognormalRisk`."""

    def _z(self, x):  # pragma: no cover - abstract
        raise NotImplementedError

    def _cdf(self, x):
        return ndtr(self._z(x))

    def _sf(self, x):
        return ndtr(-self._z(x))


@dataclass(frozen=True, kw_only=True)
class NormalRisk(_ProbitRisk):
    """P = Phi((x - mu) / sigma) = 1/2 (1 + erf((x - mu) / (sigma sqrt 2))); mu, sigma in fit units."""

    mu: float
    sigma: float

    def _z(self, x):
        return (x - self.mu) / self.sigma


@dataclass(frozen=True, kw_only=True)
class LognormalRisk(_ProbitRisk):
    """P = Phi((ln x - mu) / sigma), x in fit units; P = 0 at x = 0."""

    mu: float
    sigma: float

    def _z(self, x):
        return (_log(x) - self.mu) / self.sigma


@dataclass(frozen=True, kw_only=True)
class LogisticRisk(RiskFunction):
    """P = 1 / (1 + exp(alpha - beta x)); covariate terms are folded into ``alpha``."""

    alpha: float
    beta: float

    def _cdf(self, x):
        return expit(self.beta * x - self.alpha)

    def _sf(self, x):
        return expit(self.alpha - self.beta * x)


@dataclass(frozen=True, kw_only=True)
class WeibullRisk(RiskFunction):
    """P = 1 - exp(-(x / scale) ** shape), x >= 0 in fit units."""

    scale: float
    shape: float

    def _h(self, x):
        return (np.maximum(x, 0.0) / self.scale) ** self.shape

    def _cdf(self, x):
        return -np.expm1(-self._h(x))

    def _sf(self, x):
        return np.exp(-self._h(x))


@dataclass(frozen=True, kw_only=True)
class GumbelRisk(RiskFunction):
    """P = 1 - exp(-exp(eta)), eta = intercept + slope ln x0 + sum_j extra_slopes[j] x_{j+1}.

    The Weibull survival (accelerated failure time) form used by Kerrigan 2004, Funk 2002 and
    others; with no extra predictors it is a Weibull CDF of shape ``slope`` and scale
    ``exp(-intercept / slope)``. P = 0 at x0 = 0.
    """

    slope: float
    intercept: float
    extra_slopes: tuple[float, ...] = ()

    def _eta(self, x0, *xs):
        eta = self.intercept + self.slope * _log(x0)
        for c, x in zip(self.extra_slopes, xs, strict=True):
            eta = eta + c * x
        return eta

    def _cdf(self, *x):
        return -np.expm1(-np.exp(self._eta(*x)))

    def _sf(self, *x):
        return np.exp(-np.exp(self._eta(*x)))
