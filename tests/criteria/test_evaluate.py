"""Tests of pedsafe.criteria.evaluate on the bundled example and on built channel sets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pedsafe.cli.criteria import example_path
from pedsafe.criteria import evaluate
from pedsafe.errors import InputError
from pedsafe.metrics import METRICS, Metrics
from pedsafe.signals import Channel, ChannelSet
from pedsafe.signals import example as GEN
from pedsafe.signals.readers import read_csv

EXPECTED = GEN.expected_metrics()
# noise-free closed forms vs filtered, noisy, 6-digit data: rotation metrics see the CFC 60 filter
LOOSE = {"BrIC": 5e-3, "UBrIC_MPS": 5e-3, "UBrIC_CSDM": 1e-2}
TIGHT = 3e-3


@pytest.fixture(scope="module")
def example_metrics() -> Metrics:
    return evaluate(read_csv(example_path()))


@pytest.fixture(scope="module")
def si_channels() -> ChannelSet:
    t, cols = GEN.build_channels()
    return ChannelSet.from_arrays(t, cols)


def test_example_matches_generator_closed_forms(example_metrics):
    checked = 0
    for name, expected in EXPECTED.items():
        if name.endswith(("_t1", "_t2")):
            continue
        assert name in example_metrics, name
        assert example_metrics[name] == pytest.approx(expected, rel=LOOSE.get(name, TIGHT)), name
        checked += 1
    assert checked >= 75
    for name in ("HIC15", "HIC36"):
        w = example_metrics.windows[name]
        assert w.t1 == pytest.approx(EXPECTED[f"{name}_t1"], abs=2e-4)
        assert w.t2 == pytest.approx(EXPECTED[f"{name}_t2"], abs=2e-4)
    # the quadrants the example does not load stay at noise level
    for name in ("NTE", "NCF", "NCE"):
        assert example_metrics[name] < 0.01


def test_example_has_every_metric_of_the_registry(example_metrics):
    assert set(example_metrics) == set(METRICS)


def test_csv_and_in_memory_channels_agree(example_metrics, si_channels):
    direct = evaluate(si_channels)
    for name, value in direct.items():
        assert example_metrics[name] == pytest.approx(value, rel=2e-3, abs=1e-6), name


def test_generator_is_deterministic(tmp_path):
    out = GEN.write_csv(tmp_path / "again.csv")
    assert out.read_bytes() == example_path().read_bytes()
    assert example_path().stat().st_size < 2_000_000


def _subset(channels: ChannelSet, prefixes) -> ChannelSet:
    return ChannelSet(ch for n, ch in channels.items() if n.startswith(tuple(prefixes)))


def test_absent_channels_skip_their_metrics(si_channels):
    m = evaluate(_subset(si_channels, ["femur_moment_mid_left"]))
    assert set(m) == {"femur_moment_mid_left", "femur_moment_mid"}
    assert m["femur_moment_mid"] == m["femur_moment_mid_left"]
    assert len(evaluate(ChannelSet([]))) == 0


def test_sided_plain_name_is_the_larger_side(si_channels):
    m = evaluate(_subset(si_channels, ["wrist_force", "clavicle_force"]))
    assert m["wrist_force"] == m["wrist_force_right"] > m["wrist_force_left"]
    assert m["clavicle_force"] == m["clavicle_force_left"] > m["clavicle_force_right"]


def test_plain_ankle_pair_comes_from_one_side(si_channels):
    t = si_channels["ankle_force_z_left"].time
    chans = [
        Channel("ankle_xversion_angle_left", "rad", t, GEN.haversine(t, 0.30, 0.02, 0.02)),
        Channel("ankle_force_z_left", "N", t, GEN.haversine(t, -500.0, 0.02, 0.02)),
        Channel("ankle_xversion_angle_right", "rad", t, GEN.haversine(t, 0.20, 0.05, 0.02)),
        Channel("ankle_force_z_right", "N", t, GEN.haversine(t, -3000.0, 0.05, 0.02)),
    ]
    m = evaluate(ChannelSet(chans))
    assert m["ankle_xversion_angle"] == m["ankle_xversion_angle_left"]
    assert m["ankle_axial_force"] == m["ankle_axial_force_left"]      # not the larger (right) force
    assert m["ankle_axial_force_right"] > m["ankle_axial_force"]
    # angle without force: the angle is reported, the paired force is skipped
    m = evaluate(ChannelSet(chans[:1]))
    assert "ankle_xversion_angle_left" in m and "ankle_axial_force_left" not in m


def test_vcmax_from_the_part_present(si_channels):
    m = evaluate(_subset(si_channels, ["abdomen_halfbreadth_lateral"]))
    assert m["VCmax"] == m["VCmax_abdomen"] == pytest.approx(EXPECTED["VCmax_abdomen"], rel=TIGHT)


@pytest.mark.parametrize(
    "drop, missing",
    [
        ("head_acc_z", "head_acc_z"),
        ("femur_moment_mid_left_y", "femur_moment_mid_left_y"),
        ("thorax_halfbreadth_lateral_middle", "thorax_halfbreadth_lateral_middle"),
        ("upper_neck_moment_y", "upper_neck_moment_y"),
        ("head_vel_y", "head_vel_y"),
        ("head_angacc_x", "head_angacc_x"),
    ],
)
def test_partial_group_raises_naming_the_missing_channel(si_channels, drop, missing):
    partial = ChannelSet(ch for n, ch in si_channels.items() if n != drop)
    with pytest.raises(InputError) as exc:
        evaluate(partial)
    assert exc.value.field == missing
    assert "needs all of" in exc.value.allowed


def test_angular_acceleration_without_velocity_raises(si_channels):
    with pytest.raises(InputError) as exc:
        evaluate(_subset(si_channels, ["head_angacc"]))
    assert exc.value.field == "head_angvel_x"


def test_wrong_unit_and_bad_arguments_raise(si_channels):
    ch = si_channels["pelvis_contact_force"]
    with pytest.raises(InputError) as exc:
        evaluate(ChannelSet([Channel(ch.name, "kN", ch.time, ch.values / 1e3)]))
    assert exc.value.field == "pelvis_contact_force.unit"
    with pytest.raises(InputError) as exc:
        evaluate(si_channels, dummy="51M")
    assert exc.value.field == "dummy"
    with pytest.raises(InputError):
        evaluate([ch])


def test_no_head_contact_omits_impact_metrics(si_channels):
    t = si_channels["head_vel_x"].time
    chans = [Channel("head_contact_force", "N", t, np.full(t.size, 10.0))]
    chans += [si_channels[f"head_vel_{a}"] for a in "xyz"]
    m = evaluate(ChannelSet(chans))
    assert m["scalp_force"] == pytest.approx(10.0)
    assert "head_impact_time" not in m and "head_impact_speed" not in m


def test_head_impact_speed_closed_form(example_metrics):
    t_hit = EXPECTED["head_impact_time"]
    assert example_metrics["head_impact_time"] == pytest.approx(t_hit, abs=2e-6)
    assert t_hit - GEN.HEAD["t0"] == pytest.approx(
        GEN.HEAD["T"] / math.pi * math.asin(100.0 / (GEN.HEAD_MASS_KG * 120 * 9.80665)))
