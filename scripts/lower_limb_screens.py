"""Why the baseline's femur reaches fracture at 25 and 40 km/h: screens of docs/calibration.md.

Each variant runs the baseline design (50th male, default stance) at 40 and 25 km/h through
:func:`pedsafe.impact.simulate`, with one thing changed through its public hooks (a model edit
after settling, ``edit_model``; a tissue table, ``tissue``; a contact law, ``law``), and prints the peak femur and tibia bending moments (resultant, 3 sites, both sides,
unfiltered sensor), the number of fractured sites and HIC36:

- ``as built``: the default model;
- ``hinge damping 0``: the femur/tibia bending hinges without their damping (diagnostic: how
  much of the peak is the viscous moment of the hinge);
- ``thigh tissue 50 mm`` and ``thigh 60 / shank 40 mm``: thicker flesh layers on the femur and
  tibia pieces (``soft_tissue.csv`` has the 31 mm legform flesh as a stand-in);
- ``Table 9.2 areas``: the seed's reference areas instead of the calibrated ones (a bumper 3.5 x
  softer per unit of patch area);
- ``leg mass x 0.3``: 70 % of the femur and tibia pieces' mass and inertia removed after
  settling (diagnostic only: the flesh that a rigid piece carries).

It then splits the femur peak of the default model into the capped spring (the position
actuator) and the hinge damper (read every step by an ``observer``), and prints the rigid-rod estimate of the moment a lateral force
at the knee puts into a femur pinned at the hip (``M_max = F L / (3 sqrt 3)`` at ``L / sqrt 3``).

Usage::

    python scripts/lower_limb_screens.py [--speeds 40,25]   # smallest: --speeds 25
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import mujoco
import numpy as np

from pedsafe.criteria import evaluate
from pedsafe.impact import Scenario, simulate, simulator_settings
from pedsafe.impact.tissue import tissue_table
from pedsafe.pedestrian import FIFTY_MALE
from pedsafe.pedestrian.model import FRACTURE_MOMENT
from pedsafe.pedestrian.segments import segment_table
from pedsafe.provenance import provenance
from pedsafe.vehicle import baseline
from pedsafe.vehicle.stiffness import SEED_CONTACT_AREA, ContactLaw

#: Flesh thicknesses of the tissue variants, m (femur pieces, tibia pieces; None = unchanged).
TISSUE_VARIANTS = {"thigh tissue 50 mm": (0.050, None), "thigh 60 / shank 40 mm": (0.060, 0.040)}
#: Mass fraction kept on the femur/tibia pieces in the mass diagnostic (labelled: 0.3).
LEG_MASS_KEPT = 0.3
SIDES = ("left", "right")
SITES = ("proximal", "mid", "distal")


def _is_leg_piece(name: str) -> bool:
    return name.startswith(("femur_", "tibia_"))


def _thick_tissue(thigh, shank):
    """The package tissue table with thicker flesh on the femur / tibia geoms (same modulus)."""
    new = {"femur*_geom": thigh, "tibia*_geom": shank}
    return tuple((p, t if new.get(p) is None else dataclasses.replace(t, thickness=new[p]))
                 for p, t in tissue_table())


def _no_hinge_damping(m):
    for j in range(m.njnt):
        if "_bend_" in (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or ""):
            m.dof_damping[m.jnt_dofadr[j]] = 0.0


def _light_legs(m):
    for b in range(m.nbody):
        if _is_leg_piece(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or ""):
            m.body_mass[b] *= LEG_MASS_KEPT
            m.body_inertia[b] *= LEG_MASS_KEPT


def _variants():
    """(label, keyword arguments of :func:`pedsafe.impact.simulate`) of each variant."""
    yield "as built", {}
    yield "hinge damping 0", {"edit_model": _no_hinge_damping}
    for label, (thigh, shank) in TISSUE_VARIANTS.items():
        yield label, {"tissue": _thick_tissue(thigh, shank)}
    yield "Table 9.2 areas", {"law": ContactLaw.from_design(baseline(),
                                                            reference_areas=SEED_CONTACT_AREA)}
    yield f"leg mass x {LEG_MASS_KEPT:g}", {"edit_model": _light_legs}


def _peak(channels, bone):
    return max(float(np.max(np.hypot(channels[f"{bone}_moment_{site}_{s}_x"].values,
                                     channels[f"{bone}_moment_{site}_{s}_y"].values)))
               for site in SITES for s in SIDES)


def screen(speed_kph: float, **hooks) -> dict:
    """Peak femur / tibia moments (N m), fractures and HIC36 of one run of the baseline."""
    r = simulate(baseline(), Scenario(speed_kph=speed_kph), **hooks)
    if r.status != "ok":
        return {"status": r.status, "reason": r.reason}
    m = evaluate(r.channels)
    events = r.summary["structural_failures"]
    return {"status": "ok", "femur": _peak(r.channels, "femur"),
            "tibia": _peak(r.channels, "tibia"), "HIC36": float(m["HIC36"]),
            "fractures": sum(e["kind"] == "fracture" for e in events)}


def _femur_sites(m) -> list:
    """(site, hinge dof addresses, fracture actuator ids, sensor address) of each femur site."""
    sites = []
    for s in SIDES:
        for site in SITES:
            jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"femur_bend_{site}_{a}_{s}")
                   for a in ("x", "y")]
            aid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                     f"femur_bend_{site}_{a}_{s}_fracture") for a in ("x", "y")]
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"femur_moment_{site}_{s}")
            sites.append((f"{site}_{s}", [m.jnt_dofadr[j] for j in jid], aid, m.sensor_adr[sid]))
    return sites


def femur_peak_decomposition(speed_kph: float) -> dict:
    """The default model's largest femur site moment split into capped spring and damper, N m."""
    sites, best = [], {"sensor": -1.0}

    def watch(m, d, t):  # every recorded sample: every step at the default 10 kHz
        nonlocal best
        if not sites:
            sites.extend(_femur_sites(m))
        for name, dof, act, adr in sites:
            s = float(np.hypot(d.sensordata[adr], d.sensordata[adr + 1]))
            if s > best["sensor"]:
                best = {"site": name, "time_ms": t * 1e3, "sensor": s,
                        "spring": float(np.hypot(*d.actuator_force[act])),
                        "damper": float(np.hypot(*d.qfrc_damper[dof]))}

    simulate(baseline(), Scenario(speed_kph=speed_kph), observer=watch)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="40,25", help="km/h, comma separated")
    args = ap.parse_args(argv)
    speeds = [float(s) for s in args.speeds.split(",")]
    head = " | ".join(f"{v:g} km/h femur / tibia, N m | fractures | HIC36" for v in speeds)
    print(f"Made with: {provenance(simulator_settings()).markdown()}.\n")
    print(f"| variant | {head} |")
    print("|---|" + "---|---|---|" * len(speeds))
    for label, hooks in _variants():
        cells = []
        for v in speeds:
            r = screen(v, **hooks)
            cells.append(f"{r['femur']:.0f} / {r['tibia']:.0f} | {r['fractures']} | "
                         f"{r['HIC36']:.0f}" if r["status"] == "ok"
                         else f"failed: {r['reason']} | | ")
        print(f"| {label} | " + " | ".join(cells) + " |")
    print()
    for v in speeds:
        b = femur_peak_decomposition(v)
        print(f"{v:g} km/h: femur peak {b['sensor']:.1f} N m at {b['site']} ({b['time_ms']:.1f} ms "
              f"simulation time) = capped spring {b['spring']:.1f} + hinge damper "
              f"{b['damper']:.1f} (resultants)")
    femur_length = round(segment_table(FIFTY_MALE)["thigh"].length_m, 4)  # hip to knee joint centre, m
    coeff = 1.0 / (3.0 * math.sqrt(3.0))
    cap = FRACTURE_MOMENT["femur_bending"]
    print(f"rigid uniform femur pinned at the hip, lateral force F at the knee: M_max = "
          f"{coeff:.3f} F L; the {cap:g} N m fracture moment at F = "
          f"{cap / (coeff * femur_length) / 1e3:.1f} kN (L = {femur_length} m)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
