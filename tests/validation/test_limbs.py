"""Kerrigan thigh/leg three-point bending rig (pedsafe.validation.limbs): physics, data, errors."""

from __future__ import annotations

import math
from importlib import resources

import mujoco
import numpy as np
import pandas as pd
import pytest

from pedsafe.errors import InputError
from pedsafe.pedestrian import FIFTY_MALE, Anthropometry
from pedsafe.validation import limbs
from pedsafe.validation.modes import modes_of
from pedsafe.validation.reference import load_references

STATIC_CASES = [("femur", "mid"), ("femur", "distal"), ("tibia", "proximal")]
#: Tolerance of the static checks: the deflected geometry (cup rotations ~0.05 rad at 2 kN)
#: shortens the lever arms by ~(1 - cos 0.05) and tilts the reactions; 1 % bounds both.
STATIC_RTOL = 0.01


@pytest.fixture(scope="module")
def static_results():
    return {case: limbs.static_bending(*case, 2000.0, duration_s=0.5, damping_scale=1.0)
            for case in STATIC_CASES}


@pytest.fixture(scope="module")
def thigh_mid():
    return limbs.three_point_bending("femur", "mid")


@pytest.mark.parametrize("case", STATIC_CASES)
def test_static_moments_and_reactions_match_simply_supported_span(static_results, case):
    s = static_results[case]
    F, L, a = s.force_n, s.span_m, s.a_m
    b = L - a
    assert s.ram_speed_mps == pytest.approx(0.0, abs=1e-3)
    assert F == pytest.approx(2000.0, rel=1e-3)  # the contact carries the motor force
    loaded = limbs.build_rig(*case).load_site
    assert s.moments[loaded] == pytest.approx(F * a * b / L, rel=STATIC_RTOL)
    assert s.prox_cup_force == pytest.approx(F * b / L, rel=STATIC_RTOL)
    assert s.dist_cup_force == pytest.approx(F * a / L, rel=STATIC_RTOL)
    # every cut: M(x) = R_p x before the ram, R_d (L - x) after it
    for word, x in s.cut_positions_m.items():
        expect = F * b / L * x if x <= a + 1e-9 else F * a / L * (L - x)
        assert s.moments[word] == pytest.approx(expect, rel=STATIC_RTOL), word


@pytest.mark.parametrize("case", STATIC_CASES)
def test_static_deflection_is_the_hinge_chain_kinematics(static_results, case):
    # hand computation: hinge rotations theta_i = M(x_i) / k_i (k from the model), a chain
    # pinned at 0 and L: w(x) = phi x - sum_{x_i < x} theta_i (x - x_i), phi from w(L) = 0
    s = static_results[case]
    rig = limbs.build_rig(*case)
    F, L, a = s.force_n, s.span_m, s.a_m
    k = {}
    for j in rig.bending_joints:
        if j.endswith("_x_left"):
            word = j.split("_bend_")[1].split("_")[0]
            # the elastic slope of the hinge's fracture spring (a capped position actuator)
            aid = mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{j}_fracture")
            k[word] = rig.model.actuator_gainprm[aid, 0]
            jid = mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_JOINT, j)
            assert rig.model.jnt_stiffness[jid] == 0.0
    theta, xs = [], []
    for word, x in s.cut_positions_m.items():
        m = F * (L - a) / L * x if x <= a + 1e-9 else F * a / L * (L - x)
        theta.append(m / k[word])
        xs.append(x)
    phi = sum(t * (L - x) for t, x in zip(theta, xs, strict=True)) / L
    w = phi * a - sum(t * (a - x) for t, x in zip(theta, xs, strict=True) if x < a - 1e-9)
    assert s.deflection_m == pytest.approx(w, rel=0.02)
    assert s.penetration_m == pytest.approx(F / limbs.FLESH_STIFFNESS_N_PER_M, rel=1e-3)


def test_failure_loads_closed_form():
    F, rp, rd = limbs.failure_loads(100.0, 0.6, 0.2)
    assert F == pytest.approx(100.0 * 0.6 / (0.2 * 0.4))
    assert rp == pytest.approx(F * 0.4 / 0.6)
    assert rd == pytest.approx(F * 0.2 / 0.6)
    assert rp + rd == pytest.approx(F)
    assert limbs.failure_loads(100.0, 0.5, 0.25)[0] == pytest.approx(4 * 100.0 / 0.5)


def test_constant_ram_speed_is_followed(thigh_mid):
    r = thigh_mid
    sel = r.until_failure()
    v = limbs.RAM_SPEED_MPS
    assert r.ram_force[sel].max() > 3000.0  # under several kN of load ...
    assert np.max(np.abs(r.ram_velocity[sel] - v)) < 0.01 * v  # ... the speed holds to 1 %
    assert np.max(np.abs(r.ram_displacement[sel] - v * r.time[sel])) < 5e-4


def test_bending_run_momentum_balance_and_bounds(thigh_mid):
    r = thigh_mid
    assert r.status == "ok" and r.warnings == 0
    sel = r.until_failure()
    t = r.time[sel]
    net = (r.prox_cup_force + r.dist_cup_force - r.ram_force)[sel]
    impulse = np.concatenate(([0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(t))))
    dp = r.specimen_momentum[sel] - r.specimen_momentum[0]
    assert np.max(np.abs(impulse - dp)) < 0.02 * np.max(np.abs(dp))
    # failure happens once the ram has pushed at least the elastic deflection of the chain at
    # the failure moment's quasi-static load (static_bending scales linearly: 2 kN -> w)
    s = limbs.static_bending("femur", "mid", 2000.0, duration_s=0.5, damping_scale=1.0)
    f_q = limbs.failure_loads(r.failure_moment_nm, r.rig.span_m, r.rig.load_position_m)[0]
    w_q = (s.deflection_m + s.penetration_m) * f_q / s.force_n
    travel = r.at_failure(r.ram_displacement)
    assert 0.5 * w_q < travel < 2.0 * w_q
    assert r.at_failure(r.loaded_moment) == pytest.approx(limbs.FAILURE_MOMENT_NM["femur"])
    assert r.prox_cup_angle[sel][-1] > 0 and r.dist_cup_angle[sel][-1] > 0


def test_rig_is_the_pedestrian_bone():
    from pedsafe.pedestrian import build

    spec = mujoco.MjSpec()
    build(spec)
    rig = limbs.build_rig("tibia", "mid")
    names = [f"tibia_{i}_left" for i in range(1, 5)]
    assert rig.pieces == tuple(names)
    for n in names:
        bid = mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_BODY, n)
        assert rig.model.body_mass[bid] == pytest.approx(spec.body(n).mass)
    span = sum(spec.body(n).pos[2] for n in names[1:]) + spec.body("talus_left").pos[2]
    assert rig.span_m == pytest.approx(-span)
    for j in rig.bending_joints:
        jid = mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_JOINT, j)
        assert rig.model.jnt_stiffness[jid] == pytest.approx(spec.joint(j).stiffness[0])


def test_reference_peaks_are_the_stated_derivation():
    refs = [r for r in load_references() if "Kerrigan" in r.mode]
    modes = {m.name: m for m in modes_of("limbs")}
    assert {r.mode for r in refs} == set(modes)
    setup = {"ThighL_Kerrigan_Mid_1p5mps": ("femur", "mid"),
             "ThighL_Kerrigan_Dist_1p5mps": ("femur", "distal"),
             "LegL_Kerrigan_Prox_1p5mps": ("tibia", "proximal"),
             "LegL_Kerrigan_Mid_1p5mps": ("tibia", "mid"),
             "LegL_Kerrigan_Dist_1p5mps": ("tibia", "distal")}
    index = {"ImpactFvsT": 0, "ProxCupFvsT": 1, "DistCupFvsT": 2}
    for r in refs:
        bone, site = setup[r.mode]
        rig = limbs.build_rig(bone, site)
        mean = limbs.failure_loads(limbs.FAILURE_MOMENT_NM[bone], rig.span_m,
                                   rig.load_position_m)[index[r.signal]]
        sd = limbs.failure_loads(limbs.FAILURE_MOMENT_SD_NM[bone], rig.span_m,
                                 rig.load_position_m)[index[r.signal]]
        assert r.kind == "peak" and r.peak == pytest.approx(mean, abs=0.1)
        assert r.peak_sd == pytest.approx(sd, abs=0.1)
        assert "Kerrigan et al. 2003" in r.source


def test_modes_cover_seed_table_6_2():
    path = resources.files("pedsafe") / "data" / "validation" / "seed_table_6_2.csv"
    table = pd.read_csv(str(path), comment="#")
    kerrigan = table[table["mode"].str.contains("Kerrigan")]
    assert set(kerrigan["mode"]) == {m.name for m in modes_of("limbs")}
    force_signals = set(kerrigan["signal"]) - {"ProxCupAngvsT", "DistCupAngvsT"}
    refs = {(r.mode, r.signal) for r in load_references() if "Kerrigan" in r.mode}
    for mode, signal in zip(kerrigan["mode"], kerrigan["signal"], strict=True):
        if signal in force_signals:
            assert (mode, signal) in refs
    assert all(m.family == "limbs" and m.region in ("thigh", "leg") for m in modes_of("limbs"))


def test_mode_run_reports_failure_time_and_peak_errors():
    res = limbs.run_mode("LegL_Kerrigan_Mid_1p5mps")
    assert res.status == "ok", res.reason
    extra = {n: v for n, v, _ in res.extra}
    # elastic bone: time to the failure moment is ram travel / speed, at least the
    # quasi-static chain deflection at the failure load
    assert 0.005 < extra["time_to_failure"] < 0.05
    assert {c.reference.signal for c in res.comparisons} == {
        "ImpactFvsT", "ProxCupFvsT", "DistCupFvsT"}
    for c in res.comparisons:
        assert c.rating is None  # peak-only references
        assert math.isfinite(c.peak_error) and abs(c.peak_error) < 0.5
    assert res.mean_rating is None


def test_failure_not_reached_and_numerical_failure_are_reported():
    r = limbs.three_point_bending("tibia", "mid", failure_moment_nm=1e6, duration_s=0.005)
    assert r.status == "ok" and r.failure_time_s is None
    assert math.isnan(r.at_failure(r.ram_force))
    bad = limbs.three_point_bending("femur", "mid", flesh_stiffness_n_per_m=1e13,
                                    duration_s=0.01)
    assert bad.status == "failed" and bad.reason


@pytest.mark.parametrize("kwargs, field", [
    (dict(bone="humerus", load_site="mid"), "bone"),
    (dict(bone="femur", load_site="top"), "load_site"),
    (dict(bone="femur", load_site="mid", time_step_s=0.01), "time_step_s"),
    (dict(bone="femur", load_site="mid", anthropometry="tall"), "anthropometry"),
])
def test_build_rig_rejects_bad_arguments(kwargs, field):
    with pytest.raises(InputError) as err:
        limbs.build_rig(**kwargs)
    assert err.value.field == field


def test_run_functions_reject_bad_arguments():
    with pytest.raises(InputError):
        limbs.three_point_bending("femur", "mid", speed_mps=-1.0)
    with pytest.raises(InputError):
        limbs.three_point_bending("femur", "mid", failure_moment_nm=0.0)
    with pytest.raises(InputError):
        limbs.static_bending("femur", "mid", 0.0)
    with pytest.raises(InputError):
        limbs.failure_loads(100.0, 0.5, 0.6)
    with pytest.raises(InputError):
        limbs.run_mode("ThighL_Kerrigan_Mid_1p5mps", time_step_s=-1.0)
    with pytest.raises(InputError):
        limbs.run_mode("ThighL_Kerrigan_Dist_1p5mps", anthropometry=None)


def test_scaled_anthropometry_changes_span():
    tall = Anthropometry(stature_m=FIFTY_MALE.stature_m * 1.1, mass_kg=FIFTY_MALE.mass_kg,
                         sex=FIFTY_MALE.sex)
    assert limbs.build_rig("femur", "mid", anthropometry=tall).span_m == pytest.approx(
        1.1 * limbs.build_rig("femur", "mid").span_m, rel=1e-6)


def test_mode_uses_given_references_and_rejects_bad_ones():
    mine = [r for r in load_references() if r.mode == "LegL_Kerrigan_Prox_1p5mps"][:1]
    res = limbs.run_mode("LegL_Kerrigan_Prox_1p5mps", references=mine)
    assert [c.reference for c in res.comparisons] == mine
    assert "20 kg ram at a constant 1.5 m/s" in res.setup
    with pytest.raises(InputError):
        limbs.run_mode("LegL_Kerrigan_Prox_1p5mps", references=["ImpactFvsT"])
