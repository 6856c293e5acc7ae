"""The paper's figures with matplotlib (Agg canvas, no pyplot state).

Every axes has a title and axis labels with units; limits are dashed lines.

* :func:`plot_configurations`: initial (dashed) and final (solid) configurations
  with the end-effector paths and the obstacles: an x-y view in the plane of a
  planar robot (paper Fig. 3a, 5a), a 3-D view of a spatial one (Fig. 7).
* :func:`plot_base_rates`: base angular rate about each constrained axis (Fig.
  3b, 8), recomputed from the momentum equations by
  :meth:`Trajectory.base_angular_velocity`, independently of the planner.
* :func:`plot_joint_motion`: joint velocities and accelerations with their
  limits, arm by arm (Fig. 4, 6).
* :func:`plot_scaling_function` and :func:`plot_time_scaling`: the scaling
  dt/dτ = 1/(a_r (t - t_r) + b_r) of eq. (15) with its segment boundaries, and
  original vs scaled velocity and acceleration (Fig. 9, 10). a_r, b_r are in
  local segment time, the convention of :mod:`reactionless_pin.timescale`.
* :func:`figure_set`: all of them in one figure; :func:`save_figure` /
  :func:`save_figures` write it atomically.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from scipy.spatial import ConvexHull, QhullError

from ..errors import InputError
from ..files import atomic_write
from ..limits import Limits
from ..obstacles import ObstacleSpec, obstacle_rotation
from ..robot import SpaceRobot
from ..trajectory import Trajectory
from . import (
    arm_groups,
    check_robot,
    configuration,
    end_effectors,
    frame_paths,
    obstacles,
    plane_axes,
    require_output_folder,
)

#: Base-rate bound of the independent check (DESIGN.md "How to know it is right") [rad/s].
BASE_RATE_BOUND = 1e-6
#: Resolution of saved raster figures [dots per inch].
DPI = 120

_OBSTACLE_STYLE = dict(facecolor=(0.84, 0.15, 0.16, 0.35), edgecolor=(0.55, 0.0, 0.0, 0.6))
_LIMIT_STYLE = dict(linestyle="--", linewidth=1.0)


def _new_axes(projection: str | None = None) -> Axes:
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    return fig.add_subplot(projection=projection)


# ----------------------------------------------------------- configurations
def _link_segments(robot: SpaceRobot, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """World segments (start, end) [m]: joint to child joint, joint to its body frames.

    Segments from the base to the arm mounts are left out: the base outline shows it.
    """
    model, data = robot.model, robot.data
    pin.framesForwardKinematics(model, data, q)
    segments = []
    for jid in range(2, model.njoints):
        if model.parents[jid] >= 2:
            segments.append((data.oMi[model.parents[jid]].translation, data.oMi[jid].translation))
    for fid, frame in enumerate(model.frames):
        if (
            frame.type == pin.FrameType.BODY
            and frame.parentJoint >= 2
            and np.linalg.norm(frame.placement.translation) > 1e-9
        ):
            segments.append((data.oMi[frame.parentJoint].translation, data.oMf[fid].translation))
    return [(a.copy(), b.copy()) for a, b in segments]


def _base_points(robot: SpaceRobot, q: np.ndarray) -> np.ndarray:
    """World points (m, 3) [m] outlining the base: its URDF box, else its arm mounts."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    base = data.oMi[1]
    box = _base_box(robot)
    if box is not None:
        placement, size = box
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        local = (placement.rotation @ (corners * size / 2).T).T + placement.translation
    else:
        mounts = [
            model.jointPlacements[j].translation
            for j in range(2, model.njoints)
            if model.parents[j] == 1
        ]
        local = np.array([np.zeros(3), *mounts])
    return (base.rotation @ local.T).T + base.translation


def _base_box(robot: SpaceRobot) -> tuple[pin.SE3, np.ndarray] | None:
    """Placement in the base frame and full size [m] of the base link's first URDF box."""
    root = next(f.name for f in robot.model.frames if f.type == pin.FrameType.BODY)
    for link in ET.parse(robot.urdf_path).getroot().iter("link"):
        if link.get("name") != root:
            continue
        for kind in ("visual", "collision"):
            for element in link.iter(kind):
                box = element.find("geometry/box")
                if box is None:
                    continue
                origin = element.find("origin")
                xyz = [0.0, 0.0, 0.0] if origin is None else origin.get("xyz", "0 0 0").split()
                rpy = [0.0, 0.0, 0.0] if origin is None else origin.get("rpy", "0 0 0").split()
                rotation = pin.rpy.rpyToMatrix(*map(float, rpy))
                size = np.array(box.get("size").split(), dtype=float)
                return pin.SE3(rotation, np.array(xyz, dtype=float)), size
    return None


def _obstacle_points(obstacle: ObstacleSpec) -> np.ndarray:
    """World points (m, 3) [m] on the obstacle's surface; their convex hull is the obstacle."""
    size = np.asarray(obstacle.size, float)
    if obstacle.shape == "box":
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        local = signs * size / 2
    elif obstacle.shape == "sphere":  # Fibonacci points
        k = np.arange(200) + 0.5
        z = 1 - 2 * k / 200
        phi = np.pi * (1 + 5**0.5) * k
        r = np.sqrt(1 - z**2)
        local = size[0] * np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    else:  # cylinder along z
        phi = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        rim = np.column_stack([size[0] * np.cos(phi), size[0] * np.sin(phi)])
        local = np.vstack(
            [np.column_stack([rim, np.full(48, h)]) for h in (-size[1] / 2, size[1] / 2)]
        )
    return (obstacle_rotation(obstacle) @ local.T).T + np.asarray(obstacle.position, float)


def _hull_2d(points: np.ndarray) -> np.ndarray:
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:  # degenerate (collinear): the points themselves
        return points


def plot_configurations(
    robot: SpaceRobot,
    traj: Trajectory,
    obstacle_specs: Sequence[ObstacleSpec] | None = None,
    ax: Axes | None = None,
    frames: Sequence[str] | None = None,
) -> Axes:
    """Initial (dashed) and final (solid) configurations, end-effector paths, obstacles.

    Planar robot (paper Fig. 3a, 5a): the plane of motion, links as line
    segments between joint and frame positions, the base as its outline.
    Spatial robot (Fig. 7): a 3-D view; ``ax`` must then be a 3-D axes.

    Args:
        robot: The robot; its joints must be the file's.
        traj: The trajectory (world poses from its joint and base samples).
        obstacle_specs: Obstacles; default the recorded ones.
        ax: Axes to draw into; a new figure if None.
        frames: End-effector frames; default :func:`reactionless_pin.viz.end_effectors`.

    Returns:
        The axes.

    Raises:
        InputError: The robot does not match the file, or a spatial robot is
            given a 2-D axes.
        FrameNotFound: An end-effector frame is not in the robot.
    """
    check_robot(robot, traj)
    spatial = not robot.planar
    ax = ax if ax is not None else _new_axes("3d" if spatial else None)
    if spatial != (ax.name == "3d"):
        raise InputError("a spatial robot needs a 3-D axes (projection='3d'), a planar one 2-D")
    frames = end_effectors(robot, traj) if frames is None else list(frames)
    specs = obstacles(traj) if obstacle_specs is None else list(obstacle_specs)
    project, labels = _projection(robot)
    _draw_obstacles(ax, specs, project, spatial)
    for j, style, label in ((0, "--", "initial"), (-1, "-", "final")):
        q = configuration(robot, traj.q[j], traj.base[j])
        _draw_configuration(ax, robot, q, project, style, label)
    paths = frame_paths(robot, traj, frames)
    for i, name in enumerate(frames):
        line = project(paths[:, i])
        ax.plot(*line.T, color=f"C{(i + 2) % 10}", linewidth=1.2, label=f"{name} path")
        ax.plot(*line[-1], "o", color=f"C{(i + 2) % 10}", markersize=5)
    ax.set_title("Initial (dashed) and final (solid) configurations")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    if spatial:
        ax.set_zlabel(labels[2])
        _cube_view(ax)
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
    ax.legend(fontsize=7, loc="best")
    return ax


def _projection(robot: SpaceRobot):
    """``project(points)`` onto the drawing's axes and their labels.

    Spatial robot: the identity and x, y, z. Planar robot: the coordinates in
    the plane of motion (:func:`~reactionless_pin.viz.plane_axes`).
    """
    if not robot.planar:
        return (lambda p: np.asarray(p)), ("x [m]", "y [m]", "z [m]")
    e1, e2 = plane_axes(robot.plane_normal)
    basis = np.array([e1, e2])
    return (lambda p: np.asarray(p) @ basis.T), tuple(_axis_label(e) for e in (e1, e2))


def _draw_obstacles(ax: Axes, specs: Sequence[ObstacleSpec], project, spatial: bool) -> None:
    """Each obstacle as its (projected) convex hull, with its name."""
    for obstacle in specs:
        points = project(_obstacle_points(obstacle))
        if spatial:
            hull = ConvexHull(points)
            faces = Poly3DCollection(points[hull.simplices], **_OBSTACLE_STYLE)
            faces.set_edgecolor("none")
            ax.add_collection3d(faces)
        else:
            ax.add_patch(Polygon(_hull_2d(points), closed=True, **_OBSTACLE_STYLE))
        ax.text(*project(obstacle.position), obstacle.name, ha="center", fontsize=8)


def _draw_configuration(ax: Axes, robot: SpaceRobot, q: np.ndarray, project, style, label):
    """The links of configuration q as segments, and the base as its outline."""
    for k, (a, b) in enumerate(_link_segments(robot, q)):
        ax.plot(
            *project(np.array([a, b])).T,
            style,
            color="tab:blue",
            linewidth=2,
            marker="o",
            markersize=3,
            label=f"{label} configuration" if k == 0 else None,
        )
    outline = project(_base_points(robot, q))
    if not robot.planar:
        _box_edges(ax, outline, style)
        return
    ring = _hull_2d(outline)
    ax.add_patch(
        Polygon(ring, closed=True, fill=False, linestyle=style, edgecolor="tab:orange", linewidth=2)
    )


def _cube_view(ax: Axes) -> None:
    """A cube around the data with a cubic box: equal scales on all three axes.

    (``set_aspect("equal")`` alone squashes the short axis.)
    """
    lo = np.array([ax.get_xlim3d()[0], ax.get_ylim3d()[0], ax.get_zlim3d()[0]])
    hi = np.array([ax.get_xlim3d()[1], ax.get_ylim3d()[1], ax.get_zlim3d()[1]])
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim3d(centre[0] - half, centre[0] + half)
    ax.set_ylim3d(centre[1] - half, centre[1] + half)
    ax.set_zlim3d(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))


def _axis_label(axis: np.ndarray) -> str:
    for name, unit in zip("xyz", np.eye(3), strict=True):
        if np.allclose(axis, unit):
            return f"{name} [m]"
    return f"along ({axis[0]:.2f}, {axis[1]:.2f}, {axis[2]:.2f}) [m]"


def _box_edges(ax, points: np.ndarray, style: str) -> None:
    """Edges of the base: a box's 12 edges (8 corners), else lines to the origin."""
    if len(points) == 8:
        for i in range(8):
            for bit in (1, 2, 4):
                if not i & bit:
                    ax.plot(*points[[i, i | bit]].T, style, color="tab:orange", linewidth=1.5)
    else:
        for p in points[1:]:
            ax.plot(*np.array([points[0], p]).T, style, color="tab:orange", linewidth=1.5)


# ----------------------------------------------------------------- base rates
def plot_base_rates(
    robot: SpaceRobot, traj: Trajectory, ax: Axes | None = None, bound: float = BASE_RATE_BOUND
) -> Axes:
    """Base angular rate about each constrained axis (paper Fig. 3b, 8), log scale.

    The rates are recomputed from the momentum equations
    (:meth:`Trajectory.base_angular_velocity`, CRBA), not by the planner's
    reaction matrix. Planar robot: about the plane normal; spatial: x, y, z of
    the base frame. Exact zeros are not drawn (log scale).

    Args:
        robot: The robot; its joints must be the file's.
        traj: The trajectory.
        ax: Axes to draw into; a new figure if None.
        bound: Bound drawn as a dashed line [rad/s].

    Returns:
        The axes.

    Raises:
        InputError: The robot does not match the file.
    """
    omega = traj.base_angular_velocity(robot)
    ax = ax if ax is not None else _new_axes()
    if robot.planar:
        axis = _axis_label(robot.plane_normal)[0]
        rates = {f"about the plane normal ({axis})": omega @ robot.plane_normal}
    else:
        rates = {f"about base {name}": omega[:, i] for i, name in enumerate("xyz")}
    magnitudes = []
    for label, rate in rates.items():
        magnitude = np.abs(rate)
        magnitudes.append(magnitude)
        ax.plot(traj.t, np.where(magnitude > 0, magnitude, np.nan), linewidth=1, label=label)
    ax.axhline(bound, color="k", label=f"check bound {bound:g} rad/s", **_LIMIT_STYLE)
    ax.set_yscale("log")
    positive = np.concatenate(magnitudes)
    positive = positive[positive > 0]
    low = 10.0 ** np.floor(np.log10(positive.min())) if positive.size else bound * 1e-12
    ax.set_ylim(min(low, bound / 10), 10 * max(bound, positive.max() if positive.size else 0))
    ax.set_title("Base angular rate (momentum equations, CRBA)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|ω| [rad/s]")
    ax.legend(fontsize=7, loc="best")
    return ax


# --------------------------------------------------------------- joint motion
def _limit_lines(ax, bound: np.ndarray, colors: Sequence[str]) -> None:
    """±bound as dashed lines: one black pair if all joints share it, else one per joint."""
    finite = np.isfinite(bound)
    if not finite.any():
        return
    if np.all(bound[finite] == bound[finite][0]):
        pairs = [(bound[finite][0], "k")]
    else:
        pairs = [(v, c) for v, c, ok in zip(bound, colors, finite, strict=True) if ok]
    for i, (value, color) in enumerate(pairs):
        ax.axhline(value, color=color, label="limits" if i == 0 else None, **_LIMIT_STYLE)
        ax.axhline(-value, color=color, **_LIMIT_STYLE)


def plot_joint_motion(
    traj: Trajectory,
    limits: Limits | None = None,
    arms: Sequence[Sequence[str]] | None = None,
    axes: np.ndarray | None = None,
) -> np.ndarray:
    """Joint velocities and accelerations with their limits, arm by arm (paper Fig. 4, 6).

    Args:
        traj: The trajectory.
        limits: Limits drawn as dashed lines (±, in each joint's colour); none
            drawn if None.
        arms: Joint names per arm; default one group of all joints
            (:func:`reactionless_pin.viz.arm_groups` gives the robot's arms).
        axes: (len(arms), 2) axes: velocity and acceleration per arm; a new
            figure if None.

    Returns:
        The (len(arms), 2) array of axes.

    Raises:
        InputError: An arm names a joint the file does not have, or ``axes``
            has the wrong shape.
    """
    arms = [list(traj.joint_names)] if arms is None else [list(a) for a in arms]
    if axes is None:
        fig = Figure(figsize=(11, 3.2 * len(arms)), layout="constrained")
        FigureCanvasAgg(fig)
        axes = np.array(fig.subplots(len(arms), 2, squeeze=False))
    axes = np.asarray(axes, dtype=object).reshape(-1, 2) if np.size(axes) else axes
    if axes.shape != (len(arms), 2):
        raise InputError(f"plot_joint_motion needs ({len(arms)}, 2) axes, got {axes.shape}")
    for row, arm in enumerate(arms):
        missing = [n for n in arm if n not in traj.joint_names]
        if missing:
            raise InputError(f"joints {missing} are not in the trajectory ({traj.joint_names})")
        idx = [traj.joint_names.index(n) for n in arm]
        colors = [f"C{i % 10}" for i in range(len(idx))]
        name = f"Arm {row + 1} ({arm[0]}–{arm[-1]})" if len(arms) > 1 else "Joints"
        for col, (values, bound, what, unit) in enumerate(
            (
                (traj.qd, None if limits is None else limits.velocity, "velocities", "θ̇ [rad/s]"),
                (
                    traj.qdd,
                    None if limits is None else limits.acceleration,
                    "accelerations",
                    "θ̈ [rad/s²]",
                ),
            )
        ):
            ax = axes[row, col]
            for i, color in zip(idx, colors, strict=True):
                ax.plot(traj.t, values[:, i], color=color, linewidth=1.2, label=traj.joint_names[i])
            if bound is not None:
                _limit_lines(ax, bound[idx], colors)
            ax.set_title(
                f"{name}: joint {what}"
                + (" (limits dashed)" if bound is not None else " (no limits in file)")
            )
            ax.set_xlabel("t [s]")
            ax.set_ylabel(unit)
            ax.legend(fontsize=7, loc="best", ncol=2)
    return axes


# --------------------------------------------------------------- time scaling
def scaling_constants(scaling) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a, b, boundaries) from a mapping, a ``TimeScalingRecord`` or a ``TimeScaling``.

    Raises:
        InputError: Wrong lengths (a, b: k-1; boundaries: k ≥ 2), boundaries not
            increasing, or dτ/dt = a_r (t - t_r) + b_r not positive at a boundary.
    """
    get = scaling.get if isinstance(scaling, Mapping) else lambda k: getattr(scaling, k, None)
    try:
        a, b, t = (np.asarray(get(k), dtype=float).ravel() for k in ("a", "b", "boundaries"))
    except (TypeError, ValueError) as exc:
        raise InputError(f"time scaling needs numeric a, b and boundaries: {exc}") from exc
    if t.size < 2 or a.shape != (t.size - 1,) or b.shape != (t.size - 1,):
        raise InputError(
            f"time scaling has {a.size} slopes a, {b.size} offsets b and {t.size} boundaries; "
            f"it needs k-1, k-1 and k (k ≥ 2)"
        )
    if not (np.all(np.isfinite(np.concatenate([a, b, t]))) and np.all(np.diff(t) > 0)):
        raise InputError("time scaling boundaries must be finite and strictly increasing")
    ends = a * np.diff(t) + b  # dτ/dt at the end of each segment
    rates = np.concatenate([b, ends])
    if np.any(rates <= 0):
        raise InputError("time scaling: dτ/dt = a_r (t - t_r) + b_r must stay > 0")
    return a, b, t


def scale_function(a, b, boundaries, t: np.ndarray) -> np.ndarray:
    """s(t) = dt/dτ = 1/(a_r (t - t_r) + b_r) of eq. (15), local segment time [-]."""
    t = np.asarray(t, float)
    r = np.clip(np.searchsorted(boundaries, t, side="right") - 1, 0, len(a) - 1)
    return 1.0 / (a[r] * (t - boundaries[r]) + b[r])


def plot_scaling_function(a, b, boundaries, ax: Axes | None = None) -> Axes:
    """The scaling function dt/dτ over the original time, boundaries marked (Fig. 9a, 10a).

    Raises:
        InputError: As :func:`scaling_constants`.
    """
    a, b, boundaries = scaling_constants({"a": a, "b": b, "boundaries": boundaries})
    ax = ax if ax is not None else _new_axes()
    t = np.concatenate(
        [
            np.linspace(lo, hi, 50, endpoint=False)
            for lo, hi in zip(boundaries[:-1], boundaries[1:], strict=True)
        ]
        + [boundaries[-1:]]
    )
    ax.plot(
        t, scale_function(a, b, boundaries, t), color="tab:purple", linewidth=1.5, label="dt/dτ"
    )
    for i, tb in enumerate(boundaries):
        ax.axvline(
            tb,
            color="gray",
            linestyle=":",
            linewidth=1,
            label="segment boundaries" if i == 0 else None,
        )
    ax.set_title("Time scaling dt/dτ = 1/(a_r (t − t_r) + b_r)")
    ax.set_xlabel("t [s] (original time)")
    ax.set_ylabel("dt/dτ [-]")
    ax.legend(fontsize=7, loc="best")
    return ax


def plot_time_scaling(
    original: Trajectory,
    retimed: Trajectory,
    a,
    b,
    boundaries,
    limits: Limits | None = None,
    axes: Sequence[Axes] | None = None,
) -> list[Axes]:
    """Scaling function and original vs scaled velocity and acceleration (paper Fig. 9, 10).

    Args:
        original: The path before retiming (time t).
        retimed: The retimed trajectory (time τ).
        a, b, boundaries: Scaling constants, local segment time
            (:mod:`reactionless_pin.timescale`): dt/dτ = 1/(a_r (t - t_r) + b_r).
        limits: Limits drawn as dashed lines; none drawn if None.
        axes: Three axes (scaling, velocity, acceleration); a new figure if None.

    Returns:
        The three axes.

    Raises:
        InputError: The constants are malformed, do not span the original
            trajectory, or give a duration other than the retimed one; or the two
            files have different joints.
    """
    a, b, boundaries = scaling_constants({"a": a, "b": b, "boundaries": boundaries})
    _check_scaling_fits(original, retimed, a, b, boundaries)
    if axes is None:
        fig = Figure(figsize=(14, 3.6), layout="constrained")
        FigureCanvasAgg(fig)
        axes = list(fig.subplots(1, 3))
    if len(axes) != 3:
        raise InputError(f"plot_time_scaling needs 3 axes, got {len(axes)}")
    plot_scaling_function(a, b, boundaries, axes[0])
    velocity = None if limits is None else limits.velocity
    acceleration = None if limits is None else limits.acceleration
    _plot_scaled(axes[1], original, retimed, "qd", velocity, "velocity", "θ̇ [rad/s]")
    _plot_scaled(axes[2], original, retimed, "qdd", acceleration, "acceleration", "θ̈ [rad/s²]")
    return list(axes)


def _check_scaling_fits(original: Trajectory, retimed: Trajectory, a, b, boundaries) -> None:
    """Raise :class:`InputError` unless the scaling maps ``original`` onto ``retimed``.

    The joints must agree, the boundaries span the original, and the duration
    the constants give (eq. 18) be the retimed one.
    """
    if list(original.joint_names) != list(retimed.joint_names):
        raise InputError(
            f"the original trajectory's joints {original.joint_names} are not the retimed "
            f"one's {retimed.joint_names}; pass the file it was retimed from"
        )
    span = 1e-6 * max(original.duration, 1.0)
    if abs(boundaries[0] - original.t[0]) > span or abs(boundaries[-1] - original.t[-1]) > span:
        raise InputError(
            f"the scaling's boundaries span [{boundaries[0]:.6g}, {boundaries[-1]:.6g}] s but "
            f"the original trajectory lasts {original.duration:.6g} s; pass the file it was "
            f"retimed from"
        )
    L = np.diff(boundaries)
    T = float(np.sum(a / 2 * L**2 + b * L))  # eq. (18)
    if abs(T - retimed.duration) > 1e-6 * max(T, 1.0) + 0.01:
        raise InputError(
            f"the scaling gives a duration of {T:.6g} s but the retimed trajectory lasts "
            f"{retimed.duration:.6g} s; the constants do not belong to this file"
        )


def _plot_scaled(ax: Axes, original, retimed, key: str, bound, what: str, unit: str) -> None:
    """One joint quantity (``qd`` or ``qdd``): original dotted, scaled solid, limits dashed."""
    colors = [f"C{i % 10}" for i in range(len(retimed.joint_names))]
    for i, color in enumerate(colors):
        ax.plot(original.t, getattr(original, key)[:, i], ":", color=color, linewidth=1)
        ax.plot(
            retimed.t,
            getattr(retimed, key)[:, i],
            "-",
            color=color,
            linewidth=1.2,
            label=retimed.joint_names[i],
        )
    if bound is not None:
        _limit_lines(ax, bound, colors)
    ax.set_title(f"Joint {what}: original (dotted) vs scaled (solid)")
    ax.set_xlabel("time [s] (t original, τ scaled)")
    ax.set_ylabel(unit)
    ax.legend(fontsize=7, loc="best", ncol=2)


# ------------------------------------------------------------------ the set
def figure_set(
    robot: SpaceRobot,
    traj: Trajectory,
    *,
    obstacle_specs: Sequence[ObstacleSpec] | None = None,
    limits: Limits | None = None,
    frames: Sequence[str] | None = None,
    original: Trajectory | None = None,
    scaling=None,
) -> Figure:
    """The paper's figure set for one trajectory in one figure.

    Rows: configurations and base rates; one row per arm with joint velocities
    and accelerations; for a retimed trajectory the time scaling (with
    ``original``: also original vs scaled velocity and acceleration).

    Args:
        robot: The robot; its joints must be the file's.
        traj: The trajectory.
        obstacle_specs: Obstacles; default the recorded ones.
        limits: Limits to draw; default the recorded ones (none if absent).
        frames: End-effector frames; default :func:`reactionless_pin.viz.end_effectors`.
        original: The trajectory before retiming, if ``traj`` was retimed.
        scaling: (a, b, boundaries) as a mapping or ``TimeScaling``; default
            the recorded one (see :mod:`reactionless_pin.record`).

    Returns:
        The figure (Agg canvas attached).

    Raises:
        InputError: As the plotting functions.
    """
    check_robot(robot, traj)
    scaling = scaling if scaling is not None else traj.record.time_scaling
    if limits is None and traj.record.bounds is not None:
        limits = traj.record.limits(robot)
    arms = arm_groups(robot)
    rows = 1 + len(arms) + (scaling is not None)
    fig = Figure(figsize=(14, 4.4 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(rows, 6)
    plot_configurations(
        robot,
        traj,
        obstacle_specs,
        fig.add_subplot(grid[0, :3], projection=None if robot.planar else "3d"),
        frames,
    )
    plot_base_rates(robot, traj, fig.add_subplot(grid[0, 3:]))
    motion = np.array(
        [
            [fig.add_subplot(grid[1 + r, :3]), fig.add_subplot(grid[1 + r, 3:])]
            for r in range(len(arms))
        ],
        dtype=object,
    )
    plot_joint_motion(traj, limits, arms, motion)
    if scaling is not None:
        a, b, boundaries = scaling_constants(scaling)
        if original is None:
            plot_scaling_function(a, b, boundaries, fig.add_subplot(grid[-1, :]))
        else:
            axes = [fig.add_subplot(grid[-1, 2 * i : 2 * i + 2]) for i in range(3)]
            plot_time_scaling(original, traj, a, b, boundaries, limits, axes)
    kind = "planar" if robot.planar else "spatial"
    fig.suptitle(f"{robot.urdf_path.stem} ({kind}): {traj.duration:.3f} s, {traj.t.size} samples")
    return fig


def save_figure(fig: Figure, out: str | Path, dpi: int = DPI) -> Path:
    """Write a figure atomically; the format follows the suffix (png, pdf, svg, ...).

    Raises:
        InputError: The folder does not exist, or the suffix is not a format
            matplotlib writes (the message lists them).
    """
    fmt = _figure_format(out)
    return atomic_write(out, lambda handle: fig.savefig(handle, format=fmt, dpi=dpi))


def _figure_format(out: str | Path) -> str:
    """The matplotlib format of an output path, after checking its folder exists."""
    out = require_output_folder(out)
    formats = FigureCanvasAgg(Figure()).get_supported_filetypes()
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in formats:
        raise InputError(
            f"cannot write {out.name}: unknown figure format {out.suffix!r}; use one of "
            f"{', '.join('.' + f for f in sorted(formats))}"
        )
    return fmt


def save_figures(robot: SpaceRobot, traj: Trajectory, out: str | Path, **options) -> Path:
    """:func:`figure_set` written to ``out`` by :func:`save_figure` (path checked first).

    Args:
        robot, traj: As :func:`figure_set`.
        out: Output file; its suffix gives the format.
        **options: Keywords of :func:`figure_set`.

    Raises:
        InputError: As :func:`save_figure` and :func:`figure_set`.
    """
    _figure_format(out)
    return save_figure(figure_set(robot, traj, **options), out)
