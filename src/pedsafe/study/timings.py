"""Bookkeeping of resumable report runs: costs summed over invocations, and the source commit.

A report script (``scripts/optimize_report.py``, ``scripts/sensitivity_report.py``) may be
stopped and re-run; each invocation appends its parts' costs to ``timings.json`` in the work
folder (written atomically), so the page states the whole cost of the result, not the last call's.
"""

from __future__ import annotations

import json
import subprocess
from datetime import UTC, datetime
from pathlib import Path

from ..storage import atomic_write_text

__all__ = ["TIMINGS_FILE", "load_timings", "add_timing", "total", "git_commit"]

#: File in the work folder that holds the per-part entries.
TIMINGS_FILE = "timings.json"


def load_timings(work: Path) -> dict[str, list[dict]]:
    """Part name -> its entries (one per invocation); empty when nothing was recorded."""
    path = Path(work) / TIMINGS_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def add_timing(work: Path, name: str, entry: dict) -> None:
    """Append ``entry`` (e.g. ``{"wall_s": 3.2, "new_runs": 10}``) to part ``name``, atomically."""
    work = Path(work)
    t = load_timings(work)
    t.setdefault(name, []).append({**entry, "finished": datetime.now(UTC).isoformat(timespec="seconds")})
    atomic_write_text(work / TIMINGS_FILE, json.dumps(t, indent=2) + "\n")


def total(work: Path, name: str, key: str = "wall_s") -> float:
    """``key`` of part ``name`` summed over every invocation (0 when absent)."""
    return float(sum(e.get(key, 0) for e in load_timings(work).get(name, [])))


def git_commit(root: Path) -> str:
    """Short commit hash of the checkout at ``root`` for a page's provenance line ("unknown" outside git)."""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
