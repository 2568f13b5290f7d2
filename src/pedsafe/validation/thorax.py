"""Thorax and shoulder component tests of seed chapter 6 (§6.4-6.5): family ``thorax``.

Six pendulum test modes, named as in seed Table 6.2, each a scripted run of the
:func:`pedsafe.validation.rig.impact_test` rig on the free pedsafe pedestrian:

==========================  ========  =====================================================
mode                        region    impactor, speed, aim (seed §6.4-6.5)
==========================  ========  =====================================================
``ThoraxF_Kroell_4p3mps``   thorax    23.4 kg rigid 152 mm disc, 4.3 m/s, sternum at the
``ThoraxF_Kroell_6p7mps``             4th interspace, anterior (Kroell 1971); FvsD
``ThoraxL_Viano_4p4mps``    thorax    23.4 kg 150 mm disc, 4.4 / 6.5 m/s, xiphoid level,
``ThoraxL_Viano_6p5mps``              30 deg anterior of lateral, force line through the
                                      torso centre (Viano 1989); FvsT, FvsD (vs L2)
``ShoulderL_ISO_4p5mps``    shoulder  14 kg 152 mm disc, 4.5 m/s, lateral at the shoulder
``ShoulderL_ISO_5p5mps``              joint, arm down (ISO/TR 9790); 5.5 m/s (Meyer); FvsT
==========================  ========  =====================================================

Each ``run_<mode>(*, anthropometry=FIFTY_MALE, time_step_s=1e-4, references=None)`` returns a
:class:`~pedsafe.validation.reference.ModeResult` with the model signals compared with every
published target of that mode in the references (``references=None`` loads the bundled ones,
``references_thorax.csv``) and scalar results in ``extra``. Where no public target was found
(see ``data/validation/README_thorax.md``) the mode still runs and reports its values,
unscored.

Measured as in the tests: force = impactor mass x deceleration (CFC 180 filtered,
:data:`FORCE_CFC`); deflection = impactor travel minus the travel of the spine point at the
impact level (Kroell: the vertebral site behind the sternum; Viano: L2, the lumbar body at the
abdominal-plate level), along the blow. The aim points are read from the built model
(:func:`mode_setup`). Departures from the tests are listed in each :class:`ThoraxSetup`.

Units: SI throughout (m, s, kg, N); non-SI only in mode names (``4p3mps`` = 4.3 m/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import InputError
from ..pedestrian import DEFAULT_STANCE, FIFTY_MALE, Anthropometry, build
from ..pedestrian.model import TORSO_X_OFFSET
from ..signals.filters import cfc_filter
from .reference import ModeResult, Reference, compare, references_of
from .rig import PendulumImpactor, PendulumRecord, strike

__all__ = [
    "MODE_NAMES",
    "FORCE_CFC",
    "KROELL_IMPACTOR",
    "VIANO_IMPACTOR",
    "ISO_SHOULDER_IMPACTOR",
    "VIANO_OBLIQUE_ANGLE_DEG",
    "ThoraxSetup",
    "mode_setup",
    "run_mode",
]

#: Kroell et al. 1971 frontal thorax impactor: 23.4 kg rigid flat disc of 152 mm (seed §6.5,
#: "a rigid 15.2 cm diameter cylindrical impactor"; mass 23.4 kg as in seed Table 6.1 text and
#: the VIVA+ catalogue page for Kroell 1971).
KROELL_IMPACTOR = PendulumImpactor(23.4, "disc", 0.152)
#: Viano et al. 1989 lateral pendulum: 23.4 kg, smooth flat 150 mm disc with rounded edges
#: (seed §6.5; Viano 1989 abstract "15 cm flat circular interface on a 23.4 kg pendulum").
#: Edge radius not stated in what was read: 0 (the rig does not model it anyway).
VIANO_IMPACTOR = PendulumImpactor(23.4, "disc", 0.150)
#: ISO/TR 9790 shoulder pendulum as the seed states it: 14 kg, 152 mm (seed §6.4). The seed's
#: Meyer 5.5 m/s run is "a similar configuration": the same impactor is used.
ISO_SHOULDER_IMPACTOR = PendulumImpactor(14.0, "disc", 0.152)
#: Viano 1989: "the specimen was rotated 30 deg" so the blow is lateral on the thorax with the
#: force line through the torso CG (seed §6.5; B.9/B.10 call it "oblique"). Here the blow is
#: turned 30 deg from pure lateral towards anterior (the free, gravity-off body is the same
#: whichever of the two is rotated).
VIANO_OBLIQUE_ANGLE_DEG = 30.0
#: Viano 1989 aim: the xiphoid level, 7.5 cm below mid-sternum (seed §6.5). The model's
#: xiphoid level is the lower-thorax body origin (the XYPH landmark of the trunk split).
VIANO_BELOW_MIDSTERNUM_M = 0.075
#: CFC of the impactor force: SAE J211/1 class 180 (labelled: the class ISO/TR 9790 and most
#: pendulum studies use for impactor acceleration; the tests' own class was not read).
FORCE_CFC = 180
#: Simulated durations after first contact [s] (labelled: past the end of the loading in
#: every run at 10 kHz).
KROELL_DURATION_S, VIANO_DURATION_S, SHOULDER_DURATION_S = 0.06, 0.05, 0.04

MODE_NAMES = ("ThoraxF_Kroell_4p3mps", "ThoraxF_Kroell_6p7mps", "ThoraxL_Viano_4p4mps",
              "ThoraxL_Viano_6p5mps", "ShoulderL_ISO_4p5mps", "ShoulderL_ISO_5p5mps")
_SPEEDS = {"ThoraxF_Kroell_4p3mps": 4.3, "ThoraxF_Kroell_6p7mps": 6.7,
           "ThoraxL_Viano_4p4mps": 4.4, "ThoraxL_Viano_6p5mps": 6.5,
           "ShoulderL_ISO_4p5mps": 4.5, "ShoulderL_ISO_5p5mps": 5.5}


@dataclass(frozen=True)
class ThoraxSetup:
    """The simulated set-up of one mode (the arguments given to the rig).

    Attributes
    ----------
    mode, region : str
    impactor : PendulumImpactor
    speed_mps : float
    target : tuple
        ``(body, local_offset_m)`` aim point.
    direction : tuple of float
        World impact direction (unit).
    contact_geoms : tuple of str
        Geoms the impactor may touch.
    deflection_body : str or None
    deflection_offset_m : tuple of float
    duration_s : float
    signals : tuple of str
        Signals produced (``FvsD``, ``FvsT``, ``DvsT``).
    description : str
        Set-up and departures from the test, in words.
    """

    mode: str
    region: str
    impactor: PendulumImpactor
    speed_mps: float
    target: tuple
    direction: tuple
    contact_geoms: tuple
    deflection_body: str | None
    deflection_offset_m: tuple
    duration_s: float
    signals: tuple
    description: str


def mode_setup(mode: str, anthropometry: Anthropometry = FIFTY_MALE) -> ThoraxSetup:
    """The set-up of ``mode`` for a pedestrian of ``anthropometry`` (aim points from the model).

    Raises
    ------
    InputError
        If ``mode`` is not one of :data:`MODE_NAMES`.
    """
    if mode not in MODE_NAMES:
        raise InputError("mode", mode, f"one of {MODE_NAMES}")
    if not isinstance(anthropometry, Anthropometry):
        raise InputError("anthropometry", anthropometry, "a pedsafe.pedestrian.Anthropometry")
    lm = _landmarks(anthropometry)
    v = _SPEEDS[mode]
    side = DEFAULT_STANCE.struck_side  # the pedestrian faces +y, its left side faces -x
    posterior = (0.0, -1.0, 0.0)       # anterior -> posterior in the world (facing +y)
    lateral = (1.0, 0.0, 0.0)          # left -> right in the world (struck left)
    if mode.startswith("ThoraxF"):
        return ThoraxSetup(
            mode=mode, region="thorax", impactor=KROELL_IMPACTOR, speed_mps=v,
            target=("thorax_plate_front", (0.0, 0.0, 0.0)), direction=posterior,
            contact_geoms=("thorax_plate_front_geom", "lower_thorax_geom",
                           "upper_thorax_geom"),
            deflection_body="lower_thorax", deflection_offset_m=lm["thorax_spine"],
            duration_s=KROELL_DURATION_S, signals=("FvsD", "DvsT", "FvsT"),
            description=(
                f"Kroell 1971 frontal hub impact at {v} m/s: 23.4 kg rigid 152 mm disc on the "
                "sternal plate (model level 0.45 of the upper trunk above the xiphoid, taken "
                "as the 4th interspace), aimed along the mid-sagittal antero-posterior axis. "
                "The disc may touch the sternal plate and the thorax ellipsoids behind it. "
                "Deflection = impactor travel minus the travel of the vertebral site at the "
                "plate level (Kroell: sternum relative to spine). Seated unrestrained PMHS "
                "-> free pedsafe pedestrian in its standing stance, gravity off, arms "
                "hanging (not struck)."))
    if mode.startswith("ThoraxL"):
        a = math.radians(VIANO_OBLIQUE_ANGLE_DEG)
        e = (math.cos(a), -math.sin(a), 0.0)  # from the left-front into the left side
        z_aim = lm["thorax_spine"][2] - VIANO_BELOW_MIDSTERNUM_M
        return ThoraxSetup(
            mode=mode, region="thorax", impactor=VIANO_IMPACTOR, speed_mps=v,
            target=("lower_thorax", (lm["torso_x"], 0.0, z_aim)), direction=e,
            contact_geoms=(f"thorax_lower_plate_{side}_geom",
                           f"thorax_middle_plate_{side}_geom", "thorax_plate_front_geom",
                           "lower_thorax_geom", "upper_thorax_geom",
                           f"thorax_upper_plate_{side}_geom", f"abdomen_plate_{side}_geom",
                           "abdomen_plate_front_geom", "abdomen_geom"),
            deflection_body="lumbar", deflection_offset_m=lm["abdomen_spine"],
            duration_s=VIANO_DURATION_S, signals=("FvsT", "FvsD"),
            description=(
                f"Viano 1989 lateral thorax pendulum at {v} m/s: 23.4 kg 150 mm disc, "
                f"{VIANO_OBLIQUE_ANGLE_DEG:g} deg anterior of pure lateral on the struck "
                f"({side}) side, its axis through the torso centre line "
                f"{VIANO_BELOW_MIDSTERNUM_M * 100:g} cm below mid-sternum (the model's "
                "sternal-plate level). The disc may touch the struck-side rib and abdominal "
                "plates, the sternal and abdominal front plates and the torso ellipsoids; "
                "the arms (overhead in the test) are not struck. Deflection = impactor "
                "travel minus the L2 point (lumbar body at the abdominal-plate level) along "
                "the blow. Suspended PMHS -> free pedestrian, gravity off."))
    return ThoraxSetup(
        mode=mode, region="shoulder", impactor=ISO_SHOULDER_IMPACTOR, speed_mps=v,
        target=(f"humerus_prox_{side}", (0.0, 0.0, 0.0)), direction=lateral,
        contact_geoms=(f"humerus_prox_{side}_geom", f"clavicle_{side}_geom",
                       "upper_thorax_geom", f"thorax_upper_plate_{side}_geom", "neck_geom",
                       "head_geom"),
        deflection_body="upper_thorax", deflection_offset_m=(0.0, 0.0, 0.0),
        duration_s=SHOULDER_DURATION_S, signals=("FvsT",),
        description=(
            f"ISO/TR 9790 lateral shoulder pendulum at {v} m/s"
            + (" (Meyer & Bonnoit, same configuration)" if v > 5 else "")
            + ": 14 kg 152 mm disc (seed §6.4), pure lateral, its axis through the "
            "struck-side shoulder joint centre, arm down. The disc may touch the upper arm, "
            "clavicle, upper thorax, upper rib plate, neck and head. The model shoulder has "
            "no flesh or scapula: the humeral capsule and the clavicle are rigid. Upright "
            "PMHS -> free pedestrian, gravity off."))


def run_mode(mode: str, *, anthropometry: Anthropometry = FIFTY_MALE,
             time_step_s: float = 1e-4, references: Sequence[Reference] | None = None
             ) -> ModeResult:
    """Run one thorax-family mode and compare it with its published targets.

    Parameters
    ----------
    mode : str
        One of :data:`MODE_NAMES`.
    anthropometry : Anthropometry
    time_step_s : float
        Integration step [s]; the record is taken every step.
    references : sequence of Reference, optional
        Targets to compare with (those of other modes are ignored); None loads the bundled
        ones.

    Returns
    -------
    ModeResult
        ``status="failed"`` with the reason on a numerical failure (never raises for one).
    """
    setup = mode_setup(mode, anthropometry)
    refs = references_of(mode, references)
    rec = strike(setup, anthropometry=anthropometry, time_step_s=time_step_s,
                 record_rate_hz=1.0 / time_step_s)
    if rec.status != "ok":
        return ModeResult(mode=mode, region=setup.region, status="failed", reason=rec.reason,
                          setup=setup.description)
    signals = _signals(rec, time_step_s)
    comps = []
    for ref in refs:
        if ref.signal not in signals:
            return ModeResult(mode=mode, region=setup.region, status="failed",
                              reason=f"reference signal {ref.signal!r} not produced "
                                     f"(produced: {sorted(signals)})",
                              setup=setup.description)
        x, y = signals[ref.signal]
        comps.append(compare(ref, x, y))
    extra = _extras(rec, signals)
    if mode.startswith("ThoraxF"):
        extra += _plate_only(setup, anthropometry, time_step_s)
    note = "" if refs else " No public target read for this mode: values reported, unscored."
    return ModeResult(mode=mode, region=setup.region, status="ok", comparisons=tuple(comps),
                      setup=setup.description + note, extra=tuple(extra))


# ---------------------------------------------------------------------------------------------
def _landmarks(anthropometry):
    spec = mujoco.MjSpec()
    build(spec, anthropometry, DEFAULT_STANCE)
    return {"thorax_spine": tuple(float(c) for c in spec.site("thorax_spine").pos),
            "abdomen_spine": tuple(float(c) for c in spec.site("abdomen_spine").pos),
            # the torso's a-p centre line (the plates' reference), not the rigid core's centre,
            # which sits behind the plate stops
            "torso_x": TORSO_X_OFFSET * anthropometry.stature_m}


def _signals(rec: PendulumRecord, dt: float) -> dict:
    sel = rec.time >= 0.0
    t = rec.time[sel]
    force = cfc_filter(rec.force, 1.0 / dt, FORCE_CFC)
    x, y = rec.loading(rec.deflection, force)
    return {"FvsT": (t, force[sel]), "DvsT": (t, rec.deflection[sel]), "FvsD": (x, y)}


def _extras(rec, signals):
    t, f = signals["FvsT"]
    _, d = signals["DvsT"]
    i = int(np.argmax(f))
    impulse = float(np.sum(rec.force) * (rec.time[1] - rec.time[0]))
    lost = rec.impactor_mass_kg * float(rec.velocity[0] - rec.velocity[-1])
    return [("peak_force", float(f[i]), "N"), ("time_of_peak_force", float(t[i]), "s"),
            ("peak_deflection", float(np.max(d)), "m"),
            ("peak_contact_force", float(np.max(rec.contact_force)), "N"),
            ("impulse", impulse, "N s"), ("impactor_momentum_lost", lost, "N s"),
            ("mujoco_warnings", float(rec.warnings), "1")]


def _plate_only(setup, anthropometry, dt):
    # the same blow with only the sternal plate touchable: isolates the plate (the tuned part)
    # from the thorax ellipsoids behind it (see docs/validation/thorax.md, bottoming)
    rec = strike(setup, anthropometry=anthropometry, time_step_s=dt, record_rate_hz=1.0 / dt,
                 contact_geoms=("thorax_plate_front_geom",))
    if rec.status != "ok":
        return [("plate_only_failed", 1.0, "1")]
    s = _signals(rec, dt)
    return [("plate_only_peak_force", float(np.max(s["FvsT"][1])), "N"),
            ("plate_only_peak_deflection", float(np.max(s["DvsT"][1])), "m")]
