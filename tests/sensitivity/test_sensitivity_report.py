"""scripts/sensitivity_report.py run as a program on tiny samples: the page, resume, bad options.

The fast tests use the synthetic test double (the page then says so); the MuJoCo one (the real
simulator, 0.05 s end times) is marked slow. The computations the script calls are tested on
closed-form models in ``test_blockwise.py``.
"""

import json
import re

import numpy as np
import pandas as pd
import pytest

from pedsafe.sensitivity import MIN_CV_R2
from pedsafe.sensitivity.blockwise import OUTPUTS, direct_sample
from pedsafe.study import open_study

SCRIPT = "scripts/sensitivity_report.py"
D = 21
N_TINY = 4
DOE_TINY = 16
#: The script's defaults of the full run (its DEFAULT_N, DEFAULT_DOE), which the page states.
DEFAULT_N, DEFAULT_DOE = 16, 250



def _args(tmp, *extra):
    return ["--n", str(N_TINY), "--doe", str(DOE_TINY), "--samples", "2000", "--resamples", "20",
            "--surrogate-n", "256", "--workers", "1", "--work", str(tmp / "work"), "--page",
            str(tmp / "sensitivity.md"), "--figures", str(tmp / "figures"), *extra]


@pytest.fixture(scope="module")
def synthetic_run(run_script, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sensrep")
    assert run_script(SCRIPT, *_args(tmp, "--simulator", "synthetic")).returncode == 0
    return tmp


# -- the whole script on the test double ---------------------------------------------------------


def test_page_states_parts_counts_and_the_test_double(synthetic_run):
    page = (synthetic_run / "sensitivity.md").read_text()
    assert "TEST DOUBLE" in page
    assert f"--n {DEFAULT_N} --doe {DEFAULT_DOE} --workers 2" in page  # defaults stated
    rows = N_TINY * (D + 2)
    for v in (25, 40):
        st = open_study(synthetic_run / "work" / f"direct_{v}kph")
        assert st.counts()["done"] == rows
        np.testing.assert_array_equal(st.design_values()[0], direct_sample(N_TINY, 0)[0].x)  # --seed 0
        st.close()
        assert re.search(rf"^\| direct Saltelli rows at {v} km/h \| {rows} simulator runs \| {rows} \| [\d.]+ s \| \d+ \|$",
                         page, flags=re.M)
    assert re.search(rf"^\| DOE \(#5\), {DOE_TINY} designs x 2 speeds \| {2 * DOE_TINY} simulator runs \| {2 * DOE_TINY} \|",
                     page, flags=re.M)
    assert f"**At N = {N_TINY} the intervals are wide**" in page
    for name in ("sensitivity_direct.png", "sensitivity_surrogate_cv.png", "sensitivity_comparison.png"):
        assert (synthetic_run / "figures" / name).stat().st_size > 10_000
        assert f"](figures/{name})" in page


def test_page_tables_are_the_computed_numbers(synthetic_run):
    page = (synthetic_run / "sensitivity.md").read_text()
    work = synthetic_run / "work"
    ind = pd.read_csv(work / "direct_indices.csv")
    r = ind[(ind["output"] == "LYLC_weighted") & (ind["variable"] == "bonnet_angle")].iloc[0]
    line = next(x for x in page.splitlines() if x.startswith("| v7 bonnet_angle |"))  # the ST table comes first
    assert line.split(" | ")[1].strip("*") == f"{r['ST']:.2f} ± {r['ST_conf']:.2f}"
    cv = pd.read_csv(work / "surrogate_cv.csv")
    for _, c in cv.iterrows():
        verdict = "accepted" if c["cv_r2"] >= MIN_CV_R2 else f"**refused** (CV R^2 {c['cv_r2']:.3f} < {MIN_CV_R2:g})"
        assert re.search(rf"^\| {c['output']} \| {int(c['n'])} \| {c['cv_r2']:.3f} \|.*\| {re.escape(verdict)} \|$",
                         page, flags=re.M)
    cmp = pd.read_csv(work / "comparison.csv")
    for out, g in cmp.groupby("output"):
        m = re.search(rf"^\| {out} \| \d+ \| [\d.]+ \| .* \| (\d+) \| [-\d.na/]+ \| \w+ / \w+ \|$", page, flags=re.M)
        assert m and int(m.group(1)) == int(g["agree"].sum())
        # agree is the two influence flags equal; Sobol' influence is ST - half-width > 0.05
        np.testing.assert_array_equal(g["sobol_influential"], (g["ST"] - g["ST_conf"]) > 0.05)
        np.testing.assert_array_equal(g["agree"], g["sobol_influential"] == g["regression_influential"])
        both = int((g["sobol_influential"] & g["regression_influential"]).sum())
        neither = int((~g["sobol_influential"] & ~g["regression_influential"]).sum())
        assert f"- {out}: {int(g['agree'].sum())} of 21 variables agree ({both} influential by both, {neither} by neither)" in page
        assert page.count(f"Per variable, {out} (direct Sobol' indices)") == 1  # every output has its table
    g = cmp[(cmp["output"] == "LYLC_weighted") & (cmp["variable"] == "bonnet_angle")].iloc[0]
    section = page.split("Per variable, LYLC_weighted (direct Sobol' indices)")[1]
    row = next(x for x in section.splitlines() if x.startswith("| v7 bonnet_angle |")).split(" | ")
    assert row[2] == f"{g['ST']:.2f} ± {g['ST_conf']:.2f}" and row[5] == f"{g['regression_ST']:.3f}"
    assert row[7] == f"{g['regression_slope_std']:.3f}"


def test_interrupted_run_resumes_to_the_same_result(run_script, synthetic_run, tmp_path):
    args = _args(tmp_path, "--simulator", "synthetic")
    assert run_script(SCRIPT, *args, "--max-runs", "50").returncode == 0
    assert not (tmp_path / "sensitivity.md").exists()  # partial: no page
    assert open_study(tmp_path / "work" / "direct_25kph").counts()["done"] == 50
    assert not (tmp_path / "work" / "direct_40kph" / "study.json").exists() or \
        open_study(tmp_path / "work" / "direct_40kph").counts()["done"] == 0
    assert run_script(SCRIPT, *args, "--max-runs", "100").returncode == 0  # 25 km/h finished, 40 km/h part-way
    assert not (tmp_path / "sensitivity.md").exists()
    assert run_script(SCRIPT, *args).returncode == 0
    timings = json.loads((tmp_path / "work" / "timings.json").read_text())
    rows = N_TINY * (D + 2)
    assert [e["new_runs"] for e in timings["direct_25kph"]] == [50, rows - 50, 0]
    assert sum(e["new_runs"] for e in timings["direct_40kph"]) == rows
    assert sum(e["new_runs"] for e in timings["doe"]) == 2 * DOE_TINY
    for name in ("direct_indices.csv", "direct_outputs.csv", "surrogate_cv.csv", "comparison.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "work" / name), pd.read_csv(synthetic_run / "work" / name))
    assert run_script(SCRIPT, *args).returncode == 0  # complete: nothing new
    timings = json.loads((tmp_path / "work" / "timings.json").read_text())
    assert timings["direct_40kph"][-1]["new_runs"] == 0 and timings["doe"][-1]["new_runs"] == 0


def test_an_existing_doe_study_is_used_as_is(run_script, synthetic_run, tmp_path):
    doe = synthetic_run / "work" / "doe"
    assert run_script(SCRIPT, *_args(tmp_path, "--simulator", "synthetic"), "--doe-study", doe).returncode == 0
    assert not (tmp_path / "work" / "doe").exists()
    page = (tmp_path / "sensitivity.md").read_text()
    assert f"| DOE (#5) from `{doe}` | {DOE_TINY} designs (not run here) | 0 | 0 s |" in page
    n_failed = int((open_study(doe).runs()["status"] != "ok").sum())
    assert f"{DOE_TINY} designs (not run here) | 0 | 0 s | {n_failed} |" in page
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "work" / "surrogate_cv.csv"),
                                  pd.read_csv(synthetic_run / "work" / "surrogate_cv.csv"))


@pytest.mark.parametrize(("args", "field"), [
    (("--n", "12"), "--n"), (("--surrogate-n", "1000"), "--surrogate-n"), (("--doe", "5"), "--doe"),
    (("--end-time", "25=0.2"), "--end-time"), (("--resamples", "5"), "--resamples"),
    (("--max-runs", "-1"), "--max-runs"), (("--doe-study", "/nonexistent/study"), "--doe-study"),
])
def test_bad_options_are_named(run_script, tmp_path, args, field):
    done = run_script(SCRIPT, *_args(tmp_path, *args))
    assert done.returncode == 2
    assert done.stderr.startswith(f"sensitivity_report: error: {field}: got ")
    assert not (tmp_path / "work").exists()  # refused before anything is written


@pytest.mark.slow
def test_real_mujoco_run_on_a_tiny_sample(run_script, tmp_path):
    args = ["--n", "2", "--doe", "10", "--samples", "2000", "--resamples", "10", "--surrogate-n", "64",
            "--workers", "2", "--end-time", "25=0.05,40=0.05", "--work", str(tmp_path / "work"),
            "--page", str(tmp_path / "sensitivity.md"), "--figures", str(tmp_path / "figures")]
    assert run_script(SCRIPT, *args).returncode == 0
    page = (tmp_path / "sensitivity.md").read_text()
    assert "TEST DOUBLE" not in page and "MuJoCo (`pedsafe.impact.simulate_run`)" in page
    assert open_study(tmp_path / "work" / "direct_40kph").config.simulator == "mujoco"
    ind = pd.read_csv(tmp_path / "work" / "direct_indices.csv")
    assert set(ind["output"]) <= set(OUTPUTS) and len(ind) % D == 0
