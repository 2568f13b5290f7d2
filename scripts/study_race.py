"""Double starts of ``pedsafe study run`` on a new directory: no traceback, no mismatched plan.

Runs ``--trials`` double starts (:func:`pedsafe.cli.race.trial`: two processes racing to create
the same new study, with the same or different seeds; its docstring lists what a trial checks)
and prints the counts (:func:`pedsafe.cli.race.summary`).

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
