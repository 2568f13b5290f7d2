"""The study store: config, Latin hypercube, ledger transactions, exports, omitted-region cache."""

import json
import sqlite3

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from pedsafe.errors import InputError
from pedsafe.loss import estimate_batch
from pedsafe.study.store import (
    LOSS_COLUMNS,
    StudyConfig,
    StudyLockedError,
    create_study,
    design_matrix,
    omit_key,
    open_study,
)
from pedsafe.study.synthetic import SyntheticSimulator
from pedsafe.vehicle import VehicleDesign, design_space


def _config(**kw):
    base = dict(n_designs=8, speeds_kph=(40.0,), end_times_s=(0.2,), seed=3, simulator="synthetic", loss_samples=800)
    base.update(kw)
    return StudyConfig(**base)


def _fill(study):
    """Commit synthetic runs for every pending run; returns the metrics committed."""
    sim = SyntheticSimulator(seed=study.config.seed)
    _, x = study.design_values()
    out = {}
    for d, v in study.pending_runs():
        r = sim(VehicleDesign(x[d]), v, study.config.end_time_for(v))
        study.commit_run(d, v, r.status, r.reason, r.metrics, r.summary)
        out[(d, v)] = r.metrics
    return out


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"n_designs": 0}, "designs"),
        ({"speeds_kph": (40.0, 40.0), "end_times_s": (0.2, 0.2)}, "speeds"),
        ({"speeds_kph": (25.0, 40.0)}, "end_times_s"),
        ({"end_times_s": (-0.1,)}, "end_time"),
        ({"seed": -1}, "seed"),
        ({"loss_samples": 1}, "loss_samples"),
    ],
)
def test_config_rejects_bad_values(kw, field):
    with pytest.raises(InputError) as exc:
        _config(**kw)
    assert exc.value.field == field


def test_config_sorts_speeds_with_their_end_times_and_round_trips():
    cfg = _config(speeds_kph=(40, 25), end_times_s=(0.2, 0.25))
    assert cfg.speeds_kph == (25.0, 40.0) and cfg.end_times_s == (0.25, 0.2)
    assert cfg.end_time_for(40) == 0.2 and cfg.n_runs == 16
    assert StudyConfig.from_json_dict(json.loads(json.dumps(cfg.to_json_dict()))) == cfg


def test_plan_mismatch_names_the_option(tmp_path):
    create_study(tmp_path, _config()).close()
    with pytest.raises(InputError) as exc:
        create_study(tmp_path, _config(seed=4))
    assert exc.value.field == "--seed" and exc.value.value == 4


def test_design_matrix_is_a_latin_hypercube_from_the_seed():
    cfg = _config(n_designs=10)
    u = design_matrix(cfg)
    ref = qmc.LatinHypercube(d=21, seed=np.random.default_rng(3)).random(10)
    np.testing.assert_array_equal(u, ref)
    # one point in each of the 10 strata of every variable
    strata = np.sort(np.floor(u * 10).astype(int), axis=0)
    np.testing.assert_array_equal(strata, np.tile(np.arange(10)[:, None], (1, 21)))


def test_designs_are_stored_in_si_and_normalized(tmp_path):
    study = create_study(tmp_path, _config())
    frame = study.designs()
    sp = design_space()
    assert list(frame.columns[:21]) == list(sp.names)
    assert list(frame.columns[21:]) == [f"u_{n}" for n in sp.names]
    u = frame[[f"u_{n}" for n in sp.names]].to_numpy()
    np.testing.assert_array_equal(u, design_matrix(study.config))
    np.testing.assert_allclose(frame[list(sp.names)].to_numpy(), sp.lower + u * (sp.upper - sp.lower), rtol=0, atol=0)
    db = sqlite3.connect(tmp_path / "ledger.sqlite")
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert db.execute("SELECT count(*) FROM designs").fetchone()[0] == 8
    db.close()
    # reopening is idempotent (no second set of designs)
    study.close()
    again = open_study(tmp_path)
    np.testing.assert_array_equal(again.designs().to_numpy(), frame.to_numpy())


def test_commit_run_is_exact_and_never_repeated(tmp_path):
    study = create_study(tmp_path, _config())
    metrics = _fill(study)
    runs = study.runs()
    assert len(runs) == 8 and (runs["status"] == "ok").all()
    for (d, v), m in metrics.items():
        row = runs[(runs.design_id == d) & (runs.speed_kph == v)].iloc[0]
        for name, value in m.items():
            assert row[name] == value  # bit for bit through JSON and SQLite
    with pytest.raises(InputError) as exc:
        study.commit_run(0, 40.0, "ok", "", metrics[(0, 40.0)], {})
    assert exc.value.field == "run"
    with pytest.raises(InputError):
        study.commit_run(8, 40.0, "ok", "", {}, {})
    with pytest.raises(InputError):
        study.commit_run(0, 30.0, "ok", "", {}, {})
    assert study.pending_runs() == []


def test_failed_runs_keep_their_reason_and_are_not_scored(tmp_path):
    from pedsafe.study.run import score_runs

    study = create_study(tmp_path, _config(n_designs=3))
    sim = SyntheticSimulator(seed=3)
    _, x = study.design_values()
    study.commit_run(0, 40.0, "failed", "NaN in qpos at t = 0.0712 s", {}, {"wall_s": 1.0})
    for d in (1, 2):
        r = sim(VehicleDesign(x[d]), 40.0, 0.2)
        study.commit_run(d, 40.0, r.status, r.reason, r.metrics, r.summary)
    assert score_runs(study) == 2
    runs = study.runs()
    assert runs.loc[runs.design_id == 0, "reason"].item() == "NaN in qpos at t = 0.0712 s"
    assert list(study.losses()["design_id"]) == [1, 2]
    assert study.counts() == {"total": 3, "done": 3, "ok": 2, "failed": 1, "scored": 2}
    assert score_runs(study) == 0  # resumable: nothing left to score


def test_losses_equal_estimate_batch_and_export_round_trips(tmp_path):
    from pedsafe.study.run import score_runs

    study = create_study(tmp_path, _config())
    metrics = _fill(study)
    assert score_runs(study, chunk=3) == 8  # chunks of 3, 3, 2
    ref = estimate_batch([metrics[(d, 40.0)] for d in range(8)], samples=800, seed=3)
    got = study.losses()
    for col in LOSS_COLUMNS:
        np.testing.assert_array_equal(got[col].to_numpy(), ref[col].to_numpy())
    paths = study.export()
    pd.testing.assert_frame_equal(pd.read_parquet(paths["loss"]), got)
    pd.testing.assert_frame_equal(pd.read_parquet(paths["runs"]), study.runs())
    assert not list(study.results_dir.glob("*.tmp*"))


def test_loss_with_omitted_is_cached_and_bounded(tmp_path):
    study = create_study(tmp_path, _config(n_designs=4))
    metrics = _fill(study)
    from pedsafe.study.run import score_runs

    score_runs(study)
    full = study.losses()
    no_knee = study.loss_with_omitted(("knee",))
    ref = estimate_batch([metrics[(d, 40.0)] for d in range(4)], samples=800, seed=3, omit_regions=("knee",))
    np.testing.assert_array_equal(no_knee["LYLC"].to_numpy(), ref["LYLC"].to_numpy())
    # removing injuries cannot raise NISS (sum of the three largest AIS squared), draw by draw
    assert (no_knee["NISS"].to_numpy() <= full["NISS"].to_numpy()).all()
    db = sqlite3.connect(tmp_path / "ledger.sqlite")
    assert db.execute("SELECT count(*) FROM losses WHERE omit = 'knee'").fetchone()[0] == 4
    db.close()
    pd.testing.assert_frame_equal(study.loss_with_omitted("knee"), no_knee)  # from the cache
    pd.testing.assert_frame_equal(study.loss_with_omitted(()), full)


def test_omit_key_is_canonical_and_validated():
    assert omit_key(("face", "skull", "brain", "skull")) == "skull,brain,face"
    with pytest.raises(InputError) as exc:
        omit_key(("head",))
    assert exc.value.value == "head"


def test_lock_refuses_a_second_runner(tmp_path):
    study = create_study(tmp_path, _config())
    other = open_study(tmp_path)
    with study.lock():
        with pytest.raises(StudyLockedError):
            with other.lock():
                pass
    with other.lock():  # released
        pass


def test_open_study_requires_a_study(tmp_path):
    with pytest.raises(InputError) as exc:
        open_study(tmp_path / "none")
    assert exc.value.field == "DIR"
