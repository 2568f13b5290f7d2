"""The moving vehicle front end as a MuJoCo contact: parameters, userdata layout, numpy reference.

The vehicle is kinematic (prescribed constant speed, not a MuJoCo body): at time ``t`` the
profile of :func:`pedsafe.vehicle.profile` (vehicle frame: ``x`` rearward, ``z`` up) lies at
``x_world = x_front(t) - x``, ``x_front(t) = front_x0 + v t``, extruded across the width
``|y - y_centre| <= half_width`` with rounded side edges (the impact contract of issue #4). For each
listed pedestrian geom (sphere, capsule, ellipsoid) and each profile primitive (segment or
fillet arc) the contact gives the penetration depth, the deepest point and the outward normal;
per (geom, vehicle region) the deepest contact is kept, loaded through
:class:`pedsafe.vehicle.stiffness.ContactLaw` (three-zone curve, hysteresis state ``d_max`` per
pair, now on the vehicle deflection) with the patch area of the vehicle module, in series with
the struck segment's soft-tissue layer (:class:`pedsafe.vehicle.stiffness.SoftTissue`, table
``data/soft_tissue.csv`` keyed by geom-name pattern), plus smoothed Coulomb friction, and applied
as force and torque about the body COM through ``data.xfrc_applied``. Faces that meet at a
concave junction (bonnet/windscreen) extend past it as half-planes, so the depth in each region
is continuous in the body's position.

Two implementations of one algorithm:

- the compiled C ``mjcb_control`` callback (``contact.c``, built by :mod:`.build`), which reads
  every parameter and keeps every state in ``data.userdata`` (so ``mujoco.batch`` can run one
  design per simulation on threads): :meth:`VehicleContact.install`;
- this module's numpy reference, vectorised over geoms, used between ``mj_step1`` and
  ``mj_step2``: :meth:`VehicleContact.reference_step`.

Equations, choices and the tests that pin them: ``docs/equations/contact.md``.
"""

from __future__ import annotations

import contextlib
import csv
import fnmatch
import functools
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from typing import NamedTuple

import mujoco
import numpy as np

from ..errors import InputError
from ..vehicle import stiffness
from ..vehicle.design import VehicleDesign
from ..vehicle.profile import BODY_REGION, CONTACT_REGIONS, FILLET_RADIUS, Profile, profile
from ..vehicle.stiffness import (
    WINDSCREEN_SUPPORT_DEFLECTION,
    ContactLaw,
    SoftTissue,
    capsule_patch_area,
    ellipsoid_patch_area,
    friction_force,
    sphere_patch_area,
)

__all__ = [
    "resultant_cap_controls",
    "CHANNELS",
    "HEAD_CHANNELS",
    "SHAPES",
    "HALF_WIDTH",
    "SIDE_EDGE_RADIUS",
    "DEFAULT_FRONT_X0",
    "NEWTON_ITERATIONS",
    "Layout",
    "ContactForces",
    "VehicleContact",
    "install_callback",
    "tissue_table",
    "tissue_for",
    "concave_extensions",
    "CONCAVE_EXTENSION_DEPTH",
    "CONCAVE_BEVEL_SLOPE",
]

#: Contact-force channels a pedestrian geom may feed (the impact contract of issue #4); index =
#: channel code in userdata, ``-1`` = none (region ``""``).
CHANNELS: tuple[str, ...] = ("head", "face", "pelvis", "abdomen_t12", "abdomen_l2")
#: Channels whose contact counts as head contact (head impact time; a face-first strike is a
#: head strike).
HEAD_CHANNELS: tuple[str, ...] = ("head", "face")
#: Geom shapes of vehicle-contact geoms (contract: no boxes or meshes), index = shape code.
SHAPES: tuple[str, ...] = ("sphere", "capsule", "ellipsoid")
_MJ_GEOM = {
    "sphere": int(mujoco.mjtGeom.mjGEOM_SPHERE),
    "capsule": int(mujoco.mjtGeom.mjGEOM_CAPSULE),
    "ellipsoid": int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
}

#: Half width of the front end, m. Labelled default: 0.85 m, the prototype's extrusion
#: (research/mujoco-feasibility.md §1), a 1.70 m wide mid-size sedan; the seed strikes at the
#: centre and gives no width.
HALF_WIDTH = 0.85
#: Radius of the rounded side edges, m. Labelled default (seed silent): the profile recedes by
#: ``r - sqrt(r^2 - e^2)`` over the outer ``r`` of each side, so a body sliding off the side
#: unloads smoothly; 0.1 m is twice the profile fillet, small against the 1.7 m width.
SIDE_EDGE_RADIUS = 0.10
#: World x of the vehicle-frame origin (the UBRL, P2) at t = 0, m. Labelled default: 0.25 m
#: before a pedestrian standing at x = 0 (about 20 ms of approach at 40 km/h); the impact
#: scenario should set its own.
DEFAULT_FRONT_X0 = -0.25
#: Newton iterations for an ellipsoid against a convex fillet (quadratic convergence from the
#: centre direction; 6 steps reach round-off for the tested cases, tests/impact/test_geometry.py).
NEWTON_ITERATIONS = 6
#: Largest Newton step, rad (safeguard; the fillet angle ranges are below pi/2).
_MAX_NEWTON_STEP = 0.5

_N_REGION = len(CONTACT_REGIONS)  # 4: bumper, grille, bonnet, windscreen
_MAGIC = 7305.0  # "pedsafe contact" marker in userdata[0]
_VERSION = 3.0  # 2: soft tissue in series, concave-junction extensions; 3: bending pairs


# ---------------------------------------------------------------------------------------------
# Userdata layout (defined once here; build.py generates the matching C header from it)
# ---------------------------------------------------------------------------------------------

#: Fixed header slots, in order (userdata[i] for the i-th name).
HEADER_SLOTS: tuple[str, ...] = (
    "MAGIC", "VERSION", "SIZE", "NGEOM", "NSEG", "NARC", "NBONE",
    "OFF_CURVE", "OFF_SEG", "OFF_ARC", "OFF_GEOM", "OFF_STATE",
    "OFF_OUT_GEOM", "OFF_OUT_PAIR", "OFF_OUT_CHANNEL", "OFF_OUT_VREGION", "OFF_OUT_HEAD",
    "OFF_BONE",
    "SPEED", "FRONT_X0", "Y_CENTRE", "HALF_WIDTH", "SIDE_RADIUS", "MU", "EPS",
)  # fmt: skip
#: Fields of each record type (stride = number of fields).
RECORDS: dict[str, tuple[str, ...]] = {
    "CURVE": ("B1", "B2", "F1", "F2", "K3", "FU", "AREA"),  # one per contact region
    # segments (vehicle frame); valid range [S_LO, S_HI], bevel-free range [B_LO, B_HI] (m)
    "SEG": ("AX", "AZ", "BX", "BZ", "REGION", "S_LO", "S_HI", "B_LO", "B_HI"),
    "ARC": ("CX", "CZ", "R", "START", "SWEEP", "REG_IN", "REG_OUT"),  # fillets
    "GEOM": ("ID", "SHAPE", "CHANNEL", "TISSUE_K", "TISSUE_B"),  # listed pedestrian geoms
    "STATE": tuple(f"DMAX_{r.upper()}" for r in CONTACT_REGIONS),  # per geom: vehicle defl.
    "OUT_GEOM": ("FX", "FY", "FZ", "TX", "TY", "TZ"),  # per geom, world, torque about xipos
    "OUT_PAIR": ("FN", "DEPTH"),  # per (geom, region)
    "OUT_HEAD": ("FLAG", "TIME", "REGION", "PX", "PZ"),  # head contact
    # capped spring pairs sharing one resultant cap (the two bending hinges of a bone site):
    # their actuator ids
    "BONE": ("ACT_X", "ACT_Y"),
}


@dataclass(frozen=True)
class Layout:
    """Offsets of the sections of the contact block in ``data.userdata`` (starts at index 0).

    The block is: header (:data:`HEADER_SLOTS`), 4 curves, ``nseg`` segments, ``narc`` arcs,
    ``ngeom`` geom records, ``ngeom`` x 4 hysteresis states, then the outputs written every
    step: ``ngeom`` x 6 force/torque, ``ngeom`` x 4 x 2 (normal force, depth) per pair,
    5 channel forces, 4 vehicle-region forces, 5 head-contact values, then ``nbone``
    actuator-id pairs (:func:`resultant_cap_controls`). The C callback reads the offsets from
    the header, so one compiled library serves any geom and pair count.
    """

    ngeom: int
    nseg: int
    narc: int
    nbone: int = 0

    def _sizes(self):
        s = {k: len(v) for k, v in RECORDS.items()}
        return [
            ("CURVE", _N_REGION * s["CURVE"]),
            ("SEG", self.nseg * s["SEG"]),
            ("ARC", self.narc * s["ARC"]),
            ("GEOM", self.ngeom * s["GEOM"]),
            ("STATE", self.ngeom * s["STATE"]),
            ("OUT_GEOM", self.ngeom * s["OUT_GEOM"]),
            ("OUT_PAIR", self.ngeom * _N_REGION * s["OUT_PAIR"]),
            ("OUT_CHANNEL", len(CHANNELS)),
            ("OUT_VREGION", _N_REGION),
            ("OUT_HEAD", s["OUT_HEAD"]),
            ("BONE", self.nbone * s["BONE"]),
        ]

    @property
    def offsets(self) -> dict[str, int]:
        """Start index of each section, by name (``CURVE``, ``SEG``, ..., ``OUT_HEAD``)."""
        off, pos = {}, len(HEADER_SLOTS)
        for name, size in self._sizes():
            off[name] = pos
            pos += size
        return off

    @property
    def size(self) -> int:
        """Total length of the block, mjtNum (set ``spec.nuserdata`` to at least this)."""
        return len(HEADER_SLOTS) + sum(size for _, size in self._sizes())

    def section(self, name: str) -> slice:
        """Slice of one section of the block."""
        sizes = dict(self._sizes())
        start = self.offsets[name]
        return slice(start, start + sizes[name])

    @staticmethod
    def slot(name: str) -> int:
        """Index of a header slot."""
        return HEADER_SLOTS.index(name)

    @classmethod
    def from_userdata(cls, userdata) -> Layout:
        """Read the layout back from a written block (checks the marker and the offsets)."""
        u = np.asarray(userdata, dtype=float)
        if u.shape[-1] < len(HEADER_SLOTS) or u[..., 0].flat[0] != _MAGIC:
            raise InputError(
                "userdata", "no pedsafe contact block", "a block written by write_userdata"
            )
        head = u.reshape(-1, u.shape[-1])[0]
        lay = cls(*(int(head[cls.slot(k)]) for k in ("NGEOM", "NSEG", "NARC", "NBONE")))
        for name, off in lay.offsets.items():
            if int(head[cls.slot("OFF_" + name)]) != off:
                raise InputError(f"userdata OFF_{name}", head[cls.slot("OFF_" + name)], str(off))
        return lay


def _parse_pairs(pairs) -> tuple[tuple[str, str], ...]:
    out = []
    for p in pairs:
        if not (isinstance(p, tuple | list) and len(p) == 2
                and all(isinstance(n, str) and n for n in p)):
            raise InputError("bone_pairs", p, "pairs (x, y) of actuator names")
        out.append((p[0], p[1]))
    return tuple(out)


def resultant_cap_controls(model, data, ids: np.ndarray) -> np.ndarray:
    """Controls that cap each pair of capped joint springs on their resultant (N m or N).

    A capped spring is a position actuator: force ``f = gain ctrl + b0 + b1 q`` clipped to its
    force range ``+-cap`` (``b1 = -gain = -k``). For a pair (x, y) with equal caps, the elastic
    forces ``e = b0 + b1 q`` form a vector; when ``|e| > cap`` the pair should carry
    ``cap e / |e|`` (the failure moment in the direction of bending) instead of each axis
    clipped alone, which lets an oblique bend carry up to sqrt(2) cap. So the control is
    ``ctrl = (cap / |e| - 1) e / gain`` (``0`` while elastic); the result is inside each force
    range, so the clip does not act. Equations: docs/equations/contact.md (C6).

    Parameters
    ----------
    ids : (n, 2) int array
        Actuator ids of the pairs.

    Returns
    -------
    (n, 2) ndarray
        ``ctrl`` of each actuator.
    """
    ids = np.asarray(ids, dtype=int).reshape(-1, 2)
    q = data.qpos[model.jnt_qposadr[model.actuator_trnid[ids, 0]]]
    e = model.actuator_biasprm[ids, 0] + model.actuator_biasprm[ids, 1] * q
    cap = model.actuator_forcerange[ids[:, 0], 1]
    r = np.hypot(e[:, 0], e[:, 1])
    over = r > cap
    scale = np.where(over, cap / np.where(over, r, 1.0) - 1.0, 0.0)
    return scale[:, None] * e / model.actuator_gainprm[ids, 0]


def c_header() -> str:
    """The C header matching :data:`HEADER_SLOTS` and :data:`RECORDS` (generated, not edited)."""
    lines = [
        "/* Generated by pedsafe.impact.contact.c_header(); do not edit. */",
        "#ifndef PEDSAFE_CONTACT_LAYOUT_H",
        "#define PEDSAFE_CONTACT_LAYOUT_H",
        f"#define PS_MAGIC {_MAGIC!r}",
        f"#define PS_VERSION {_VERSION!r}",
        f"#define PS_NHEADER {len(HEADER_SLOTS)}",
        f"#define PS_NREGION {_N_REGION}",
        f"#define PS_BODY_REGION {BODY_REGION}",
        f"#define PS_NCHANNEL {len(CHANNELS)}",
        f"#define PS_NEWTON_ITERATIONS {NEWTON_ITERATIONS}",
        f"#define PS_MAX_NEWTON_STEP {_MAX_NEWTON_STEP!r}",
        f"#define PS_TINY_LENGTH {_TINY_LENGTH!r}",
        f"#define PS_TINY_LENGTH2 {_TINY_LENGTH2!r}",
        f"#define PS_CONCAVE_BEVEL_SLOPE {CONCAVE_BEVEL_SLOPE!r}",
        f"#define PS_CAPSULE_AXIS_POINTS {_capsule_points()[0]}",
        f"#define PS_CAPSULE_PATCH_POINTS {_capsule_points()[1]}",
    ]
    for i, name in enumerate(HEADER_SLOTS):
        lines.append(f"#define PS_H_{name} {i}")
    for rec, fields in RECORDS.items():
        lines.append(f"#define PS_{rec}_STRIDE {len(fields)}")
        for i, f in enumerate(fields):
            lines.append(f"#define PS_{rec}_{f} {i}")
    for i, s in enumerate(SHAPES):
        lines.append(f"#define PS_SHAPE_{s.upper()} {i}")
    for i, c in enumerate(CHANNELS):
        lines.append(f"#define PS_CHANNEL_{c.upper()} {i}")
    lines.append("#endif")
    return "\n".join(lines) + "\n"


def _capsule_points() -> tuple[int, int]:
    # the quadrature of pedsafe.vehicle.stiffness.capsule_patch_area, which the C code mirrors
    return stiffness._CAPSULE_AXIS_POINTS, stiffness._CAPSULE_PATCH_POINTS


# ---------------------------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------------------------


class ContactForces(NamedTuple):
    """Contact outputs of the last step, read from userdata (SI, world frame).

    Attributes
    ----------
    force, torque : ndarray, (ngeom, 3)
        Force on each listed geom, N, and its torque about the body COM (``xipos``), N m.
    normal_force, depth : ndarray, (ngeom, 4)
        Normal force, N, and penetration, m, per (geom, vehicle region); 0 when not in contact.
    d_max : ndarray, (ngeom, 4)
        Hysteresis state: largest vehicle deflection so far per (geom, region), m (the
        overlap minus the tissue compression; the overlap itself for a rigid geom).
    channel : dict
        Magnitude of the summed contact force on the geoms of each :data:`CHANNELS`, N.
    vehicle_region : dict
        Magnitude of the summed contact force in each vehicle region, N.
    head_contact : bool
        Whether a head or face geom touches the vehicle now.
    head_contact_time : float
        Time of the first head/face contact, s (NaN before it).
    head_contact_region : str
        Vehicle region of the first head contact ("" before it).
    head_contact_point : ndarray, (2,)
        Point of the first head contact in the vehicle frame (x rearward, z up), m.
    """

    force: np.ndarray
    torque: np.ndarray
    normal_force: np.ndarray
    depth: np.ndarray
    d_max: np.ndarray
    channel: dict
    vehicle_region: dict
    head_contact: bool
    head_contact_time: float
    head_contact_region: str
    head_contact_point: np.ndarray


# ---------------------------------------------------------------------------------------------
# The contact
# ---------------------------------------------------------------------------------------------


class VehicleContact:
    """The moving front end of one design as a contact on a list of pedestrian geoms.

    Parameters
    ----------
    design : VehicleDesign
    speed_mps : float
        Vehicle speed in world +x, m/s (> 0; kinematic, constant).
    geoms : sequence
        The vehicle-contact geoms: objects with ``name`` and ``region`` attributes (the
        pedestrian's ``ContactGeom``), or ``(name, region)`` pairs. ``region`` is one of
        :data:`CHANNELS` or ``""``; the shape is read from the model.
    front_x0 : float
        World x of the vehicle-frame origin (UBRL) at t = 0, m.
    y_centre : float
        World y of the vehicle centre line, m.
    half_width, side_radius : float
        Half width of the front end and radius of its rounded side edges, m.
    fillet_radius : float
        Corner radius of the profile, m (:func:`pedsafe.vehicle.profile`).
    law : ContactLaw, optional
        Defaults to ``ContactLaw.from_design(design)``.
    tissue : "default", None or mapping
        Soft-tissue layer of each geom: ``"default"`` looks each geom name up in
        :func:`tissue_table` (``data/soft_tissue.csv``; a name that matches no row is rigid);
        ``None`` makes every geom rigid (the vehicle law alone); a mapping gives
        ``name -> SoftTissue`` (or ``None`` = rigid) explicitly, missing names rigid.
    bone_pairs : sequence of (str, str)
        Actuator names of capped joint springs to be capped on their resultant, in pairs
        (the two bending hinges of a bone site, :func:`pedsafe.pedestrian.model.fracture_pairs`):
        every step the callback sets their ``ctrl`` by :func:`resultant_cap_controls`. The
        run's only per-step hook is this callback, so the cap lives here. Default none.

    Notes
    -----
    Use: set ``spec.nuserdata = contact.nuserdata`` (or more) before compiling, then
    ``contact.write_userdata(model, data)`` after every ``mj_resetData`` (which zeroes
    userdata). Step with the C callback inside ``with contact.install(): mujoco.mj_step(...)``,
    or with the numpy reference via :meth:`reference_step` between ``mj_step1`` and
    ``mj_step2``. Both overwrite ``xfrc_applied`` of every body that carries a listed geom.
    """

    def __init__(
        self,
        design: VehicleDesign,
        speed_mps: float,
        geoms: Sequence,
        *,
        front_x0: float = DEFAULT_FRONT_X0,
        y_centre: float = 0.0,
        half_width: float = HALF_WIDTH,
        side_radius: float = SIDE_EDGE_RADIUS,
        fillet_radius: float = FILLET_RADIUS,
        law: ContactLaw | None = None,
        tissue: str | Mapping | None = "default",
        bone_pairs: Sequence[tuple[str, str]] = (),
    ):
        if not isinstance(design, VehicleDesign):
            raise InputError("design", type(design).__name__, "a VehicleDesign")
        for name, val, ok, allowed in (
            ("speed_mps", speed_mps, lambda x: x > 0, "a finite speed > 0 m/s"),
            ("front_x0", front_x0, lambda x: True, "a finite position in m"),
            ("y_centre", y_centre, lambda x: True, "a finite position in m"),
            ("half_width", half_width, lambda x: x > 0, "a finite half width > 0 m"),
            ("side_radius", side_radius, lambda x: x > 0, "a finite radius > 0 m"),
        ):
            if not (isinstance(val, int | float) and np.isfinite(val) and ok(val)):
                raise InputError(name, val, allowed)
        if side_radius > half_width:
            raise InputError("side_radius", side_radius, f"<= half_width ({half_width} m)")
        if law is not None and not isinstance(law, ContactLaw):
            raise InputError("law", type(law).__name__, "a ContactLaw")
        self.design = design
        self.speed_mps = float(speed_mps)
        self.front_x0 = float(front_x0)
        self.y_centre = float(y_centre)
        self.half_width = float(half_width)
        self.side_radius = float(side_radius)
        self.profile: Profile = profile(design, fillet_radius)
        self.law: ContactLaw = ContactLaw.from_design(design) if law is None else law
        self.geom_names, self.geom_channels = _parse_geoms(geoms)
        self.bone_pairs = _parse_pairs(bone_pairs)
        self.layout = Layout(len(self.geom_names), len(self.profile.seg_a),
                             len(self.profile.radii), len(self.bone_pairs))
        self.tissues: tuple[SoftTissue | None, ...] = _resolve_tissue(tissue, self.geom_names)
        ext = concave_extensions(self.profile)
        self.seg_s_lo, self.seg_s_hi, self.seg_b_lo, self.seg_b_hi = ext

    # -- configuration ----------------------------------------------------------------------
    @property
    def tissue_parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """Per geom: tissue pressure stiffness ``E / T`` (Pa/m, ``inf`` = rigid) and ``1 / T``."""
        kt = np.array([np.inf if t is None else t.stiffness for t in self.tissues])
        bt = np.array([0.0 if t is None else t.inverse_thickness for t in self.tissues])
        return kt, bt

    @property
    def nuserdata(self) -> int:
        """Length of the userdata block this contact needs, mjtNum."""
        return self.layout.size

    def userdata(self, model: mujoco.MjModel) -> np.ndarray:
        """The userdata block (parameters, zero state, zero outputs) for ``model``."""
        ids, shapes = self._resolve(model)
        lay = self.layout
        off = lay.offsets
        u = np.zeros(lay.size)
        head = {
            "MAGIC": _MAGIC, "VERSION": _VERSION, "SIZE": lay.size, "NGEOM": lay.ngeom,
            "NSEG": lay.nseg, "NARC": lay.narc, "NBONE": lay.nbone,
            "SPEED": self.speed_mps, "FRONT_X0": self.front_x0, "Y_CENTRE": self.y_centre,
            "HALF_WIDTH": self.half_width, "SIDE_RADIUS": self.side_radius,
            "MU": self.law.friction_coefficient, "EPS": self.law.friction_smoothing_speed,
        }  # fmt: skip
        head.update({"OFF_" + k: v for k, v in off.items()})
        for k, v in head.items():
            u[Layout.slot(k)] = v
        u[lay.section("CURVE")] = np.concatenate(
            [list(c._params()) + [c.reference_area or 0.0] for c in self.law.characteristics]
        )
        p = self.profile
        u[lay.section("SEG")] = np.column_stack(
            [p.seg_a, p.seg_b, p.seg_region, self.seg_s_lo, self.seg_s_hi, self.seg_b_lo,
             self.seg_b_hi]
        ).ravel()
        u[lay.section("ARC")] = np.column_stack(
            [p.arc_center, p.radii, p.arc_start, p.arc_sweep, p.arc_region_in, p.arc_region_out]
        ).ravel()
        kt, bt = self.tissue_parameters
        u[lay.section("GEOM")] = np.column_stack([ids, shapes, self.geom_channels, kt, bt]).ravel()
        u[lay.section("BONE")] = self._bone_ids(model).ravel()
        u[lay.offsets["OUT_HEAD"] + 1] = -1.0  # head contact time: none yet
        u[lay.offsets["OUT_HEAD"] + 2] = -1.0
        return u

    def _bone_ids(self, model: mujoco.MjModel) -> np.ndarray:
        ids = np.zeros((len(self.bone_pairs), 2))
        for i, pair in enumerate(self.bone_pairs):
            for k, name in enumerate(pair):
                a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
                if a < 0:
                    raise InputError("bone_pairs", name, "actuator names of the model")
                ids[i, k] = a
        return ids

    def write_userdata(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write the block into ``data.userdata`` (after every ``mj_resetData``)."""
        if model.nuserdata < self.nuserdata:
            raise InputError(
                "model.nuserdata", int(model.nuserdata), f">= {self.nuserdata} (contact.nuserdata)"
            )
        data.userdata[: self.nuserdata] = self.userdata(model)

    def install(self):
        """Context manager: the compiled C contact as ``mjcb_control`` while inside.

        The callback is process-global; it is reset to the previous one on exit, also on error.
        Raises :class:`pedsafe.impact.build.BuildError` if no C compiler is available.
        """
        return install_callback()

    # -- numpy reference --------------------------------------------------------------------
    def reference_step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Compute the contact with numpy and set ``xfrc_applied`` and the userdata outputs.

        Call between ``mj_step1`` and ``mj_step2`` (positions and velocities of the current
        step), with no control callback installed. Reads the state from ``data.userdata``.
        """
        ids, shapes = self._resolve(model)
        lay = self.layout
        u = data.userdata
        if u.shape[0] < lay.size or u[0] != _MAGIC:
            raise InputError(
                "data.userdata", "no contact block", "write_userdata(model, data) first"
            )
        state = u[lay.section("STATE")].reshape(lay.ngeom, _N_REGION)
        res = _reference(self, model, data, ids, shapes, state)
        bodies = model.geom_bodyid[ids]
        data.xfrc_applied[np.unique(bodies)] = 0.0
        np.add.at(data.xfrc_applied, bodies, np.concatenate([res["force"], res["torque"]], 1))
        u[lay.section("STATE")] = res["d_max"].ravel()
        u[lay.section("OUT_GEOM")] = np.concatenate([res["force"], res["torque"]], 1).ravel()
        u[lay.section("OUT_PAIR")] = np.stack([res["fn"], res["depth"]], -1).ravel()
        u[lay.section("OUT_CHANNEL")] = res["channel"]
        u[lay.section("OUT_VREGION")] = res["vregion"]
        if lay.nbone:
            ids = u[lay.section("BONE")].reshape(-1, 2).astype(int)
            data.ctrl[ids.ravel()] = resultant_cap_controls(model, data, ids).ravel()
        h = lay.offsets["OUT_HEAD"]
        u[h] = float(res["head_now"])
        if res["head_now"] and u[h + 1] < 0.0:
            u[h + 1 : h + 5] = [data.time, res["head_region"], *res["head_point"]]

    def step_reference(self, model: mujoco.MjModel, data: mujoco.MjData, nstep: int = 1) -> None:
        """``nstep`` steps of ``mj_step1``, :meth:`reference_step`, ``mj_step2``."""
        for _ in range(int(nstep)):
            mujoco.mj_step1(model, data)
            self.reference_step(model, data)
            mujoco.mj_step2(model, data)

    # -- outputs ----------------------------------------------------------------------------
    def read_forces(self, data_or_userdata) -> ContactForces:
        """The outputs of the last step (from an MjData or a userdata row)."""
        u = np.asarray(getattr(data_or_userdata, "userdata", data_or_userdata), dtype=float)
        return read_forces(u, self.layout)

    # -- private ----------------------------------------------------------------------------
    def _resolve(self, model):
        ids, shapes = [], []
        for name in self.geom_names:
            gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if gid < 0:
                raise InputError("geom", name, "the name of a geom of the model")
            gtype = int(model.geom_type[gid])
            if gtype not in _MJ_GEOM.values():
                raise InputError(f"geom {name} type", gtype, "sphere, capsule or ellipsoid")
            ids.append(gid)
            shapes.append(SHAPES.index(next(k for k, v in _MJ_GEOM.items() if v == gtype)))
        return np.array(ids, dtype=int), np.array(shapes, dtype=int)


def read_forces(userdata, layout: Layout | None = None) -> ContactForces:
    """:class:`ContactForces` from one userdata row (layout read from the row if not given)."""
    u = np.asarray(userdata, dtype=float)
    lay = Layout.from_userdata(u) if layout is None else layout
    g = lay.ngeom
    out = u[lay.section("OUT_GEOM")].reshape(g, 6)
    pair = u[lay.section("OUT_PAIR")].reshape(g, _N_REGION, 2)
    h = u[lay.section("OUT_HEAD")]
    reg = int(h[2])
    return ContactForces(
        force=out[:, :3].copy(),
        torque=out[:, 3:].copy(),
        normal_force=pair[..., 0].copy(),
        depth=pair[..., 1].copy(),
        d_max=u[lay.section("STATE")].reshape(g, _N_REGION).copy(),
        channel=dict(zip(CHANNELS, u[lay.section("OUT_CHANNEL")].tolist(), strict=True)),
        vehicle_region=dict(
            zip(CONTACT_REGIONS, u[lay.section("OUT_VREGION")].tolist(), strict=True)
        ),
        head_contact=bool(h[0] > 0.5),
        head_contact_time=float(h[1]) if h[1] >= 0.0 else float("nan"),
        head_contact_region=CONTACT_REGIONS[reg] if reg >= 0 else "",
        head_contact_point=h[3:5].copy() if h[1] >= 0.0 else np.full(2, np.nan),
    )


@contextlib.contextmanager
def install_callback() -> Iterator[None]:
    """Install the compiled contact as ``mjcb_control``; restore the previous one on exit."""
    from .build import load_library

    fn = load_library().pedsafe_contact_control
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(fn)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(previous)


def _parse_geoms(geoms) -> tuple[tuple[str, ...], np.ndarray]:
    if isinstance(geoms, str | bytes) or not isinstance(geoms, Sequence) or not len(geoms):
        raise InputError("geoms", geoms, "a non-empty sequence of ContactGeom or (name, region)")
    names, chans = [], []
    for g in geoms:
        if hasattr(g, "name") and hasattr(g, "region"):
            name, region = g.name, g.region
            shape = getattr(g, "shape", None)
            if shape is not None and shape not in SHAPES:
                raise InputError(f"geom {name} shape", shape, "one of: " + ", ".join(SHAPES))
        elif isinstance(g, tuple | list) and len(g) == 2:
            name, region = g
        else:
            raise InputError("geoms item", g, "a ContactGeom or a (name, region) pair")
        if region not in CHANNELS and region != "":
            raise InputError(
                f"geom {name} region", region, "one of: " + ", ".join(CHANNELS) + ", ''"
            )
        if name in names:
            raise InputError("geoms", name, "each geom listed once")
        names.append(str(name))
        chans.append(CHANNELS.index(region) if region else -1)
    return tuple(names), np.array(chans, dtype=int)


#: Slope of the bevel that ends a face past a concave junction (depth lost per metre beyond the
#: face end), -. Labelled default (the seed's profile has a sharp or filleted junction and no
#: structure beneath it): 1.0, a 45 deg bevel. 0 would be a full half-plane (a body 30 mm deep
#: in the windscreen would then also be in the bonnet up to 0.03 / tan(12 deg) = 0.14 m above
#: the baseline junction, i.e. loaded twice over a wide band); infinity is the old cut at the
#: face end, which made the depth jump (docs/equations/contact.md C2).
CONCAVE_BEVEL_SLOPE = 1.0
#: Depth removed by the bevel at the end of a face's extension, m (:func:`concave_extensions`):
#: the extension is ``CONCAVE_EXTENSION_DEPTH / CONCAVE_BEVEL_SLOPE`` long (capped by the
#: neighbouring face), so only a body more than this deep in the extended half-plane still
#: sees a cut. Labelled default: the windscreen support deflection
#: (``stiffness.WINDSCREEN_SUPPORT_DEFLECTION``, 0.1 m), beyond the bottoming of every baseline
#: region (bonnet zone III from 62 mm).
CONCAVE_EXTENSION_DEPTH = WINDSCREEN_SUPPORT_DEFLECTION

#: Package data file of the default soft-tissue table (provenance: ``soft_tissue.md``).
TISSUE_TABLE_FILE = "soft_tissue.csv"


@functools.lru_cache(maxsize=1)
def _tissue_rows() -> tuple[tuple[str, SoftTissue], ...]:
    text = resources.files("pedsafe.data").joinpath(TISSUE_TABLE_FILE).read_text(encoding="utf-8")
    rows = []
    for r in csv.DictReader(text.splitlines()):
        tissue = SoftTissue(float(r["thickness_m"]), float(r["modulus_pa"]), r["body_part"],
                            r["source"])  # fmt: skip
        rows.append((r["pattern"], tissue))
    return tuple(rows)


def tissue_table() -> tuple[tuple[str, SoftTissue], ...]:
    """The default soft-tissue table: ``(geom-name pattern, SoftTissue)`` rows, in match order.

    Read from ``pedsafe/data/soft_tissue.csv`` (sources in ``soft_tissue.md``); the first row
    whose ``fnmatch`` pattern matches a geom name gives that geom's layer.
    """
    return _tissue_rows()


def tissue_for(geom_name: str) -> SoftTissue | None:
    """The default layer of a geom name (:func:`tissue_table`), ``None`` (rigid) if no row."""
    if not isinstance(geom_name, str):
        raise InputError("geom_name", geom_name, "a geom name (str)")
    for pattern, tissue in _tissue_rows():
        if fnmatch.fnmatchcase(geom_name, pattern):
            return tissue
    return None


def _resolve_tissue(tissue, names) -> tuple[SoftTissue | None, ...]:
    if tissue is None:
        return tuple(None for _ in names)
    if isinstance(tissue, str):
        if tissue != "default":
            raise InputError("tissue", tissue, "'default', None or a mapping name -> SoftTissue")
        return tuple(tissue_for(n) for n in names)
    if not isinstance(tissue, Mapping):
        raise InputError("tissue", type(tissue).__name__, "'default', None or a mapping")
    for k, t in tissue.items():
        if k not in names:
            raise InputError("tissue key", k, "the name of a listed geom")
        if t is not None and not isinstance(t, SoftTissue):
            raise InputError(f"tissue[{k}]", type(t).__name__, "a SoftTissue or None")
    return tuple(tissue.get(n) for n in names)


def concave_extensions(prof: Profile) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Valid range ``[s_lo, s_hi]`` and bevel-free range ``[b_lo, b_hi]`` of each face, m.

    A face is valid over itself, ``[0, L]``, except at an end where it meets the next face at a
    concave fillet (positive sweep; the bonnet/windscreen junction): there it extends past the
    end, as its half-plane less a bevel (depth minus ``CONCAVE_BEVEL_SLOPE`` x the distance
    beyond the end), by ``E = min(L_neighbour, CONCAVE_EXTENSION_DEPTH / CONCAVE_BEVEL_SLOPE)``
    (0.1 m for the baseline). The bevel starts at the corner apex, where the two face lines
    meet, ``R tan(sweep / 2)`` past the fillet's tangent point; the concave fillet itself is
    not used (the contact skips it), so the valley is the sharp corner of the two faces, at
    most ``R (1 / cos(sweep / 2) - 1)`` (0.27 mm for the baseline) deeper than the fillet.
    In a concave corner the vehicle material is the union of the material behind the two
    faces, so a body sliding through the corner keeps a continuous depth in each region; the
    old cut at ``s = L`` made a body deep in one face suddenly deep in the other
    (docs/equations/contact.md C2). Arc ``k`` joins the end of face ``k - 1`` to the start of
    face ``k`` (:func:`pedsafe.vehicle.profile`).

    Returns
    -------
    s_lo, s_hi, b_lo, b_hi : ndarray, (nseg,)
        m, along each face from its start point.
    """
    nseg = len(prof.seg_a)
    vec = prof.seg_b - prof.seg_a
    length = np.hypot(vec[:, 0], vec[:, 1])
    s_lo, s_hi = np.zeros(nseg), length.copy()
    b_lo, b_hi = np.zeros(nseg), length.copy()
    for k in range(len(prof.radii)):
        if not _concave_junction(prof, k):
            continue
        before, after = (k - 1) % nseg, k % nseg
        apex = prof.radii[k] * np.tan(0.5 * prof.arc_sweep[k])
        reach = apex + CONCAVE_EXTENSION_DEPTH / CONCAVE_BEVEL_SLOPE
        s_hi[before] = length[before] + min(length[after], reach)
        s_lo[after] = -min(length[before], reach)
        b_hi[before] = length[before] + apex
        b_lo[after] = -apex
    return s_lo, s_hi, b_lo, b_hi


def _concave_junction(prof: Profile, k: int) -> bool:
    """Whether arc k is a concave fillet between two contact regions (contact.c: the same)."""
    return bool(
        prof.radii[k] > 0.0 and prof.arc_sweep[k] > 0.0
        and prof.arc_region_in[k] != BODY_REGION and prof.arc_region_out[k] != BODY_REGION
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# numpy reference (the C callback, contact.c, implements the same steps in the same order)
# ---------------------------------------------------------------------------------------------


def _world_normal(nv: np.ndarray) -> np.ndarray:
    """Vehicle-frame (x rearward, z up) normal (..., 2) -> world (..., 3)."""
    return np.stack([-nv[..., 0], np.zeros_like(nv[..., 0]), nv[..., 1]], -1)


def _support(M, hl, e, n):
    """Support height along n and its gradient (the support point relative to the centre)."""
    Mn = np.einsum("...ij,...j->...i", M, n)
    q = np.sqrt(np.einsum("...i,...i->...", n, Mn))
    en = np.einsum("...i,...i->...", e, n)
    h = q + hl * np.abs(en)
    grad = Mn / q[..., None] + (hl * np.sign(en))[..., None] * e
    return h, grad


def _reference(contact: VehicleContact, model, data, ids, shapes, state):  # noqa: C901
    p = contact.profile
    v, t = contact.speed_mps, float(data.time)
    xf = contact.front_x0 + v * t
    G = len(ids)
    c = data.geom_xpos[ids].copy()  # (G, 3)
    R = data.geom_xmat[ids].reshape(G, 3, 3).copy()
    size = model.geom_size[ids].copy()
    cap, ell = shapes == 1, shapes == 2
    r = size[:, 0]
    hl = np.where(cap, size[:, 1], 0.0)
    e = R[:, :, 2]  # capsule axis = local z
    M = np.where(
        ell[:, None, None],
        np.einsum("gij,gj,gkj->gik", R, size**2, R),
        (r**2)[:, None, None] * np.eye(3),
    )
    cv = np.stack([xf - c[:, 0], c[:, 2]], -1)  # centre in the vehicle frame (x, z)
    # bounding radius (no point of the body is farther from its centre); bodies wholly beyond a
    # side, and (below) primitives the body cannot reach, are culled -- exactly, as in contact.c
    rb = np.where(ell, size.max(axis=1), r + hl)
    beside = np.abs(c[:, 1] - contact.y_centre) >= contact.half_width + rb

    cand = []  # (depth, region(G,), n_w (G,3), p_star (G,3), h (G,))

    # segments
    for k in range(len(p.seg_a)):
        if p.seg_region[k] == BODY_REGION:
            continue
        a, b = p.seg_a[k], p.seg_b[k]
        L = float(np.hypot(*(b - a)))
        u = (b - a) / L
        nv = np.array([-u[1], u[0]])
        s_lo, s_hi = contact.seg_s_lo[k], contact.seg_s_hi[k]  # concave ends extend
        b_lo, b_hi = contact.seg_b_lo[k], contact.seg_b_hi[k]  # ... with a bevel beyond
        near = (
            ((cv - a) @ nv < rb) & ((cv - a) @ u >= s_lo - rb) & ((cv - a) @ u <= s_hi + rb)
            & ~beside
        )  # fmt: skip
        nw = np.broadcast_to(_world_normal(nv), (G, 3))
        h, grad = _support(M, hl, e, nw)
        # ellipsoid: the support point, valid if it lies over the (bevelled, extended) face
        ps_e = c - grad
        s = (np.stack([xf - ps_e[:, 0], ps_e[:, 2]], -1) - a) @ u
        depth_e = h - (cv - a) @ nv - _bevel(s, b_lo, b_hi)
        ok_e = (s >= s_lo) & (s <= s_hi)
        # swept spheres (sphere, capsule): the deepest axis point among those over the face
        ev = np.stack([-e[:, 0], e[:, 2]], -1) * hl[:, None]
        s0, s1 = (cv - a) @ u, ev @ u
        h0, h1 = (cv - a) @ nv, ev @ nv
        big = np.abs(s1) > _TINY_LENGTH
        s1b = np.where(big, s1, 1.0)
        ta, tb = (s_lo - s0) / s1b, (s_hi - s0) / s1b
        lo = np.where(big, np.maximum(np.minimum(ta, tb), -1.0), -1.0)
        hi = np.where(big, np.minimum(np.maximum(ta, tb), 1.0), 1.0)
        ok_s = np.where(big, lo <= hi, (s0 >= s_lo) & (s0 <= s_hi))
        ts = np.where(h1 > 0.0, lo, np.where(h1 < 0.0, hi, 0.5 * (lo + hi)))
        # past a concave end the depth tapers (bevel): concave piecewise linear in t, so its
        # maximum is at ts (no taper), an end of the range, or a kink (s = b_lo or s = b_hi)
        t0 = np.where(big, np.clip((b_lo - s0) / s1b, lo, hi), ts)
        t_l = np.where(big, np.clip((b_hi - s0) / s1b, lo, hi), ts)
        tc = np.stack([ts, lo, hi, t0, t_l], 0)  # order = tie-break order (first max), as C
        dc = r - (h0 + tc * h1) - _bevel(s0 + tc * s1, b_lo, b_hi)
        j = np.argmax(dc, axis=0)
        ts = tc[j, np.arange(G)]
        depth_s = dc[j, np.arange(G)]
        ps_s = c + (ts * hl)[:, None] * e - r[:, None] * nw
        depth = np.where(ell, depth_e, depth_s)
        ps = np.where(ell[:, None], ps_e, ps_s)
        ok = np.where(ell, ok_e, ok_s) & near
        cand.append((np.where(ok, depth, -np.inf), np.full(G, p.seg_region[k]), nw, ps, h))

    # fillets
    for k in range(len(p.radii)):
        Rk = p.radii[k]
        if Rk <= 0.0 or (p.arc_region_in[k] == BODY_REGION and p.arc_region_out[k] == BODY_REGION):
            continue
        if _concave_junction(p, k):  # replaced by the sharp corner of the extended faces
            continue
        C = p.arc_center[k]
        sk = 1.0 if p.arc_sweep[k] > 0.0 else -1.0  # +1 concave, -1 convex
        phi = abs(p.arc_sweep[k])
        dc = np.hypot(cv[:, 0] - C[0], cv[:, 1] - C[1])
        near = (dc < Rk + rb if sk < 0.0 else dc + rb > Rk) & ~beside
        # swept-sphere bodies (sphere, capsule): exact closest/farthest axis point
        qm = c - hl[:, None] * e
        qp = c + hl[:, None] * e
        Qm = np.stack([xf - qm[:, 0], qm[:, 2]], -1)
        Qp = np.stack([xf - qp[:, 0], qp[:, 2]], -1)
        if sk < 0.0:
            D = Qp - Qm
            dd = np.einsum("gi,gi->g", D, D)
            tt = np.where(
                dd > _TINY_LENGTH2,
                np.clip(np.einsum("gi,gi->g", C - Qm, D) / np.where(dd > 0, dd, 1.0), 0.0, 1.0),
                0.5,
            )
            qs = qm + tt[:, None] * (qp - qm)
        else:
            far = np.linalg.norm(Qp - C, axis=1) > np.linalg.norm(Qm - C, axis=1)
            qs = np.where(far[:, None], qp, qm)
        Qs = np.stack([xf - qs[:, 0], qs[:, 2]], -1)
        delta = Qs - C
        dist = np.linalg.norm(delta, axis=1)
        radial = delta / np.where(dist > 0, dist, 1.0)[:, None]
        nv_s = -sk * radial
        depth_s = sk * dist + r + (-sk) * Rk  # convex: R + r - dist; concave: dist + r - R
        ps_s = qs - r[:, None] * _world_normal(nv_s)
        # ellipsoids
        d0 = cv - C
        dist0 = np.linalg.norm(d0, axis=1)
        theta = np.arctan2(d0[:, 1], d0[:, 0])
        if sk < 0.0:
            for _ in range(NEWTON_ITERATIONS):
                cs, sn = np.cos(theta), np.sin(theta)
                n = np.stack([-cs, np.zeros(G), sn], -1)
                n1 = np.stack([sn, np.zeros(G), cs], -1)
                Mn = np.einsum("gij,gj->gi", M, n)
                hh = np.sqrt(np.einsum("gi,gi->g", n, Mn))
                h1 = np.einsum("gi,gi->g", n1, Mn) / hh
                h2 = (np.einsum("gi,gij,gj->g", n1, M, n1) - hh * hh - h1 * h1) / hh
                D1 = h1 - (-sn * d0[:, 0] + cs * d0[:, 1])
                D2 = h2 + (cs * d0[:, 0] + sn * d0[:, 1])
                step = np.clip(D1 / np.where(D2 > 0, D2, 1.0), -_MAX_NEWTON_STEP, _MAX_NEWTON_STEP)
                theta = np.where(D2 > 0, theta - step, theta)
            rad_e = np.stack([np.cos(theta), np.sin(theta)], -1)
        else:
            rad_e = d0 / np.where(dist0 > 0, dist0, 1.0)[:, None]
        nv_e = -sk * rad_e
        nw_e = _world_normal(nv_e)
        h_e, grad_e = _support(M, hl, e, nw_e)
        depth_e = np.where(sk < 0.0, Rk + h_e - np.einsum("gi,gi->g", nv_e, d0), dist0 + h_e - Rk)
        ps_e = c - grad_e
        # pick by shape
        radial = np.where(ell[:, None], rad_e, radial)
        nv = -sk * radial
        nw = _world_normal(nv)
        depth = np.where(ell, depth_e, depth_s)
        ps = np.where(ell[:, None], ps_e, ps_s)
        h, _ = _support(M, hl, e, nw)
        ang = np.arctan2(radial[:, 1], radial[:, 0])
        uu = sk * _wrap(ang - p.arc_start[k])
        ok = (uu >= 0.0) & (uu <= phi)
        reg = np.where(uu <= 0.5 * phi, p.arc_region_in[k], p.arc_region_out[k])
        ok &= (reg != BODY_REGION) & near
        cand.append((np.where(ok, depth, -np.inf), reg, nw, ps, h))

    depth = np.stack([x[0] for x in cand], 1)  # (G, P)
    creg = np.stack([x[1] for x in cand], 1)
    cn = np.stack([x[2] for x in cand], 1)
    cps = np.stack([x[3] for x in cand], 1)
    ch = np.stack([x[4] for x in cand], 1)
    # body not through the face; rounded side edges
    depth = np.where(depth < 2.0 * ch, depth, -np.inf)
    W, rs = contact.half_width, contact.side_radius
    ey = np.abs(cps[..., 1] - contact.y_centre) - (W - rs)
    recess = np.where(ey <= 0.0, 0.0, rs - np.sqrt(np.clip(rs * rs - ey * ey, 0.0, None)))
    depth = np.where(ey < rs, depth - recess, -np.inf)
    depth = np.where(depth > 0.0, depth, -np.inf)

    fn_out = np.zeros((G, _N_REGION))
    depth_out = np.zeros((G, _N_REGION))
    d_max = state.copy()
    force = np.zeros((G, 3))
    torque = np.zeros((G, 3))
    vreg = np.zeros((_N_REGION, 3))
    gb = model.geom_bodyid[ids]
    xipos = data.xipos[gb]
    root = model.body_rootid[gb]
    w_ang = data.cvel[gb, :3]
    v_lin = data.cvel[gb, 3:]
    com = data.subtree_com[root]
    rows = np.arange(G)
    tissue_k, tissue_b = contact.tissue_parameters
    head_depth = np.full(G, -np.inf)
    head_reg = np.full(G, -1)
    head_pt = np.zeros((G, 2))
    for rg in range(_N_REGION):
        dr = np.where(creg == rg, depth, -np.inf)
        best = np.argmax(dr, axis=1)
        d = dr[rows, best]
        on = np.isfinite(d)
        if not on.any():
            continue
        idx = np.flatnonzero(on)
        d = d[idx]
        n = cn[idx, best[idx]]
        ps = cps[idx, best[idx]]
        area = np.zeros(len(idx))
        for code in range(len(SHAPES)):  # the vehicle module's patch areas
            m = shapes[idx] == code
            if not m.any():
                continue
            gi = idx[m]
            if code == 0:
                area[m] = sphere_patch_area(r[gi], d[m])
            elif code == 1:
                area[m] = capsule_patch_area(r[gi], hl[gi], e[gi], n[m], d[m])
            else:
                area[m] = ellipsoid_patch_area(size[gi], R[gi], n[m], d[m])
        f_n, dm = contact.law.normal_force(
            np.full(len(idx), rg), d, d_max[idx, rg], area, tissue_k[idx], tissue_b[idx]
        )
        d_max[idx, rg] = dm
        pc = ps + d[:, None] * n  # contact point on the (receded) surface
        vel = v_lin[idx] + np.cross(w_ang[idx], pc - com[idx])
        vel[:, 0] -= v
        vt = vel - np.einsum("gi,gi->g", vel, n)[:, None] * n
        ft = friction_force(
            f_n, vt, contact.law.friction_coefficient, contact.law.friction_smoothing_speed
        )
        f = f_n[:, None] * n + ft
        force[idx] += f
        torque[idx] += np.cross(pc - xipos[idx], f)
        vreg[rg] += f.sum(0)
        fn_out[idx, rg] = f_n
        depth_out[idx, rg] = d
        deeper = d > head_depth[idx]
        head_depth[idx[deeper]] = d[deeper]
        head_reg[idx[deeper]] = rg
        head_pt[idx[deeper]] = np.stack([xf - pc[deeper, 0], pc[deeper, 2]], -1)
    chan = np.zeros((len(CHANNELS), 3))
    valid = contact.geom_channels >= 0
    np.add.at(chan, contact.geom_channels[valid], force[valid])
    is_head = np.isin(contact.geom_channels, [CHANNELS.index(h) for h in HEAD_CHANNELS])
    head_hits = is_head & np.isfinite(head_depth)
    head_now = bool(head_hits.any())
    if head_now:
        j = int(np.argmax(np.where(head_hits, head_depth, -np.inf)))
        head_region, head_point = int(head_reg[j]), head_pt[j]
    else:
        head_region, head_point = -1, np.zeros(2)
    return {
        "force": force,
        "torque": torque,
        "fn": fn_out,
        "depth": depth_out,
        "d_max": d_max,
        "channel": np.linalg.norm(chan, axis=1),
        "vregion": np.linalg.norm(vreg, axis=1),
        "head_now": head_now,
        "head_region": head_region,
        "head_point": head_point,
    }


#: Projected half length below which a capsule axis is treated as parallel to a face (m).
_TINY_LENGTH = 1e-12
#: Squared projected length below which a capsule axis is treated as a point (m^2): the axis
#: is then along y, and its middle is taken.
_TINY_LENGTH2 = 1e-24


def _bevel(s, b_lo, b_hi):
    """Depth lost outside a face's bevel-free range, m: ``CONCAVE_BEVEL_SLOPE`` x distance.

    Zero over ``[b_lo, b_hi]`` (the face, or up to the apex of a concave corner); only the
    extended (concave) end of a face is ever evaluated beyond it.
    """
    return CONCAVE_BEVEL_SLOPE * (np.maximum(s - b_hi, 0.0) + np.maximum(b_lo - s, 0.0))


def _wrap(a):
    """Wrap angles to (-pi, pi] (as pedsafe.vehicle.profile)."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)
