"""The optimization ledger and the evaluator: simulate + score designs, stored and resumable.

An optimization directory is laid out like a study directory (``docs/study.md``) and uses the
study's machinery for everything but the choice of designs:

    DIR/optimize.json     the plan (problem, algorithm, seed, simulator, end times, samples, seeds)
    DIR/ledger.sqlite     WAL ledger, one writer (the parent process), one transaction per run
        designs(design_id INTEGER PRIMARY KEY, key TEXT UNIQUE, u_1..u_21, x_1..x_21)
        runs(design_id, speed_kph, status, reason, metrics_json, summary_json, started,
             finished, worker)                                 -- the study's runs table
        losses(design_id, speed_kph, samples, seed, NISS, NISS_se, ..., LYLC_se,
               fallback_draws, uncoded_draws)                  -- one row per scoring

A study's designs are fixed when it is created (a Latin hypercube, ``Study._ensure_designs``);
an optimizer's are proposed one generation at a time, so the designs table here grows and is
keyed by the exact bytes of the normalized design (``key`` = SHA-256 of the 21 float64 values).
Runs go through :func:`pedsafe.study.run.execute_run` (same simulator contract, same failure
handling) on a study executor, and are scored by :func:`pedsafe.study.run.score_chunk`, i.e.
:func:`pedsafe.loss.estimate_batch` with one seed for every design (common random numbers).

Resume by replay: the optimizer is deterministic given its seed and the objective values
(:mod:`pedsafe.optimize.algorithms`), so a killed optimization is restarted from generation 1;
every design already in the ledger is answered from it without simulating, and the run
continues where it stopped with exactly the designs an uninterrupted run would have proposed.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import ledger
from ..errors import InputError
from ..ledger import LEDGER_FILE, PlanLedger, design_key
from ..storage import guard_ledger_methods
from ..study.executors import Executor
from ..study.run import DEFAULT_SCORE_CHUNK, RunTask, execute_run, score_chunk
from ..study.store import LOSS_COLUMNS, StudyLockedError
from ..vehicle import design_space
from .algorithms import StopOptimization
from .problem import DesignProblem

__all__ = [
    "OPTIMIZE_FORMAT",
    "OPTIMIZE_VERSION",
    "CONFIG_FILE",
    "LEDGER_FILE",
    "OptimizationStore",
    "Evaluator",
    "EvaluationBatch",
    "design_key",
]

OPTIMIZE_FORMAT = "pedsafe.optimize"
OPTIMIZE_VERSION = 1
CONFIG_FILE = "optimize.json"
#: Loss columns an objective can use.
_LOSS_NAMES = ("LYLF", "LYLD", "LYLC")


@guard_ledger_methods
class OptimizationStore(PlanLedger):
    """An optimization directory: plan (``optimize.json``) and ledger with the per-speed runs and
    losses tables.

    ``OptimizationStore(path, plan, plan_keys=None)``: a :class:`pedsafe.ledger.PlanLedger`
    (plan checked on resume, connection, transactions, the designs table, the lock).
    """

    config_file, plan_format, plan_version = CONFIG_FILE, OPTIMIZE_FORMAT, OPTIMIZE_VERSION
    kind, made_by = "optimization", "pedsafe optimize"
    #: A second runner gets :class:`~pedsafe.study.StudyLockedError` (as for a study).
    locked_error = StudyLockedError
    space = staticmethod(design_space)

    def tables(self) -> tuple[str, ...]:
        return (
            *super().tables(),
            ledger.RUNS_TABLE_DDL,
            "CREATE TABLE IF NOT EXISTS losses (design_id INTEGER NOT NULL, speed_kph REAL NOT NULL, "
            f"samples INTEGER NOT NULL, seed INTEGER NOT NULL, {ledger.loss_columns_ddl(LOSS_COLUMNS)}, "
            "PRIMARY KEY (design_id, speed_kph, samples, seed))",
        )

    # -- runs -------------------------------------------------------------------------------------
    def run_status(self, ids, speeds) -> dict[tuple[int, float], str]:
        """``{(design_id, speed): status}`` of the recorded runs among ``ids`` x ``speeds``."""
        ids = [int(d) for d in ids]
        if not ids:
            return {}
        rows = self.connection().execute(
            f"SELECT design_id, speed_kph, status FROM runs WHERE design_id IN ({','.join('?' * len(ids))})", ids
        ).fetchall()
        wanted = {float(v) for v in speeds}
        return {(int(d), float(v)): s for d, v, s in rows if float(v) in wanted}

    def commit_run(self, rec) -> None:
        """Record one :class:`~pedsafe.study.run.RunRecord` in its own transaction."""
        r = rec.result
        with self.transaction() as tx:
            ledger.insert_run(tx, rec.design_id, rec.speed_kph, r.status, r.reason, r.metrics, r.summary,
                              rec.started, rec.finished, rec.worker)

    def run_metrics(self, ids, speed_kph: float) -> list[dict | None]:
        """Metrics of the ok run of each design at ``speed_kph`` (None if failed or missing)."""
        out = []
        db = self.connection()
        for d in ids:
            row = db.execute(
                "SELECT status, metrics_json FROM runs WHERE design_id = ? AND speed_kph = ?", (int(d), float(speed_kph))
            ).fetchone()
            out.append(json.loads(row[1]) if row is not None and row[0] == "ok" else None)
        return out

    def run_reasons(self, ids) -> dict[int, str]:
        """Reason of the first failed run of each design (only designs with a failure)."""
        ids = [int(d) for d in ids]
        if not ids:
            return {}
        rows = self.connection().execute(
            f"SELECT design_id, speed_kph, reason FROM runs WHERE status = 'failed' AND design_id IN ({','.join('?' * len(ids))}) "
            "ORDER BY design_id, speed_kph", ids
        ).fetchall()
        out: dict[int, str] = {}
        for d, v, reason in rows:
            out.setdefault(int(d), f"{v:g} km/h: {reason}")
        return out

    def runs_frame(self):
        """Every recorded run: design_id, speed_kph, status, reason, metrics..., worker."""
        import pandas as pd

        rows = self.connection().execute(
            "SELECT design_id, speed_kph, status, reason, metrics_json, started, finished, worker FROM runs ORDER BY design_id, speed_kph"
        ).fetchall()
        recs = []
        for d, v, s, reason, mj, st, fi, w in rows:
            recs.append({"design_id": d, "speed_kph": v, "status": s, "reason": reason, **json.loads(mj),
                         "started": st, "finished": fi, "worker": w})
        return pd.DataFrame(recs)

    def count_runs(self) -> int:
        return int(self.connection().execute("SELECT count(*) FROM runs").fetchone()[0])

    # -- losses -----------------------------------------------------------------------------------
    def losses(self, ids, speeds, samples: int, seed: int) -> dict[str, np.ndarray]:
        """Stored losses for ``ids`` x ``speeds``: name -> array (n, n_speeds) for every column
        of :data:`~pedsafe.study.store.LOSS_COLUMNS` (NaN where no row)."""
        ids = [int(d) for d in ids]
        speeds = [float(v) for v in speeds]
        out = {c: np.full((len(ids), len(speeds)), np.nan) for c in LOSS_COLUMNS}
        if not ids:
            return out
        cols = ", ".join(LOSS_COLUMNS)
        rows = self.connection().execute(
            f"SELECT design_id, speed_kph, {cols} FROM losses WHERE samples = ? AND seed = ? "
            f"AND design_id IN ({','.join('?' * len(set(ids)))})",
            (int(samples), int(seed), *sorted(set(ids))),
        ).fetchall()
        pos: dict[int, list[int]] = {}
        for i, d in enumerate(ids):
            pos.setdefault(d, []).append(i)
        spos = {v: j for j, v in enumerate(speeds)}
        for row in rows:
            d, v = int(row[0]), float(row[1])
            if v not in spos:
                continue
            for i in pos.get(d, []):
                for c, val in zip(LOSS_COLUMNS, row[2:], strict=True):
                    out[c][i, spos[v]] = val
        return out

    def unscored(self, ids, speeds, samples: int, seed: int) -> list[tuple[int, float, dict]]:
        """(design_id, speed_kph, metrics) of ok runs among ids x speeds without a loss row."""
        ids = sorted({int(d) for d in ids})
        if not ids:
            return []
        wanted = {float(v) for v in speeds}
        rows = self.connection().execute(
            "SELECT r.design_id, r.speed_kph, r.metrics_json FROM runs r WHERE r.status = 'ok' "
            f"AND r.design_id IN ({','.join('?' * len(ids))}) AND NOT EXISTS (SELECT 1 FROM losses l WHERE "
            "l.design_id = r.design_id AND l.speed_kph = r.speed_kph AND l.samples = ? AND l.seed = ?) "
            "ORDER BY r.design_id, r.speed_kph",
            (*ids, int(samples), int(seed)),
        ).fetchall()
        return [(int(d), float(v), json.loads(mj)) for d, v, mj in rows if float(v) in wanted]

    def commit_losses(self, rows: Sequence[Mapping], samples: int, seed: int) -> None:
        """Record loss rows (``design_id, speed_kph`` + LOSS_COLUMNS) in one transaction."""
        values = [
            (int(r["design_id"]), float(r["speed_kph"]), int(samples), int(seed), *(float(r[c]) for c in LOSS_COLUMNS))
            for r in rows
        ]
        with self.transaction() as tx:
            ledger.insert_rows(tx, "losses", ["design_id", "speed_kph", "samples", "seed", *LOSS_COLUMNS], values)

    def score(self, ids, speeds, samples: int, seed: int, executor: Executor | None = None,
              chunk: int | None = None) -> int:
        """Score (and store) every ok run among ids x speeds not yet scored with
        ``(samples, seed)``; returns the rows added. Chunks of ``chunk`` runs (default: the
        runs spread over the executor's workers, at most the study's 50), one transaction each."""
        todo = self.unscored(ids, speeds, samples, seed)
        if chunk is None:
            workers = executor.workers if executor is not None else 1
            chunk = max(1, min(DEFAULT_SCORE_CHUNK, -(-len(todo) // workers)))
        chunks = [todo[i : i + chunk] for i in range(0, len(todo), chunk)]
        if executor is None or len(chunks) < 2:
            results = (score_chunk(c, samples, seed) for c in chunks)
        else:
            results = executor.map_unordered(score_chunk, chunks, samples, seed, "", window=executor.workers)
        added = 0
        for rows in results:
            self.commit_losses(rows, samples, seed)
            added += len(rows)
        return added


def read_plan(path, *, config_file: str = CONFIG_FILE, plan_format: str = OPTIMIZE_FORMAT,
              made_by: str = "pedsafe optimize") -> dict:
    """The stored plan of an optimization directory (``optimize.json``; the keywords name
    another store's plan file and format): :func:`pedsafe.ledger.read_plan`."""
    return ledger.read_plan(path, config_file=config_file, plan_format=plan_format, made_by=made_by)


@dataclass(frozen=True)
class EvaluationBatch:
    """Per-speed losses of a batch of designs.

    Attributes
    ----------
    design_ids : ndarray (n,)
    losses : dict
        ``LYLF``, ``LYLD``, ``LYLC``, ... and their ``_se`` -> array (n, n_speeds), years.
    failed : ndarray (n,) of bool
        Any run of the design failed (its losses are NaN).
    """

    design_ids: np.ndarray
    losses: dict
    failed: np.ndarray


class Evaluator:
    """Evaluate designs of a :class:`~pedsafe.optimize.problem.DesignProblem`: simulate each at
    every speed (skipping runs in the ledger), score with common random numbers, store.

    Parameters
    ----------
    store : OptimizationStore
    problem : DesignProblem
    simulator : callable
        The study simulator contract ``simulator(design, speed_kph, end_time_s) -> RunResult``.
    end_times_s : sequence of float
        Simulation end time of each speed of the problem, s.
    loss_samples : int
        Virtual pedestrians M per scoring.
    loss_seed : int
        The one seed of every scoring (common random numbers).
    executor : Executor, optional
        Where runs (and scoring chunks) execute; ``None`` runs them in this process.
    max_new_runs : int, optional
        Simulate at most this many new runs, then raise
        :class:`~pedsafe.optimize.algorithms.StopOptimization` (an interruption; resume later).
    on_run : callable, optional
        Called with no argument after each new run is committed (progress).
    """

    def __init__(
        self,
        store: OptimizationStore,
        problem: DesignProblem,
        simulator: Callable,
        end_times_s: Sequence[float],
        loss_samples: int,
        loss_seed: int,
        executor: Executor | None = None,
        max_new_runs: int | None = None,
        on_run: Callable[[], None] | None = None,
    ):
        self.store = store
        self.problem = problem
        self.simulator = simulator
        self.end_times_s = tuple(float(t) for t in end_times_s)
        if len(self.end_times_s) != len(problem.speeds_kph):
            raise InputError("end_times_s", end_times_s, f"one end time per speed ({len(problem.speeds_kph)})")
        self.loss_samples = int(loss_samples)
        self.loss_seed = int(loss_seed)
        self.executor = executor
        if max_new_runs is not None and (isinstance(max_new_runs, bool) or not isinstance(max_new_runs, int) or max_new_runs < 0):
            raise InputError("max_new_runs", max_new_runs, "an integer >= 0")
        self.max_new_runs = max_new_runs
        self.on_run = on_run
        self.new_runs = 0
        self.cached_runs = 0

    def run_designs(self, U) -> np.ndarray:
        """Simulate (and commit) every missing run of the normalized designs ``U``; returns ids.

        Raises
        ------
        StopOptimization
            When ``max_new_runs`` is reached (the runs done so far are committed).
        """
        ids = self.store.design_ids(U)
        speeds = self.problem.speeds_kph
        status = self.store.run_status(ids, speeds)
        _, _, x = self.store.design_values(sorted(set(ids.tolist())))
        xs = dict(zip(sorted(set(ids.tolist())), x, strict=True))
        tasks, seen = [], set()
        for d in ids.tolist():
            for v, t in zip(speeds, self.end_times_s, strict=True):
                if (d, v) in status or (d, v) in seen:
                    continue
                seen.add((d, v))
                tasks.append(RunTask(int(d), float(v), t, tuple(float(a) for a in xs[d])))
        self.cached_runs += len(ids) * len(speeds) - len(tasks)
        stop = False
        if self.max_new_runs is not None and self.new_runs + len(tasks) > self.max_new_runs:
            tasks = tasks[: max(0, self.max_new_runs - self.new_runs)]
            stop = True
        if self.executor is None:
            records = (execute_run(task, self.simulator) for task in tasks)
        else:
            records = self.executor.map_unordered(execute_run, tasks, self.simulator)
        for rec in records:
            self.store.commit_run(rec)
            self.new_runs += 1
            if self.on_run is not None:
                self.on_run()
        if stop:
            raise StopOptimization(f"max_new_runs = {self.max_new_runs} reached")
        return ids

    def evaluate_u(self, U, samples: int | None = None, seed: int | None = None) -> EvaluationBatch:
        """Run, score and read the losses of normalized designs ``U`` (n, 21).

        ``samples`` and ``seed`` default to the optimization's; other values re-score (e.g. the
        final designs with many samples), stored under their own key.
        """
        m = self.loss_samples if samples is None else int(samples)
        s = self.loss_seed if seed is None else int(seed)
        ids = self.run_designs(U)
        speeds = self.problem.speeds_kph
        self.store.score(ids, speeds, m, s, self.executor)
        losses = self.store.losses(ids, speeds, m, s)
        status = self.store.run_status(ids, speeds)
        failed = np.array([any(status.get((int(d), v)) != "ok" for v in speeds) for d in ids], dtype=bool)
        for c in losses:
            losses[c][failed] = np.nan
        return EvaluationBatch(ids, losses, failed)

    def __call__(self, Z) -> tuple[np.ndarray, np.ndarray]:
        """``(F, failed)`` of free coordinates ``Z`` (n, n_var): the optimizer's evaluation."""
        batch = self.evaluate_u(self.problem.to_full(Z))
        F = self.problem.objectives({k: batch.losses[k] for k in _LOSS_NAMES})
        return F, batch.failed

