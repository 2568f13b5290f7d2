"""Double starts of ``pedsafe study run`` on a new directory: no traceback, no mismatched plan.

Each trial starts two ``pedsafe study run DIR`` processes on the same new DIR. Both import
pedsafe first and then wait for one common start time, so they race for the creation of the
study as closely as two processes can. Odd trials give them different seeds (``--seed 3`` and
``--seed 4``), even trials the same plan. A trial passes when

- neither process prints a traceback and each exits 0 or 2 (2 with a named message: "being run by
  another process", or the plan field that differs from the study the other one created);
- ``study.json`` names the seed whose Latin hypercube is stored in the ledger (the designs are
  recomputed from the stored plan and compared bit for bit), and each process that ran added its runs;
- a process that exited 0 asked for the plan that ``study.json`` holds.

The trials and their checks are :mod:`pedsafe.cli.race`; this script runs them and prints the
report.

Usage::

    python scripts/study_race.py --trials 50          # the acceptance run (docs/study.md)
    python scripts/study_race.py --trials 3 --json    # quick mode (tests/study/test_race.py)
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from pedsafe.cli.race import summary, trial


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="pedsafe-race-") as tmp:
        rows = [trial(Path(tmp), i) for i in range(args.trials)]
    wall = time.perf_counter() - t0
    counts = summary(rows, wall)
    failed = counts["failures"]
    if args.json:
        print(json.dumps(counts, indent=2))
    else:
        print(f"{len(rows)} double starts in {wall:.0f} s: {len(failed)} failed, {counts['tracebacks']} tracebacks, "
              f"{counts['mismatched_plans']} mismatched plans; losers told 'being run by another process' "
              f"{counts['loser_locked_message']} times, refused for a different plan {counts['loser_plan_refused']} times")
        for r in failed:
            print(f"  trial {r['trial']} seeds {r['seeds']} exit {r['exit']}: {'; '.join(r['problems'])}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
