"""A synthetic simulator: a TEST DOUBLE for the study pipeline, NOT a physical model.

:class:`SyntheticSimulator` maps a design's normalized variables and the impact speed to injury
metrics through a fixed smooth formula with known coefficients, so that the study (LHS, parallel
runs, ledger, scoring, report) runs end to end and is tested without MuJoCo. Its numbers mean
nothing about pedestrians: every coefficient below was *chosen* (not measured) so that the
metrics land in the ranges the injury risk functions care about, and so that the sensitivities
have the *signs* the seed reports qualitatively in §9.4 (Figs 9.17-9.26). The study records the
simulator name (``"synthetic"``) with every study, and the command line never uses it unless it
is named (``--simulator synthetic``).

The formula, for metric ``m`` with base value ``b`` at 40 km/h, speed exponent ``p``, linear
coefficients ``c_j`` and quadratic coefficients ``q_j`` on the normalized variables ``u_j``::

    m = b * (v / 40 km/h)**p * exp(sum_j c_j (u_j - 1/2) + sum_j q_j (u_j - 1/2)**2 + s * z)

with ``s = NOISE_SIGMA`` and ``z`` a standard normal drawn from a generator seeded by
``(seed, the design's bytes, the speed's bytes)``, so the same design gives the same metrics in
any process, on any machine, in any order (a deterministic "scatter", like run-to-run design
noise). Ratio metrics (chest deflections, CSDM) are capped at :data:`RATIO_CAP`. ``HIC36`` is
``HIC36_RATIO * HIC15`` and ``Nij = max(NTF, NTE)`` so the definitional orderings hold.

Failures: at speeds >= :data:`FAIL_MIN_SPEED_KPH` a run fails when ``u[bonnet_angle] +
u[windscreen_peak_force] >`` :data:`FAIL_SUM` -- about 1.6 % of uniformly spread designs,
mimicking the seed's 4 of 250 unstable runs at 40 km/h (§9.3); the reason names the values.

Head contact: the head strikes at :func:`SyntheticSimulator.head_impact_time`; if the end time is
earlier, the head-contact metrics (HIC, face force, CSDM) are 0 and ``head_impact_*`` are absent
from the summary -- so the end-time check of the report (Table 9.10) has something to see.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..runresult import RunResult
from ..vehicle import VehicleDesign, design_space

__all__ = [
    "SyntheticSimulator",
    "REFERENCE_SPEED_KPH",
    "NOISE_SIGMA",
    "RATIO_CAP",
    "HIC36_RATIO",
    "FAIL_MIN_SPEED_KPH",
    "FAIL_SUM",
    "FAIL_VARIABLES",
    "TERMS",
]

#: Speed at which the base values apply, km/h (the seed's high speed, §9.2).
REFERENCE_SPEED_KPH = 40.0
#: Standard deviation of the log-normal design scatter (chosen: ~10 % run-to-run spread).
NOISE_SIGMA = 0.10
#: Upper cap of ratio metrics (deflection / depth, CSDM), dimensionless (chosen, < 1).
RATIO_CAP = 0.95
#: HIC36 / HIC15 (chosen; HIC36 >= HIC15 always holds since its window is longer).
HIC36_RATIO = 1.15
#: Runs at or above this speed can fail, km/h (the seed's failures were all at 40 km/h, §9.3).
FAIL_MIN_SPEED_KPH = 40.0
#: Failure threshold on u[bonnet_angle] + u[windscreen_peak_force]: P(U1 + U2 > t) =
#: (2 - t)**2 / 2 = 1.6 % for t = 1.82, the seed's 4 / 250 (§9.3).
FAIL_SUM = 1.82
#: The two variables of the failure rule (the seed blames shoulder and head contact, §9.3).
FAIL_VARIABLES = ("bonnet_angle", "windscreen_peak_force")
#: Head impact time at 40 km/h and the baseline bonnet, s (chosen: the seed's end times of 0.20 s
#: at 40 km/h and 0.25 s at 25 km/h were set "to ensure head contact", §9.2).
_HEAD_TIME_40_S = 0.13
#: Exponent of head impact time on speed, t ~ v**-0.8 (chosen).
_HEAD_TIME_SPEED_EXP = 0.8
#: Log-sensitivity of head impact time to the normalized bonnet length (chosen: longer bonnet,
#: later head contact).
_HEAD_TIME_BONNET = 0.3
#: Head speed relative to the vehicle at contact / vehicle speed (chosen, order of 0.9).
_HEAD_SPEED_RATIO = 0.9
#: km/h -> m/s, exact (1000 m / 3600 s).
_KPH_TO_MPS = 1000.0 / 3600.0


@dataclass(frozen=True)
class _Term:
    """One synthetic metric: base at 40 km/h (SI), speed exponent, coefficients on u - 1/2."""

    name: str
    base: float
    speed_exp: float
    linear: tuple[tuple[str, float], ...] = ()
    quadratic: tuple[tuple[str, float], ...] = ()
    ratio: bool = False
    head: bool = False


#: The synthetic metrics (chosen coefficients; signs follow the seed's §9.4 observations where
#: it makes one: HIC36 up with windscreen peak force (Fig 9.17), UBrIC up with bonnet angle and
#: non-linear in bonnet length (Figs 9.18, 9.19), a-p chest compression with bonnet angle
#: (Fig 9.22), pelvis force up with BLERL height (Fig 9.23), femur moment down with bumper lead
#: (Fig 9.24), tibia moment with bumper force2 and def2 (Figs 9.25, 9.26)). Units SI.
TERMS: tuple[_Term, ...] = (
    _Term("HIC15", 500.0, 2.5, (("windscreen_peak_force", 0.8), ("bonnet_angle", 0.3), ("bonnet_length", -0.2)), head=True),
    _Term("UBrIC_CSDM", 0.30, 1.5, (("bonnet_angle", 0.6), ("bonnet_length", 0.2)), (("bonnet_length", 2.0),), ratio=True, head=True),
    _Term("NTF", 0.35, 1.0, (("windscreen_angle", 0.1),)),
    _Term("NTE", 0.40, 1.0, (("bonnet_angle", -0.1),)),
    _Term("face_force", 900.0, 1.5, (("bonnet_length", -0.3), ("windscreen_angle", 0.2)), head=True),
    _Term("clavicle_force", 1300.0, 1.2, (("bonnet_angle", 0.2),)),
    _Term("humerus_moment", 110.0, 1.5, (("bonnet_force1", 0.2),)),
    _Term("forearm_moment", 55.0, 1.5),
    _Term("Cmax_lateral", 0.18, 1.2, (("bonnet_angle", 0.3), ("blerl_height", 0.2)), ratio=True),
    _Term("Cmax_ap", 0.12, 1.2, (("bonnet_angle", 0.7),), ratio=True),
    _Term("VCmax", 0.45, 2.0, (("blerl_height", 0.3),)),
    _Term("VCmaxCmax", 0.10, 2.5, (("blerl_height", 0.3),)),
    _Term("abdomen_force_L2", 2200.0, 1.5, (("blerl_height", 0.4), ("grille_force1", 0.2))),
    _Term("abdomen_force_T12", 1800.0, 1.5, (("blerl_height", 0.4),)),
    _Term("pelvis_force", 3800.0, 1.5, (("blerl_height", 0.6), ("grille_force2", 0.3))),
    _Term("femoral_neck_force", 2600.0, 1.5, (("blerl_height", 0.4),)),
    _Term("femur_moment_mid", 260.0, 1.5, (("bumper_lead", -0.6), ("ubrl_height", 0.3))),
    _Term("tibia_moment_mid", 280.0, 1.5, (("bumper_force2", 0.5), ("bumper_def2", -0.4), ("bumper_bottom_height", -0.2))),
    _Term("tibial_plateau_force", 3200.0, 1.5, (("bumper_force1", 0.3),)),
    _Term("femoral_condyle_force", 3000.0, 1.5, (("bumper_force1", 0.3), ("ubrl_height", 0.2))),
    _Term("knee_bending_angle", 0.22, 1.0, (("bumper_lead", 0.4), ("bumper_bottom_depth", -0.3), ("ubrl_height", -0.3))),
    _Term("ankle_xversion_angle", 0.30, 1.0, (("bumper_bottom_height", 0.2),)),
    _Term("ankle_axial_force", 1400.0, 1.0),
)


@dataclass(frozen=True)
class SyntheticSimulator:
    """Deterministic synthetic simulator -- a TEST DOUBLE, not a physical model.

    Callable as ``simulator(design, speed_kph, end_time_s) -> RunResult`` (the study's simulator
    contract, :mod:`pedsafe.study.run`). See the module docstring for the formula and the
    failure rule.

    Parameters
    ----------
    seed : int
        Seed of the deterministic design scatter (>= 0). The study passes its own seed.
    cost_s : float
        CPU time, s, that each run burns in a pure-Python busy loop (measured with
        ``time.thread_time``, so it costs the same CPU whatever the contention): emulates a
        CPU-bound simulation for benchmarks and kill/resume tests. Default 0 (instant). It does
        not change any result.

    Examples
    --------
    >>> from pedsafe.vehicle import baseline
    >>> r = SyntheticSimulator(seed=0)(baseline(), 40.0, 0.2)
    >>> r.status, 0 < r.metrics["HIC15"] < r.metrics["HIC36"]
    ('ok', True)
    """

    seed: int = 0
    cost_s: float = 0.0

    #: Name recorded in the study config.
    name = "synthetic"
    #: The busy loop holds the GIL, so thread pools would not run it in parallel.
    releases_gil = False

    def __post_init__(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise InputError("seed", self.seed, "an integer >= 0")
        if not (isinstance(self.cost_s, int | float) and math.isfinite(self.cost_s) and self.cost_s >= 0):
            raise InputError("cost_s", self.cost_s, "a finite number of seconds >= 0")

    def __call__(self, design: VehicleDesign, speed_kph: float, end_time_s: float):
        t0 = time.perf_counter()
        speed, end_time = _check_call(design, speed_kph, end_time_s)
        if self.cost_s > 0:
            _burn_cpu(self.cost_s)
        sp = design_space()
        u = dict(zip(sp.names, design.normalized, strict=True))
        fail_sum = sum(u[name] for name in FAIL_VARIABLES)
        if speed >= FAIL_MIN_SPEED_KPH and fail_sum > FAIL_SUM:
            reason = (
                f"synthetic failure (test double): u[{FAIL_VARIABLES[0]}] + u[{FAIL_VARIABLES[1]}] = "
                f"{fail_sum:.4f} > {FAIL_SUM} at {speed:g} km/h (emulates the seed's unstable runs, §9.3)"
            )
            return RunResult("failed", reason, {}, {"wall_s": time.perf_counter() - t0})
        head_time = self.head_impact_time(design, speed)
        head_hit = head_time <= end_time
        z = _scatter(self.seed, design, speed, len(TERMS))
        metrics: dict[str, float] = {}
        for term, zi in zip(TERMS, z, strict=True):
            if term.head and not head_hit:
                metrics[term.name] = 0.0
                continue
            log_m = sum(c * (u[n] - 0.5) for n, c in term.linear)
            log_m += sum(q * (u[n] - 0.5) ** 2 for n, q in term.quadratic)
            value = term.base * (speed / REFERENCE_SPEED_KPH) ** term.speed_exp * math.exp(log_m + NOISE_SIGMA * zi)
            metrics[term.name] = min(value, RATIO_CAP) if term.ratio else value
        metrics["HIC36"] = HIC36_RATIO * metrics["HIC15"]
        metrics["Nij"] = max(metrics["NTF"], metrics["NTE"])
        summary = {}
        if head_hit:
            summary["head_impact_time_s"] = head_time
            summary["head_impact_speed_mps"] = _HEAD_SPEED_RATIO * speed * _KPH_TO_MPS
        summary["wall_s"] = time.perf_counter() - t0
        return RunResult("ok", "", metrics, summary)

    @staticmethod
    def head_impact_time(design: VehicleDesign, speed_kph: float) -> float:
        """Synthetic head impact time, s: ``0.13 s (40 / v)**0.8 exp(0.3 (u_bonnet_length - 1/2))``."""
        u_len = float(design.normalized[design_space().index("bonnet_length")])
        return (
            _HEAD_TIME_40_S
            * (REFERENCE_SPEED_KPH / float(speed_kph)) ** _HEAD_TIME_SPEED_EXP
            * math.exp(_HEAD_TIME_BONNET * (u_len - 0.5))
        )


def _check_call(design, speed_kph, end_time_s) -> tuple[float, float]:
    if not isinstance(design, VehicleDesign):
        raise InputError("design", type(design).__name__, "a pedsafe.vehicle.VehicleDesign")
    speed = float(speed_kph)
    if not (math.isfinite(speed) and speed > 0):
        raise InputError("speed_kph", speed_kph, "a finite speed > 0 km/h")
    end_time = float(end_time_s)
    if not (math.isfinite(end_time) and end_time > 0):
        raise InputError("end_time_s", end_time_s, "a finite time > 0 s")
    return speed, end_time


def _scatter(seed: int, design: VehicleDesign, speed_kph: float, n: int) -> np.ndarray:
    """Standard normals keyed by (seed, design bytes, speed bytes): the same in every process."""
    words = np.frombuffer(np.ascontiguousarray(design.values, dtype="<f8").tobytes(), dtype="<u4")
    speed_words = np.frombuffer(np.float64(speed_kph).astype("<f8").tobytes(), dtype="<u4")
    entropy = [int(seed), *(int(w) for w in words), *(int(w) for w in speed_words)]
    return np.random.default_rng(np.random.SeedSequence(entropy)).standard_normal(n)


def _burn_cpu(seconds: float) -> None:
    """Spin in pure Python until this thread has used ``seconds`` of CPU time."""
    end = time.thread_time() + seconds
    x = 0
    while time.thread_time() < end:
        for _ in range(1000):
            x += 1
