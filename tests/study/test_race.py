"""Concurrent starts of ``pedsafe study run`` on a new directory (pedsafe.cli.race, the trials
of scripts/study_race.py)."""

from __future__ import annotations

from pedsafe.cli.race import LOCKED_MESSAGE, PLAN_REFUSED_MESSAGE, summary, trial


def test_double_starts_give_no_traceback_and_no_mismatched_plan(tmp_path):
    rows = [trial(tmp_path, i) for i in range(2)]  # same plan, then seeds 3 and 4
    for r in rows:
        assert r["problems"] == [], r
        assert sorted(r["exit"]) in ([0, 0], [0, 2]), r
    # the loser of the different-seed start exits 2 with a named reason (locked, or the plan differs)
    loser = [m for r in rows for code, m in zip(r["exit"], r["messages"], strict=True) if code == 2]
    assert all(LOCKED_MESSAGE in m or PLAN_REFUSED_MESSAGE in m for m in loser)
    s = summary(rows, 12.34)
    assert (s["trials"], s["failed_trials"], s["wall_s"], s["failures"]) == (2, 0, 12.3, [])
    assert s["loser_locked_message"] + s["loser_plan_refused"] == len(loser)


def test_summary_counts_the_outcomes():
    ok = {"trial": 0, "seeds": [3, 3], "exit": [0, 2], "problems": [],
          "messages": ["", f"pedsafe: error: study 'x' is {LOCKED_MESSAGE}"]}
    bad = {"trial": 1, "seeds": [3, 4], "exit": [0, 1], "messages": ["", "RuntimeError: boom"],
           "problems": ["seed 4: traceback: RuntimeError: boom", "seed 4: exit 1",
                        "seed 4 exited 0 but the study has seed 3"]}
    refused = {"trial": 2, "seeds": [3, 4], "exit": [2, 0], "problems": [],
               "messages": [f"pedsafe: error: seed: got 3; allowed: 4, {PLAN_REFUSED_MESSAGE}", ""]}
    s = summary([ok, bad, refused], 1.0)
    assert (s["failed_trials"], s["tracebacks"], s["mismatched_plans"]) == (1, 1, 1)
    assert (s["loser_locked_message"], s["loser_plan_refused"]) == (1, 1)
    assert s["failures"] == [bad]
