"""Animation of one impact: the pedestrian's geoms and the moving front end, side and rear views.

The GIF (matplotlib's :class:`~matplotlib.animation.PillowWriter`, Agg canvas, no pyplot) has two
panels, both in world coordinates (z up, ground at z = 0, the vehicle drives toward +x):

- **side view** (x-z plane, seen from the vehicle's side): the filleted profile of
  :func:`pedsafe.vehicle.profile`, placed at ``x_world = x_front(t) - x_vehicle``;
- **rear view** (y-z plane, seen from behind the vehicle, looking along the direction of travel):
  the front end's silhouette across the width (drawn translucent behind the pedestrian).

Each pedestrian geom is drawn as its exact orthographic shadow: an ellipsoid (or sphere) projects
to the ellipse with shape matrix ``P R diag(s^2) R^T P^T`` (``P`` the 2 x 3 view projection,
``R`` the geom's world rotation, ``s`` its semi-axes); a capsule to the convex hull of two circles
of its radius around its projected end points; a cylinder to the hull of its two projected end
discs; a box to the hull of its eight corners. Ellipses are drawn with :data:`OUTLINE_POINTS`
points.

Timing: :data:`PLAYBACK_FPS` frames per second of playback, :data:`SLOWDOWN` times slower than
real time, so one frame per ``1 / (PLAYBACK_FPS * SLOWDOWN)`` = 4 ms of simulated time
(:func:`frame_times`). The file is kept below :data:`MAX_BYTES` by lowering the resolution.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.collections import PolyCollection
from matplotlib.patches import Polygon
from scipy.spatial import ConvexHull

from ..errors import InputError
from ..storage import atomic_write
from ..vehicle.profile import ROOF_HEIGHT, profile
from .plots import agg_figure, display_factor

__all__ = [
    "PLAYBACK_FPS",
    "SLOWDOWN",
    "MAX_BYTES",
    "OUTLINE_POINTS",
    "frame_times",
    "geom_outlines",
    "write_animation",
]

#: Playback frame rate of the GIF, frames per second (about 25 fps: smooth playback in a browser).
PLAYBACK_FPS = 25.0
#: Slow-motion factor: the GIF plays this many times slower than real time (10x: the 200 ms impact plays in 2 s).
SLOWDOWN = 10.0
#: Largest GIF size, bytes (kept below 5 MB so a report page stays light).
MAX_BYTES = 5 * 1024 * 1024
#: Points per projected ellipse or circle of a geom outline: the drawn polygon is inscribed in
#: the exact outline and falls short of it by at most 1 - cos(pi / 48) = 0.2 %.
OUTLINE_POINTS = 48
#: Resolutions tried in turn until the GIF fits :data:`MAX_BYTES`, dots per inch.
_DPI_STEPS = (80, 60, 45, 30)
#: Figure width, in; the height follows from the data extents (equal axis scales).
_FIG_WIDTH_IN = 10.0
#: Share of the figure width the two panels take, and the height left for titles and labels, in.
_AXES_WIDTH_SHARE, _DECOR_HEIGHT_IN = 0.86, 1.2
_GEOM_TYPES = {int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
               int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
               int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
               int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
               int(mujoco.mjtGeom.mjGEOM_BOX): "box"}
_REL_TOL = 1e-9
#: World y of the front end's centre line, m: the vehicle strikes the pedestrian, who stands at
#: the origin, with its centre (seed §9.2 models the centre of the car; the impact contract of docs/impact.md).
_VEHICLE_Y_CENTRE = 0.0


def frame_times(t_start: float, t_end: float, *, fps: float = PLAYBACK_FPS,
                slowdown: float = SLOWDOWN) -> np.ndarray:
    """Simulated times of the GIF frames, s: ``t_start + k / (fps * slowdown)`` up to ``t_end``.

    A 200 ms impact at the defaults (25 fps, 10x slower) gives 51 frames, 2.04 s of playback.
    """
    if not (np.isfinite(t_start) and np.isfinite(t_end) and t_end >= t_start):
        raise InputError("animation time span", (t_start, t_end), "finite t_end >= t_start (s)")
    if not (fps > 0 and slowdown > 0):
        raise InputError("fps, slowdown", (fps, slowdown), "positive numbers")
    step = 1.0 / (fps * slowdown)
    n = int(np.floor((t_end - t_start) / step * (1 + _REL_TOL) + _REL_TOL)) + 1
    return t_start + step * np.arange(n)


def _ellipse(center, shape) -> np.ndarray:
    """Points on the ellipse {c + L u : |u| = 1} with L L^T = shape (2 x 2, PSD)."""
    lam, vec = np.linalg.eigh(shape)
    ang = np.linspace(0.0, 2 * np.pi, OUTLINE_POINTS, endpoint=False)
    circle = np.stack([np.cos(ang), np.sin(ang)])
    return center + ((vec * np.sqrt(np.clip(lam, 0.0, None))) @ circle).T


def _outline_points(kind: str, size, pos, rot, proj) -> np.ndarray:
    """2-D points whose convex hull is the projected outline of one geom (m)."""
    s = np.asarray(size, dtype=float)
    c = proj @ pos
    if kind in ("sphere", "ellipsoid"):
        semi = np.full(3, s[0]) if kind == "sphere" else s[:3]
        a = proj @ rot
        return _ellipse(c, (a * semi**2) @ a.T)  # P R diag(s^2) R^T P^T
    if kind in ("capsule", "cylinder"):
        r, h = s[0], s[1]
        axis = rot[:, 2]
        ends = (pos + h * axis, pos - h * axis)
        if kind == "capsule":  # two hemispheres: circles of radius r around the projected ends
            disc = r**2 * np.eye(2)
        else:  # two end discs: ellipses r^2 P (I - a a^T) P^T
            disc = r**2 * proj @ (np.eye(3) - np.outer(axis, axis)) @ proj.T
        return np.vstack([_ellipse(proj @ e, disc) for e in ends])
    if kind == "box":
        corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
        return (pos + (corners * s[:3]) @ rot.T) @ proj.T
    raise InputError("geom type", kind, ", ".join(_GEOM_TYPES.values()))


def _hull(points_2d: np.ndarray) -> np.ndarray:
    try:
        h = ConvexHull(points_2d)
    except Exception:  # degenerate (flat) projection: draw the extent as a segment
        return points_2d[[np.argmin(points_2d[:, 0]), np.argmax(points_2d[:, 0])]]
    return points_2d[h.vertices]


def geom_outlines(types, sizes, pos, mat, axes: tuple[int, int]) -> list[np.ndarray]:
    """Outlines of geoms projected onto a world coordinate plane.

    Parameters
    ----------
    types : sequence of int
        MuJoCo geom types (``mjtGeom``); planes, meshes and other types are skipped.
    sizes : array_like, (ngeom, 3)
        MuJoCo geom sizes, m.
    pos : array_like, (ngeom, 3)
        World positions, m.
    mat : array_like, (ngeom, 3, 3) or (ngeom, 9)
        World orientations: rotation matrices whose columns are the geom axes in the world
        (``data.geom_xmat`` reshaped).
    axes : (int, int)
        World axes of the plane, e.g. ``(0, 2)`` for x-z.

    Returns
    -------
    list of ndarray (m_i, 2)
        Closed outline of each drawable geom, in the order of ``types``.
    """
    pos = np.asarray(pos, dtype=float)
    rot = np.asarray(mat, dtype=float).reshape(-1, 3, 3)
    proj = np.eye(3)[list(axes)]
    out = []
    for i, t in enumerate(types):
        kind = _GEOM_TYPES.get(int(t))
        if kind is None:
            continue
        out.append(_hull(_outline_points(kind, sizes[i], pos[i], rot[i], proj)))
    return out


def _frames_view(frames):
    """Validated arrays of an :class:`~pedsafe.impact.AnimationFrames`."""
    times = np.asarray(frames.times, dtype=float)
    types = np.asarray(frames.geom_types, dtype=int)
    sizes = np.asarray(frames.geom_sizes, dtype=float)
    pos = np.asarray(frames.geom_pos, dtype=float)
    mat = np.asarray(frames.geom_mat, dtype=float)
    x_front = np.asarray(frames.vehicle_x_front, dtype=float)
    k, g = times.size, types.size
    checks = (("frames.geom_sizes", sizes, (g, 3)), ("frames.geom_pos", pos, (k, g, 3)),
              ("frames.geom_mat", mat, (k, g, 3, 3)), ("frames.vehicle_x_front", x_front, (k,)))
    for name, arr, shape in checks:
        if arr.shape != shape:
            raise InputError(name, f"shape {arr.shape}", f"shape {shape}")
    return times, types, sizes, pos, mat, x_front


def write_animation(result, path, *, fps: float = PLAYBACK_FPS, slowdown: float = SLOWDOWN,
                    max_bytes: int = MAX_BYTES) -> int:
    """Write the side- and rear-view GIF of one impact; return the number of frames.

    Parameters
    ----------
    result : ImpactResult
        Needs ``frames`` (:class:`~pedsafe.impact.AnimationFrames`: ``times`` (k,) s,
        ``geom_types`` (g,), ``geom_sizes`` (g, 3) m, ``geom_pos`` (k, g, 3) m, ``geom_mat``
        (k, g, 3, 3), ``vehicle_x_front`` (k,) m, ``profile_xz`` (m, 2) m, ``half_width`` m),
        ``design`` and ``scenario``.
    path : path-like
        Output ``.gif``; written atomically.
    fps, slowdown : float
        Playback rate and slow-motion factor (:func:`frame_times`).
    max_bytes : int
        Largest file size; the resolution is lowered (:data:`_DPI_STEPS`) until it fits.

    Raises
    ------
    InputError
        If the frames are empty or malformed, or no resolution fits ``max_bytes``.
    """
    times, types, sizes, pos, mat, x_front = _frames_view(result.frames)
    if times.size == 0:
        raise InputError("frames.times", "0 frames", "at least one animation frame")
    want = frame_times(times[0], times[-1], fps=fps, slowdown=slowdown)
    idx = np.clip(np.searchsorted(times, want - 1e-12), 0, times.size - 1)
    prev = np.clip(idx - 1, 0, times.size - 1)
    idx = np.where(np.abs(times[prev] - want) < np.abs(times[idx] - want), prev, idx)

    xz = np.asarray(result.frames.profile_xz, dtype=float)
    if xz.ndim != 2 or xz.shape[0] < 3 or xz.shape[1] != 2:
        xz, _ = profile(result.design).polyline(points_per_arc=12)
    y_c = _VEHICLE_Y_CENTRE
    half_width = float(result.frames.half_width)
    drawn = np.array([int(t) in _GEOM_TYPES for t in types])
    body = pos[:, drawn]
    x_lo = min(float(x_front.min()) - 2.0, float(body[..., 0].min()) - 0.3)
    x_hi = max(float(x_front.max()) + 0.5, float(body[..., 0].max()) + 0.3)
    y_mid = float(np.median(body[0, :, 1]))
    y_half = max(1.2, half_width + 0.3, float(np.abs(body[..., 1] - y_mid).max()) + 0.3)
    z_hi = max(2.1, float(body[..., 2].max()) + 0.3)
    ms = display_factor("ms")
    data_w = (x_hi - x_lo) + 2 * y_half
    figsize = (_FIG_WIDTH_IN,
               (z_hi + 0.05) * _FIG_WIDTH_IN * _AXES_WIDTH_SHARE / data_w + _DECOR_HEIGHT_IN)

    def draw(dpi):
        # Static decoration (titles, ticks, labels, ground, rear silhouette) is drawn once into
        # a background image; the frames redraw only the moving artists on bare axes placed
        # exactly over the background's axes (same pixel transform), which is ~10x faster.
        bg = agg_figure(figsize=figsize, dpi=dpi, layout="constrained")
        axes_bg = bg.subplots(1, 2, width_ratios=[x_hi - x_lo, 2 * y_half])
        views = (("side view (x-z)", "x [m]", (x_lo, x_hi)),
                 ("rear view (y-z), along the direction of travel", "y [m]",
                  (y_mid - y_half, y_mid + y_half)))
        for ax, (title, xl, xlim) in zip(axes_bg, views, strict=True):
            ax.set_title(title, fontsize=9)
            ax.set_xlabel(xl, fontsize=8)
            ax.set_ylabel("z [m]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.axhline(0.0, color="0.4", lw=1)
            ax.set_xlim(*xlim)
            ax.set_ylim(-0.05, z_hi)
            ax.set_aspect("equal")
            ax.grid(True, lw=0.3, color="0.85")
        z_lo = float(xz[:, 1].min())
        axes_bg[1].add_patch(Polygon(
            [[y_c - half_width, z_lo], [y_c + half_width, z_lo], [y_c + half_width, ROOF_HEIGHT],
             [y_c - half_width, ROOF_HEIGHT]], closed=True, fc="0.75", ec="0.3", alpha=0.35, lw=1))
        bg.suptitle(f"{result.scenario.speed_kph:g} km/h, {slowdown:g}x slower than real time",
                    fontsize=9)
        bg.canvas.draw()
        image = np.asarray(bg.canvas.buffer_rgba()).copy()
        boxes = [ax.get_position() for ax in axes_bg]
        limits = [(ax.get_xlim(), ax.get_ylim()) for ax in axes_bg]

        fig = agg_figure(figsize=figsize, dpi=dpi)
        fig.figimage(image, 0, 0, origin="upper", zorder=-1)
        ax_s, ax_r = (fig.add_axes(b) for b in boxes)
        for ax, (xlim, ylim) in zip((ax_s, ax_r), limits, strict=True):
            ax.set_xlim(*xlim)
            ax.set_ylim(*ylim)
            ax.set_axis_off()
            ax.patch.set_visible(False)
        car_s = Polygon(np.c_[x_front[0] - xz[:, 0], xz[:, 1]], closed=True, fc="0.75", ec="0.3",
                        lw=1, zorder=1)
        ax_s.add_patch(car_s)
        peds = [PolyCollection([], fc="peachpuff", ec="sienna", lw=0.6, zorder=2)
                for _ in range(2)]
        ax_s.add_collection(peds[0])
        ax_r.add_collection(peds[1])
        label = ax_s.text(0.02, 0.95, "", transform=ax_s.transAxes, fontsize=9, va="top")
        writer = PillowWriter(fps=fps)

        def fill(tmp):
            with writer.saving(fig, str(tmp), dpi):
                for i in idx:
                    car_s.set_xy(np.c_[x_front[i] - xz[:, 0], xz[:, 1]])
                    peds[0].set_verts(geom_outlines(types, sizes, pos[i], mat[i], (0, 2)))
                    peds[1].set_verts(geom_outlines(types, sizes, pos[i], mat[i], (1, 2)))
                    label.set_text(f"t = {times[i] / ms:6.1f} ms")
                    writer.grab_frame()
        return fill

    out = Path(path)
    for dpi in _DPI_STEPS:
        atomic_write(out, draw(dpi))
        if out.stat().st_size <= max_bytes:
            return int(idx.size)
    size = out.stat().st_size
    out.unlink()
    raise InputError("animation size", f"{size} bytes at {_DPI_STEPS[-1]} dpi",
                     f"at most {max_bytes} bytes")
