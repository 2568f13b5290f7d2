"""Impact simulation of a pedestrian struck by the parametric front end.

- :mod:`pedsafe.impact.contact` -- the moving vehicle front end as a MuJoCo contact: userdata
  layout, numpy reference (:meth:`VehicleContact.reference_step`) and the compiled C
  ``mjcb_control`` callback (:meth:`VehicleContact.install`)
- :mod:`pedsafe.impact.build`   -- compile-and-cache of the C callback

Equations and choices: ``docs/equations/contact.md``.
"""

from .build import BuildError, build_library, load_library
from .contact import (
    CHANNELS,
    DEFAULT_FRONT_X0,
    HALF_WIDTH,
    SIDE_EDGE_RADIUS,
    ContactForces,
    Layout,
    VehicleContact,
    install_callback,
)

__all__ = [
    "BuildError",
    "build_library",
    "load_library",
    "CHANNELS",
    "DEFAULT_FRONT_X0",
    "HALF_WIDTH",
    "SIDE_EDGE_RADIUS",
    "ContactForces",
    "Layout",
    "VehicleContact",
    "install_callback",
]

from .recording import wrap_around_distance  # noqa: E402
from .run import ImpactRun, placement_front_x0, simulate, simulate_run, simulator_settings  # noqa: E402
from .scenario import AnimationFrames, ImpactResult, Scenario, default_end_time_s  # noqa: E402

__all__ += [
    "AnimationFrames",
    "ImpactResult",
    "ImpactRun",
    "Scenario",
    "default_end_time_s",
    "placement_front_x0",
    "simulate",
    "simulate_run",
    "simulator_settings",
    "wrap_around_distance",
]
