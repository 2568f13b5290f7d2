"""Abdomen, pelvis and head component tests of seed chapter 6 (§6.1, §6.6, §6.7): family ``trunk``.

Seven pendulum test modes, named as in seed Table 6.2, each a scripted run of the
:func:`pedsafe.validation.rig.impact_test` rig on the free pedsafe pedestrian:

======================================  =========  ==========================================
mode                                    region     impactor, speed, target (seed)
======================================  =========  ==========================================
``AbdomenF_Cavanaugh_6p1mps``           abdomen    32 kg, 25 mm x 381 mm bar across the body,
                                                   6.1 m/s, L3 level, anterior (Cavanaugh 1986)
``AbdomenL_Viano_4p8mps`` / ``6p8``     abdomen    23.4 kg, 150 mm disc, 4.8 / 6.8 m/s, 7.5 cm
                                                   below the xiphoid, lateral (Viano 1989)
``PelvisL_Viano_5p2mps`` / ``9p8``      pelvis     23.4 kg, 150 mm disc, 5.2 / 9.8 m/s, greater
                                                   trochanter, lateral (Viano 1989)
``HeadF_Melvin_2p0mps`` / ``5p5``       head       23.4 kg, 152 mm cylinder, 2.0 / 5.5 m/s,
                                                   forehead, mid-sagittal (Melvin 1985)
======================================  =========  ==========================================

Each ``run_<mode>(*, anthropometry=FIFTY_MALE, time_step_s=1e-4, references=None)`` returns a
:class:`~pedsafe.validation.reference.ModeResult`: the impactor force-time history (and, for
the abdomen, the deflection) compared with every published target of that mode found in the
references (``references=None`` loads the bundled ones, ``references_trunk.csv``), plus the
scalar results in ``extra`` (peak force and its time, peak deflection, impulse, momentum
balance). Where no public target exists (the case for all seven modes in the bundled data, see
``data/validation/README_trunk.md``) the mode still runs and reports its values, unscored.

The anatomical aim points are read from the built model (:func:`mode_setup`); the departures
from the tests (the model has one rigid lumbar body, no flesh at the pelvis or scalp, arms not
struck) are written in each :class:`TrunkSetup` and in ``docs/validation/trunk.md``.

Units: SI throughout (m, s, kg, N); non-SI only in mode names (``6p1mps`` = 6.1 m/s).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import InputError
from ..pedestrian import DEFAULT_STANCE, FIFTY_MALE, Anthropometry, build
from .reference import ModeResult, Reference, compare, references_of
from .rig import PendulumImpactor, PendulumRecord, strike

__all__ = [
    "MODE_NAMES",
    "TrunkSetup",
    "mode_setup",
    "run_mode",
    "CAVANAUGH_IMPACTOR",
    "VIANO_IMPACTOR",
    "MELVIN_IMPACTOR",
    "VIANO_BELOW_XIPHOID_M",
]

# ---- impactors (seed §6.1, §6.6, §6.7) ------------------------------------------------------
#: Cavanaugh et al. 1986 (seed §6.6): 32 kg impactor (the lighter of the 32 / 64 kg series), an
#: aluminium bar 25 mm in diameter and 381 mm long, its long axis across the body.
CAVANAUGH_IMPACTOR = PendulumImpactor(mass_kg=32.0, shape="bar", diameter_m=0.025,
                                      length_m=0.381)
#: Viano et al. 1989 (seed §6.5-6.7; abstract: "a 15 cm flat circular interface on a 23.4 kg
#: pendulum"): 23.4 kg, 150 mm disc with rounded edges (edge radius not given; not modelled by
#: the rig, which strikes with the flat face).
VIANO_IMPACTOR = PendulumImpactor(mass_kg=23.4, shape="disc", diameter_m=0.150)
#: Melvin et al. 1985 (seed §6.1): 23.4 kg, 152 mm diameter cylindrical impactor, its flat face
#: striking the forehead.
MELVIN_IMPACTOR = PendulumImpactor(mass_kg=23.4, shape="disc", diameter_m=0.152)

#: Viano 1989 abdomen aim point: 7.5 cm below the xiphoid process (seed §6.6), for the 50th
#: male; scaled with stature for other anthropometries (:data:`_REFERENCE_STATURE_M`).
VIANO_BELOW_XIPHOID_M = 0.075
#: Stature the test distances refer to [m]: the pedsafe 50th male (FIFTY_MALE, 1.76 m); the
#: PMHS were near-50th males (labelled: the tests give no normalization stature).
_REFERENCE_STATURE_M = FIFTY_MALE.stature_m

#: Simulated time after first contact [s] (labelled: longer than the force pulse of each test
#: in the model, checked in tests/validation/test_trunk.py; the head pulse is a few ms).
_DURATION_S = {"abdomen": 0.06, "pelvis": 0.05, "head": 0.03}

_SPEEDS_MPS = {
    "AbdomenF_Cavanaugh_6p1mps": 6.1,
    "AbdomenL_Viano_4p8mps": 4.8,
    "AbdomenL_Viano_6p8mps": 6.8,
    "PelvisL_Viano_5p2mps": 5.2,
    "PelvisL_Viano_9p8mps": 9.8,
    "HeadF_Melvin_2p0mps": 2.0,
    "HeadF_Melvin_5p5mps": 5.5,
}
#: The seven modes of this family, in report order.
MODE_NAMES = tuple(_SPEEDS_MPS)


@dataclass(frozen=True)
class TrunkSetup:
    """The simulated set-up of one trunk/head mode (what is passed to the rig).

    Attributes
    ----------
    mode, region : str
        Mode name (seed Table 6.2 style) and body region.
    impactor : PendulumImpactor
    speed_mps : float
        Impactor speed at contact [m/s].
    target : numpy.ndarray
        World point [m] on the impact line (the disc axis / bar mid-point passes through it).
    direction : numpy.ndarray
        Unit impact direction (world).
    contact_geoms : tuple of str
        Pedestrian geoms the impactor may touch.
    deflection_body : str or None
        Body whose point ``deflection_offset_m`` is the deflection reference.
    deflection_offset_m : numpy.ndarray
        That point in the body frame [m].
    duration_s : float
        Simulated time after the first contact [s].
    landmark : str
        The anatomical level aimed at, in words, and where it is in the model.
    landmark_height_m : float
        Height of that model landmark [m] (world z, standing stance).
    departures : str
        How the simulated set-up departs from the test.
    """

    mode: str
    region: str
    impactor: PendulumImpactor
    speed_mps: float
    target: np.ndarray
    direction: np.ndarray
    contact_geoms: tuple[str, ...]
    deflection_body: str | None
    deflection_offset_m: np.ndarray
    duration_s: float
    landmark: str
    landmark_height_m: float
    departures: str


def mode_setup(mode: str, *, anthropometry: Anthropometry = FIFTY_MALE) -> TrunkSetup:
    """The set-up of a trunk/head mode for a pedestrian of the given anthropometry.

    Aim points are read from the built model in the default stance (struck side left: the
    struck side faces world -x, lateral blows travel +x; the front faces +y).

    Parameters
    ----------
    mode : str
        One of :data:`MODE_NAMES`.
    anthropometry : Anthropometry, optional

    Returns
    -------
    TrunkSetup

    Raises
    ------
    InputError
        If the mode is unknown or the anthropometry is not an :class:`Anthropometry`.
    """
    if mode not in _SPEEDS_MPS:
        raise InputError("mode", mode, f"one of {MODE_NAMES}")
    if not isinstance(anthropometry, Anthropometry):
        raise InputError("anthropometry", anthropometry, "a pedsafe.pedestrian.Anthropometry")
    lm = _landmarks(anthropometry)
    speed = _SPEEDS_MPS[mode]
    side = DEFAULT_STANCE.struck_side
    lateral = np.array([1.0, 0.0, 0.0])  # struck side faces -x (model docstring)
    posterior = -lm["anterior"]

    def setup(region, impactor, target, direction, *, contact_geoms, landmark, departures,
              deflection_body=None, deflection_offset_m=None) -> TrunkSetup:
        # the fields every mode fills the same way: run length by region, aim height from target
        offset = np.zeros(3) if deflection_offset_m is None else deflection_offset_m
        return TrunkSetup(mode=mode, region=region, impactor=impactor, speed_mps=speed, target=target,
                          direction=direction, contact_geoms=contact_geoms, deflection_body=deflection_body,
                          deflection_offset_m=offset, duration_s=_DURATION_S[region], landmark=landmark,
                          landmark_height_m=float(target[2]), departures=departures)

    if mode.startswith("AbdomenF"):
        target = lm["abdomen_plate_front_geom"]
        return setup(
            "abdomen", CAVANAUGH_IMPACTOR, target, posterior,
            contact_geoms=("abdomen_plate_front_geom", "abdomen_geom", "pelvis_geom",
                           "lower_thorax_geom"),
            deflection_body="lumbar", deflection_offset_m=lm["abdomen_spine_local"],
            landmark=("L3 level (Cavanaugh 1986); struck at the centre of the model's anterior "
                      "abdominal plate, the only deformable anterior abdomen of the model"),
            departures=(
                "The model's lumbar body is one rigid body from the omphalion (L3/L4, "
                f"z = {lm['omphalion_z']:.3f} m) to the xiphoid; at the omphalion only the "
                "rigid pelvis and lumbar ellipsoids face the bar, so the bar strikes the "
                f"anterior abdomen plate centre {target[2] - lm['omphalion_z']:.3f} m higher. "
                "Deflection = bar displacement minus that of the lumbar body at the plate's "
                "spine site. Subject free (gravity off, standing stance) instead of seated "
                "with the back free."))
    if mode.startswith("AbdomenL"):
        scale = anthropometry.stature_m / _REFERENCE_STATURE_M
        z = lm["xiphoid_z"] - VIANO_BELOW_XIPHOID_M * scale
        plate = lm[f"abdomen_plate_{side}_geom"]
        target = np.array([plate[0], plate[1], z])
        return setup(
            "abdomen", VIANO_IMPACTOR, target, lateral,
            contact_geoms=(f"abdomen_plate_{side}_geom", f"lumbar_plate_{side}_geom",
                           f"thorax_lower_plate_{side}_geom", "abdomen_geom",
                           "lower_thorax_geom", "pelvis_geom"),
            deflection_body="lumbar", deflection_offset_m=lm["abdomen_spine_local"],
            landmark=(f"{VIANO_BELOW_XIPHOID_M * scale:.3f} m below the xiphoid (the lumbar / "
                      "lower-thorax joint of the model), on the struck-side abdomen plate line"),
            departures=(
                "Pure lateral blow on the model's struck side (the PMHS was turned 30 deg so "
                "that the contact was lateral, seed §6.6); arms not struck (raised in the "
                "test); subject free, gravity off. Deflection relative to the L2 site of the "
                "rigid lumbar body (the abdomen plates' spine site)."))
    if mode.startswith("PelvisL"):
        target = lm[f"hip_{side}"]
        return setup(
            "pelvis", VIANO_IMPACTOR, target, lateral,
            contact_geoms=(f"pelvis_plate_{side}_geom", "pelvis_geom"),
            landmark=("greater trochanter: at the hip joint centre height in the model (the "
                      "trochanter tip lies near the level of the femoral head centre; labelled)"),
            departures=(
                "The struck-side hip (seed: right; pedsafe default struck side left, the "
                "model is mirror-symmetric). The trochanter region is the struck lateral "
                "pelvis plate (pelvis_plate_<side>, class pelvis_plate: the pelvic ring's "
                "lateral compression, its outer face flush with the proximal femur capsule) "
                "behind the 30 mm trochanter layer of data/soft_tissue.csv, with the rigid "
                "pelvis core behind the plate's stop. The proximal femur capsule is not "
                "struck: in the model it joins the pelvis through the rigid hip joint, so "
                "listing it would bypass the pelvic ring's compliance that the plate "
                "represents. Subject free, gravity off."))
    # head
    target = lm["head_geom"]
    return setup(
        "head", MELVIN_IMPACTOR, target, posterior,
        contact_geoms=("head_geom",),
        landmark=("forehead, mid-sagittal: the head ellipsoid's anterior pole at its centre "
                  "height, where its normal is the impact direction (seed §6.1)"),
        departures=(
            "Standing, not seated; the face ellipsoid (nose/mouth) is not struck (the disc's "
            "lower rim overlaps it in the model only). The head is rigid; the compliance is "
            "the rig's soft-tissue contact (6 mm scalp of data/soft_tissue.csv, which "
            "bottoms out here)."))


def run_mode(mode: str, *, anthropometry: Anthropometry = FIFTY_MALE,
             time_step_s: float = 1e-4,
             references: Sequence[Reference] | None = None) -> ModeResult:
    """Run one trunk/head mode and compare it with its published targets.

    Parameters
    ----------
    mode : str
        One of :data:`MODE_NAMES`.
    anthropometry : Anthropometry, optional
    time_step_s : float, optional
        Integration step [s] (record at 10 kHz; the step must divide 0.1 ms).
    references : sequence of Reference, optional
        Targets to compare with (those of other modes are ignored); None loads the bundled
        references.

    Returns
    -------
    ModeResult
        ``status="failed"`` with the rig's reason on a numerical failure (never raises then).

    Raises
    ------
    InputError
        On a bad argument.
    """
    setup = mode_setup(mode, anthropometry=anthropometry)
    refs = references_of(mode, references)
    rec = strike(setup, anthropometry=anthropometry, time_step_s=time_step_s)
    text = _setup_text(setup)
    if rec.status != "ok":
        return ModeResult(mode=mode, region=setup.region, status="failed", reason=rec.reason,
                          setup=text)
    comparisons = []
    notes = []
    for ref in refs:
        xy = _signal(rec, ref.signal, setup)
        if xy is None:
            notes.append(f"{ref.signal}: not produced by this rig")
            continue
        comparisons.append(compare(ref, *xy))
    if not refs:
        notes.append("no public target in the references: model values reported, not scored")
    if notes:
        text += " Notes: " + "; ".join(notes) + "."
    return ModeResult(mode=mode, region=setup.region, status="ok",
                      comparisons=tuple(comparisons), setup=text, extra=_scalars(rec, setup))


# ---------------------------------------------------------------------------------------------
def _landmarks(anthropometry: Anthropometry) -> dict[str, np.ndarray | float]:
    """World positions of the model landmarks in the default stance (built and compiled)."""
    spec = mujoco.MjSpec()
    build(spec, anthropometry, DEFAULT_STANCE)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    out: dict[str, np.ndarray | float] = {}
    for g in ("abdomen_plate_front_geom", "abdomen_plate_left_geom",
              "abdomen_plate_right_geom", "head_geom"):
        out[g] = data.geom(g).xpos.copy()
    for side in ("left", "right"):
        out[f"hip_{side}"] = data.body(f"femur_1_{side}").xpos.copy()
    out["xiphoid_z"] = float(data.body("lower_thorax").xpos[2])  # XYPH: lumbar top
    out["omphalion_z"] = float(data.body("lumbar").xpos[2])  # OMPH: lumbar origin
    out["abdomen_spine_local"] = model.site("abdomen_spine").pos.copy()
    # anterior (body x) in the world: the pelvis frame's first axis
    out["anterior"] = data.body("pelvis").xmat.reshape(3, 3)[:, 0].copy()
    return out


def _signal(rec: PendulumRecord, signal: str, setup: TrunkSetup):
    """(x, y) of a Table 6.2 signal from the record (SI), or None if not produced."""
    sel = rec.time >= 0.0
    if signal in ("FvsT", "ImpactFvsT"):
        return rec.time[sel], rec.force[sel]
    if signal == "DvsT" and setup.deflection_body is not None:
        return rec.time[sel], rec.deflection[sel]
    if signal == "FvsD" and setup.deflection_body is not None:
        return rec.loading()
    return None


def _scalars(rec: PendulumRecord, setup: TrunkSetup) -> tuple[tuple[str, float, str], ...]:
    sel = rec.time >= 0.0
    t, f = rec.time[sel], rec.force[sel]
    i = int(np.argmax(f))
    dt = float(np.median(np.diff(rec.time)))
    out = [
        ("peak_force", float(f[i]), "N"),
        ("time_of_peak_force", float(t[i]), "s"),
        ("impulse", float(np.sum(rec.force) * dt), "N s"),
        ("impactor_speed_end", float(rec.velocity[-1]), "m/s"),
        ("pedestrian_momentum_gain", float(rec.body_momentum[-1] - rec.body_momentum[0]),
         "N s"),
        ("impactor_displacement_max", float(np.max(rec.displacement)), "m"),
        ("aim_height", float(setup.target[2]), "m"),
    ]
    if setup.deflection_body is not None:
        j = int(np.argmax(rec.deflection))
        out += [("peak_deflection", float(rec.deflection[j]), "m"),
                ("time_of_peak_deflection", float(rec.time[j]), "s")]
    return tuple(out)


def _setup_text(s: TrunkSetup) -> str:
    d = ", ".join(f"{v:+.2f}" for v in s.direction)
    return (f"{s.impactor.mass_kg:g} kg {s.impactor.shape} (diameter "
            f"{s.impactor.diameter_m * 1e3:g} mm"
            + (f", length {s.impactor.length_m * 1e3:g} mm" if s.impactor.shape == "bar" else "")
            + f") at {s.speed_mps:g} m/s along ({d}), aimed at {s.landmark}, "
            f"z = {s.landmark_height_m:.3f} m; contact with {', '.join(s.contact_geoms)}. "
            f"Departures: {s.departures}")
