"""Injury metric names, their SI units, and a container for metric values.

The names here are the stable identifiers that join the pipeline: :mod:`pedsafe.criteria` produces
them from channels, :mod:`pedsafe.risk` consumes them. A metric that is computed per side of the body
may also be reported as ``<name>_left`` / ``<name>_right``; the plain name is the maximum of the
two, and it is the plain name that risk functions read.

Units are SI. "1" marks a dimensionless value. HIC is reported in its conventional units
(resultant acceleration in g, time in s), which is the one exception to SI the field expects.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError

__all__ = ["MetricSpec", "METRICS", "Window", "Metrics", "metric_spec", "SIDES"]

SIDES = ("left", "right")


@dataclass(frozen=True)
class MetricSpec:
    """Definition of one injury metric."""

    #: Stable identifier.
    name: str
    #: SI unit of the value ("1" for dimensionless).
    unit: str
    #: What it is and where it is measured.
    description: str
    #: True when a negative value is physically impossible (peak magnitudes, HIC, ...).
    nonnegative: bool = True
    #: True when the metric is also reported per body side (``_left`` / ``_right``).
    sided: bool = False


def _m(name, unit, description, nonnegative=True, sided=False):
    return MetricSpec(name, unit, description, nonnegative, sided)


# Seed Table 8.1 (metric per body region) and chapter 4 (the risk functions' predictors).
_SPECS: tuple[MetricSpec, ...] = (
    # head / skull / brain / face
    _m("HIC15", "g^2.5 s", "Head Injury Criterion, 15 ms window, resultant head CG acceleration (CFC 1000)"),
    _m("HIC36", "g^2.5 s", "Head Injury Criterion, 36 ms window, resultant head CG acceleration (CFC 1000)"),
    _m("BrIC", "1", "Brain Injury Criterion (Takhounts 2013), peak |angular velocity| per axis (CFC 60)"),
    _m("UBrIC_MPS", "1", "Universal Brain Injury Criterion, MPS-calibrated (Gabler 2018); reads as MPS"),
    _m("UBrIC_CSDM", "1", "CSDM(0.25) estimate from UBrIC (Gabler 2018), the predictor of seed Eq 4.4"),
    _m("scalp_force", "N", "Peak head (scalp) contact force, seed Eq 4.1"),
    _m("face_force", "N", "Peak face contact force, seed Eq 4.9"),
    _m("head_impact_time", "s", "Time of first head contact with the vehicle"),
    _m("head_impact_speed", "m/s", "Head speed relative to the vehicle at first head contact"),
    # neck
    _m("Nij", "1", "Neck injury criterion, maximum over time, six-region scheme (seed Eq 4.6/4.7, CFC 600)"),
    _m("NTF", "1", "Nij in tension-flexion, maximum over time"),
    _m("NTE", "1", "Nij in tension-extension, maximum over time"),
    _m("NCF", "1", "Nij in compression-flexion, maximum over time"),
    _m("NCE", "1", "Nij in compression-extension, maximum over time"),
    _m("upper_neck_tension", "N", "Peak upper-neck axial tension"),
    _m("upper_neck_compression", "N", "Peak upper-neck axial compression (magnitude)"),
    _m("upper_neck_shear_force", "N", "Peak resultant upper-neck shear force, sqrt(Fx^2 + Fy^2)"),
    # upper extremity
    _m("clavicle_force", "N", "Peak clavicle axial compressive force", sided=True),
    _m("humerus_moment", "N m", "Peak humerus resultant bending moment", sided=True),
    _m("forearm_moment", "N m", "Peak forearm (radius/ulna) resultant bending moment", sided=True),
    _m("wrist_force", "N", "Peak wrist axial compressive force", sided=True),
    # thorax / abdomen
    _m("Cmax_lateral", "1", "Peak lateral chest deflection / initial half breadth, average of three levels (seed Fig 4.2)"),
    _m("Cmax_ap", "1", "Peak a-p chest deflection near the sternum / initial depth"),
    _m("VCmax_thorax", "m/s", "Viscous criterion max of V(t) C(t), thorax lateral"),
    _m("VCmax_abdomen", "m/s", "Viscous criterion max of V(t) C(t), abdomen lateral (C: struck-side half breadth)"),
    _m("VCmax", "m/s", "max(VCmax_thorax, VCmax_abdomen): the lateral VC fed to seed Eq 4.16"),
    _m("Cmax_abdomen_ap", "1", "Peak a-p abdominal deflection / initial depth"),
    _m("VCmaxCmax", "m/s", "VCmax times Cmax of a-p abdominal deflection (seed Eq 4.17)"),
    _m("abdomen_force_T12", "N", "Peak lateral abdominal contact force at T12 level (Walfisch impactor area)"),
    _m("abdomen_force_L2", "N", "Peak lateral abdominal contact force at L2 level (Viano impactor area)"),
    # spine / pelvis / hip
    _m("lumbar_force", "N", "Peak lumbar axial compressive force"),
    _m("Cmax_lumbar_lateral", "1", "Peak lateral lumbar-region deflection / initial half breadth"),
    _m("pelvis_force", "N", "Peak lateral pelvis contact force"),
    _m("femoral_neck_force", "N", "Peak femoral neck axial compressive force", sided=True),
    # lower extremity
    _m("femur_moment_proximal", "N m", "Peak femur resultant bending moment at 1/3 length", sided=True),
    _m("femur_moment_mid", "N m", "Peak femur resultant bending moment at mid-shaft", sided=True),
    _m("femur_moment_distal", "N m", "Peak femur resultant bending moment at 2/3 length", sided=True),
    _m("tibia_moment_proximal", "N m", "Peak tibia resultant bending moment at 1/3 length", sided=True),
    _m("tibia_moment_mid", "N m", "Peak tibia resultant bending moment at mid-shaft", sided=True),
    _m("tibia_moment_distal", "N m", "Peak tibia resultant bending moment at 2/3 length", sided=True),
    _m("femoral_condyle_force", "N", "Peak femoral condyle axial compressive force (femur local axis)", sided=True),
    _m("tibial_plateau_force", "N", "Peak tibial plateau axial compressive force (tibia local axis)", sided=True),
    _m("knee_bending_angle", "rad", "Peak knee varus/valgus (lateral bending) angle magnitude", sided=True),
    _m("knee_shear_displacement", "m", "Peak knee lateral shear displacement magnitude", sided=True),
    _m("ankle_xversion_angle", "rad", "Peak ankle inversion/eversion angle magnitude", sided=True),
    _m("ankle_axial_force", "N", "Ankle axial compressive force at the time of peak xversion angle", sided=True),
)


def _expand(specs):
    out = {}
    for s in specs:
        out[s.name] = s
        if s.sided:
            for side in SIDES:
                name = f"{s.name}_{side}"
                out[name] = MetricSpec(name, s.unit, f"{s.description} ({side})", s.nonnegative, False)
    return out


#: All metric definitions by name (plain and per-side names).
METRICS: Mapping[str, MetricSpec] = _expand(_SPECS)


def metric_spec(name: str) -> MetricSpec:
    """Definition of metric ``name``; :class:`InputError` if unknown."""
    try:
        return METRICS[name]
    except KeyError:
        raise InputError("metric", name, "a metric name listed by `pedsafe metrics`") from None


@dataclass(frozen=True)
class Window:
    """Time window of a windowed metric (e.g. HIC), in s."""

    t1: float
    t2: float


@dataclass(frozen=True)
class Metrics(Mapping[str, float]):
    """Metric values by name (SI units), with the time window of windowed metrics.

    Behaves as a read-only mapping ``name -> value``. Values are validated on construction: the
    name must be known, the value finite, and non-negative where the metric cannot be negative.
    """

    values: Mapping[str, float]
    windows: Mapping[str, Window] = field(default_factory=dict)

    def __post_init__(self):
        clean = {}
        for name, value in self.values.items():
            spec = metric_spec(name)
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise InputError(name, value, "a finite number") from None
            if not math.isfinite(v):
                raise InputError(name, value, "a finite number")
            if spec.nonnegative and v < 0.0:
                raise InputError(name, value, f"a value >= 0 ({spec.unit})")
            clean[name] = v
        for name in self.windows:
            if name not in clean:
                raise InputError("windows", name, "a window only for a metric that has a value")
        object.__setattr__(self, "values", clean)
        object.__setattr__(self, "windows", dict(self.windows))

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.values)

    def __len__(self) -> int:
        return len(self.values)

    def to_json_dict(self) -> dict:
        """``{name: {"value": v, "unit": u[, "t1": s, "t2": s]}}``, the `--json` form."""
        out = {}
        for name, v in self.values.items():
            entry = {"value": v, "unit": METRICS[name].unit}
            w = self.windows.get(name)
            if w is not None:
                entry["t1"] = w.t1
                entry["t2"] = w.t2
            out[name] = entry
        return out

    @classmethod
    def from_json_dict(cls, data: Mapping) -> Metrics:
        """Inverse of :meth:`to_json_dict`; also accepts plain ``{name: value}``.

        A ``unit`` entry, when present, must equal the metric's SI unit.
        """
        if not isinstance(data, Mapping):
            raise InputError("metrics", type(data).__name__, "a JSON object of metric name -> value")
        values, windows = {}, {}
        for name, entry in data.items():
            spec = metric_spec(name)
            if isinstance(entry, Mapping):
                if "value" not in entry:
                    raise InputError(f"{name}.value", None, "a number")
                unit = entry.get("unit", spec.unit)
                if unit != spec.unit:
                    raise InputError(f"{name}.unit", unit, f"{spec.unit!r} (SI)")
                values[name] = entry["value"]
                if "t1" in entry and "t2" in entry:
                    windows[name] = Window(float(entry["t1"]), float(entry["t2"]))
            else:
                values[name] = entry
        return cls(values, windows)

    @classmethod
    def read_json(cls, path: str | Path) -> Metrics:
        """Read a metrics JSON file (the output of ``pedsafe criteria --json``, or plain name -> value)."""
        p = Path(path)
        try:
            data = json.loads(p.read_text())
        except FileNotFoundError:
            raise InputError("METRICS", str(p), "an existing JSON file") from None
        except json.JSONDecodeError as exc:
            raise InputError("METRICS", str(p), f"valid JSON ({exc.msg} at line {exc.lineno})") from None
        if isinstance(data, Mapping) and "metrics" in data and isinstance(data["metrics"], Mapping):
            data = data["metrics"]
        return cls.from_json_dict(data)
