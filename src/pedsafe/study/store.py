"""The transactional study store: ``study.json``, an SQLite ledger in WAL mode, Parquet exports.

Layout of a study directory::

    DIR/study.json            the configuration (StudyConfig), written once (temp file + rename),
                              last: a study exists once this file does
    DIR/ledger.sqlite         the ledger (WAL mode; ledger.sqlite-wal / -shm beside it)
    DIR/results/designs.parquet, runs.parquet, loss.parquet   exports (temp file + rename)
    DIR/summary.json          the summary of the latest `study run` invocation
    DIR/.lock                 held (flock) by the process running the study

Ledger tables:

- ``designs(design_id INTEGER PRIMARY KEY, u_1..u_21 REAL, x_1..x_21 REAL)`` -- normalized
  coordinates and SI values in seed order v1..v21 (names: :func:`pedsafe.vehicle.design_space`).
- ``runs(design_id, speed_kph, status, reason, metrics_json, summary_json, started, finished,
  worker)``, PRIMARY KEY (design_id, speed_kph); one transaction per finished run.
- ``losses(design_id, speed_kph, omit, NISS, NISS_se, ..., LYLC_se, fallback_draws,
  uncoded_draws)``, PRIMARY KEY (design_id, speed_kph, omit); ``omit`` is ``""`` for the full
  loss and the comma-joined omitted regions (canonical order) for :meth:`Study.loss_with_omitted`.

Floats are stored as SQLite REAL (IEEE 754 binary64) and metrics as JSON with ``repr`` round
trip, so what a worker computed is what every reader gets, bit for bit. Every write is one
``BEGIN IMMEDIATE ... COMMIT`` transaction by the one writer (the parent process); SQLite
transactions are durable across an application crash whatever the ``synchronous`` setting, and
WAL with ``synchronous=NORMAL`` is never corrupted, though the last commits may roll back after
an OS crash or power loss (SQLite PRAGMA synchronous documentation). Readers (the report) may
open the study while it runs; :func:`open_study` with ``readonly=True`` reads it without writing
anything (an archive in a read-only folder) and :meth:`Study.snapshot` holds one consistent
snapshot of the ledger for all reads inside it.

Creation happens under the study lock: the first process to take it writes the ledger (tables
and designs, one transaction) and then ``study.json``; any other process gets
:class:`StudyLockedError`, or, once the first has finished, finds the plan and resumes it or is
refused with the field that differs. So a plan in ``study.json`` always matches its designs. A
ledger without ``study.json`` is a creation that died before its end: it holds no runs and is
discarded by the next creation.

Faults of the files (a damaged or truncated ledger, invalid JSON, a read-only folder, a full
disk) raise :class:`pedsafe.errors.StorageError` naming the file and what to do.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sqlite3
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from .. import ledger
from .._version import __version__
from ..errors import InputError, StorageError
from ..ledger import BUSY_TIMEOUT_S, LEDGER_FILE, LOCK_FILE, Ledger, LedgerLockedError
from ..loss import DEFAULT_SAMPLES, HEAD_REGIONS
from ..metrics import METRICS
from ..provenance import Provenance, provenance
from ..regions import REGIONS, check_region
from ..storage import (
    atomic_write,
    atomic_write_text,
    guard_ledger_method,
    ledger_errors,
    os_errors,
    read_json_file,
)
from ..vehicle import design_space
from .scoring import DEFAULT_SCORE_CHUNK, LOSS_COLUMNS, score_chunk, score_runs

__all__ = [
    "STUDY_FORMAT",
    "STUDY_VERSION",
    "CONFIG_FILE",
    "LEDGER_FILE",
    "SUMMARY_FILE",
    "RESULTS_DIR",
    "LOSS_COLUMNS",
    "StudyConfig",
    "Study",
    "StudyLockedError",
    "create_study",
    "open_study",
    "design_matrix",
    "study_lock",
    "lock_held",
    "prepare_study_dir",
    "create_locked",
    "REPORT_OMISSIONS",
]

#: ``format`` tag of study.json.
STUDY_FORMAT = "pedsafe.study"
#: ``version`` of the study directory layout written by this module.
STUDY_VERSION = 1
CONFIG_FILE = "study.json"
SUMMARY_FILE = "summary.json"
RESULTS_DIR = "results"
#: Omitted-region sets the study report uses: each region alone (the §9.3 ranking) and the head
#: regions together (the §9.4.5 scenario without head injuries).
REPORT_OMISSIONS: tuple[tuple[str, ...], ...] = tuple((r,) for r in REGIONS) + (tuple(HEAD_REGIONS),)
#: Designs inserted per statement when a study is created (bounds the rows built in memory).
_DESIGN_INSERT_CHUNK = 10_000
#: Fields of StudyConfig that define the plan; a re-run must match them all.
_PLAN_FIELDS = ("n_designs", "speeds_kph", "end_times_s", "seed", "simulator", "loss_samples")
#: Command-line option of each plan field, for error messages.
_OPTION_NAMES = {
    "n_designs": "--designs",
    "speeds_kph": "--speeds",
    "end_times_s": "--end-time",
    "seed": "--seed",
    "simulator": "--simulator",
    "loss_samples": "--samples",
}


@dataclass(frozen=True)
class StudyConfig:
    """The configuration of a study, as stored in ``study.json``.

    Attributes
    ----------
    n_designs : int
        Number of Latin hypercube designs.
    speeds_kph : tuple of float
        Impact speeds, km/h (ascending, distinct).
    end_times_s : tuple of float
        Simulation end time for each speed, s (same order as ``speeds_kph``).
    seed : int
        Study seed: ``numpy.random.default_rng(seed)`` draws the Latin hypercube, and the same
        integer seeds the Monte Carlo loss (:func:`pedsafe.loss.estimate_batch`, common random
        numbers), so any loss row equals ``pedsafe loss --seed SEED --samples LOSS_SAMPLES``.
    simulator : str
        Simulator name (``"mujoco"`` or ``"synthetic"``).
    loss_samples : int
        Virtual pedestrians M of the Monte Carlo loss (seed: 50,000).
    pedsafe_version, created : str
        Version that created the study and the UTC creation time (ISO 8601); informational.
    provenance : Provenance or None
        Versions, git commit, time step and solver of the process that created the study
        (:func:`simulator_provenance`); None in a study made before it was recorded.
        Informational: a resumed run may use other versions (its ``summary.json`` says which).
    """

    n_designs: int
    speeds_kph: tuple[float, ...]
    end_times_s: tuple[float, ...]
    seed: int
    simulator: str
    loss_samples: int = DEFAULT_SAMPLES
    pedsafe_version: str = __version__
    created: str = field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    provenance: Provenance | None = None

    def __post_init__(self):
        if isinstance(self.provenance, Mapping):
            object.__setattr__(self, "provenance", Provenance.from_json_dict(dict(self.provenance)))
        n = self.n_designs
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InputError("designs", n, "an integer >= 1")
        speeds = tuple(float(v) for v in self.speeds_kph)
        ends = tuple(float(t) for t in self.end_times_s)
        if not speeds:
            raise InputError("speeds", self.speeds_kph, "one or more speeds > 0 km/h")
        for v in speeds:
            if not (math.isfinite(v) and v > 0):
                raise InputError("speeds", v, "finite speeds > 0 km/h")
        if len(set(speeds)) != len(speeds):
            raise InputError("speeds", self.speeds_kph, "distinct speeds")
        if len(ends) != len(speeds):
            raise InputError("end_times_s", self.end_times_s, f"one end time per speed ({len(speeds)})")
        for t in ends:
            if not (math.isfinite(t) and t > 0):
                raise InputError("end_time", t, "finite end times > 0 s")
        order = np.argsort(speeds, kind="stable")
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0:
            raise InputError("seed", s, "an integer >= 0")
        m = self.loss_samples
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 2:
            raise InputError("loss_samples", m, "an integer >= 2")
        if not isinstance(self.simulator, str) or not self.simulator:
            raise InputError("simulator", self.simulator, "a simulator name")
        object.__setattr__(self, "n_designs", int(n))
        object.__setattr__(self, "speeds_kph", tuple(speeds[i] for i in order))
        object.__setattr__(self, "end_times_s", tuple(ends[i] for i in order))
        object.__setattr__(self, "seed", int(s))
        object.__setattr__(self, "loss_samples", int(m))

    def end_time_for(self, speed_kph: float) -> float:
        """End time, s, of the runs at ``speed_kph``."""
        for v, t in zip(self.speeds_kph, self.end_times_s, strict=True):
            if v == float(speed_kph):
                return t
        raise InputError("speed_kph", speed_kph, "one of: " + ", ".join(f"{v:g}" for v in self.speeds_kph))

    @property
    def n_runs(self) -> int:
        """Number of runs: designs x speeds."""
        return self.n_designs * len(self.speeds_kph)

    def to_json_dict(self) -> dict:
        """The ``study.json`` object."""
        d = asdict(self)
        d["provenance"] = None if self.provenance is None else self.provenance.to_json_dict()
        d["speeds_kph"] = list(self.speeds_kph)
        d["end_times_s"] = list(self.end_times_s)
        return {"format": STUDY_FORMAT, "version": STUDY_VERSION, **d}

    @classmethod
    def from_json_dict(cls, obj: Mapping) -> StudyConfig:
        """Inverse of :meth:`to_json_dict`."""
        if not isinstance(obj, Mapping):
            raise InputError(CONFIG_FILE, type(obj).__name__, "a JSON object")
        if obj.get("format") != STUDY_FORMAT:
            raise InputError(f"{CONFIG_FILE} format", obj.get("format"), STUDY_FORMAT)
        if obj.get("version") != STUDY_VERSION:
            raise InputError(f"{CONFIG_FILE} version", obj.get("version"), str(STUDY_VERSION))
        names = {f for f in cls.__dataclass_fields__}
        unknown = set(obj) - names - {"format", "version"}
        if unknown:
            raise InputError(f"{CONFIG_FILE} key", sorted(unknown)[0], ", ".join(sorted(names)))
        try:
            return cls(**{k: v for k, v in obj.items() if k in names})
        except TypeError as exc:
            raise InputError(CONFIG_FILE, str(exc), "all of: " + ", ".join(sorted(names))) from None

    def check_same_plan(self, other: StudyConfig) -> None:
        """Raise :class:`InputError` naming the first plan field where ``other`` differs."""
        for name in _PLAN_FIELDS:
            mine, theirs = getattr(self, name), getattr(other, name)
            if mine != theirs:
                raise InputError(
                    _OPTION_NAMES.get(name, name),
                    theirs,
                    f"{mine!r}, the value this study was created with (a different plan needs a new study directory)",
                )


class StudyLockedError(LedgerLockedError):
    """Another process is running this study (or optimization, or population run)."""


def design_matrix(config: StudyConfig) -> np.ndarray:
    """The normalized Latin hypercube of a study, shape (n_designs, 21).

    ``scipy.stats.qmc.LatinHypercube(d=21, seed=numpy.random.default_rng(seed)).random(n)``: one
    point in each of the n strata of every variable, at a random position in the stratum (seed
    §9.2 used MATLAB ``lhsdesign`` on the normalized box, which stratifies the same way and by
    default also keeps the best of a few hypercubes by the maximin criterion; that step is not
    applied here).
    """
    from scipy.stats import qmc

    rng = np.random.default_rng(config.seed)
    return qmc.LatinHypercube(d=len(design_space()), seed=rng).random(config.n_designs)


def create_study(path, config: StudyConfig, *, designs_u=None) -> Study:
    """Create the study directory (or reopen it if it holds the same plan) and its designs.

    Runs under the study lock (:func:`study_lock`): the ledger tables and designs are written in
    one transaction, then ``study.json`` atomically (temp file + rename), so a process killed
    at any point leaves either a complete study or a ledger without a plan, which the next call
    discards and redoes. A refused call removes what it created.

    Parameters
    ----------
    path : path-like
        Study directory.
    config : StudyConfig
        The plan.
    designs_u : array_like, shape (n_designs, 21), optional
        Normalized designs to store instead of the Latin hypercube of :func:`design_matrix`
        (e.g. a Saltelli sample of :mod:`pedsafe.sensitivity`). Reopening with ``designs_u``
        checks that they equal the stored designs bit for bit. :func:`run_study` then runs them
        like any study.

    Raises
    ------
    InputError
        If the directory holds a study with a different plan (names the field), or other
        designs than ``designs_u``.
    StudyLockedError
        If another process holds the study lock.
    StorageError
        If the directory cannot be written or its files are damaged.
    """
    root, made = prepare_study_dir(path)
    with study_lock(root):
        return create_locked(root, config, designs_u=designs_u, made_dir=made)


def prepare_study_dir(path) -> tuple[Path, bool]:
    """Create the study directory if missing; return it and whether this call created it."""
    root = Path(path)
    if root.exists() and not root.is_dir():
        raise InputError("DIR", str(root), "a directory (or a path to create)")
    made = not root.exists()
    with os_errors(root):
        root.mkdir(parents=True, exist_ok=True)
    return root, made


def create_locked(root: Path, config: StudyConfig, *, designs_u=None, made_dir: bool = False) -> Study:
    """:func:`create_study` for a caller that holds :func:`study_lock` of ``root``."""
    cfg_path = root / CONFIG_FILE
    if cfg_path.exists():
        stored = _read_config(cfg_path)
        stored.check_same_plan(config)
        study = Study(root, stored)
        study._check_designs(designs_u)
        return study
    _discard_unplanned_ledger(root)
    study = Study(root, config)
    try:
        study.ensure_schema()
        study._ensure_designs(designs_u)
        study.close()
        with os_errors(cfg_path):
            atomic_write_text(cfg_path, json.dumps(config.to_json_dict(), indent=2) + "\n", durable=True)
    except BaseException:
        study.close()
        if not cfg_path.exists():
            _remove_ledger_files(root)
        if made_dir:
            _remove_new_dir(root)
        raise
    return study


def open_study(path, *, readonly: bool = False) -> Study:
    """Open an existing study directory for reading (and resuming); writes nothing on opening.

    Parameters
    ----------
    path : path-like
        Study directory.
    readonly : bool
        Open the ledger read-only: no write of any kind, not even SQLite's ``-shm`` file when
        no process runs the study (``immutable``), so an archived study in a read-only folder can
        be read. Writing methods then raise.

    Raises
    ------
    InputError
        If ``path`` holds no ``study.json``.
    StorageError
        If ``study.json`` or the ledger is missing, damaged or unreadable (names the file).
    """
    root = Path(path)
    cfg_path = root / CONFIG_FILE
    if not cfg_path.is_file():
        raise InputError("DIR", str(root), f"a study directory with {CONFIG_FILE} (made by `pedsafe study run`)")
    config = _read_config(cfg_path)
    if not (root / LEDGER_FILE).is_file():
        raise StorageError(root / LEDGER_FILE, f"the ledger is missing (the plan {CONFIG_FILE} is there)",
                           "restore it from a backup, or delete the directory and run again")
    study = Study(root, config, readonly=readonly)
    study._check_designs()
    return study


def lock_held(root) -> bool:
    """Whether another process holds the study lock of ``root`` now (is running the study).

    Opens ``DIR/.lock`` read-only and tries a shared lock, so it writes nothing; a missing lock
    file means no process has run the study since it was copied here.
    """
    fd = _shared_lock(root)
    if fd is False:
        return True
    if fd is not None:
        os.close(fd)
    return False


def _shared_lock(root) -> int | bool | None:
    """A shared lock on ``DIR/.lock`` for a reader (:func:`pedsafe.ledger.shared_lock`)."""
    return ledger.shared_lock(Path(root) / LOCK_FILE)


def study_lock(root):
    """Hold the exclusive lock of the study in ``root`` (``DIR/.lock``, flock).

    Raises
    ------
    StudyLockedError
        If another process holds it. The lock dies with its process (even on SIGKILL).
    StorageError
        If the lock file cannot be created (a read-only folder).
    """
    root = Path(root)
    return ledger.exclusive_lock(root / LOCK_FILE, lambda: StudyLockedError(
        f"study {str(root)!r} is being run by another process (or read by `study report`); wait for it or stop it"))


class Study(Ledger):
    """A study directory: configuration, ledger (:class:`pedsafe.ledger.Ledger`) and exports.

    Use :func:`open_study` or :func:`create_study`. Reading methods return new pandas
    DataFrames; writing methods are used by :func:`pedsafe.study.run.run_study` (one writer).
    """

    def __init__(self, path: Path, config: StudyConfig, *, readonly: bool = False):
        self.path = Path(path)
        self.config = config
        self.readonly = bool(readonly)
        self._conn: sqlite3.Connection | None = None
        self._in_snapshot = False
        self._reader_lock: int | bool | None = None

    def __repr__(self) -> str:
        return f"Study({str(self.path)!r}, n_designs={self.config.n_designs}, speeds_kph={self.config.speeds_kph})"

    # -- connection -----------------------------------------------------------------------------
    @property
    def results_dir(self) -> Path:
        return self.path / RESULTS_DIR

    def open_connection(self) -> sqlite3.Connection:
        """A writer's connection, or for a read-only study :meth:`_connect_readonly`."""
        return self._connect_readonly() if self.readonly else super().open_connection()

    def _connect_readonly(self) -> sqlite3.Connection:
        """Nobody runs the study and everything is in the main file: hold a shared study lock (no
        runner can start while it is held) and read the file as immutable, which writes nothing,
        not even a ``-shm`` file. Otherwise (a runner is active, or a killed one left a ``-wal``):
        a plain read-only WAL connection, which sees the runner's commits."""
        self._reader_lock = _shared_lock(self.path)
        wal = self.ledger_path.with_name(LEDGER_FILE + "-wal")
        if self._reader_lock is not False and not (wal.exists() and wal.stat().st_size > 0):
            return ledger.connect_readonly(self.ledger_path, BUSY_TIMEOUT_S, immutable=True)
        self._release_reader_lock()
        conn = ledger.connect_readonly(self.ledger_path, BUSY_TIMEOUT_S)
        conn.execute("SELECT count(*) FROM sqlite_master").fetchone()  # fails here if -shm cannot be made
        return conn

    def _release_reader_lock(self) -> None:
        fd = getattr(self, "_reader_lock", None)
        if isinstance(fd, int) and not isinstance(fd, bool):
            os.close(fd)
        self._reader_lock = None

    @contextlib.contextmanager
    def snapshot(self):
        """Read inside one read transaction: every read sees the ledger as it was at the first
        one, whatever a running study commits meanwhile (SQLite WAL snapshot isolation)."""
        if self._in_snapshot:
            yield self
            return
        with ledger_errors(self.ledger_path):
            db = self.connection()
            db.execute("BEGIN")
            db.execute("SELECT count(*) FROM designs").fetchone()  # the snapshot starts at the first read
        self._in_snapshot = True
        try:
            yield self
        finally:
            self._in_snapshot = False
            with contextlib.suppress(sqlite3.Error):
                db.execute("COMMIT")

    def _writable(self) -> None:
        if self.readonly:
            raise StorageError(self.ledger_path, "this study was opened read-only", "open it with open_study(path) to write")

    def close(self) -> None:
        """Close the ledger connection (reopened on the next call)."""
        super().close()
        self._release_reader_lock()

    def __del__(self):
        # a reader's shared study lock must not outlive an object that was never closed
        with contextlib.suppress(Exception):
            self._release_reader_lock()

    def __enter__(self) -> Study:
        return self

    def transaction(self):
        """A write transaction (:meth:`pedsafe.ledger.Ledger.transaction`); refused read-only."""
        self._writable()
        return super().transaction()

    def tables(self) -> tuple[str, ...]:
        return (
            ledger.designs_table_ddl(len(design_space()), keyed=False),
            ledger.RUNS_TABLE_DDL,
            "CREATE TABLE IF NOT EXISTS losses (design_id INTEGER NOT NULL, speed_kph REAL NOT NULL, "
            f"omit TEXT NOT NULL, {ledger.loss_columns_ddl(LOSS_COLUMNS)}, PRIMARY KEY (design_id, speed_kph, omit))",
        )

    def _given_designs(self, designs_u):
        if designs_u is None:
            return None
        given = np.asarray(designs_u, dtype=float)
        if given.shape != (self.config.n_designs, len(design_space())):
            raise InputError("designs_u", given.shape, f"shape ({self.config.n_designs}, {len(design_space())})")
        return given

    @guard_ledger_method
    def _check_designs(self, designs_u=None) -> None:
        """Check that the ledger holds the plan's designs (and ``designs_u``, if given)."""
        given = self._given_designs(designs_u)
        count = self.connection().execute("SELECT count(*) FROM designs").fetchone()[0]
        if count != self.config.n_designs:
            raise StorageError(
                self.ledger_path, f"the ledger holds {count} designs where {CONFIG_FILE} plans {self.config.n_designs}",
                "restore both files from a backup, or delete the directory and run again",
            )
        if given is not None and not np.array_equal(self.design_values()[0], given):
            raise InputError("designs_u", "other designs", f"the designs stored in {LEDGER_FILE} (a new plan needs a new directory)")

    @guard_ledger_method
    def _ensure_designs(self, designs_u=None) -> None:
        given = self._given_designs(designs_u)
        count = self.connection().execute("SELECT count(*) FROM designs").fetchone()[0]
        if count:
            self._check_designs(designs_u)
            return
        u = design_matrix(self.config) if given is None else given
        x = design_space().to_physical(u)
        cols = ["design_id", *ledger.design_columns(u.shape[1])]
        with self.transaction() as tx:
            for lo in range(0, u.shape[0], _DESIGN_INSERT_CHUNK):
                hi = min(lo + _DESIGN_INSERT_CHUNK, u.shape[0])
                ledger.insert_rows(tx, "designs", cols, [(i, *map(float, u[i]), *map(float, x[i])) for i in range(lo, hi)])

    # -- locking --------------------------------------------------------------------------------
    def lock(self):
        """Hold an exclusive lock on the study (``DIR/.lock``) while running it (:func:`study_lock`).

        Raises
        ------
        StudyLockedError
            If another process holds it. The lock dies with its process (even on SIGKILL).
        """
        return study_lock(self.path)

    # -- reading --------------------------------------------------------------------------------
    @guard_ledger_method
    def design_values(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, x): normalized and SI design arrays, shape (n_designs, 21), row i = design_id i."""
        n = len(design_space())
        cols = ", ".join(ledger.design_columns(n))
        rows = self.connection().execute(f"SELECT {cols} FROM designs ORDER BY design_id").fetchall()
        arr = np.array(rows, dtype=float).reshape(len(rows), 2 * n)
        return arr[:, :n], arr[:, n:]

    def designs(self):
        """The designs: index ``design_id``; columns the 21 variable names (SI values), then
        ``u_<name>`` (normalized 0..1)."""
        import pandas as pd

        names = design_space().names
        u, x = self.design_values()
        frame = pd.DataFrame(
            np.hstack([x, u]), columns=list(names) + [f"u_{n}" for n in names], index=pd.RangeIndex(len(u), name="design_id")
        )
        return frame

    @guard_ledger_method
    def run_records(self) -> list[dict]:
        """Every finished run as a dict (metrics and summary parsed), ordered by design, speed."""
        cur = self.connection().execute(
            "SELECT design_id, speed_kph, status, reason, metrics_json, summary_json, started, finished, worker "
            "FROM runs ORDER BY design_id, speed_kph"
        )
        out = []
        for d, v, status, reason, mj, sj, started, finished, worker in cur.fetchall():
            out.append(
                {
                    "design_id": int(d),
                    "speed_kph": float(v),
                    "status": status,
                    "reason": reason,
                    "metrics": self._parse_json(mj, d, v, "metrics_json"),
                    "summary": self._parse_json(sj, d, v, "summary_json"),
                    "started": started,
                    "finished": finished,
                    "worker": worker,
                }
            )
        return out

    def runs(self):
        """One row per finished run: ``design_id, speed_kph, status, reason``, one column per
        metric (SI; NaN if absent, in :data:`pedsafe.metrics.METRICS` order), then the summary
        values as ``summary_<key>``, then ``started, finished, worker``."""
        import pandas as pd

        records = self.run_records()
        metric_names = _ordered_metric_names(r["metrics"] for r in records)
        summary_names = sorted({k for r in records for k in r["summary"]})
        rows = []
        for r in records:
            row = {"design_id": r["design_id"], "speed_kph": r["speed_kph"], "status": r["status"], "reason": r["reason"]}
            row.update({m: r["metrics"].get(m, math.nan) for m in metric_names})
            row.update({f"summary_{k}": r["summary"].get(k, math.nan) for k in summary_names})
            row.update({"started": r["started"], "finished": r["finished"], "worker": r["worker"]})
            rows.append(row)
        columns = (
            ["design_id", "speed_kph", "status", "reason"]
            + metric_names
            + [f"summary_{k}" for k in summary_names]
            + ["started", "finished", "worker"]
        )
        frame = pd.DataFrame(rows, columns=columns)
        return frame.astype({"design_id": "int64", "speed_kph": "float64"})

    def losses(self):
        """Loss of every scored ok run: ``design_id, speed_kph`` and :data:`LOSS_COLUMNS`."""
        return self._loss_frame("")

    def loss_with_omitted(self, regions: Iterable[str] | str, *, chunk: int | None = None):
        """Loss of every ok run with the injuries of ``regions`` omitted (seed §9.3 ranking).

        Computed on demand with the study seed and samples (common random numbers, so the
        ratio to :meth:`losses` isolates the omitted regions) and cached in the ledger: a second
        call reads the cache; an interrupted call keeps the chunks it committed.

        Parameters
        ----------
        regions : str or iterable of str
            Body regions (:data:`pedsafe.regions.REGIONS`); ``()`` gives :meth:`losses`.
        chunk : int, optional
            Runs per committed transaction (default 50).

        Returns
        -------
        pandas.DataFrame
            Same columns as :meth:`losses`.
        """
        key = omit_key(regions)
        if self.readonly:
            return self._loss_with_omitted_in_memory(key, chunk)
        score_runs(self, omit=key, chunk=chunk)
        return self._loss_frame(key)

    def _loss_with_omitted_in_memory(self, key: str, chunk: int | None):
        """Read-only study: the cached rows plus the missing ones scored here and not stored."""
        import pandas as pd

        cached = self._loss_frame(key)
        todo = self.unscored_runs(key)
        if not todo:
            return cached
        size = DEFAULT_SCORE_CHUNK if chunk is None else chunk
        rows = []
        for lo in range(0, len(todo), size):
            rows.extend(score_chunk(todo[lo : lo + size], self.config.loss_samples, self.config.seed, key))
        fresh = pd.DataFrame(rows, columns=["design_id", "speed_kph", *LOSS_COLUMNS]).astype(cached.dtypes.to_dict())
        frame = pd.concat([cached, fresh], ignore_index=True) if len(cached) else fresh
        return frame.sort_values(["design_id", "speed_kph"], kind="stable").reset_index(drop=True)

    @guard_ledger_method
    def _loss_frame(self, key: str):
        import pandas as pd

        cols = ", ".join(LOSS_COLUMNS)
        rows = self.connection().execute(
            f"SELECT design_id, speed_kph, {cols} FROM losses WHERE omit = ? ORDER BY design_id, speed_kph", (key,)
        ).fetchall()
        frame = pd.DataFrame(rows, columns=["design_id", "speed_kph", *LOSS_COLUMNS])
        return frame.astype({"design_id": "int64", "speed_kph": "float64", **{c: "float64" for c in LOSS_COLUMNS}})

    @guard_ledger_method
    def counts(self) -> dict[str, int]:
        """``{"total", "done", "ok", "failed", "scored"}`` run counts."""
        db = self.connection()
        by_status = dict(db.execute("SELECT status, count(*) FROM runs GROUP BY status").fetchall())
        scored = db.execute("SELECT count(*) FROM losses WHERE omit = ''").fetchone()[0]
        ok, failed = int(by_status.get("ok", 0)), int(by_status.get("failed", 0))
        return {"total": self.config.n_runs, "done": ok + failed, "ok": ok, "failed": failed, "scored": int(scored)}

    @guard_ledger_method
    def pending_runs(self) -> list[tuple[int, float]]:
        """(design_id, speed_kph) of every run not yet in the ledger, design-major order."""
        done = set(self.connection().execute("SELECT design_id, speed_kph FROM runs").fetchall())
        return [
            (d, v)
            for d in range(self.config.n_designs)
            for v in self.config.speeds_kph
            if (d, v) not in done
        ]

    @guard_ledger_method
    def unscored_runs(self, omit: str = "") -> list[tuple[int, float, dict]]:
        """(design_id, speed_kph, metrics) of ok runs without a ``losses`` row for ``omit``."""
        rows = self.connection().execute(
            "SELECT r.design_id, r.speed_kph, r.metrics_json FROM runs r WHERE r.status = 'ok' AND NOT EXISTS "
            "(SELECT 1 FROM losses l WHERE l.design_id = r.design_id AND l.speed_kph = r.speed_kph AND l.omit = ?) "
            "ORDER BY r.design_id, r.speed_kph",
            (omit,),
        ).fetchall()
        return [(int(d), float(v), self._parse_json(mj, d, v, "metrics_json")) for d, v, mj in rows]

    def _parse_json(self, text: str, design_id, speed_kph, column: str) -> dict:
        try:
            obj = json.loads(text)
        except (json.JSONDecodeError, TypeError) as exc:
            raise StorageError(
                self.ledger_path, f"the run of design {design_id} at {speed_kph:g} km/h has invalid {column} ({exc})",
                "restore the ledger from a backup, or delete that run's row (it is run again on resume): "
                f"DELETE FROM runs WHERE design_id = {design_id} AND speed_kph = {speed_kph!r}",
            ) from None
        if not isinstance(obj, dict):
            raise StorageError(self.ledger_path, f"the run of design {design_id} at {speed_kph:g} km/h has {column} "
                               f"that is not a JSON object", "restore the ledger from a backup")
        return obj

    # -- writing (one writer: the parent process) -----------------------------------------------
    @guard_ledger_method
    def commit_run(
        self,
        design_id: int,
        speed_kph: float,
        status: str,
        reason: str,
        metrics: Mapping[str, float],
        summary: Mapping[str, float],
        started: str | None = None,
        finished: str | None = None,
        worker: str | None = None,
    ) -> None:
        """Record one finished run in its own transaction.

        Raises
        ------
        InputError
            If the run is already recorded (a finished run is never repeated) or unknown.
        """
        if not 0 <= int(design_id) < self.config.n_designs:
            raise InputError("design_id", design_id, f"0 to {self.config.n_designs - 1}")
        self.config.end_time_for(speed_kph)
        try:
            with self.transaction() as tx:
                ledger.insert_run(tx, design_id, speed_kph, status, reason, metrics, summary, started, finished, worker)
        except sqlite3.IntegrityError:
            raise InputError("run", (int(design_id), float(speed_kph)), "a run not yet recorded") from None

    @guard_ledger_method
    def commit_losses(self, rows: Sequence[Mapping], omit: str = "") -> None:
        """Record loss rows (``design_id, speed_kph`` and :data:`LOSS_COLUMNS`) in one transaction."""
        values = [
            (int(r["design_id"]), float(r["speed_kph"]), omit, *(float(r[c]) for c in LOSS_COLUMNS)) for r in rows
        ]
        with self.transaction() as tx:
            ledger.insert_rows(tx, "losses", ["design_id", "speed_kph", "omit", *LOSS_COLUMNS], values)

    def export(self) -> dict[str, Path]:
        """Write ``results/designs.parquet``, ``runs.parquet`` and ``loss.parquet`` atomically."""
        self._writable()
        with os_errors(self.results_dir):
            self.results_dir.mkdir(exist_ok=True)
        out = {}
        for name, frame in (
            ("designs", self.designs().reset_index()),
            ("runs", self.runs()),
            ("loss", self.losses()),
        ):
            path = self.results_dir / f"{name}.parquet"
            try:
                atomic_write(path, lambda tmp, f=frame: f.to_parquet(tmp, index=False))
            except OSError as exc:
                raise StorageError(path, f"cannot write the export ({exc})",
                                   "free disk space or make results/ writable, then run the command again "
                                   "(the ledger is intact; the exports are rewritten)") from None
            out[name] = path
        return out

    def write_summary(self, summary: Mapping) -> Path:
        """Write ``summary.json`` atomically."""
        self._writable()
        path = self.path / SUMMARY_FILE
        with os_errors(path):
            atomic_write_text(path, json.dumps(dict(summary), indent=2, allow_nan=False) + "\n", durable=True)
        return path


def simulator_provenance(simulator: str) -> Provenance:
    """:func:`pedsafe.provenance.provenance` of a study's simulator: with the impact model's time
    step and solver for ``"mujoco"`` (:func:`pedsafe.impact.simulator_settings`), none otherwise."""
    if simulator != "mujoco":
        return provenance()
    from ..impact import simulator_settings

    return provenance(simulator_settings())


def omit_key(regions: Iterable[str] | str) -> str:
    """Canonical ledger key of an omitted-region set (comma-joined, :data:`REGIONS` order)."""
    if isinstance(regions, str):
        regions = (regions,)
    names = set()
    for r in regions:
        names.add(check_region(r, field="regions"))
    return ",".join(r for r in REGIONS if r in names)


# ---------------------------------------------------------------------------------------------
# Private helpers
# ---------------------------------------------------------------------------------------------


def _read_config(path: Path) -> StudyConfig:
    obj = read_json_file(path, "the study plan")
    try:
        return StudyConfig.from_json_dict(obj)
    except InputError as exc:
        raise StorageError(path, f"the study plan is not valid ({exc})",
                           "restore it from a backup, or delete the directory and run again") from None


def _ledger_files(root: Path) -> list[Path]:
    return [root / (LEDGER_FILE + suffix) for suffix in ("", "-wal", "-shm", "-journal")]


def _remove_ledger_files(root: Path) -> None:
    for p in _ledger_files(root):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()


def _discard_unplanned_ledger(root: Path) -> None:
    """Remove a ledger left by a creation that died before writing ``study.json``.

    Such a ledger holds designs at most (runs start only once the plan exists); one with runs is
    not ours to delete and is refused.
    """
    path = root / LEDGER_FILE
    if not path.exists():
        _remove_ledger_files(root)
        return
    with ledger_errors(path):
        conn = sqlite3.connect(path, timeout=BUSY_TIMEOUT_S)
        try:
            has_runs = conn.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'runs'").fetchone()
            n_runs = conn.execute("SELECT count(*) FROM runs").fetchone()[0] if has_runs else 0
        finally:
            conn.close()
    if n_runs:
        raise StorageError(path, f"the ledger holds {n_runs} runs but {CONFIG_FILE} is missing",
                           f"restore {CONFIG_FILE} from a backup, or delete the directory to start a new study")
    with os_errors(path):
        _remove_ledger_files(root)


def _remove_new_dir(root: Path) -> None:
    """Undo a directory this process created for a study that was refused or failed."""
    _remove_ledger_files(root)
    with contextlib.suppress(FileNotFoundError):
        (root / LOCK_FILE).unlink()
    with contextlib.suppress(OSError):
        root.rmdir()  # only if empty: anything else in it is not ours


def _ordered_metric_names(metric_dicts: Iterable[Mapping]) -> list[str]:
    present: set[str] = set()
    for m in metric_dicts:
        present.update(m)
    known = [n for n in METRICS if n in present]
    return known + sorted(present - set(known))
