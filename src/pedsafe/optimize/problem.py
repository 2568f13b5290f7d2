"""The optimization problem: objectives over the normalized design space, fixed variables, bounds.

A :class:`DesignProblem` is a pure description -- no simulation, no storage, no randomness:

- which objective(s): ``"LYLC"``, ``"LYLF"`` or ``"LYLD"`` (one objective) or ``"pareto"``
  (two objectives, LYLF and LYLD, for the fatality-vs-disability Pareto front);
- at which impact speeds and with which exposure weights (default 25 and 40 km/h weighted 4 : 1,
  the seed's exposure ratio of §9.3);
- over which of the 21 normalized variables of Table 9.1 (``pedsafe.vehicle.design_space``):
  variables can be *fixed* at a value and the free ones *bounded* to a sub-interval (styling and
  packaging constraints). A bound or a fixed value outside the Table 9.1 box is a named error.

The optimizer sees only the free variables, as coordinates ``z`` in their user bounds;
:meth:`DesignProblem.to_full` maps them to the full normalized vector ``u`` (21 values in [0, 1])
and :meth:`DesignProblem.objectives` maps per-speed losses to the objective values. Both are
vectorized and side-effect free; evaluating a design (simulate + score) is the job of
:class:`pedsafe.optimize.store.Evaluator`.

Exposure weighting: with speeds ``v_s`` and weights ``w_s`` (normalized to sum 1) an objective is
``J(u) = sum_s w_s L_s(u)`` with ``L_s`` the expected life years lost of the run at ``v_s``
(seed Eq 8.3-8.5 via :func:`pedsafe.loss.estimate_batch`), exactly the exposure-weighted loss
of seed §9.3 (Figs 9.13-9.16, "the ratio of 25 to 40 kph ... 4:1").
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, finite_float
from ..units import to_si
from ..vehicle import DesignSpace, design_space

__all__ = [
    "OBJECTIVES",
    "SINGLE_OBJECTIVES",
    "PARETO",
    "PARETO_OBJECTIVES",
    "DEFAULT_SPEEDS_KPH",
    "DEFAULT_WEIGHTS",
    "DesignProblem",
    "parse_variable_value",
]

#: Single objectives: life years lost to fatality, disability, and both (seed Eq 8.3-8.5).
SINGLE_OBJECTIVES = ("LYLC", "LYLF", "LYLD")
#: The two-objective problem: LYLF vs LYLD.
PARETO = "pareto"
#: Objectives of the Pareto problem, in order (f1, f2).
PARETO_OBJECTIVES = ("LYLF", "LYLD")
#: Every accepted ``objective``.
OBJECTIVES = SINGLE_OBJECTIVES + (PARETO,)
#: Default impact speeds, km/h (the seed's DOE speeds, §9.2).
DEFAULT_SPEEDS_KPH = (25.0, 40.0)
#: Default exposure weights of those speeds (seed §9.3: "the ratio of 25 to 40 kph ... 4:1").
DEFAULT_WEIGHTS = (4.0, 1.0)


@dataclass(frozen=True, init=False)
class DesignProblem:
    """An optimization problem over the 21 normalized design variables.

    Parameters
    ----------
    objective : {"LYLC", "LYLF", "LYLD", "pareto"}
        One loss to minimize, or ``"pareto"`` for (LYLF, LYLD).
    speeds_kph : sequence of float
        Impact speeds, km/h (distinct, > 0). Default 25 and 40.
    weights : sequence of float, optional
        Exposure weight of each speed (>= 0, not all 0; normalized to sum 1). Default 4 : 1 for
        the default speeds; required for other speeds unless there is one speed.
    fixed : mapping of str to float, optional
        Variable name -> fixed *normalized* value in [0, 1] (use :meth:`from_physical` for
        SI or printed units).
    bounds : mapping of str to (float, float), optional
        Variable name -> normalized (lo, hi) with 0 <= lo < hi <= 1; unbounded free variables
        range over [0, 1].

    Raises
    ------
    InputError
        For an unknown objective or variable name, a value outside [0, 1] (i.e. outside Table 9.1),
        a variable both fixed and bounded, bad speeds or weights, or no free variable left.
    """

    objective: str
    speeds_kph: tuple[float, ...]
    weights: tuple[float, ...]
    fixed: tuple[tuple[str, float], ...]
    bounds: tuple[tuple[str, float, float], ...]

    def __init__(
        self,
        objective: str = "LYLC",
        speeds_kph: Sequence[float] = DEFAULT_SPEEDS_KPH,
        weights: Sequence[float] | None = None,
        fixed: Mapping[str, float] | None = None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
    ):
        space = design_space()
        if objective not in OBJECTIVES:
            raise InputError("objective", objective, ", ".join(OBJECTIVES))
        speeds = _check_speeds(speeds_kph)
        w = _check_weights(weights, speeds)
        fixed_items = []
        for name, value in dict(fixed or {}).items():
            space.index(name)
            v = finite_float(value, f"fixed[{name}]")
            if not 0.0 <= v <= 1.0:
                raise InputError(f"fixed[{name}]", value, "a normalized value in [0, 1] (inside Table 9.1)")
            fixed_items.append((name, v))
        bound_items = []
        for name, pair in dict(bounds or {}).items():
            space.index(name)
            if name in dict(fixed_items):
                raise InputError(f"bounds[{name}]", pair, "no bound for a fixed variable")
            try:
                lo, hi = (float(p) for p in pair)
            except (TypeError, ValueError):
                raise InputError(f"bounds[{name}]", pair, "a (lo, hi) pair of normalized values") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi <= 1.0):
                raise InputError(
                    f"bounds[{name}]", (lo, hi), "0 <= lo < hi <= 1 in normalized units (inside Table 9.1)"
                )
            bound_items.append((name, lo, hi))
        order = {n: i for i, n in enumerate(space.names)}
        fixed_items.sort(key=lambda t: order[t[0]])
        bound_items.sort(key=lambda t: order[t[0]])
        if len(fixed_items) == len(space):
            raise InputError("fixed", len(fixed_items), f"at most {len(space) - 1} fixed variables (one must be free)")
        object.__setattr__(self, "objective", objective)
        object.__setattr__(self, "speeds_kph", speeds)
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "fixed", tuple(fixed_items))
        object.__setattr__(self, "bounds", tuple(bound_items))

    # -- alternative constructor ----------------------------------------------------------------
    @classmethod
    def from_physical(
        cls,
        objective: str = "LYLC",
        speeds_kph: Sequence[float] = DEFAULT_SPEEDS_KPH,
        weights: Sequence[float] | None = None,
        fixed: Mapping[str, float] | None = None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
    ) -> DesignProblem:
        """Like the constructor, with fixed values and bounds in physical units.

        Keys follow the design-file convention (``docs/vehicle.md``): ``<name>_<unit>`` with the
        Table 9.1 printed unit or the SI unit (``bonnet_angle_deg``, ``bumper_lead_mm``,
        ``bumper_lead_m``), or the bare ``<name>`` meaning SI.

        Raises
        ------
        InputError
            For a value outside the Table 9.1 bound of its variable (names the key, the value in
            the unit given and the allowed interval in that unit).
        """
        space = design_space()
        fixed_u = {}
        for key, value in dict(fixed or {}).items():
            name, u = parse_variable_value(key, value, space, field=f"fixed[{key}]")
            fixed_u[name] = u
        bounds_u = {}
        for key, pair in dict(bounds or {}).items():
            try:
                lo, hi = pair
            except (TypeError, ValueError):
                raise InputError(f"bounds[{key}]", pair, "a (lo, hi) pair") from None
            name, ulo = parse_variable_value(key, lo, space, field=f"bounds[{key}] lower")
            _, uhi = parse_variable_value(key, hi, space, field=f"bounds[{key}] upper")
            if not ulo < uhi:
                raise InputError(f"bounds[{key}]", (lo, hi), "lo < hi")
            bounds_u[name] = (ulo, uhi)
        return cls(objective, speeds_kph, weights, fixed_u, bounds_u)

    # -- structure --------------------------------------------------------------------------------
    @property
    def space(self) -> DesignSpace:
        """The Table 9.1 design space."""
        return design_space()

    @property
    def objective_names(self) -> tuple[str, ...]:
        """Names of the objective columns: ``("LYLC",)`` etc., or ``("LYLF", "LYLD")``."""
        return PARETO_OBJECTIVES if self.objective == PARETO else (self.objective,)

    @property
    def n_obj(self) -> int:
        """Number of objectives (1 or 2)."""
        return len(self.objective_names)

    @property
    def free_names(self) -> tuple[str, ...]:
        """Names of the free variables, seed order."""
        fixed = dict(self.fixed)
        return tuple(n for n in self.space.names if n not in fixed)

    @property
    def n_var(self) -> int:
        """Number of free variables the optimizer sees."""
        return len(self.free_names)

    @property
    def xl(self) -> np.ndarray:
        """Lower normalized bound of each free variable, shape (n_var,)."""
        b = {n: lo for n, lo, _ in self.bounds}
        return np.array([b.get(n, 0.0) for n in self.free_names])

    @property
    def xu(self) -> np.ndarray:
        """Upper normalized bound of each free variable, shape (n_var,)."""
        b = {n: hi for n, _, hi in self.bounds}
        return np.array([b.get(n, 1.0) for n in self.free_names])

    # -- maps -------------------------------------------------------------------------------------
    def to_full(self, z) -> np.ndarray:
        """Full normalized designs from free coordinates.

        Parameters
        ----------
        z : array_like, shape (n_var,) or (n, n_var)
            Free-variable values (normalized units), within ``[xl, xu]``; values beyond the
            bounds by round-off (<= 1e-12) are clipped, larger excursions are an error.

        Returns
        -------
        ndarray, shape (21,) or (n, 21)
            Normalized designs with the fixed variables at their values.
        """
        arr = np.asarray(z, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.n_var:
            raise InputError("z shape", arr.shape, f"({self.n_var},) or (n, {self.n_var})")
        z2 = np.atleast_2d(arr)
        lo, hi = self.xl, self.xu
        bad = ~np.isfinite(z2) | (z2 < lo - _CLIP_TOL) | (z2 > hi + _CLIP_TOL)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise InputError(f"z[{self.free_names[col]}]", float(z2[row, col]), f"{lo[col]:g} to {hi[col]:g} (normalized)")
        z2 = np.clip(z2, lo, hi)
        u = np.empty((z2.shape[0], len(self.space)))
        names = self.space.names
        fixed = dict(self.fixed)
        free_idx = [i for i, n in enumerate(names) if n not in fixed]
        u[:, free_idx] = z2
        for n, v in self.fixed:
            u[:, names.index(n)] = v
        return u[0] if arr.ndim == 1 else u

    def to_free(self, u) -> np.ndarray:
        """Free coordinates of full normalized designs (inverse of :meth:`to_full`), clipped to
        the user bounds (used to start from a given design)."""
        arr = np.asarray(u, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != len(self.space):
            raise InputError("u shape", arr.shape, f"({len(self.space)},) or (n, {len(self.space)})")
        fixed = dict(self.fixed)
        idx = [i for i, n in enumerate(self.space.names) if n not in fixed]
        return np.clip(arr[..., idx], self.xl, self.xu)

    def weighted(self, per_speed) -> np.ndarray:
        """Exposure-weighted sum over speeds.

        Parameters
        ----------
        per_speed : array_like, shape (..., n_speeds)
            A loss at each of :attr:`speeds_kph` (last axis).

        Returns
        -------
        ndarray, shape (...)
            ``sum_s w_s L_s``.
        """
        arr = np.asarray(per_speed, dtype=float)
        if arr.shape[-1] != len(self.speeds_kph):
            raise InputError("per_speed shape", arr.shape, f"last axis = {len(self.speeds_kph)} speeds")
        return arr @ np.asarray(self.weights)

    def objectives(self, losses: Mapping[str, np.ndarray]) -> np.ndarray:
        """Objective values from per-speed losses.

        Parameters
        ----------
        losses : mapping
            ``"LYLF"``, ``"LYLD"``, ``"LYLC"`` (those needed) -> array (n, n_speeds), years.

        Returns
        -------
        ndarray, shape (n, n_obj)
        """
        cols = [self.weighted(np.atleast_2d(losses[name])) for name in self.objective_names]
        return np.stack(cols, axis=-1)

    def to_json_dict(self) -> dict:
        """A JSON-ready description (normalized values)."""
        return {
            "objective": self.objective,
            "speeds_kph": list(self.speeds_kph),
            "weights": list(self.weights),
            "fixed": {n: v for n, v in self.fixed},
            "bounds": {n: [lo, hi] for n, lo, hi in self.bounds},
        }

    @classmethod
    def from_json_dict(cls, obj: Mapping) -> DesignProblem:
        """Inverse of :meth:`to_json_dict`."""
        return cls(
            obj["objective"],
            obj["speeds_kph"],
            obj["weights"],
            dict(obj.get("fixed", {})),
            {k: tuple(v) for k, v in dict(obj.get("bounds", {})).items()},
        )


#: Round-off tolerance when mapping the optimizer's coordinates back into the bounds.
_CLIP_TOL = 1e-12


def parse_variable_value(key: str, value, space: DesignSpace | None = None, *, field: str | None = None) -> tuple[str, float]:
    """``(name, u)`` for a physical value keyed the design-file way.

    Parameters
    ----------
    key : str
        ``<name>_<printed unit>``, ``<name>_<SI unit>`` or the bare ``<name>`` (SI).
    value : float
        The value in that unit.

    Returns
    -------
    (str, float)
        The variable name and the normalized value in [0, 1].

    Raises
    ------
    InputError
        For an unknown key, or a value outside the Table 9.1 bound (given in the key's unit).
    """
    sp = space if space is not None else design_space()
    fld = field or key
    for var in sp.variables:
        for unit, k in ((var.si_unit, var.name), (var.unit_printed, f"{var.name}_{var.unit_printed}"),
                        (var.si_unit, f"{var.name}_{var.si_unit}")):
            if key != k:
                continue
            v = finite_float(value, fld)
            factor = float(to_si(1.0, unit)[0])
            si = v * factor
            tol = 1e-9 * (var.upper - var.lower)
            if not var.lower - tol <= si <= var.upper + tol:
                raise InputError(
                    fld, v, f"{var.lower / factor:g} to {var.upper / factor:g} {unit} (Table 9.1 bound of {var.name})"
                )
            return var.name, float(np.clip((si - var.lower) / (var.upper - var.lower), 0.0, 1.0))
    allowed = ", ".join(f"{v.name}_{v.unit_printed}" for v in sp.variables)
    raise InputError(fld, key, f"one of: {allowed} (or the bare SI name)")


def _check_speeds(speeds_kph) -> tuple[float, ...]:
    try:
        speeds = tuple(float(v) for v in speeds_kph)
    except (TypeError, ValueError):
        raise InputError("speeds", speeds_kph, "speeds > 0 km/h") from None
    if not speeds or any(not (math.isfinite(v) and v > 0) for v in speeds):
        raise InputError("speeds", speeds_kph, "one or more finite speeds > 0 km/h")
    if len(set(speeds)) != len(speeds):
        raise InputError("speeds", speeds_kph, "distinct speeds")
    return speeds


def _check_weights(weights, speeds: tuple[float, ...]) -> tuple[float, ...]:
    if weights is None:
        if speeds == DEFAULT_SPEEDS_KPH:
            weights = DEFAULT_WEIGHTS
        elif len(speeds) == 1:
            weights = (1.0,)
        else:
            raise InputError("weights", None, f"{len(speeds)} exposure weights for speeds {speeds} (default 4:1 only for 25,40)")
    try:
        w = np.array([float(x) for x in weights])
    except (TypeError, ValueError):
        raise InputError("weights", weights, "numbers >= 0") from None
    if w.shape != (len(speeds),):
        raise InputError("weights", tuple(weights), f"{len(speeds)} weights, one per speed")
    if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise InputError("weights", tuple(weights), "finite weights >= 0, not all 0")
    return tuple(float(x) for x in w / w.sum())
