"""Double starts of ``pedsafe study run`` on a new directory: no traceback, no mismatched plan.

A check of the study store's creation lock through the command line, as users meet it: each
:func:`trial` starts two ``pedsafe study run DIR`` processes on the same new DIR. Both import
pedsafe first and then wait for one common start time, so they race for the creation of the
study as closely as two processes can. Odd trials give them different seeds (``--seed 3`` and
``--seed 4``), even trials the same plan. A trial passes when

- neither process prints a traceback and each exits 0 or 2 (2 with a named message: "being run by
  another process", or the plan field that differs from the study the other one created);
- ``study.json`` names the seed whose Latin hypercube is stored in the ledger (the designs are
  recomputed from the stored plan and compared bit for bit), and each process that ran added its runs;
- a process that exited 0 asked for the plan that ``study.json`` holds.

:func:`summary` counts the outcomes over trials; ``scripts/study_race.py`` runs them and prints
the report (``docs/study.md``). It lives with the command line because it tests the command
line: the child processes run ``pedsafe.cli``'s app; it is not a command itself.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ..study.store import design_matrix, open_study

__all__ = ["START_DELAY_S", "TRIAL_TIMEOUT_S", "PLAN", "LOCKED_MESSAGE", "PLAN_REFUSED_MESSAGE", "trial", "summary"]

#: The loser's message when the other process holds the study (``StudyLockedError``).
LOCKED_MESSAGE = "being run by another process"
#: The loser's message when its plan differs from the study the other one created.
PLAN_REFUSED_MESSAGE = "the value this study was created with"
#: Seconds between spawning the two processes and their common start (covers the imports).
START_DELAY_S = 4.0
#: Seconds one trial may take before it counts as hung.
TRIAL_TIMEOUT_S = 120.0
#: The plan of every trial: the seed's 250 designs (so creation takes long enough to race on),
#: synthetic, two runs only (``--max-runs``), one local worker each (CI has 2 cores).
PLAN = ("--designs", "250", "--max-runs", "2", "--speeds", "40", "--simulator", "synthetic", "--samples", "300",
        "--workers", "1",
        "--no-omitted", "--quiet", "--json")

_LAUNCH = (
    "import sys, time\n"
    "from pedsafe.cli import register_commands, app\n"
    "register_commands()\n"
    "import pedsafe.study.run, pedsafe.study.synthetic, pedsafe.loss, scipy.stats.qmc  # imported before the start\n"
    "try:\n"
    "    import pedsafe.impact.scenario\n"
    "except ImportError:\n"
    "    pass\n"
    "t = float(sys.argv[1])\n"
    "while time.time() < t:\n"
    "    time.sleep(0.0005)\n"
    "sys.argv = ['pedsafe'] + sys.argv[2:]\n"
    "app()\n"
)


def _check(directory: Path, seeds: tuple[int, int], results: list[tuple[int, str, str]]) -> list[str]:
    problems = []
    for (rc, _out, err), seed in zip(results, seeds, strict=True):
        if "Traceback" in err:
            problems.append(f"seed {seed}: traceback: {err.strip().splitlines()[-1]}")
        if rc not in (0, 2):
            problems.append(f"seed {seed}: exit {rc}")
        if rc == 2 and "pedsafe: error:" not in err:
            problems.append(f"seed {seed}: exit 2 without a named error")
    if not (directory / "study.json").is_file():
        return problems + ["no study.json after both processes ended"]
    study = open_study(directory, readonly=True)
    try:
        cfg = study.config
        stored_u, _ = study.design_values()
        if not np.array_equal(stored_u, design_matrix(cfg)):
            problems.append(f"study.json says seed {cfg.seed} but the ledger holds other designs")
        for (rc, _out, _err), seed in zip(results, seeds, strict=True):
            if rc == 0 and seed != cfg.seed:
                problems.append(f"seed {seed} exited 0 but the study has seed {cfg.seed}")
        counts = study.counts()
        if counts["done"] not in (2, 4):  # each process that ran adds its --max-runs 2
            problems.append(f"{counts['done']} runs in the ledger after both ended (2 or 4 expected)")
    finally:
        study.close()
    return problems


def trial(base: Path, index: int) -> dict:
    """One double start of ``pedsafe study run`` on the new directory ``base/race<index>``.

    Parameters
    ----------
    base : path-like
        An existing folder to create the study in.
    index : int
        Trial number: odd trials start seeds 3 and 4 (different plans), even ones seed 3 twice.

    Returns
    -------
    dict
        The JSON record ``{"trial", "seeds", "exit", "messages", "problems"}``: the two exit
        codes, the last line of each process's stderr, and every problem found (empty when the
        trial passed: no traceback, exits 0 or 2 with a named error, ``study.json`` and the
        ledger agree, a process that exited 0 got the plan it asked for).
    """
    directory = base / f"race{index}"
    seeds = (3, 4) if index % 2 else (3, 3)
    start = time.time() + START_DELAY_S
    env = dict(os.environ)
    procs = [
        subprocess.Popen([sys.executable, "-c", _LAUNCH, repr(start), "study", "run", str(directory), "--seed", str(s),
                          *PLAN], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        for s in seeds
    ]
    results = []
    for p in procs:
        try:
            out, err = p.communicate(timeout=TRIAL_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
        results.append((p.returncode, out, err))
    problems = _check(directory, seeds, results)
    return {
        "trial": index,
        "seeds": list(seeds),
        "exit": [r[0] for r in results],
        "messages": [r[2].strip().splitlines()[-1] if r[2].strip() else "" for r in results],
        "problems": problems,
    }


def summary(rows: list[dict], wall_s: float) -> dict:
    """Counts over trials (:func:`trial` records) for the report.

    Returns
    -------
    dict
        The JSON record ``{"trials", "failed_trials", "tracebacks", "mismatched_plans",
        "loser_locked_message", "loser_plan_refused", "wall_s", "failures"}``: how many trials
        had a problem, a traceback or a plan other than the one stored; how often the losing
        process was told the study is being run by another process or refused for a different
        plan; the wall time (s, rounded to 0.1) and the failed trials' records.
    """
    failed = [r for r in rows if r["problems"]]
    locked = sum(LOCKED_MESSAGE in m for r in rows for m in r["messages"])
    refused = sum(PLAN_REFUSED_MESSAGE in m for r in rows for m in r["messages"])
    tracebacks = sum("traceback" in p for r in rows for p in r["problems"])
    mismatched = sum("ledger holds other designs" in p or "exited 0 but" in p for r in rows for p in r["problems"])
    return {"trials": len(rows), "failed_trials": len(failed), "tracebacks": tracebacks,
            "mismatched_plans": mismatched, "loser_locked_message": locked, "loser_plan_refused": refused,
            "wall_s": round(wall_s, 1), "failures": failed}
