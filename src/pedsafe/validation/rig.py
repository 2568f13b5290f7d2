"""Pendulum-impactor rig: a rigid impactor striking the free pedsafe pedestrian.

The cadaver pendulum tests of seed chapter 6 (Kroell 1971 frontal thorax, Viano 1989 lateral
thorax / abdomen / pelvis, ISO/TR 9790 shoulder, head drop-less impacts ...) strike a suspended
or unrestrained subject with a rigid impactor of known mass and face and measure the impactor
force as its mass times its deceleration. :func:`impact_test` reproduces that in MuJoCo:

* the pedestrian (:func:`pedsafe.pedestrian.build`) is **free** (its pelvis free joint, no
  ground) and gravity is off by default: over the 30-100 ms of the impact a suspended or
  unrestrained cadaver is in free flight to first order (gravity changes its velocity by
  0.3-1 m/s... over 100 ms only vertically, perpendicular to a horizontal blow). This is the
  documented stand-in for the tests' suspension; the arms hang in the pedsafe stance but are
  not struck unless their geoms are listed (the tests raised the arms out of the path);
* the impactor is a rigid body on a **slide joint** along the impact direction (no gravity on
  it: gravity compensation when ``gravity=True``) started at ``speed_mps``, its face 1 mm
  (:data:`START_GAP_M`) from the first listed geom along the impact line;
* contact (default ``contact="tissue"``) goes **through the struck geom's soft-tissue
  layer**, the layer the vehicle contact uses (:class:`pedsafe.vehicle.stiffness.SoftTissue`,
  the per-geom rows of ``pedsafe/data/soft_tissue.csv`` via
  :func:`pedsafe.impact.contact.tissue_for`): a penalty contact computed here each step
  (:func:`tissue_contact`). For each listed geom, ``x = -dist`` (MuJoCo ``mj_geomDistance``,
  the penetration of the geom into the rigid impactor: a disc is a flat face bounded by its
  radius, a bar a cylinder, a sphere a sphere), ``F = p(x) A(x)`` with
  ``p(x) = (E/T) x / (1 - x/T)`` (continued along its tangent beyond ``0.9 T``,
  :data:`BONE_MARGIN`) and ``A(x)`` the geom's patch area (the vehicle module's
  ``ellipsoid_patch_area`` / ``capsule_patch_area`` / ``sphere_patch_area``) bounded by the
  impactor's own cut; along the separating direction (the face normal on the face), at the
  geom's deepest point (``data.xfrc_applied`` on its body, force and moment about its centre
  of mass), equal and opposite on the impactor slide (``qfrc_applied``); frictionless and
  elastic. The impactor touches only the listed geoms (its contype and conaffinity are 0).
  The force starts from zero at first touch (no contact time constant);
* ``contact="native"`` is the rigid-contact alternative: native MuJoCo contact
  through explicit pairs impactor <-> each listed geom, with the stated
  :data:`CONTACT_SOLREF` / :data:`CONTACT_SOLIMP` (a 1 ms time constant, so the first-contact
  force is set by the plate masses and that constant); frictionless by default (smooth
  impactor faces, Viano et al. 1989: "a smooth, flat ... disc").

Measured as the tests did: force = impactor mass x deceleration along the direction (averaged
over each record interval from the velocity change, so its time integral is exactly the momentum
the impactor lost), plus the contact force on the impactor; deflection = impactor displacement
minus the displacement, along the direction, of a named body point (spine, L2, ...).

Units: SI throughout (m, s, kg, N). Time 0 of the record is the first contact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import mujoco
import numpy as np

from ..errors import InputError
from ..impact.contact import tissue_for
from ..pedestrian import DEFAULT_STANCE, FIFTY_MALE, Anthropometry, Stance, build
from ..vehicle.stiffness import (
    SoftTissue,
    capsule_patch_area,
    ellipsoid_patch_area,
    sphere_patch_area,
)

__all__ = [
    "SHAPES",
    "CONTACTS",
    "TissueContact",
    "tissue_contact",
    "rig_pressure",
    "BONE_MARGIN",
    "START_GAP_M",
    "CONTACT_SOLREF",
    "CONTACT_SOLIMP",
    "FACE_HALF_THICKNESS_M",
    "PendulumImpactor",
    "PendulumRecord",
    "strike",
    "impact_test",
]

#: Impactor face shapes: ``disc`` (flat cylinder face, axis along the blow), ``bar`` (cylinder,
#: axis horizontal across the blow), ``sphere`` (rig checks, e.g. momentum conservation).
SHAPES = ("disc", "bar", "sphere")
#: Impactor-pedestrian contact models: ``tissue`` (default: the penalty contact through the
#: struck geom's soft-tissue layer, :func:`tissue_contact`) and ``native`` (MuJoCo contact
#: pairs with :data:`CONTACT_SOLREF` / :data:`CONTACT_SOLIMP`, rigid contact
#: with a contact time constant).
CONTACTS = ("tissue", "native")
#: Initial clearance between the impactor face and the first listed geom [m] (labelled: small
#: against the deflections, 0.23 ms of flight at 4.3 m/s).
START_GAP_M = 1e-3
#: Contact-pair solref (time constant [s], damping ratio). Labelled default: a stiff, critically
#: damped contact, so the measured compliance is the pedestrian's (rib/abdomen plate springs,
#: joints), not the contact's. MuJoCo native contact is mass-normalized (pitfall 7 of
#: shared/research/mujoco-feasibility.md): no N/m value can be stated; 1 ms is 10 steps of the
#: default 0.1 ms step (MuJoCo clamps it at >= 2 steps).
CONTACT_SOLREF = (1e-3, 1.0)
#: Contact-pair solimp (d0, dmax, width [m], midpoint, power): MuJoCo's defaults
#: (0.9, 0.95, 0.001, 0.5, 2) - documented defaults of ``geom/solimp``.
CONTACT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
#: Half thickness of the disc impactor geom behind its face [m] (geometry only; the mass is
#: the impactor's). Labelled.
FACE_HALF_THICKNESS_M = 0.02
#: Upper bound on the impactor mass and speed accepted (kg, m/s): sanity limits, labelled.
_MAX_MASS_KG, _MAX_SPEED_MPS = 2000.0, 30.0
_IMPACTOR = "impactor"
_VERTICAL = np.array([0.0, 0.0, 1.0])
#: Search distance of the per-step geom-distance query [m]: pairs farther apart than this are
#: skipped early (only the sign of the distance matters; any value > 0 gives the same result).
_DISTMAX_M = 1e-2
#: Gauss-Legendre points of the tissue elastic-energy integral (energy check only; the
#: integrand p(s) A(s) is smooth below the bottoming depth).
_ENERGY_POINTS = 24
#: Bone-contact margin of the tissue law in the rig (labelled numerical stand-in): beyond the
#: compression ``(1 - BONE_MARGIN) T`` the layer's pressure continues along its tangent,
#: ``p_t(x_b) + p_t'(x_b) (x - x_b)`` with ``p_t'(x_b) = (E / T) / BONE_MARGIN^2`` (100 E/T),
#: instead of its pole at ``T``. The pole stands for the rigid bone behind the flesh; against a
#: rigid impactor nothing else yields, and the stored energy of the hyperbola diverges only
#: logarithmically, so a blow of more than a few joules (head 6 mm scalp: ~2 J to x = T/2)
#: would need x within 1e-12 m of T and forces of 1e14 N, beyond any time step. The tangent
#: keeps the law C1 (no force jump) and elastic; it binds only when a blow bottoms out the
#: layer, and the report says which modes it does (docs/validation/thorax.md, trunk.md).
BONE_MARGIN = 0.1
#: Pedestrian geom types the tissue contact can cut (their patch-area functions exist).
_TISSUE_GEOMS = {
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
}


@dataclass(frozen=True)
class PendulumImpactor:
    """A rigid pendulum impactor.

    Parameters
    ----------
    mass_kg : float
        Impactor (moving) mass [kg].
    shape : str
        ``"disc"`` (flat circular face, its axis along the blow), ``"bar"`` (a cylinder lying
        with its axis horizontal and across the blow) or ``"sphere"``.
    diameter_m : float
        Face / bar / sphere diameter [m].
    length_m : float, optional
        Bar length [m] (``bar`` only; must be 0 otherwise).
    edge_radius_m : float, optional
        Edge rounding of a disc face [m], 0 <= r < diameter/2. Recorded, **not modelled**: the
        MuJoCo cylinder has a sharp edge (it matters only when the edge, not the face, strikes).
    """

    mass_kg: float
    shape: str
    diameter_m: float
    length_m: float = 0.0
    edge_radius_m: float = 0.0

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise InputError("shape", self.shape, f"one of {SHAPES}")
        _positive("mass_kg", self.mass_kg, _MAX_MASS_KG)
        _positive("diameter_m", self.diameter_m, 2.0)
        if self.shape == "bar":
            _positive("length_m", self.length_m, 3.0)
        elif self.length_m != 0.0:
            raise InputError("length_m", self.length_m, "0 unless shape is 'bar'")
        r = self.edge_radius_m
        if (not isinstance(r, (int, float)) or not math.isfinite(r)
                or not 0.0 <= r < 0.5 * self.diameter_m):
            raise InputError("edge_radius_m", r, "a finite value in [0, diameter_m / 2)")

    @property
    def radius_m(self) -> float:
        """Half the diameter [m]."""
        return 0.5 * self.diameter_m


@dataclass(frozen=True, eq=False)
class PendulumRecord:
    """Time histories of one pendulum test (SI, time 0 = first contact).

    Attributes
    ----------
    time : numpy.ndarray
        Time [s] from the first contact (negative before it).
    force : numpy.ndarray
        Impactor force [N] = impactor mass x deceleration along the direction, averaged over
        each record interval (positive when the impactor is slowed).
    contact_force : numpy.ndarray
        Contact force on the impactor against the direction [N]: the summed normal force of its
        native contacts at each record instant, or (tissue contact) the summed tissue force
        along the direction that acted over the step ending there.
    displacement : numpy.ndarray
        Impactor displacement along the direction since the first contact [m].
    velocity : numpy.ndarray
        Impactor speed along the direction [m/s].
    deflection : numpy.ndarray
        ``displacement`` minus the displacement of the deflection point along the direction
        since the first contact [m] (``displacement`` itself when no deflection body is named).
    body_momentum : numpy.ndarray
        Pedestrian linear momentum along the direction [N s].
    trajectories : Mapping[str, numpy.ndarray]
        Requested body name -> world position of its origin, shape (n, 3) [m].
    impactor_mass_kg, pedestrian_mass_kg : float
    direction : numpy.ndarray
        Unit impact direction (world).
    contact_time_s : float or None
        Simulation time of the first contact [s] (None: no contact).
    warnings : int
        Number of MuJoCo warnings raised during the run (all kinds).
    status : str
        ``"ok"`` or ``"failed"``.
    reason : str
        Why it failed (empty when ok).
    notes : tuple of str
    energy : numpy.ndarray or None
        MuJoCo's kinetic + potential energy of the whole model (impactor, pedestrian and its
        joint springs) [J] (``energy=True`` runs only).
    tissue_energy : numpy.ndarray or None
        Elastic energy stored in the soft-tissue layers [J] (``energy=True``, tissue contact).
    contact : str
        The contact model, ``"tissue"`` or ``"native"``.
    """

    time: np.ndarray
    force: np.ndarray
    contact_force: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    deflection: np.ndarray
    body_momentum: np.ndarray
    trajectories: Mapping[str, np.ndarray]
    impactor_mass_kg: float
    pedestrian_mass_kg: float
    direction: np.ndarray
    contact_time_s: float | None
    warnings: int
    status: str
    reason: str = ""
    notes: tuple[str, ...] = field(default=())
    energy: np.ndarray | None = None
    tissue_energy: np.ndarray | None = None
    contact: str = "tissue"

    def loading(self, x=None, y=None) -> tuple[np.ndarray, np.ndarray]:
        """Loading branch of ``y`` against ``x`` (default force vs deflection).

        Keeps the samples from the first contact up to the maximum of ``x`` where ``x`` is
        strictly increasing (a running maximum), for force-deflection comparisons.
        """
        x = self.deflection if x is None else np.asarray(x, float)
        y = self.force if y is None else np.asarray(y, float)
        sel = self.time >= 0.0
        xs, ys = x[sel], y[sel]
        if xs.size == 0:
            return xs, ys
        stop = int(np.argmax(xs)) + 1
        xs, ys = xs[:stop], ys[:stop]
        keep = np.concatenate(([True], xs[1:] > np.maximum.accumulate(xs)[:-1]))
        return xs[keep], ys[keep]


@dataclass(frozen=True, eq=False)
class TissueContact:
    """One impactor-geom tissue contact at one instant (SI).

    Attributes
    ----------
    depth : float
        Penetration ``x`` of the geom into the impactor [m] (the tissue compression).
    area : float
        Contact patch area ``A(x)`` [m^2].
    force : float
        Normal force magnitude ``p(x) A(x)`` [N], ``p`` = :func:`rig_pressure`.
    normal : numpy.ndarray
        Unit direction of the force on the pedestrian geom (world).
    point : numpy.ndarray
        Application point [m]: the geom's deepest point inside the impactor (world).
    energy : float
        Elastic energy stored in the layer, ``integral_0^x p_t(s) A(s) ds`` [J] at the current
        orientation.
    """

    depth: float
    area: float
    force: float
    normal: np.ndarray
    point: np.ndarray
    energy: float


def tissue_contact(model, data, impactor_geom: int, geom: int, impactor: PendulumImpactor,
                   tissue: SoftTissue, *, energy: bool = True) -> TissueContact | None:
    """Soft-tissue penalty contact between the rigid impactor and one pedestrian geom.

    ``x = -dist`` with ``dist`` the signed distance of the two geoms (MuJoCo
    ``mj_geomDistance``, its penetration depth when negative); the force on the geom is
    ``F = p(x) A(x)`` along the separating direction (the disc's face normal when the face,
    not its edge, is struck), applied at the geom's deepest point inside the impactor, and
    equal and opposite on the impactor; frictionless. ``p`` is the layer's pressure
    (:meth:`pedsafe.vehicle.stiffness.SoftTissue.pressure`, continued along its tangent past
    ``(1 - BONE_MARGIN) T``: :func:`rig_pressure`) and
    ``A(x) = min(A_geom(x), A_imp(x))``: the geom's cross-section cut at depth ``x`` by the plane
    normal to the force (:func:`~pedsafe.vehicle.stiffness.ellipsoid_patch_area`,
    :func:`~pedsafe.vehicle.stiffness.capsule_patch_area`,
    :func:`~pedsafe.vehicle.stiffness.sphere_patch_area`, as the vehicle contact does), bounded
    by the impactor's own cut: ``pi R^2`` for a disc (the flat face), ``2 L sqrt(2 R x - x^2)``
    for a bar of length ``L``, ``pi (2 R x - x^2)`` for a sphere.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        Kinematics (``geom_xpos``, ``geom_xmat``) must be current.
    impactor_geom, geom : int
        Geom ids of the impactor and the pedestrian geom (sphere, ellipsoid or capsule).
    impactor : PendulumImpactor
    tissue : SoftTissue
        The geom's layer.
    energy : bool
        Integrate the stored elastic energy (``nan`` when False).

    Returns
    -------
    TissueContact or None
        None when the geoms do not overlap.
    """
    fromto = np.zeros(6)
    dist = mujoco.mj_geomDistance(model, data, impactor_geom, geom, _DISTMAX_M, fromto)
    if not dist < 0.0:
        return None
    x = -float(dist)
    sep = fromto[:3] - fromto[3:]  # impactor's deepest point minus the geom's: along the push
    nrm = float(np.linalg.norm(sep))
    if nrm <= 0.0:  # pragma: no cover - EPA returns the two witness points of a penetration
        return None
    n = sep / nrm
    kind = _TISSUE_GEOMS.get(int(model.geom_type[geom]))
    if kind is None:
        raise InputError("geom type", mujoco.mjtGeom(model.geom_type[geom]).name,
                         f"one of {sorted(_TISSUE_GEOMS.values())}")
    size = np.array(model.geom_size[geom], float)
    rot = np.array(data.geom_xmat[geom], float).reshape(3, 3)

    def area(depth):
        return np.minimum(_geom_patch(kind, size, rot, n, depth), _impactor_patch(impactor, depth))

    a = float(area(np.array(x)))
    force = float(rig_pressure(tissue, x)) * a
    if not energy:
        energy = math.nan
    else:  # integral of p A over [0, x], split at the bone-contact knee
        nodes, weights = np.polynomial.legendre.leggauss(_ENERGY_POINTS)
        xb = (1.0 - BONE_MARGIN) * tissue.thickness
        energy = 0.0
        for lo, hi in ((0.0, min(x, xb)), (xb, max(x, xb))):
            s = lo + 0.5 * (hi - lo) * (nodes + 1.0)
            energy += 0.5 * (hi - lo) * float(np.sum(weights * rig_pressure(tissue, s) * area(s)))
    return TissueContact(depth=x, area=a, force=force, normal=n, point=fromto[3:].copy(),
                         energy=energy)


def rig_pressure(tissue: SoftTissue, compression) -> np.ndarray:
    """Tissue pressure used by the rig [Pa]: :meth:`SoftTissue.pressure` up to the
    bone-contact knee ``x_b = (1 - BONE_MARGIN) T``, its tangent beyond (:data:`BONE_MARGIN`).

    Parameters
    ----------
    tissue : SoftTissue
    compression : array_like
        Tissue compression ``x`` [m] (``<= 0``: no load).
    """
    x = np.asarray(compression, dtype=float)
    xb = (1.0 - BONE_MARGIN) * tissue.thickness
    slope = tissue.stiffness / BONE_MARGIN**2
    return tissue.pressure(np.minimum(x, xb)) + slope * np.maximum(x - xb, 0.0)


def _geom_patch(kind, size, rot, n, depth):
    if kind == "sphere":
        return sphere_patch_area(size[0], depth)
    if kind == "ellipsoid":
        return ellipsoid_patch_area(size, rot, n, depth)
    return capsule_patch_area(size[0], size[1], rot[:, 2], n, depth)


def _impactor_patch(imp, depth):
    r = imp.radius_m
    if imp.shape == "disc":
        return np.full(np.shape(depth), math.pi * r * r)
    d = np.clip(depth, 0.0, r)
    if imp.shape == "bar":
        return 2.0 * imp.length_m * np.sqrt(2.0 * r * d - d * d)
    return sphere_patch_area(r, depth)


def strike(setup, *, anthropometry: Anthropometry = FIFTY_MALE, time_step_s: float = 1e-4,
           **options) -> PendulumRecord:
    """:func:`impact_test` of a mode set-up.

    Parameters
    ----------
    setup : ThoraxSetup or TrunkSetup
        Any object with the ``impactor``, ``speed_mps``, ``target``, ``direction``,
        ``contact_geoms``, ``duration_s``, ``deflection_body`` and ``deflection_offset_m`` of
        a test.
    anthropometry : Anthropometry, optional
    time_step_s : float, optional
        [s].
    **options
        Further :func:`impact_test` keywords; one named above replaces the set-up's.
    """
    kw = {"speed_mps": setup.speed_mps, "target": setup.target, "direction": setup.direction,
          "contact_geoms": setup.contact_geoms, "duration_s": setup.duration_s,
          "deflection_body": setup.deflection_body,
          "deflection_offset_m": setup.deflection_offset_m}
    return impact_test(setup.impactor, anthropometry=anthropometry, time_step_s=time_step_s,
                       **{**kw, **options})


def impact_test(impactor: PendulumImpactor, *, speed_mps: float, target, direction,
                contact_geoms: Sequence[str], duration_s: float,
                anthropometry: Anthropometry = FIFTY_MALE, stance: Stance = DEFAULT_STANCE,
                gravity: bool = False, deflection_body: str | None = None,
                deflection_offset_m=(0.0, 0.0, 0.0), trajectory_bodies: Sequence[str] = (),
                time_step_s: float = 1e-4, record_rate_hz: float = 10_000.0,
                contact_solref=CONTACT_SOLREF, contact_solimp=CONTACT_SOLIMP,
                friction: float = 0.0, contact: str = "tissue",
                tissue: Mapping[str, SoftTissue] | None = None,
                energy: bool = False) -> PendulumRecord:
    """Strike the free pedestrian with a pendulum impactor and record the test signals.

    Parameters
    ----------
    impactor : PendulumImpactor
    speed_mps : float
        Initial impactor speed along ``direction`` [m/s], > 0.
    target : array_like (3,) or tuple (str, array_like (3,))
        A world point [m] on the impact line, or ``(body_name, local_offset_m)``: a point fixed
        in a pedestrian body (body frame, in the built stance). The impactor axis (disc) or its
        mid-point (bar, sphere) moves along the line through this point.
    direction : array_like (3,)
        Impact direction in the world (normalized here; a bar needs a non-vertical direction).
    contact_geoms : sequence of str
        Pedestrian geoms the impactor may touch (no other contact is made by it).
    duration_s : float
        Simulated time after the first contact [s].
    anthropometry, stance
        Pedestrian build arguments.
    gravity : bool
        Gravity on the pedestrian (default False: the free-flight stand-in for a suspended
        cadaver); the impactor is gravity-compensated either way.
    deflection_body : str, optional
        Body whose point ``deflection_offset_m`` (body frame) gives the reference displacement.
    trajectory_bodies : sequence of str
        Bodies whose origin positions are recorded.
    time_step_s : float
        Integration step [s] (1e-4 default).
    record_rate_hz : float
        Record rate [Hz]; the step must divide the record interval.
    contact_solref, contact_solimp : sequence of float
        Contact-pair solver parameters (MuJoCo semantics; defaults :data:`CONTACT_SOLREF`,
        :data:`CONTACT_SOLIMP`); used by ``contact="native"`` only (validated either way).
    friction : float
        Sliding friction of the impactor contacts (0: frictionless, condim 1); ``native`` only
        (the tissue contact is frictionless and accepts 0 only).
    contact : str
        ``"tissue"`` (default; :func:`tissue_contact` through each geom's soft-tissue layer) or
        ``"native"`` (MuJoCo contact pairs).
    tissue : Mapping[str, SoftTissue], optional
        Per-geom layers overriding the default table
        (:func:`pedsafe.impact.contact.tissue_for`); ``tissue`` contact only.
    energy : bool
        Record the mechanical energy (``PendulumRecord.energy``, ``tissue_energy``; slower).

    Returns
    -------
    PendulumRecord
        ``status="failed"`` (with the reason) on a non-finite state, a MuJoCo warning or no
        contact; never raises on a numerical failure.

    Raises
    ------
    InputError
        On a bad argument (unknown geom or body, non-positive speed or duration, ...).
    """
    if not isinstance(impactor, PendulumImpactor):
        raise InputError("impactor", type(impactor).__name__, "a PendulumImpactor")
    _positive("speed_mps", speed_mps, _MAX_SPEED_MPS)
    _positive("duration_s", duration_s, 10.0)
    _positive("time_step_s", time_step_s, 1e-2)
    _positive("record_rate_hz", record_rate_hz, 1e6)
    ratio = 1.0 / (record_rate_hz * time_step_s)
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise InputError("record_rate_hz", record_rate_hz,
                         "a rate whose interval is a whole number of time steps")
    e = _unit("direction", direction)
    if not isinstance(gravity, bool):
        raise InputError("gravity", gravity, "True or False")
    if not (isinstance(friction, (int, float)) and math.isfinite(friction) and friction >= 0):
        raise InputError("friction", friction, "a finite value >= 0")
    if contact not in CONTACTS:
        raise InputError("contact", contact, f"one of {CONTACTS}")
    if contact == "tissue" and friction != 0:
        raise InputError("friction", friction, "0 with contact='tissue' (frictionless)")
    solref = _vector("contact_solref", contact_solref, 2)
    solimp = _vector("contact_solimp", contact_solimp, 5)
    if solref[0] < 2.0 * time_step_s and solref[0] > 0:
        raise InputError("contact_solref", tuple(solref),
                         f"a time constant >= 2 time steps ({2 * time_step_s} s)")
    if isinstance(contact_geoms, str) or not len(contact_geoms):
        raise InputError("contact_geoms", contact_geoms, "a non-empty sequence of geom names")
    offset = _vector("deflection_offset_m", deflection_offset_m, 3)
    if impactor.shape == "bar" and abs(float(e @ _VERTICAL)) > 0.99:
        raise InputError("direction", tuple(e), "a non-vertical direction for a bar impactor")

    spec = mujoco.MjSpec()
    spec.option.timestep = float(time_step_s)
    spec.option.gravity = (0.0, 0.0, -9.80665) if gravity else (0.0, 0.0, 0.0)
    spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    ped = build(spec, anthropometry, stance)
    geom_names = set()
    for b in spec.bodies:
        for g in b.geoms:
            geom_names.add(g.name)
    for g in contact_geoms:
        if g not in geom_names:
            raise InputError("contact_geoms", g, "names of geoms of the pedsafe pedestrian")
    layers = _layers(contact, tissue, list(contact_geoms))
    for b in ([deflection_body] if deflection_body is not None else []) + list(trajectory_bodies):
        if b not in ped.bodies:
            raise InputError("body", b, "a body of the pedsafe pedestrian")
    target_body, target_offset = _parse_target(target, ped.bodies)

    # the impactor: body frame z along the blow, slide joint along z
    body = spec.worldbody.add_body(name=_IMPACTOR, pos=(0.0, 0.0, 0.0),
                                   quat=_quat_z_to(e, impactor.shape))
    body.mass = float(impactor.mass_kg)
    r = impactor.radius_m
    body.inertia = impactor.mass_kg * np.array([r * r / 4, r * r / 4, r * r / 2])
    body.explicitinertial = True
    body.gravcomp = 1.0
    jt = body.add_joint(name=f"{_IMPACTOR}_slide", type=mujoco.mjtJoint.mjJNT_SLIDE,
                        axis=(0.0, 0.0, 1.0))
    jt.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    geom = body.add_geom(name=f"{_IMPACTOR}_geom")
    if impactor.shape == "disc":
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        geom.size = (r, FACE_HALF_THICKNESS_M, 0.0)
        geom.pos = (0.0, 0.0, -FACE_HALF_THICKNESS_M)  # face at the body origin
    elif impactor.shape == "bar":
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        geom.size = (r, 0.5 * impactor.length_m, 0.0)
        geom.pos = (0.0, 0.0, -r)
        geom.quat = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # axis along y
    else:
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = (r, 0.0, 0.0)
        geom.pos = (0.0, 0.0, -r)
    geom.contype = 0
    geom.conaffinity = 0
    geom.rgba = (0.4, 0.4, 0.8, 1.0)
    condim = 1 if friction == 0 else 3
    for g in (contact_geoms if contact == "native" else ()):
        pair = spec.add_pair(name=f"{_IMPACTOR}_{g}", geomname1=f"{_IMPACTOR}_geom",
                             geomname2=g)
        pair.condim = condim
        pair.solref = tuple(solref)
        pair.solimp = tuple(solimp)
        pair.friction = (max(friction, 1e-6), max(friction, 1e-6), 0.005, 0.0001, 0.0001)

    try:
        model = spec.compile()
    except Exception as err:  # noqa: BLE001 - a compile failure is a bad argument combination
        raise InputError("impact_test", str(err), "a model that compiles") from err
    for g in contact_geoms:
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g)
        if contact == "tissue" and int(model.geom_type[gid]) not in _TISSUE_GEOMS:
            raise InputError("contact_geoms", g, "sphere, ellipsoid or capsule geoms with "
                             "contact='tissue'")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    p_target = _world_point(model, data, target_body, target_offset)
    return _run(model, data, ped, impactor, e, p_target, float(speed_mps), list(contact_geoms),
                float(duration_s), deflection_body, offset, tuple(trajectory_bodies),
                int(round(ratio)), layers, energy)


def _layers(contact, tissue, geoms):
    """The soft-tissue layer of each listed geom (tissue contact), None for native."""
    if contact == "native":
        if tissue is not None:
            raise InputError("tissue", type(tissue).__name__, "None with contact='native'")
        return None
    if tissue is not None and not isinstance(tissue, Mapping):
        raise InputError("tissue", type(tissue).__name__, "None or a mapping geom -> SoftTissue")
    tissue = dict(tissue or {})
    for k, t in tissue.items():
        if k not in geoms:
            raise InputError("tissue key", k, "the name of a listed contact geom")
        if not isinstance(t, SoftTissue):
            raise InputError(f"tissue[{k}]", type(t).__name__, "a SoftTissue")
    out = []
    for g in geoms:
        t = tissue.get(g) or tissue_for(g)
        if t is None:
            raise InputError("contact_geoms", g, "geoms with a soft-tissue layer "
                             "(pedsafe/data/soft_tissue.csv) or a tissue= entry")
        out.append(t)
    return tuple(out)


# ---------------------------------------------------------------------------------------------
def _run(model, data, ped, imp, e, p_target, speed, geoms, duration, dbody, doffset, traj,
         every, layers, with_energy):
    notes = []
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, _IMPACTOR)
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{_IMPACTOR}_slide")
    qadr, vadr = model.jnt_qposadr[jid], model.jnt_dofadr[jid]
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{_IMPACTOR}_geom")
    gids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in geoms]
    pelvis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ped.root_body)
    # place the impactor on the impact line, far back, then advance it to START_GAP_M
    back = 1.0
    model.body_pos[bid] = p_target - back * e
    mujoco.mj_kinematics(model, data)
    s = 0.0
    for _ in range(200):
        data.qpos[qadr] = s
        mujoco.mj_kinematics(model, data)
        gap = min(mujoco.mj_geomDistance(model, data, gid, g, back + 1.0, None) for g in gids)
        if gap <= START_GAP_M + 1e-6:
            break
        s += gap - START_GAP_M
    else:  # pragma: no cover - conservative advancement converges for convex geoms
        notes.append("start gap search did not converge")
    if gap < 0.0:
        return _failed(model, ped, imp, e, "the impactor starts inside a listed geom "
                       "(the impact line passes through the body behind the target?)")
    if s >= back + 0.5:
        return _failed(model, ped, imp, e, "the impact line misses the listed geoms")
    data.qpos[qadr] = s
    data.qvel[:] = 0.0
    data.qvel[vadr] = speed
    mujoco.mj_forward(model, data)
    dt = model.opt.timestep
    n_pre = int(math.ceil((START_GAP_M + gap) / speed / dt)) + 10 * every
    n_steps = n_pre + int(math.ceil(duration / dt)) + every
    n_rec = n_steps // every + 1
    out = {k: np.zeros(n_rec) for k in ("t", "F", "Fc", "x", "v", "ref", "p", "E", "U")}
    tr = {b: np.zeros((n_rec, 3)) for b in traj}
    tids = {b: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in traj}
    dbid = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, dbody)
            if dbody is not None else -1)
    m_imp = imp.mass_kg
    m_ped = float(model.body_subtreemass[pelvis])
    contact_t = None
    status, reason = "ok", ""
    v_prev = speed
    i_rec = 0
    bodies = [int(model.geom_bodyid[g]) for g in gids]
    tissue_on = layers is not None
    applied = {"f": 0.0, "u": 0.0}  # impactor force of the current state, tissue energy [N, J]

    def push():
        # tissue contact of the current state (kinematics current): forces for the next step
        if not tissue_on:
            return None
        mujoco.mj_kinematics(model, data)
        f, u, bottomed = _tissue_forces(model, data, imp, gid, gids, bodies, layers, e, vadr,
                                        with_energy)
        applied["f"], applied["u"] = f, u
        return bottomed

    def sample(i):
        # after mj_step the derived quantities are those of the previous state: recompute the
        # positions and velocities of the new state (the contact forces stay those that acted
        # over the step just taken)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        mujoco.mj_subtreeVel(model, data)
        out["t"][i] = data.time
        out["x"][i] = data.qpos[qadr]
        out["v"][i] = data.qvel[vadr]
        out["Fc"][i] = f_acted if tissue_on else _normal_force(model, data, gid)
        out["U"][i] = applied["u"]
        if with_energy:
            mujoco.mj_crb(model, data)
            mujoco.mj_energyPos(model, data)
            mujoco.mj_energyVel(model, data)
            out["E"][i] = float(data.energy[0] + data.energy[1])
        out["p"][i] = m_ped * float(data.subtree_linvel[pelvis] @ e)
        if dbid >= 0:
            pt = data.xpos[dbid] + data.xmat[dbid].reshape(3, 3) @ doffset
            out["ref"][i] = float(pt @ e)
        for b, k in tids.items():
            tr[b][i] = data.xpos[k]

    f_acted = 0.0
    push()
    sample(0)
    for step in range(1, n_steps + 1):
        mujoco.mj_step(model, data)
        f_acted = applied["f"]  # the tissue force that acted over this step
        bottomed = push()
        if bottomed is not None:
            status, reason = "failed", (f"non-finite tissue force on {bottomed} at "
                                        f"t = {data.time:.5f} s")
            break
        if contact_t is None and (f_acted if tissue_on
                                  else _normal_force(model, data, gid)) > 0.0:
            contact_t = float(data.time)
        if step % every == 0:
            i_rec += 1
            sample(i_rec)
            out["F"][i_rec] = m_imp * (v_prev - out["v"][i_rec]) / (every * dt)
            v_prev = out["v"][i_rec]
            if not np.all(np.isfinite(data.qpos)) or not np.all(np.isfinite(data.qvel)):
                status, reason = "failed", f"non-finite state at t = {data.time:.5f} s"
                break
            nwarn = int(sum(w.number for w in data.warning))
            if nwarn:
                kinds = [mujoco.mjtWarning(k).name for k, w in enumerate(data.warning)
                         if w.number]
                status, reason = "failed", f"MuJoCo warning {kinds} at t = {data.time:.5f} s"
                break
            if contact_t is not None and data.time >= contact_t + duration - 1e-12:
                break
    n = i_rec + 1
    if contact_t is None and status == "ok":
        status, reason = "failed", "no contact within the run"
    t0 = contact_t if contact_t is not None else 0.0
    t = out["t"][:n] - t0
    i0 = int(np.searchsorted(t, 0.0))
    i0 = min(max(i0 - 1, 0), n - 1)
    x = out["x"][:n] - out["x"][i0]
    ref = out["ref"][:n] - out["ref"][i0]
    defl = x - ref if dbid >= 0 else x.copy()
    return PendulumRecord(
        time=t, force=out["F"][:n], contact_force=out["Fc"][:n], displacement=x,
        velocity=out["v"][:n], deflection=defl, body_momentum=out["p"][:n],
        energy=out["E"][:n] if with_energy else None,
        tissue_energy=out["U"][:n] if with_energy and tissue_on else None,
        contact="tissue" if tissue_on else "native",
        trajectories=MappingProxyType({b: v[:n] for b, v in tr.items()}),
        impactor_mass_kg=float(m_imp), pedestrian_mass_kg=m_ped, direction=e,
        contact_time_s=contact_t, warnings=int(sum(w.number for w in data.warning)),
        status=status, reason=reason, notes=tuple(notes))


def _tissue_forces(model, data, imp, gid, gids, bodies, layers, e, vadr, with_energy):
    """Apply the tissue contact forces of the current state; (impactor force along e [N],
    tissue energy [J], name of a geom with a non-finite force, else None)."""
    for b in bodies:
        data.xfrc_applied[b] = 0.0
    fz, u = 0.0, 0.0
    for g, b, layer in zip(gids, bodies, layers, strict=True):
        c = tissue_contact(model, data, gid, g, imp, layer, energy=with_energy)
        if c is None:
            continue
        if not math.isfinite(c.force):
            return fz, u, mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
        f = c.force * c.normal
        data.xfrc_applied[b, :3] += f
        data.xfrc_applied[b, 3:] += np.cross(c.point - data.xipos[b], f)
        fz += float(f @ e)
        u += c.energy if with_energy else 0.0
    data.qfrc_applied[vadr] = -fz
    return fz, u, None


def _failed(model, ped, imp, e, reason):
    z = np.zeros(1)
    pelvis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ped.root_body)
    return PendulumRecord(time=z, force=z, contact_force=z, displacement=z, velocity=z,
                          deflection=z, body_momentum=z, trajectories=MappingProxyType({}),
                          impactor_mass_kg=float(imp.mass_kg),
                          pedestrian_mass_kg=float(model.body_subtreemass[pelvis]),
                          direction=e, contact_time_s=None, warnings=0, status="failed",
                          reason=reason)


def _normal_force(model, data, gid):
    total = 0.0
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if c.geom1 == gid or c.geom2 == gid:
            mujoco.mj_contactForce(model, data, i, f6)
            total += f6[0]
    return float(total)


def _world_point(model, data, body, offset):
    if body is None:
        return np.asarray(offset, float)
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    return data.xpos[bid] + data.xmat[bid].reshape(3, 3) @ np.asarray(offset, float)


def _parse_target(target, bodies):
    if (isinstance(target, (tuple, list)) and len(target) == 2
            and isinstance(target[0], str)):
        if target[0] not in bodies:
            raise InputError("target", target[0], "a body of the pedsafe pedestrian")
        return target[0], _vector("target offset", target[1], 3)
    return None, _vector("target", target, 3)


def _quat_z_to(e, shape):
    """Frame with z along e; for a bar, y horizontal (bar axis) and x = y cross z."""
    z = e
    y = np.cross(_VERTICAL, z)
    if np.linalg.norm(y) < 1e-9:  # vertical blow (disc/sphere only)
        y = np.array([0.0, 1.0, 0.0])
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.column_stack((x, y, z)).ravel())
    return q


def _positive(name, value, upper):
    if (not isinstance(value, (int, float)) or isinstance(value, bool)
            or not math.isfinite(value) or not 0.0 < value <= upper):
        raise InputError(name, value, f"a finite number in (0, {upper}]")


def _vector(name, value, n):
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InputError(name, value, f"{n} finite numbers") from err
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise InputError(name, value, f"{n} finite numbers")
    return arr


def _unit(name, value):
    v = _vector(name, value, 3)
    nrm = float(np.linalg.norm(v))
    if nrm < 1e-9:
        raise InputError(name, value, "a non-zero 3-vector")
    return v / nrm
