"""Kerrigan three-point lateral bending of the isolated thigh and leg (seed §6.8, Table 6.2).

Kerrigan (2008a) potted the ends of isolated PMHS thighs and legs (flesh on) in cups on roller
supports and drove an impactor (ram) latero-medially at a constant 1.5 m/s at mid-span, a
third of the length from the distal end, or a third from the proximal end, until the bone
fractured, measuring the ram force, the two support (cup) forces and the cup rotations.

The rig here is built with :class:`mujoco.MjSpec` from the pedsafe pedestrian's own bone
pieces: :func:`build_rig` builds the full pedestrian (:func:`pedsafe.pedestrian.build`), reads
the femur (hip to knee joint centre: ``femur_1`` ... ``femur_condyle``) or tibia (knee to
ankle: ``tibia_1`` ... ``tibia_4``) piece bodies of the **left** leg with their masses,
inertias, capsules, J211 moment sites and bending hinges (``k = EI / l_j``, damping, range),
and copies them, straightened, into a new spec:

* the specimen lies along world ``-z`` from the proximal joint centre (``z = 0``) to the
  distal one (``z = -L``); body frames = world frame at rest (x anterior, y left = lateral for
  the left leg); gravity is off (the test is horizontal and its kN loads dwarf the weight);
* **proximal cup**: the specimen's first piece hangs from the world on a hinge about ``x``
  (the lateral-bending axis) at the proximal joint centre: a pin, the cup rotates with the
  bone end;
* **distal cup (roller)**: a 0.1 kg carriage on an axial slide joint, tied to the distal
  joint centre of the last piece by an equality ``connect``: lateral and anterior translation
  held, axial translation and rotation free; the support forces are MuJoCo force sensors on
  the two cups (the world's push on them);
* **ram**: a 20 kg body on a slide joint along ``-y`` (latero-medial), started at 1.5 m/s in
  contact with the limb surface at the load point, driven by a stiff velocity servo (the
  Instron's constant speed); the ram-limb force is a Hunt-Crossley flesh law
  ``F = k p (1 + alpha dp/dt)`` (``p`` = penetration into the limb's capsule surface at the
  loaded cut) applied at the cut through ``data.xfrc_applied``, and that force is the ram
  load cell's ImpactF.

The load points coincide with the pedsafe bone cuts (1/3, 1/2, 2/3 of the length from the
proximal joint centre; :data:`pedsafe.pedestrian.model.BONE_CUTS`), so the moment at the
loaded site is read by the pedestrian's own proximal / mid / distal moment sensor.
Failure: the PMHS tests end at fracture; the seed's femur/tibia risk functions are moment
based, so the run ends when the lateral bending moment at the loaded site reaches the
published failure moment (:data:`FAILURE_MOMENT_NM`).

Units: SI (m, s, kg, N, N m, rad). Time 0 = first ram contact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import mujoco
import numpy as np

from ..criteria import first_crossing
from ..errors import InputError
from ..pedestrian import FIFTY_MALE, Anthropometry, build
from ..pedestrian.model import BONE_SITES, WOBBLE_SUFFIX
from .reference import ModeResult, Reference, compare, load_references

__all__ = [
    "BONES",
    "LOAD_SITES",
    "RAM_SPEED_MPS",
    "FAILURE_MOMENT_NM",
    "FAILURE_MOMENT_SD_NM",
    "FUNK_FEMUR_FAILURE_MOMENT_NM",
    "FLESH_STIFFNESS_N_PER_M",
    "FLESH_DAMPING_S_PER_M",
    "RAM_MASS_KG",
    "RAM_SERVO_GAIN_N_S_PER_M",
    "CARRIAGE_MASS_KG",
    "LimbRig",
    "BendingRecord",
    "StaticBending",
    "build_rig",
    "three_point_bending",
    "static_bending",
    "failure_loads",
    "MODE_NAMES",
    "run_mode",
]

#: Bones that can be tested: the pedsafe femur (thigh) and tibia (leg) piece chains.
BONES = ("femur", "tibia")
#: Load sites = the pedsafe moment cuts (``BONE_SITES``), at ``BONE_CUTS`` of the length from
#: the proximal joint centre: Kerrigan's proximal third, mid-diaphysis and distal third.
LOAD_SITES = BONE_SITES
#: Ram speed [m/s]: seed §6.8 ("an Instron machine was used to move the impactor at a rate of
#: 1.5 m/s").
RAM_SPEED_MPS = 1.5
#: Lateral bending failure moments [N m], mean and SD: femur 382 +- 103, tibia 291 +- 69,
#: Kerrigan et al. 2003, SAE 2003-01-0895 (abstract; research/public-data.md §3).
FAILURE_MOMENT_NM = MappingProxyType({"femur": 382.0, "tibia": 291.0})
FAILURE_MOMENT_SD_NM = MappingProxyType({"femur": 103.0, "tibia": 69.0})
#: Femur dynamic three-point bending failure moment [N m], 458 +- 95 (15 femurs, 8 males):
#: Funk, Kerrigan & Crandall, AAAM 2004 48:215 (PMC3217417 abstract). Before, the thigh
#: modes reported the time to it; the pedestrian's femur now fractures at the Kerrigan 382 N m
#: (model.FRACTURE_MOMENT), so it is no longer reached. Kept as the published alternative.
FUNK_FEMUR_FAILURE_MOMENT_NM = 458.0
#: Ram-limb (flesh) contact stiffness [N/m]. Labelled default, NOT a flesh property: the
#: pedsafe limb is a rigid capsule with no flesh layer (vehicle contact laws carry the
#: compliance), and no public force-indentation law of Kerrigan's specimens was found; 1 MN/m
#: keeps the contact compression below 4 mm at the failure loads (a bone-dominated response).
FLESH_STIFFNESS_N_PER_M = 1.0e6
#: Hunt-Crossley damping coefficient alpha [s/m] of the ram-limb contact (labelled default:
#: damps the contact ringing; the damping force vanishes at zero penetration, so the force
#: starts at 0 at first contact).
FLESH_DAMPING_S_PER_M = 0.5
#: Ram mass [kg] and velocity-servo gain [N s/m]. Labelled defaults for a displacement
#: controlled Instron ram: with 1 MN s/m the speed drops by F / gain = 4 mm/s (0.3 %) at 4 kN.
RAM_MASS_KG = 20.0
RAM_SERVO_GAIN_N_S_PER_M = 1.0e6
#: Mass [kg] of the distal roller carriage (labelled: numerical, small against the pieces).
CARRIAGE_MASS_KG = 0.1
#: Roller constraint (equality ``connect``) time constant in time steps and its solimp. MuJoCo's
#: default 20 ms makes the "rigid" roller a soft spring (a few kN/m at these masses); 4 steps
#: (0.4 ms at 0.1 ms) with d = 0.99-0.999 keeps the distal end's lateral drift below 0.1 mm
#: at the failure loads (checked in the tests). Numerical, labelled.
ROLLER_TIMECONST_STEPS = 4.0
ROLLER_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
#: Ram radius [m] (labelled: geometry for pictures only; the force law acts at the cut).
RAM_RADIUS_M = 0.0125
#: Longest bending run [s] (labelled: 150 mm of ram travel at 1.5 m/s, far past failure).
MAX_DURATION_S = 0.1
#: Run past the failure time by this factor (the overlays show the post-fracture plateau).
_POST_FAILURE_FACTOR = 1.5

_SIDE = "left"
_FIRST = {"femur": "femur_1", "tibia": "tibia_1"}
_LAST = {"femur": "femur_condyle", "tibia": "tibia_4"}
_NEXT = {"femur": "tibia_1", "tibia": "talus"}  # the body beyond the distal joint centre


@dataclass(frozen=True, eq=False)
class LimbRig:
    """A compiled bending rig of one bone.

    Attributes
    ----------
    model : mujoco.MjModel
    bone : str
        ``"femur"`` or ``"tibia"``.
    load_site : str
        ``"proximal"``, ``"mid"`` or ``"distal"``: the moment cut under (or between) the rams
        whose moment defines failure.
    span_m : float
        Distance between the support points [m] (Kerrigan: proximal to distal joint centre).
    load_position_m : float
        First ram's position from the proximal support, ``a`` [m].
    flesh_radius_m : float
        Capsule radius of the limb at the first ram (surface the ram meets) [m].
    pieces : tuple of str
        Copied bone bodies, proximal to distal.
    loaded_body : str
        Piece the first ram loads.
    moment_sensors : Mapping[str, tuple of (str, float)]
        Site word -> (sensor name, sign to the J211 channel), pedsafe's moment sensors.
    bending_joints : tuple of str
        Copied bending hinges.
    bone_length_m : float
        Proximal to distal joint centre of the pedsafe bone [m].
    supports_m : tuple of float
        Proximal and distal support positions from the proximal joint centre [m].
    load_positions_m : tuple of float
        Every ram's position from the proximal joint centre [m].
    ram_sites : tuple of str
        Site on the loaded piece where each ram's force acts.
    loaded_bodies : tuple of str
        Piece each ram loads.
    ram_radii_m : tuple of float
        Capsule radius under each ram [m].
    flesh : bool
        Whether the pieces carry their wobbling soft-tissue bodies.
    """

    model: mujoco.MjModel
    bone: str
    load_site: str
    span_m: float
    load_position_m: float
    flesh_radius_m: float
    pieces: tuple[str, ...]
    loaded_body: str
    moment_sensors: Mapping[str, tuple[str, float]]
    bending_joints: tuple[str, ...]
    bone_length_m: float = float("nan")
    supports_m: tuple[float, float] = (0.0, float("nan"))
    load_positions_m: tuple[float, ...] = ()
    ram_sites: tuple[str, ...] = ()
    loaded_bodies: tuple[str, ...] = ()
    ram_radii_m: tuple[float, ...] = ()
    flesh: bool = True

    @property
    def b_m(self) -> float:
        """Ram position from the distal support, ``b = L - a`` [m]."""
        return self.span_m - self.load_position_m

    @property
    def rams(self) -> tuple[str, ...]:
        """Ram body names (``"ram"``, ``"ram2"``, ...)."""
        return tuple(_ram_name(k) for k in range(len(self.ram_sites)))


def _ram_name(k):
    return "ram" if k == 0 else f"ram{k + 1}"


def build_rig(bone: str, load_site: str, *, anthropometry: Anthropometry = FIFTY_MALE,
              time_step_s: float = 1e-4, flesh: bool = True, supports_m=None,
              loads_m=None) -> LimbRig:
    """Build a bending rig of the pedsafe femur or tibia.

    By default the Kerrigan three-point rig: supports at the two joint centres, one ram at the
    ``load_site`` cut, wobbling soft tissue on. ``supports_m`` and ``loads_m`` place the
    supports and rams elsewhere along the bone (the isolated-shaft tests).

    Parameters
    ----------
    bone : str
        ``"femur"`` (thigh, hip to knee joint centre) or ``"tibia"`` (leg, knee to ankle).
    load_site : str
        ``"proximal"`` (1/3 from the proximal end), ``"mid"`` or ``"distal"`` (1/3 from the
        distal end): the cut under the ram, or, with ``loads_m``, the cut whose moment is
        watched.
    anthropometry : Anthropometry, optional
    time_step_s : float, optional
        MuJoCo time step [s].
    flesh : bool, optional
        Copy each piece's wobbling soft-tissue body (True) or test the bone alone (False).
    supports_m : pair of float, optional
        Proximal and distal support (pin and roller) positions from the proximal joint centre
        [m], ``0 <= s_p < s_d <= L``; default the joint centres ``(0, L)``.
    loads_m : sequence of float, optional
        Ram positions from the proximal joint centre [m], strictly between the supports;
        default one ram at the ``load_site`` cut.

    Returns
    -------
    LimbRig
    """
    if bone not in BONES:
        raise InputError("bone", bone, f"one of {BONES}")
    if load_site not in LOAD_SITES:
        raise InputError("load_site", load_site, f"one of {LOAD_SITES}")
    if not isinstance(anthropometry, Anthropometry):
        raise InputError("anthropometry", anthropometry, "a pedsafe.pedestrian.Anthropometry")
    if not isinstance(flesh, bool):
        raise InputError("flesh", flesh, "True or False")
    _check_step(time_step_s)
    if supports_m is not None:
        supports_m = _positions("supports_m", supports_m)
        if len(supports_m) != 2 or not supports_m[0] < supports_m[1]:
            raise InputError("supports_m", supports_m, "two increasing positions [m]")
    if loads_m is not None:
        loads_m = _positions("loads_m", loads_m)
        if not 1 <= len(loads_m) <= 4:
            raise InputError("loads_m", loads_m, "one to four ram positions [m]")
    return _build(bone, load_site, anthropometry, float(time_step_s), flesh=flesh,
                  supports=supports_m, loads=loads_m)


def _positions(name, values):
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as err:
        raise InputError(name, values, "a sequence of positions [m]") from err
    if not all(math.isfinite(v) for v in out):
        raise InputError(name, values, "finite positions [m]")
    return out


def _check_step(time_step_s):
    if not (isinstance(time_step_s, (int, float)) and math.isfinite(time_step_s)
            and 1e-6 <= time_step_s <= 5e-4):
        raise InputError("time_step_s", time_step_s, "a time step in [1e-6, 5e-4] s")


def _chain(full, bone):
    """Piece names of the bone, proximal to distal, and the body beyond its distal joint."""
    names = []
    b = full.body(f"{_FIRST[bone]}_{_SIDE}")
    while b is not None and b.name != f"{_NEXT[bone]}_{_SIDE}":
        names.append(b.name)
        kids = [c for c in b.bodies if not c.name.endswith(WOBBLE_SUFFIX)]
        b = kids[0] if kids else None
    if names[-1] != f"{_LAST[bone]}_{_SIDE}" or b is None:  # pragma: no cover - model guard
        raise InputError("pedestrian model", names, f"a {bone} chain ending at {_LAST[bone]}")
    return names, b


def _piece_at(starts, s, *, distal_end=False):
    """Index of the piece holding position ``s`` (a cut belongs to the distal piece)."""
    i = int(np.searchsorted(starts, s, side="left" if distal_end else "right")) - 1
    return max(0, min(i, len(starts) - 1))


def _copy_joint(src, nb):
    nj = nb.add_joint(name=src.name)
    nj.type, nj.axis, nj.range, nj.limited = src.type, src.axis, src.range, src.limited
    nj.stiffness, nj.damping, nj.springref = src.stiffness, src.damping, src.springref
    nj.armature = src.armature
    nj.solref_limit, nj.solimp_limit = src.solref_limit, src.solimp_limit


def _build(bone, load_site, anthropometry, dt, *, flesh=True, supports=None, loads=None):
    full = mujoco.MjSpec()
    ped = build(full, anthropometry)
    names, beyond = _chain(full, bone)
    # piece starts along the bone from the proximal joint centre, and the bone length
    starts = [0.0]
    for n in names[1:]:
        starts.append(starts[-1] - float(full.body(n).pos[2]))
    length = starts[-1] - float(beyond.pos[2])
    s_p, s_d = (0.0, length) if supports is None else supports
    if not (0.0 <= s_p and s_d <= length + 1e-12):
        raise InputError("supports_m", supports, f"positions within the bone, [0, {length:.4f}] m")
    if loads is not None and not all(s_p < s < s_d for s in loads):
        raise InputError("loads_m", loads, f"ram positions strictly between the supports "
                                           f"({s_p:.4f}, {s_d:.4f}) m")
    spec = mujoco.MjSpec()
    spec.compiler.degree = full.compiler.degree
    spec.option.timestep = dt
    spec.option.gravity = (0.0, 0.0, 0.0)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    cup = spec.worldbody.add_body(name="prox_cup", pos=(0, 0, -s_p))
    hinge = cup.add_joint(name="prox_cup_rot")
    hinge.type = mujoco.mjtJoint.mjJNT_HINGE
    hinge.axis = (1.0, 0.0, 0.0)
    cup.add_site(name="prox_cup_site")
    parent = cup
    bend = []
    cut_z = {}
    radius_at = {}
    made = {}
    for i, n in enumerate(names):
        src = full.body(n)
        pos = (0.0, 0.0, s_p) if i == 0 else tuple(src.pos)
        nb = parent.add_body(name=n, pos=pos)
        made[n] = nb
        nb.mass, nb.ipos, nb.inertia = src.mass, src.ipos, src.inertia
        nb.explicitinertial = True
        for j in src.joints:
            if "_bend_" not in j.name:
                continue  # the anatomical hip / knee joints are replaced by the cups
            _copy_joint(j, nb)
            bend.append(j.name)
        for g in src.geoms:
            ng = nb.add_geom(name=g.name)
            ng.type, ng.size, ng.fromto, ng.rgba = g.type, g.size, g.fromto, g.rgba
            ng.contype = ng.conaffinity = 0  # the ram force is the contact law below
            ng.mass = 0.0
            radius_at[n] = float(g.size[0])
        for w in src.bodies:  # the piece's wobbling soft tissue, when the flesh is on
            if flesh and w.name.endswith(WOBBLE_SUFFIX):
                nw = nb.add_body(name=w.name, pos=w.pos)
                nw.mass, nw.ipos, nw.inertia = w.mass, w.ipos, w.inertia
                nw.explicitinertial = True
                for j in w.joints:
                    _copy_joint(j, nw)
        for s in src.sites:
            nb.add_site(name=s.name, pos=s.pos, quat=s.quat)
            for word in BONE_SITES:
                if s.name == f"{bone}_{word}_{_SIDE}":
                    cut_z[word] = (n, starts[i])
        parent = nb
    for fa in full.actuators:  # the bone's fracture springs (model.FRACTURE_MOMENT)
        if fa.target in bend:
            na = spec.add_actuator(name=fa.name, target=fa.target)
            na.trntype, na.gaintype, na.biastype = fa.trntype, fa.gaintype, fa.biastype
            na.gainprm, na.biasprm = fa.gainprm, fa.biasprm
            na.forcelimited, na.forcerange = fa.forcelimited, fa.forcerange
    car = spec.worldbody.add_body(name="dist_carriage", pos=(0, 0, -s_d))
    car.mass = CARRIAGE_MASS_KG
    car.inertia = (1e-5, 1e-5, 1e-5)
    car.explicitinertial = True
    sl = car.add_joint(name="dist_carriage_slide")
    sl.type = mujoco.mjtJoint.mjJNT_SLIDE
    sl.axis = (0.0, 0.0, 1.0)
    car.add_site(name="dist_cup_site")
    eq = spec.add_equality(name="dist_roller")
    eq.type = mujoco.mjtEq.mjEQ_CONNECT
    eq.objtype = mujoco.mjtObj.mjOBJ_BODY
    eq.name1 = "dist_carriage"
    eq.name2 = names[_piece_at(starts, s_d, distal_end=True)]
    eq.data[0:3] = (0.0, 0.0, 0.0)  # anchor at the carriage origin = the distal support
    eq.solref = (ROLLER_TIMECONST_STEPS * dt, 1.0)
    eq.solimp = ROLLER_SOLIMP
    if loads is None:  # one ram on the load-site cut (its J211 site)
        piece, a = cut_z[load_site]
        rams = [(piece, a, f"{bone}_{load_site}_{_SIDE}")]
    else:
        rams = []
        for k, s in enumerate(loads):
            i = _piece_at(starts, s)
            site = f"{_ram_name(k)}_point"
            made[names[i]].add_site(name=site, pos=(0.0, 0.0, -(s - starts[i])))
            rams.append((names[i], s, site))
    for k, (piece, s, _) in enumerate(rams):
        _add_ram(spec, _ram_name(k), radius_at[piece], s)
    for site in ("prox_cup_site", "dist_cup_site"):
        spec.add_sensor(name=site.replace("_site", "_force"), type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)
    moments = {}
    for s in ped.sensors:
        for word in BONE_SITES:
            if s.name == f"{bone}_moment_{word}_{_SIDE}":
                spec.add_sensor(name=s.name, type=mujoco.mjtSensor.mjSENS_TORQUE,
                                objtype=mujoco.mjtObj.mjOBJ_SITE,
                                objname=f"{bone}_{word}_{_SIDE}")
                moments[word] = (s.name, float(s.sign))
    model = spec.compile()
    return LimbRig(model=model, bone=bone, load_site=load_site, span_m=float(s_d - s_p),
                   load_position_m=float(rams[0][1] - s_p),
                   flesh_radius_m=radius_at[rams[0][0]], pieces=tuple(names),
                   loaded_body=rams[0][0], moment_sensors=MappingProxyType(moments),
                   bending_joints=tuple(bend), bone_length_m=float(length),
                   supports_m=(float(s_p), float(s_d)),
                   load_positions_m=tuple(float(r[1]) for r in rams),
                   ram_sites=tuple(r[2] for r in rams), loaded_bodies=tuple(r[0] for r in rams),
                   ram_radii_m=tuple(radius_at[r[0]] for r in rams), flesh=flesh)


def _add_ram(spec, name, r, s):
    """A ram on a latero-medial (``-y``) slide at ``z = -s``, its face on the surface ``y = r``."""
    ram = spec.worldbody.add_body(name=name, pos=(0.0, r, -s))
    ram.mass = RAM_MASS_KG
    ram.inertia = (0.1, 0.1, 0.1)
    ram.explicitinertial = True
    rs = ram.add_joint(name=f"{name}_slide")
    rs.type = mujoco.mjtJoint.mjJNT_SLIDE
    rs.axis = (0.0, -1.0, 0.0)
    rg = ram.add_geom(name=f"{name}_geom")
    rg.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    rg.size = (RAM_RADIUS_M, 0.0, 0.0)
    rg.fromto = (-0.08, RAM_RADIUS_M, 0.0, 0.08, RAM_RADIUS_M, 0.0)
    rg.contype = rg.conaffinity = 0
    rg.mass = 0.0
    act = spec.add_actuator(name=f"{name}_servo", target=f"{name}_slide")
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.gainprm[0] = RAM_SERVO_GAIN_N_S_PER_M
    act.biasprm[2] = -RAM_SERVO_GAIN_N_S_PER_M
    motor = spec.add_actuator(name=f"{name}_force", target=f"{name}_slide")  # static checks
    motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
    motor.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    motor.gainprm[0] = 1.0


@dataclass(frozen=True, eq=False)
class BendingRecord:
    """Time histories of one three-point bending run (SI, time 0 = first contact).

    Attributes
    ----------
    rig : LimbRig
    time : numpy.ndarray
        [s].
    ram_displacement, ram_velocity : numpy.ndarray
        Ram travel since contact [m] and speed [m/s], latero-medial positive.
    ram_force : numpy.ndarray
        ImpactF: ram-limb force [N], compressive positive.
    prox_cup_force, dist_cup_force : numpy.ndarray
        Support forces [N]: the lateral (world ``y``) push of the supports on the cups,
        positive against the ram.
    prox_cup_angle, dist_cup_angle : numpy.ndarray
        Cup rotations about the bending axis [rad], positive as the ram load turns them
        (each end's inner side toward the ram's travel).
    moments : Mapping[str, numpy.ndarray]
        ``"proximal"``/``"mid"``/``"distal"`` -> lateral bending moment [N m]: the pedsafe
        J211 channel ``<bone>_moment_<site>_left_x``, positive under a latero-medial load of
        the left leg.
    specimen_momentum : numpy.ndarray
        Lateral (world ``y``) linear momentum of the specimen (all bone pieces) [N s]; its
        rate is ``prox + dist cup force - ram force`` (the momentum balance).
    failure_moment_nm : float
        Moment that defines failure at the loaded site [N m].
    failure_time_s : float or None
        Time the loaded-site moment first reaches ``failure_moment_nm`` (linear
        interpolation between samples); None when it does not within the run.
    warnings : int
        MuJoCo warnings raised during the run.
    status, reason : str
    """

    rig: LimbRig
    time: np.ndarray
    ram_displacement: np.ndarray
    ram_velocity: np.ndarray
    ram_force: np.ndarray
    prox_cup_force: np.ndarray
    dist_cup_force: np.ndarray
    prox_cup_angle: np.ndarray
    dist_cup_angle: np.ndarray
    moments: Mapping[str, np.ndarray]
    specimen_momentum: np.ndarray
    failure_moment_nm: float
    failure_time_s: float | None
    warnings: int
    status: str
    reason: str = ""

    @property
    def loaded_moment(self) -> np.ndarray:
        """Moment at the loaded site [N m]."""
        return self.moments[self.rig.load_site]

    def time_to_moment(self, moment_nm: float) -> float | None:
        """First time [s] the loaded-site moment reaches ``moment_nm`` (None if never)."""
        return first_crossing(self.time, self.loaded_moment, moment_nm)

    def at_failure(self, values) -> float:
        """``values`` linearly interpolated at the failure time (nan if no failure)."""
        if self.failure_time_s is None:
            return float("nan")
        return float(np.interp(self.failure_time_s, self.time, np.asarray(values, float)))

    def until_failure(self) -> slice:
        """Samples from contact up to the first sample at or after failure."""
        if self.failure_time_s is None:
            return slice(0, self.time.size)
        return slice(0, int(np.searchsorted(self.time, self.failure_time_s)) + 1)


@dataclass(frozen=True)
class _Ram:
    body: int  # loaded piece
    ram: int
    site: int
    q: int
    v: int
    servo: int
    motor: int


class _Handles:
    def __init__(self, rig: LimbRig):
        m = rig.model
        oid = mujoco.mj_name2id
        self.rams = []
        for name, piece, site in zip(rig.rams, rig.loaded_bodies, rig.ram_sites, strict=True):
            jid = oid(m, mujoco.mjtObj.mjOBJ_JOINT, f"{name}_slide")
            self.rams.append(_Ram(body=oid(m, mujoco.mjtObj.mjOBJ_BODY, piece),
                                  ram=oid(m, mujoco.mjtObj.mjOBJ_BODY, name),
                                  site=oid(m, mujoco.mjtObj.mjOBJ_SITE, site),
                                  q=m.jnt_qposadr[jid], v=m.jnt_dofadr[jid],
                                  servo=oid(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_servo"),
                                  motor=oid(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_force")))
        first = self.rams[0]
        self.body, self.ram, self.site = first.body, first.ram, first.site
        self.ram_q, self.ram_v = first.q, first.v
        self.servo, self.motor = first.servo, first.motor
        self.first = oid(m, mujoco.mjtObj.mjOBJ_BODY, rig.pieces[0])
        self.last = oid(m, mujoco.mjtObj.mjOBJ_BODY, rig.pieces[-1])
        self.sensors = {}
        for name in ("prox_cup_force", "dist_cup_force"):
            sid = oid(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            self.sensors[name] = (m.sensor_adr[sid], oid(m, mujoco.mjtObj.mjOBJ_SITE,
                                                         name.replace("_force", "_site")))
        self.moments = {}
        for word, (sname, sign) in rig.moment_sensors.items():
            sid = oid(m, mujoco.mjtObj.mjOBJ_SENSOR, sname)
            self.moments[word] = (m.sensor_adr[sid], sign)
        self.cup = oid(m, mujoco.mjtObj.mjOBJ_BODY, "prox_cup")
        self.jac = np.zeros((3, m.nv))


def _penetration(rig, h, data, ram):
    """Penetration [m] of a ram face into the limb surface and its rate [m/s]."""
    y_site = data.site_xpos[ram.site, 1]
    p = y_site + data.qpos[ram.q]  # surface at y_site + r, ram face at r - s
    mujoco.mj_jacSite(rig.model, data, h.jac, None, ram.site)
    pdot = float(h.jac[1] @ data.qvel) + data.qvel[ram.v]
    return float(p), pdot


def _flesh_force(rig, h, data, k, alpha):
    """Penetration of the (first) ram face into the limb surface and the Hunt-Crossley force."""
    p, pdot = _penetration(rig, h, data, h.rams[0])
    if p <= 0.0:
        return 0.0, p
    return max(0.0, k * p * (1.0 + alpha * pdot)), p


def _apply(h, data, force):
    _apply_all(h, data, (force,))


def _apply_all(h, data, forces):
    """Each ram's force on its piece at its site (latero-medial) and the reaction on the ram."""
    data.xfrc_applied[:] = 0.0
    for ram, force in zip(h.rams, forces, strict=False):
        f = np.array([0.0, -force, 0.0])
        point = data.site_xpos[ram.site]
        data.xfrc_applied[ram.body, :3] += f
        data.xfrc_applied[ram.body, 3:] += np.cross(point - data.xipos[ram.body], f)
        data.xfrc_applied[ram.ram, :3] -= f


def _rotation_x(data, body):
    zb = data.xmat[body].reshape(3, 3)[:, 2]
    return math.atan2(zb[1], zb[2])


def _read(rig, h, data):
    out = {}
    for name, (adr, site) in h.sensors.items():
        local = data.sensordata[adr:adr + 3]
        out[name] = float((data.site_xmat[site].reshape(3, 3) @ local)[1])
    for word, (adr, sign) in h.moments.items():
        out[word] = sign * float(data.sensordata[adr])  # the pedsafe J211 channel
    return out


def three_point_bending(bone: str, load_site: str, *, anthropometry: Anthropometry = FIFTY_MALE,
                        speed_mps: float = RAM_SPEED_MPS, time_step_s: float = 1e-4,
                        failure_moment_nm: float | None = None,
                        duration_s: float | None = None,
                        flesh_stiffness_n_per_m: float = FLESH_STIFFNESS_N_PER_M,
                        flesh_damping_s_per_m: float = FLESH_DAMPING_S_PER_M) -> BendingRecord:
    """Drive the ram at constant speed into the rig until the loaded site fails.

    Parameters
    ----------
    bone, load_site : str
        As :func:`build_rig`.
    anthropometry : Anthropometry, optional
    speed_mps : float, optional
        Ram speed [m/s] (default 1.5, seed §6.8).
    time_step_s : float, optional
        [s].
    failure_moment_nm : float, optional
        Moment at the loaded site that ends the test [N m] (default
        :data:`FAILURE_MOMENT_NM` of the bone).
    duration_s : float, optional
        Fixed run length [s]; default: until ``1.5 x`` the failure time (the post-fracture
        plateau), at most :data:`MAX_DURATION_S`.
    flesh_stiffness_n_per_m, flesh_damping_s_per_m : float, optional
        Ram-limb contact law ``F = k p (1 + alpha dp/dt)``.

    Returns
    -------
    BendingRecord
        ``status="failed"`` (with the reason) on a non-finite state or a MuJoCo warning.
    """
    if bone not in BONES:
        raise InputError("bone", bone, f"one of {BONES}")
    if not (isinstance(speed_mps, (int, float)) and math.isfinite(speed_mps)
            and 0.0 < speed_mps <= 20.0):
        raise InputError("speed_mps", speed_mps, "a ram speed in (0, 20] m/s")
    m_fail = FAILURE_MOMENT_NM[bone] if failure_moment_nm is None else failure_moment_nm
    if not (isinstance(m_fail, (int, float)) and math.isfinite(m_fail) and m_fail > 0):
        raise InputError("failure_moment_nm", failure_moment_nm, "a moment > 0 N m")
    if duration_s is not None and not (isinstance(duration_s, (int, float))
                                       and 0.0 < duration_s <= MAX_DURATION_S):
        raise InputError("duration_s", duration_s, f"a duration in (0, {MAX_DURATION_S}] s")
    for nm, v in (("flesh_stiffness_n_per_m", flesh_stiffness_n_per_m),
                  ("flesh_damping_s_per_m", flesh_damping_s_per_m)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise InputError(nm, v, "a finite value >= 0")
    if flesh_stiffness_n_per_m <= 0:
        raise InputError("flesh_stiffness_n_per_m", flesh_stiffness_n_per_m, "> 0 N/m")
    rig = build_rig(bone, load_site, anthropometry=anthropometry, time_step_s=time_step_s)
    return _run(rig, float(speed_mps), float(m_fail), duration_s,
                float(flesh_stiffness_n_per_m), float(flesh_damping_s_per_m))


def _run(rig, v, m_fail, duration_s, k, alpha):
    m = rig.model
    d = mujoco.MjData(m)
    h = _Handles(rig)
    d.qvel[h.ram_v] = v
    d.ctrl[h.servo] = v
    mujoco.mj_forward(m, d)
    t_max = MAX_DURATION_S if duration_s is None else duration_s
    n_max = int(round(t_max / m.opt.timestep))
    rows = []
    t_fail = None
    stop_at = n_max
    a0 = _rotation_x(d, h.first)
    b0 = _rotation_x(d, h.last)
    for i in range(n_max + 1):
        f, _ = _flesh_force(rig, h, d, k, alpha)
        _apply(h, d, f)
        mujoco.mj_forward(m, d)  # sensors consistent with the applied force
        r = _read(rig, h, d)
        mujoco.mj_subtreeVel(m, d)
        rows.append((d.time, d.qpos[h.ram_q], d.qvel[h.ram_v], f, r["prox_cup_force"],
                     r["dist_cup_force"], _rotation_x(d, h.first) - a0,
                     -(_rotation_x(d, h.last) - b0), r["proximal"], r["mid"], r["distal"],
                     m.body_subtreemass[h.cup] * d.subtree_linvel[h.cup, 1]))
        if t_fail is None and r[rig.load_site] >= m_fail:
            t_fail = d.time
            if duration_s is None:
                stop_at = min(n_max, int(math.ceil(i * _POST_FAILURE_FACTOR)) + 1)
        if i >= stop_at:
            break
        reason = _step_checked(m, d)
        if reason:
            break
    warnings, status, reason = _run_status(d, reason)
    a = np.array(rows, float)
    moments = {"proximal": a[:, 8], "mid": a[:, 9], "distal": a[:, 10]}
    t = a[:, 0]
    tf = first_crossing(t, moments[rig.load_site], m_fail)
    return BendingRecord(rig=rig, time=t, ram_displacement=a[:, 1], ram_velocity=a[:, 2],
                         ram_force=a[:, 3], prox_cup_force=a[:, 4], dist_cup_force=a[:, 5],
                         prox_cup_angle=a[:, 6], dist_cup_angle=a[:, 7],
                         moments=MappingProxyType(moments), specimen_momentum=a[:, 11],
                         failure_moment_nm=m_fail,
                         failure_time_s=tf, warnings=warnings, status=status, reason=reason)


def _step_checked(m, d) -> str:
    """One MuJoCo step; the failure reason on a non-finite state, else ``""``."""
    mujoco.mj_step(m, d)
    if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
        return f"non-finite state at t = {d.time:.6f} s"
    return ""


def _run_status(d, reason):
    """(MuJoCo warning count, status, reason) at the end of a run."""
    warnings = int(sum(w.number for w in d.warning))
    if reason:
        return warnings, "failed", reason
    if warnings:
        return warnings, "failed", f"{warnings} MuJoCo warning(s)"
    return warnings, "ok", ""


@dataclass(frozen=True)
class StaticBending:
    """Static equilibrium of the rig under a constant ram force (SI).

    Attributes
    ----------
    force_n : float
        Ram-limb force at equilibrium [N].
    moments : Mapping[str, float]
        Site word -> lateral bending moment [N m].
    prox_cup_force, dist_cup_force : float
        Support forces [N].
    ram_speed_mps : float
        Residual ram speed (0 at equilibrium) [m/s].
    deflection_m : float
        Lateral displacement of the loaded cut, along the ram travel [m].
    penetration_m : float
        Ram-limb contact compression [m].
    span_m, a_m, cut_positions_m : float, float, Mapping[str, float]
        Span, ram position from the proximal support and each cut's position [m].
    """

    force_n: float
    moments: Mapping[str, float]
    prox_cup_force: float
    dist_cup_force: float
    ram_speed_mps: float
    deflection_m: float
    penetration_m: float
    span_m: float
    a_m: float
    cut_positions_m: Mapping[str, float] = field(default_factory=dict)


def static_bending(bone: str, load_site: str, force_n: float, *,
                   anthropometry: Anthropometry = FIFTY_MALE, duration_s: float = 1.0,
                   damping_scale: float = 20.0) -> StaticBending:
    """Press the ram with a constant force until the rig is at rest (a quasi-static check).

    The ram servo is off and the ``ram_force`` motor pushes with ``force_n``; joint and ram
    damping are raised (``damping_scale``; they carry no load at rest) so the rig settles in
    ``duration_s``.

    Parameters
    ----------
    bone, load_site : str
        As :func:`build_rig`.
    force_n : float
        Ram force [N], 0 < F <= 5000.
    anthropometry : Anthropometry, optional
    duration_s : float, optional
        Settling time [s].
    damping_scale : float, optional
        Damping multiplier during settling.

    Returns
    -------
    StaticBending
    """
    if not (isinstance(force_n, (int, float)) and math.isfinite(force_n)
            and 0.0 < force_n <= 5000.0):
        raise InputError("force_n", force_n, "a force in (0, 5000] N")
    rig = build_rig(bone, load_site, anthropometry=anthropometry)
    m = rig.model
    d = mujoco.MjData(m)
    h = _Handles(rig)
    m.dof_damping[:] *= damping_scale
    m.dof_damping[h.ram_v] = 2.0 * math.sqrt(FLESH_STIFFNESS_N_PER_M * RAM_MASS_KG)
    d.ctrl[h.motor] = force_n
    m.actuator_gainprm[h.servo, 0] = 0.0
    m.actuator_biasprm[h.servo, 2] = 0.0
    n = int(round(duration_s / m.opt.timestep))
    f = 0.0
    for _ in range(n):
        f, _ = _flesh_force(rig, h, d, FLESH_STIFFNESS_N_PER_M, FLESH_DAMPING_S_PER_M)
        _apply(h, d, f)
        mujoco.mj_step(m, d)
    f, pen = _flesh_force(rig, h, d, FLESH_STIFFNESS_N_PER_M, FLESH_DAMPING_S_PER_M)
    _apply(h, d, f)
    mujoco.mj_forward(m, d)
    r = _read(rig, h, d)
    deflection = -float(d.site_xpos[h.site, 1])
    cuts = {w: c * rig.span_m for w, c in zip(BONE_SITES, _cut_fractions(rig), strict=True)}
    return StaticBending(force_n=f, moments=MappingProxyType({w: r[w] for w in BONE_SITES}),
                         prox_cup_force=r["prox_cup_force"], dist_cup_force=r["dist_cup_force"],
                         ram_speed_mps=float(d.qvel[h.ram_v]), deflection_m=deflection,
                         penetration_m=float(pen), span_m=rig.span_m,
                         a_m=rig.load_position_m, cut_positions_m=MappingProxyType(cuts))


def _cut_fractions(rig):
    d = mujoco.MjData(rig.model)
    mujoco.mj_forward(rig.model, d)
    out = []
    for w in BONE_SITES:
        sid = mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_SITE, f"{rig.bone}_{w}_{_SIDE}")
        out.append(-d.site_xpos[sid, 2] / rig.span_m)
    return out


def failure_loads(moment_nm: float, span_m: float, a_m: float) -> tuple[float, float, float]:
    """Quasi-static loads of a simply supported span when the loaded section reaches a moment.

    With the ram at ``a`` from the proximal support and ``b = L - a`` from the distal one,
    ``M = F a b / L``, so ``F = M L / (a b)``, the proximal reaction ``F b / L = M / a`` and
    the distal reaction ``F a / L = M / b``.

    Parameters
    ----------
    moment_nm, span_m, a_m : float
        [N m], [m], [m] with ``0 < a < L``.

    Returns
    -------
    tuple of float
        Ram force, proximal and distal support forces [N].
    """
    if not (span_m > 0 and 0 < a_m < span_m):
        raise InputError("a_m", a_m, f"a load position in (0, span_m = {span_m}) m")
    b = span_m - a_m
    return moment_nm * span_m / (a_m * b), moment_nm / a_m, moment_nm / b


# ---- test modes -------------------------------------------------------------------------
_MODE_SETUP = {
    "ThighL_Kerrigan_Mid_1p5mps": ("femur", "mid", "thigh"),
    "ThighL_Kerrigan_Dist_1p5mps": ("femur", "distal", "thigh"),
    "LegL_Kerrigan_Prox_1p5mps": ("tibia", "proximal", "leg"),
    "LegL_Kerrigan_Mid_1p5mps": ("tibia", "mid", "leg"),
    "LegL_Kerrigan_Dist_1p5mps": ("tibia", "distal", "leg"),
}
#: The five Kerrigan modes of this rig, in report order.
MODE_NAMES = tuple(_MODE_SETUP)
_SETUP_TEXT = (
    "Isolated pedsafe {bone} of the {who} (left leg, {n} pieces, span {span:.4f} m between the "
    "{ends} joint centres, bending hinges k = EI/l_j as in the pedestrian), proximal end on a "
    "pinned cup, distal end on an axial roller; {ram:.0f} kg ram at a constant {v} m/s "
    "latero-medially "
    "at {where} (a = {a:.4f} m from the proximal support), ram-limb force F = k p (1 + alpha "
    "dp/dt), k = {k:.3g} N/m (labelled: no flesh layer in pedsafe), gravity off. Ends when the "
    "{where_site} moment reaches {mfail:.0f} N m (Kerrigan et al. 2003). Departures from Kerrigan "
    "(2008a): no flesh compliance, no cup/potting mass, 50th-male span instead of each "
    "specimen's; the bone is elastic to the failure moment, where the pedestrian's fracture "
    "cap (model.FRACTURE_MOMENT, the same Kerrigan 2003 moments) begins and the run ends."
)


def _guarded(name, region, run):
    """``(run(), None)``, or ``(None, failed ModeResult)`` on a numerical failure (bad
    arguments, InputError, are the caller's error and raise)."""
    try:
        return run(), None
    except InputError:
        raise
    except Exception as err:  # a numerical failure never raises out of a mode
        return None, ModeResult(mode=name, region=region, status="failed",
                                reason=f"{type(err).__name__}: {err}")


def _check_run_args(anthropometry, references, time_step_s):
    if not isinstance(anthropometry, Anthropometry):
        raise InputError("anthropometry", anthropometry, "a pedsafe.pedestrian.Anthropometry")
    _check_step(time_step_s)
    if references is None:
        return load_references()
    references = tuple(references)
    if not all(isinstance(r, Reference) for r in references):
        raise InputError("references", "items that are not Reference",
                         "None or a sequence of pedsafe Reference objects")
    return references


def _run_mode(name, anthropometry, time_step_s, references):
    bone, site, region = _MODE_SETUP[name]
    refs = [r for r in references if r.mode == name]
    rec, failed = _guarded(name, region, lambda: three_point_bending(
        bone, site, anthropometry=anthropometry, time_step_s=time_step_s))
    if failed is not None:
        return failed
    rig = rec.rig
    setup = _SETUP_TEXT.format(
        bone=bone, who="thigh" if bone == "femur" else "leg", n=len(rig.pieces),
        span=rig.span_m, ends="hip and knee" if bone == "femur" else "knee and ankle",
        where={"mid": "mid-span", "distal": "a third of the span from the distal end",
               "proximal": "a third of the span from the proximal end"}[site],
        where_site=site, a=rig.load_position_m, k=FLESH_STIFFNESS_N_PER_M, ram=RAM_MASS_KG,
        v=RAM_SPEED_MPS,
        mfail=rec.failure_moment_nm)
    if rec.status != "ok":
        return ModeResult(mode=name, region=region, status="failed", reason=rec.reason,
                          setup=setup)
    if rec.failure_time_s is None:
        return ModeResult(mode=name, region=region, status="failed",
                          reason=f"the {site} moment did not reach {rec.failure_moment_nm} N m "
                                 f"within {rec.time[-1]:.3f} s", setup=setup)
    sel = rec.until_failure()
    signals = {"ImpactFvsT": rec.ram_force, "ProxCupFvsT": rec.prox_cup_force,
               "DistCupFvsT": rec.dist_cup_force, "ProxCupAngvsT": rec.prox_cup_angle,
               "DistCupAngvsT": rec.dist_cup_angle}
    comparisons = []
    for ref in refs:
        if ref.signal in signals:
            comparisons.append(compare(ref, rec.time[sel], signals[ref.signal][sel]))
    f_static = failure_loads(rec.failure_moment_nm, rig.span_m, rig.load_position_m)
    extra = [
        ("time_to_failure", rec.failure_time_s, "s"),
        ("ram_force_at_failure", rec.at_failure(rec.ram_force), "N"),
        ("prox_cup_force_at_failure", rec.at_failure(rec.prox_cup_force), "N"),
        ("dist_cup_force_at_failure", rec.at_failure(rec.dist_cup_force), "N"),
        ("prox_cup_angle_at_failure", rec.at_failure(rec.prox_cup_angle), "rad"),
        ("dist_cup_angle_at_failure", rec.at_failure(rec.dist_cup_angle), "rad"),
        ("ram_travel_at_failure", rec.at_failure(rec.ram_displacement), "m"),
        ("quasi_static_ram_force_at_failure", f_static[0], "N"),
        ("span", rig.span_m, "m"),
        ("load_position_from_proximal", rig.load_position_m, "m"),
    ]
    return ModeResult(mode=name, region=region, status="ok", comparisons=tuple(comparisons),
                      setup=setup, extra=tuple(extra))


def run_mode(mode: str, *, anthropometry: Anthropometry = FIFTY_MALE, time_step_s: float = 1e-4,
             references=None) -> ModeResult:
    """Run one Kerrigan lateral-bending mode (:data:`MODE_NAMES`, seed §6.8) on the rig of
    :func:`three_point_bending` and compare it with its peaks.

    ``references`` defaults to the bundled ``references_limbs.csv``; ``time_step_s`` is in s.
    Returns a :class:`ModeResult` (``status="failed"`` with the reason on a numerical
    failure); raises :class:`~pedsafe.errors.InputError` on a bad argument.
    """
    if mode not in _MODE_SETUP:
        raise InputError("mode", mode, "one of " + ", ".join(MODE_NAMES))
    refs = _check_run_args(anthropometry, references, time_step_s)
    return _run_mode(mode, anthropometry, time_step_s, refs)
