"""Injury metric names, their SI units, and a container for metric values.

The names here are the stable identifiers that join the pipeline: :mod:`pedsafe.criteria` produces
them from channels, :mod:`pedsafe.risk` consumes them. A metric that is computed per side of the body
may also be reported as ``<name>_left`` / ``<name>_right``; the plain name is the maximum of the
two, and it is the plain name that risk functions read.

Units are SI. "1" marks a dimensionless value. HIC is reported in its conventional units
(resultant acceleration in g, time in s), which is the one exception to SI the field expects.
"""

from __future__ import annotations

import csv
import functools
import io
import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .errors import InputError, finite_float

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


#: Bundled table of the metric definitions (seed Table 8.1 and chapter 4; sidecar ``metrics.md``).
_SPECS_FILE = "metrics.csv"
_FLAGS = {"true": True, "false": False}


def _load_specs() -> tuple[MetricSpec, ...]:
    text = resources.files("pedsafe").joinpath("data", _SPECS_FILE).read_text(encoding="utf-8")
    return tuple(
        MetricSpec(r["name"], r["unit"], r["description"], _FLAGS[r["nonnegative"]], _FLAGS[r["sided"]])
        for r in csv.DictReader(io.StringIO(text))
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


#: All metric definitions by name (plain and per-side names), read from ``data/metrics.csv`` on
#: first use.
METRICS: Mapping[str, MetricSpec]


@functools.cache
def _metrics() -> Mapping[str, MetricSpec]:
    return _expand(_load_specs())


def __getattr__(name: str):
    # METRICS is read from the bundled table on first use, so importing the module stays cheap.
    if name == "METRICS":
        return _metrics()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def metric_spec(name: str) -> MetricSpec:
    """Definition of metric ``name``; :class:`InputError` if unknown."""
    try:
        return _metrics()[name]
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
            v = finite_float(value, name)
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
            entry = {"value": v, "unit": _metrics()[name].unit}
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
