"""Before/after table of docs/calibration.md: the baseline impact after each calibration step.

Each step switches on one change on top of the previous ones, by editing the compiled model
(the knee and the shoulder, through ``simulate(..., edit_model=...)``) or by choosing the
reference areas (``simulate(..., law=...)``), so the table can be regenerated from the current
code:

0. as committed before the calibration: Table 9.2 areas, knee varus linear spring with a
   +-25 deg stiff stop, no shoulder armature;
1. + reference areas calibrated with the standard impactors (stiffness.CALIBRATED_CONTACT_AREA);
2. + shoulder armature (model.SHOULDER_ARMATURE): step 1 alone diverges at 40 km/h;
3. + knee ligament failure: the varus moment saturates at model.KNEE_LIGAMENT_FAILURE_MOMENT
   (the current default).

Usage::

    python scripts/calibration_steps.py [--speeds 40,25]   # smallest: --speeds 25
"""

from __future__ import annotations

import argparse
import math

import mujoco
import numpy as np

from pedsafe.criteria import evaluate
from pedsafe.impact import Scenario, simulate, simulator_settings
from pedsafe.provenance import provenance
from pedsafe.vehicle import baseline
from pedsafe.vehicle.stiffness import CALIBRATED_CONTACT_AREA, SEED_CONTACT_AREA, ContactLaw

#: The knee varus stop of step 0, deg (pedestrian_joints.csv before the calibration).
OLD_KNEE_STOP_DEG = 25.0
STEPS = ("0 committed", "1 calibrated areas", "2 + shoulder armature", "3 + knee ligament failure")


def _edit(step: int):
    """The model edit of ``step`` (``edit_model`` of :func:`pedsafe.impact.simulate`)."""

    def edit(m):
        for j in range(m.njnt):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or ""
            if name.startswith("shoulder_") and step < 2:
                m.dof_armature[m.jnt_dofadr[j]] = 0.0
            if name.startswith("knee_varus") and step < 3:
                a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_ligament")
                m.jnt_stiffness[j] = m.actuator_gainprm[a, 0]
                m.actuator_gainprm[a, 0] = 0.0
                m.actuator_biasprm[a, 1] = 0.0
                m.jnt_range[j] = np.radians([-OLD_KNEE_STOP_DEG, OLD_KNEE_STOP_DEG])

    return edit


def row(step: int, speed: float) -> dict:
    design = baseline()
    areas = SEED_CONTACT_AREA if step == 0 else CALIBRATED_CONTACT_AREA
    res = simulate(design, Scenario(speed_kph=speed), edit_model=_edit(step),
                   law=ContactLaw.from_design(design, reference_areas=areas))
    if not res.ok:
        return {"status": res.reason}
    m = evaluate(res.channels).values
    s = res.summary
    return {
        "HIC15": m["HIC15"], "HIT_ms": s["head_impact_time_s"] * 1e3,
        "WAD_m": s["head_wrap_around_distance_m"], "v_head": s["head_impact_speed_mps"],
        "femur_Nm": m["femur_moment_mid"], "tibia_Nm": m["tibia_moment_mid"],
        "knee_deg": math.degrees(m["knee_bending_angle"]), "Nij": m["Nij"],
        "scalp_kN": m["scalp_force"] / 1e3, "region": s["head_impact_region"],
    }  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="40,25")
    args = ap.parse_args(argv)
    cols = ("HIC15", "HIT_ms", "WAD_m", "v_head", "femur_Nm", "tibia_Nm", "knee_deg", "Nij",
            "scalp_kN", "region")
    print(f"Made with: {provenance(simulator_settings()).markdown()}.\n")
    print("| km/h | step | " + " | ".join(cols) + " |")
    print("|" + " --- |" * (len(cols) + 2))
    for speed in (float(v) for v in args.speeds.split(",")):
        for i, label in enumerate(STEPS):
            r = row(i, speed)
            if "status" in r:
                print(f"| {speed:g} | {label} | failed: {r['status']} |")
                continue
            cells = [f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols]
            print(f"| {speed:g} | {label} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
