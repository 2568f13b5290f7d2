"""What made a number: pedsafe version, git commit, library versions, time step and solver.

Every stored or generated result (``summary.json`` of ``pedsafe simulate``, the study's
``study.json`` and ``summary.json``, the optimization and population plans and summaries, the
reports under ``docs/``) records :func:`provenance`, so a number can be traced to the code and
the numerical settings that produced it and re-made with the same versions
(``requirements.lock``, README).

:func:`provenance` never fails for want of git: outside a git checkout (an installed wheel) the
commit is ``""``. The commit is read only when this package's own ``__init__.py`` is a file
tracked by the enclosing repository, so a package installed into a virtual environment that
happens to sit inside some other checkout does not claim that checkout's commit.

:class:`SolverSettings` is read from a compiled MuJoCo model (``model.opt``);
:func:`pedsafe.impact.simulator_settings` gives those of the impact simulator for a scenario.
"""

from __future__ import annotations

import platform
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from ._version import __version__
from .errors import InputError

__all__ = ["Provenance", "SolverSettings", "provenance", "package_version", "GIT_TIMEOUT_S"]

#: Longest wait for one git command, s (labelled: git answers in milliseconds; a hung network
#: file system must not hang a simulation).
GIT_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of a MuJoCo model (``mjModel.opt``)."""

    #: Integration step, s.
    time_step_s: float
    #: ``mjtIntegrator`` name (e.g. ``"mjINT_EULER"``).
    integrator: str
    #: ``mjtSolver`` name (e.g. ``"mjSOL_NEWTON"``).
    solver: str
    #: Constraint solver iteration limit.
    iterations: int
    #: Constraint solver tolerance (dimensionless).
    tolerance: float
    #: ``mjtCone`` name (e.g. ``"mjCONE_PYRAMIDAL"``).
    cone: str

    @classmethod
    def from_model(cls, model) -> SolverSettings:
        """The settings of a compiled ``mujoco.MjModel``."""
        import mujoco

        o = model.opt
        return cls(time_step_s=float(o.timestep),
                   integrator=mujoco.mjtIntegrator(int(o.integrator)).name,
                   solver=mujoco.mjtSolver(int(o.solver)).name,
                   iterations=int(o.iterations), tolerance=float(o.tolerance),
                   cone=mujoco.mjtCone(int(o.cone)).name)  # fmt: skip

    def to_json_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Provenance:
    """The software and numerical settings behind a result."""

    #: ``pedsafe.__version__``.
    pedsafe_version: str
    #: Commit of the pedsafe checkout the code was imported from; ``""`` when unknown (not a git
    #: checkout, or git is not installed).
    git_commit: str
    #: True when tracked files differ from that commit (the numbers are not
    #: reproducible from the commit alone); None when the commit is unknown.
    git_dirty: bool | None
    #: Python version in use.
    python_version: str
    #: MuJoCo version in use (``""`` when it is not installed).
    mujoco_version: str
    #: NumPy version in use (``""`` when it is not installed).
    numpy_version: str
    #: ``platform.platform()`` (operating system and machine).
    platform: str
    #: Time step and solver of the simulation, when one ran.
    solver: SolverSettings | None = None

    def with_solver(self, solver: SolverSettings | None) -> Provenance:
        """The same provenance with ``solver`` set."""
        if solver is not None and not isinstance(solver, SolverSettings):
            raise InputError("solver", type(solver).__name__, "a pedsafe.provenance.SolverSettings or None")
        return replace(self, solver=solver)

    def to_json_dict(self) -> dict:
        """Plain JSON form (``solver`` is ``null`` or an object)."""
        out = asdict(self)
        out["solver"] = None if self.solver is None else self.solver.to_json_dict()
        return out

    @classmethod
    def from_json_dict(cls, obj: Mapping) -> Provenance:
        """Inverse of :meth:`to_json_dict`.

        Stored provenance is informational, so a store written by another pedsafe version still
        opens: a missing entry reads as unknown (``""``, None) and an entry this version does not
        know is ignored.
        """
        if not isinstance(obj, Mapping):
            raise InputError("provenance", type(obj).__name__, "a JSON object")
        known = {k: obj[k] for k in cls.__dataclass_fields__ if k in obj}
        for k in cls.__dataclass_fields__:
            known.setdefault(k, None if k in ("git_dirty", "solver") else "")
        solver = known["solver"]
        if solver is not None:
            if not isinstance(solver, Mapping):
                raise InputError("provenance.solver", solver, "a JSON object or null")
            fields = SolverSettings.__dataclass_fields__
            missing = sorted(set(fields) - set(solver))
            if missing:
                raise InputError("provenance.solver", sorted(solver), "the keys " + ", ".join(sorted(fields)))
            solver = SolverSettings(**{k: solver[k] for k in fields})
        return cls(**{**known, "solver": solver})

    def markdown(self) -> str:
        """One line for a generated report: versions, commit and solver."""
        if self.git_commit:
            commit = f"git {self.git_commit[:12]}" + (" (uncommitted changes)" if self.git_dirty else "")
        else:
            commit = "git commit unknown"
        text = (f"pedsafe {self.pedsafe_version}, {commit}; Python {self.python_version}, "
                f"MuJoCo {self.mujoco_version or 'not installed'}, numpy {self.numpy_version}; "
                f"{self.platform}")
        s = self.solver
        if s is not None:
            text += (f"; time step {s.time_step_s * 1e3:g} ms, {s.integrator}, {s.solver} "
                     f"({s.iterations} iterations, tolerance {s.tolerance:g}), {s.cone}")
        return text


def package_version(name: str) -> str:
    """Installed version of distribution ``name`` (``""`` when it is not installed)."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return ""


def _git(args: list[str], cwd: Path) -> str | None:
    try:
        done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True,
                              timeout=GIT_TIMEOUT_S, check=False)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@lru_cache(maxsize=1)
def _git_state() -> tuple[str, bool | None]:
    here = Path(__file__).resolve().parent
    if _git(["ls-files", "--error-unmatch", "__init__.py"], here) is None:
        return "", None
    commit = _git(["rev-parse", "HEAD"], here)
    if not commit:
        return "", None
    status = _git(["status", "--porcelain", "--untracked-files=no"], here)
    return commit, (None if status is None else bool(status))


def provenance(solver: SolverSettings | None = None) -> Provenance:
    """The provenance of results made by this process.

    Parameters
    ----------
    solver : SolverSettings, optional
        Time step and solver of the simulation (:func:`pedsafe.impact.simulator_settings`).

    Returns
    -------
    Provenance
    """
    import numpy as np

    commit, dirty = _git_state()
    mj = sys.modules.get("mujoco")
    mj_version = str(getattr(mj, "__version__", "")) if mj is not None else package_version("mujoco")
    return Provenance(pedsafe_version=__version__, git_commit=commit, git_dirty=dirty,
                      python_version=platform.python_version(), mujoco_version=mj_version,
                      numpy_version=np.__version__, platform=platform.platform()).with_solver(solver)
