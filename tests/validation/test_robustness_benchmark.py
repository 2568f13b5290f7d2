"""benchmarks/robustness.py --quick: the sets it runs, its statistics and the MuJoCo comparison."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from pedsafe.assessment import assess
from pedsafe.impact import Scenario, simulate
from pedsafe.validation.robustness import HIC15_RATIO_MAX, checks
from pedsafe.vehicle import baseline


@pytest.fixture(scope="module")
def quick(run_script, tmp_path_factory):
    d = tmp_path_factory.mktemp("robust")
    # the same interpreter as the "other MuJoCo": the comparison must then be exact
    done = run_script("benchmarks/robustness.py", "--quick", "--python", sys.executable, "--out", d / "r.md",
                      "--json", d / "r.json")
    assert done.returncode == 0, done.stderr
    return json.loads((d / "r.json").read_text()), (d / "r.md").read_text()


def test_quick_runs_every_set_of_the_baseline_at_40(quick):
    result, text = quick
    (case,) = result["cases"]
    assert (case["label"], case["speed_kph"]) == ("baseline", 40.0)
    assert [len(case["sets"][k]) for k in ("speed", "lateral", "time step")] == [5, 3, 2]
    assert case["stats"]["MuJoCo"]["runs"] == 2
    assert "## Acceptance checks" in text and "| baseline 40 km/h | speed |" in text


def test_statistics_are_those_of_the_runs(quick):
    result, _ = quick
    case = result["cases"][0]
    hic = [r["values"]["HIC15"] for r in case["sets"]["speed"]]
    st = case["stats"]["speed"]["stats"]["HIC15"]
    assert st["median"] == pytest.approx(np.median(hic), rel=1e-12)
    assert st["ratio"] == pytest.approx(max(hic) / min(hic), rel=1e-12)
    assert st["cv"] == pytest.approx(np.std(hic, ddof=1) / np.mean(hic), rel=1e-12)
    ratio_row = [r for r in checks(result) if r[1].startswith("HIC15 max/min")][0]
    assert ratio_row[3] == (st["ratio"] <= HIC15_RATIO_MAX)


def test_nominal_run_equals_the_public_api(quick):
    result, _ = quick
    case = result["cases"][0]
    r = simulate(baseline(), Scenario(speed_kph=40.0))
    a = assess(r.channels, samples=result["samples"], seed=result["seed"])
    assert case["nominal"]["values"]["HIC15"] == a.metrics["HIC15"]
    assert case["nominal"]["values"]["LYLC"] == a.loss.LYLC


def test_same_interpreter_gives_zero_version_difference(quick):
    result, _ = quick
    diff = result["cases"][0]["version_diff"]
    assert diff is not None
    assert all(v == 0.0 for v in diff.values() if v is not None)
    assert result["other_provenance"]["mujoco_version"] == result["provenance"]["mujoco_version"]
