"""Meshcat replay of a trajectory: live on 127.0.0.1, or a self-contained HTML page.

The scene (paths under meshcat's ``/meshcat`` root):

* ``robot/visuals/<geometry>``: the robot, drawn by Pinocchio's
  ``MeshcatVisualizer`` from the URDF's visual geometry (meshes resolved in
  ``package_dirs``). Where a joint's bodies have no visual geometry, their
  collision geometry is drawn instead, and where they have neither, sticks
  (cylinders) from the joint to its child joints and body frames.
* ``obstacles/<name>``: boxes, spheres and cylinders of the scenario. A meshcat
  cylinder is along its y axis, a URDF/fcl one along z: a rotation of +90° about
  x is prepended.
* ``paths/<frame>``: end-effector paths, line segments through the world
  positions at every sample.
* ``targets/<frame>``: the capture targets, small spheres at the final
  end-effector positions.
* ``base_frame``: a triad on the base, moving with it.

The animation (``meshcat.animation.Animation``) has one key frame every 1/fps s
of trajectory time (the last one at the end); meshcat's "Animations" panel
plays, pauses, resets and scrubs it. Poses between samples are interpolated
(:func:`reactionless_pin.viz.poses_at`).

Static page: :func:`scene_html` records the meshcat commands with meshcat's own
server logic (``ZMQWebSocketBridge``, scene tree and ``get_scene``) run in this
process without its sockets; the page inlines meshcat's ``main.min.js`` and
every command as a ``data:`` URI, so it opens from ``file://`` with no server
and no network. With ``at_time`` the robot is placed at that time and the
animation is loaded paused (a snapshot page; the browser test compares two).

Live: :func:`serve` runs meshcat's server in a thread with both the web server
and the ZeroMQ socket bound to 127.0.0.1 only (meshcat itself would listen on
every interface) and returns the URL.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import queue
import threading
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import umsgpack
import zmq

with warnings.catch_warnings():  # meshcat 0.3 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge
    from pinocchio.visualize import MeshcatVisualizer

from ..errors import InputError, RobotError
from ..files import atomic_write
from ..obstacles import ObstacleSpec, obstacle_rotation
from ..robot import SpaceRobot
from ..trajectory import Trajectory
from . import (
    check_robot,
    configuration,
    end_effectors,
    frame_paths,
    obstacles,
    plane_axes,
    poses_at,
    require_output_folder,
)

#: Key frames per second of trajectory time.
FPS = 30.0
#: The only address the live server binds.
LOOPBACK = "127.0.0.1"
#: Radius of the sticks drawn for bodies without geometry [m].
STICK_RADIUS = 0.03
#: Radius of the capture-target spheres [m].
TARGET_RADIUS = 0.06

_DEFAULT_COLOR = (0.9, 0.9, 0.9, 1.0)  # Pinocchio's colour for geometry without a material
_BASE_COLOR = np.array([0.85, 0.65, 0.25, 1.0])
_ARM_COLOR = np.array([0.25, 0.45, 0.75, 1.0])
_PATH_COLORS = (0xD62728, 0x2CA02C, 0x9467BD, 0xFF7F0E, 0x17BECF, 0x8C564B)
# meshcat cylinders are along y; URDF/fcl cylinders along z: +90° about x maps y to z.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


@dataclass
class ReplayScene:
    """What :func:`build_scene` drew.

    Attributes:
        geometry: Meshcat paths of the robot's geometry (``robot/visuals/<name>``).
        end_effectors: Frames whose paths and capture targets are drawn.
        obstacles: Obstacle names.
        frames: Key frames of the animation.
        fps: Key frames per second of trajectory time.
        duration: Trajectory duration [s].
        at_time: Time the robot is shown at before playing [s].
    """

    geometry: list[str]
    end_effectors: list[str]
    obstacles: list[str]
    frames: int
    fps: float
    duration: float
    at_time: float = 0.0


def default_package_dirs(robot: SpaceRobot) -> list[Path]:
    """Where ``package://`` meshes resolve: the URDF's folder and example-robot-data's."""
    dirs = [robot.urdf_path.parent]
    try:
        from ..robot_data import package_dirs
    except ImportError:
        return dirs
    try:
        return dirs + package_dirs()
    except InputError:  # example-robot-data not installed: only the URDF's folder
        return dirs


def visual_model(
    robot: SpaceRobot, package_dirs: Sequence[str | Path] | None = None
) -> pin.GeometryModel:
    """Geometry to draw: the URDF's visuals, collisions where a joint has none, else sticks.

    Args:
        robot: The robot.
        package_dirs: Folders where ``package://`` URIs resolve; default
            :func:`default_package_dirs`.

    Returns:
        A geometry model; geometry without a material is coloured (base gold,
        arms blue).

    Raises:
        RobotError: The URDF's geometry does not load (e.g. a mesh is missing).
    """
    dirs = [str(p) for p in (default_package_dirs(robot) if package_dirs is None else package_dirs)]
    visual = _geometry(robot, pin.GeometryType.VISUAL, dirs)
    covered = {g.parentJoint for g in visual.geometryObjects}
    if covered != set(range(1, robot.model.njoints)):  # collision meshes only when needed
        for g in _geometry(robot, pin.GeometryType.COLLISION, dirs).geometryObjects:
            if g.parentJoint not in covered:
                visual.addGeometryObject(g)
    covered = {g.parentJoint for g in visual.geometryObjects}
    for jid in range(1, robot.model.njoints):
        if jid not in covered:
            for g in _sticks(robot.model, jid):
                visual.addGeometryObject(g)
    for g in visual.geometryObjects:
        if tuple(np.round(g.meshColor, 6)) == _DEFAULT_COLOR and not g.overrideMaterial:
            g.meshColor = _BASE_COLOR if g.parentJoint == 1 else _ARM_COLOR
    return visual


def _geometry(robot: SpaceRobot, kind: pin.GeometryType, dirs: list[str]) -> pin.GeometryModel:
    try:
        return pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), kind, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotError(
            robot.urdf_path.name,
            f"geometry does not load ({first}); give the folders where its package:// meshes "
            f"resolve (looked in {', '.join(dirs)})",
        ) from exc


def _sticks(model: pin.Model, jid: int) -> list[pin.GeometryObject]:
    """Cylinders from joint ``jid`` to its child joints and body frames, and a ball on it."""
    ends = [
        model.jointPlacements[k].translation
        for k in range(jid + 1, model.njoints)
        if model.parents[k] == jid
    ] + [
        f.placement.translation
        for f in model.frames
        if f.parentJoint == jid and f.type == pin.FrameType.BODY
    ]
    frame = model.getFrameId(model.names[jid], pin.FrameType.JOINT)
    name = model.names[jid]
    out = [
        pin.GeometryObject(
            f"{name}_ball", jid, frame, pin.SE3.Identity(), coal.Sphere(1.5 * STICK_RADIUS)
        )
    ]
    for i, end in enumerate(e for e in ends if np.linalg.norm(e) > 1e-6):
        length = float(np.linalg.norm(end))
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), end / length)
        placement = pin.SE3(rotation.toRotationMatrix(), end / 2)
        out.append(
            pin.GeometryObject(
                f"{name}_stick{i}", jid, frame, placement, coal.Cylinder(STICK_RADIUS, length)
            )
        )
    return out


def frame_times(duration: float, fps: float = FPS) -> np.ndarray:
    """Key-frame times [s]: every 1/fps s from 0, the last one clamped to the end."""
    count = int(np.ceil(duration * fps - 1e-9)) + 1
    return np.minimum(np.arange(count) / fps, duration)


def _homogeneous(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = position
    return T


def _base_transform(base: np.ndarray) -> np.ndarray:
    return _homogeneous(pin.Quaternion(base[3:7]).normalized().toRotationMatrix(), base[:3])


def _obstacle_object(obstacle: ObstacleSpec):
    size = np.asarray(obstacle.size, float)
    if obstacle.shape == "box":
        return mg.Box(size.tolist()), np.eye(4)
    if obstacle.shape == "sphere":
        return mg.Sphere(float(size[0])), np.eye(4)
    return mg.Cylinder(height=float(size[1]), radius=float(size[0])), _Y_TO_Z


def build_scene(
    vis: meshcat.Visualizer,
    robot: SpaceRobot,
    traj: Trajectory,
    *,
    obstacle_specs: Sequence[ObstacleSpec] | None = None,
    frames: Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] | None = None,
    fps: float = FPS,
    at_time: float | None = None,
) -> ReplayScene:
    """Draw the robot, obstacles, end-effector paths, base frame and targets; set the animation.

    Args:
        vis: A meshcat visualizer (live or recording).
        robot: The robot; its joints must be the file's.
        traj: The trajectory.
        obstacle_specs: Obstacles; default the recorded ones (see :mod:`reactionless_pin.record`).
        frames: End-effector frames; default :func:`reactionless_pin.viz.end_effectors`.
        package_dirs: Where meshes resolve; default :func:`default_package_dirs`.
        fps: Key frames per second of trajectory time (> 0).
        at_time: If given, show the robot at this time [s] with the animation
            loaded paused; otherwise at t = 0 with the animation playing once.

    Returns:
        What was drawn.

    Raises:
        InputError: The robot does not match the file, ``fps`` ≤ 0, or
            ``at_time`` is outside [0, duration].
        FrameNotFound: An end-effector frame is not in the robot.
        RobotError: The URDF's geometry does not load.
    """
    _check_scene_request(robot, traj, fps, at_time)
    frames = end_effectors(robot, traj) if frames is None else list(frames)
    for f in frames:
        robot.frame_id(f)
    specs = obstacles(traj) if obstacle_specs is None else list(obstacle_specs)

    geometry = visual_model(robot, package_dirs)
    viz = MeshcatVisualizer(robot.model, None, geometry)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName="robot")
    _draw_obstacles(vis, specs)
    paths = frame_paths(robot, traj, frames)
    _draw_paths_and_targets(vis, frames, paths)
    radius = _radius(traj, paths, specs)
    vis["base_frame"].set_object(mg.triad(0.3 * radius))

    shown = 0.0 if at_time is None else float(at_time)
    theta, base = poses_at(traj, [shown])
    viz.display(configuration(robot, theta[0], base[0]))
    vis["base_frame"].set_transform(_base_transform(base[0]))
    times = frame_times(traj.duration, fps)
    animation = _animation(vis, viz, robot, traj, times, fps)
    vis.set_animation(animation, play=at_time is None, repetitions=1)
    _place_camera(vis, robot, radius)
    return ReplayScene(
        geometry=[
            viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in geometry.geometryObjects
        ],
        end_effectors=frames,
        obstacles=[o.name for o in specs],
        frames=int(times.size),
        fps=float(fps),
        duration=traj.duration,
        at_time=shown,
    )


def _check_scene_request(robot: SpaceRobot, traj: Trajectory, fps: float, at_time) -> None:
    """Raise :class:`InputError` for another robot's file, fps ≤ 0 or a time outside the file."""
    check_robot(robot, traj)
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps = {fps} must be a positive number of frames per second")
    if at_time is not None and not 0.0 <= at_time <= traj.duration:
        raise InputError(
            f"time {at_time} s is outside the trajectory [0, {traj.duration:.6g}] s; "
            f"pick one inside"
        )


def _draw_obstacles(vis: meshcat.Visualizer, specs: Sequence[ObstacleSpec]) -> None:
    """Each obstacle as a translucent red solid at its pose, under ``obstacles/<name>``."""
    for obstacle in specs:
        obj, intrinsic = _obstacle_object(obstacle)
        node = vis["obstacles"][obstacle.name]
        node.set_object(obj, mg.MeshPhongMaterial(color=0xCC3333, opacity=0.6, transparent=True))
        node.set_transform(_homogeneous(obstacle_rotation(obstacle), obstacle.position) @ intrinsic)


def _draw_paths_and_targets(vis: meshcat.Visualizer, frames: Sequence[str], paths) -> None:
    """Each end effector's path (``paths/<frame>``) and a sphere at its end (``targets/...``)."""
    for i, name in enumerate(frames):
        color = _PATH_COLORS[i % len(_PATH_COLORS)]
        vis["paths"][name].set_object(
            mg.Line(
                mg.PointsGeometry(paths[:, i].T.astype(np.float32)),
                mg.LineBasicMaterial(color=color, linewidth=2),
            )
        )
        vis["targets"][name].set_object(mg.Sphere(TARGET_RADIUS), mg.MeshPhongMaterial(color=color))
        vis["targets"][name].set_transform(_homogeneous(np.eye(3), paths[-1, i]))


def _animation(vis, viz, robot, traj, times, fps) -> Animation:
    """One key frame per time: every geometry's pose and the base triad's."""
    animation = Animation(default_framerate=fps)
    thetas, bases = poses_at(traj, times)
    try:
        for k, (theta, base) in enumerate(zip(thetas, bases, strict=True)):
            frame = animation.at_frame(vis, k)
            viz.viewer = frame  # MeshcatVisualizer writes the placements into the key frame
            viz.display(configuration(robot, theta, base))
            frame["base_frame"].set_transform(_base_transform(base))
    finally:
        viz.viewer = vis
    return animation


def _radius(traj, paths, specs) -> float:
    """Distance [m] from the world origin to the farthest moving point or obstacle (≥ 0.5 m)."""
    points = [
        paths.reshape(-1, 3),
        traj.base[:, :3],
        *(np.asarray(o.position)[None] for o in specs),
    ]
    return max(float(np.linalg.norm(np.vstack(points), axis=1).max()), 0.5)


def _place_camera(vis, robot, radius) -> None:
    """View the whole motion: from the plane normal (planar) or obliquely (spatial).

    meshcat 0.3's orbit controls always aim at the world origin, so the camera
    is placed relative to it (the base starts near it).
    """
    if robot.planar:  # tilted so that the plane's second axis points up on screen
        offset = radius * (2.0 * robot.plane_normal - 0.5 * plane_axes(robot.plane_normal)[1])
    else:
        offset = radius * np.array([1.4, -1.4, 1.0])
    # The camera sits in meshcat's y-up "rotated" frame: world (x, y, z) is (x, z, -y) there.
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


# ------------------------------------------------------------------ static page
class _Replies:
    """The bridge's reply socket, in process: keeps the last reply."""

    def __init__(self):
        self.last = b""

    def send(self, data: bytes) -> None:
        self.last = data


class _InProcessWindow:
    """A meshcat ``ViewerWindow`` that runs meshcat's server logic here, with no socket.

    Commands go to ``ZMQWebSocketBridge.handle_zmq`` (its scene tree and object
    cache); ``get_scene`` returns meshcat's static page of that tree.
    """

    def __init__(self):
        bridge = ZMQWebSocketBridge.__new__(ZMQWebSocketBridge)  # no sockets, no I/O loop
        bridge.tree = SceneTree()
        bridge.websocket_pool = set()
        bridge.zmq_socket = self._replies = _Replies()
        self._bridge = bridge

    def send(self, command) -> None:
        data = command.lower()
        self._bridge.handle_zmq(
            [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        )
        if self._replies.last != b"ok":
            raise RuntimeError(f"meshcat rejected {data['type']}: {self._replies.last!r}")

    def get_scene(self) -> str:
        self._bridge.handle_zmq([b"get_scene"])
        return self._replies.last.decode("utf-8")


def scene_html(robot: SpaceRobot, traj: Trajectory, **options) -> tuple[str, ReplayScene]:
    """The static meshcat page of :func:`build_scene` (``options`` are its keywords).

    Returns:
        The HTML text and what was drawn.
    """
    vis = meshcat.Visualizer(window=_InProcessWindow())
    scene = build_scene(vis, robot, traj, **options)
    return vis.static_html(), scene


def export_html(robot: SpaceRobot, traj: Trajectory, out: str | Path, **options) -> ReplayScene:
    """Write the self-contained replay page atomically.

    Args:
        robot, traj: As :func:`build_scene`.
        out: The ``.html`` file; its folder must exist.
        **options: Keywords of :func:`build_scene` (``at_time``, ``fps``, ...).

    Raises:
        InputError: The output folder does not exist, or as :func:`build_scene`.
    """
    out = require_output_folder(out)
    html, scene = scene_html(robot, traj, **options)
    atomic_write(out, lambda handle: handle.write(html.encode("utf-8")))
    return scene


# ------------------------------------------------------------------ live server
class _LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's server with its web server bound to 127.0.0.1 (meshcat binds all), and
    its ZeroMQ socket in a context of its own, so that :meth:`LiveReplay.close` can wait
    for exactly that socket's release by terminating the context."""

    def __init__(self, **kwargs):
        self.context = zmq.Context()  # meshcat's default: one context for every bridge
        super().__init__(**kwargs)

    def make_app(self):
        app = super().make_app()
        listen = app.listen

        def listen_loopback(port, **kwargs):
            self.http_server = listen(port, address=LOOPBACK, **kwargs)
            return self.http_server

        app.listen = listen_loopback
        return app


class LiveReplay:
    """A running replay server. Stop it with :meth:`close` (or use it as a context manager).

    Attributes:
        url: Page to open in a browser (``http://127.0.0.1:<port>/static/``).
        zmq_url: The server's command socket (``tcp://127.0.0.1:<port>``).
        scene: What was drawn.
    """

    def __init__(self, bridge: _LoopbackBridge, thread: threading.Thread, vis, scene):
        self._bridge = bridge
        self._thread = thread
        self._vis = vis
        self.url: str = bridge.web_url
        self.zmq_url: str = bridge.zmq_url
        self.scene: ReplayScene = scene

    def close(self) -> None:
        """Stop the server and release its ports."""
        bridge = self._bridge

        def shutdown():
            bridge.http_server.stop()
            bridge.zmq_stream.close()
            bridge.ioloop.stop()

        bridge.ioloop.add_callback(shutdown)
        self._thread.join(timeout=10)
        self._vis.window.zmq_socket.close(linger=0)
        # Tornado closed the web port in the server thread. ZeroMQ releases a closed
        # socket's port later, in its own I/O thread; terminating the bridge's context
        # waits for that, so "closed" means "released". (Probing the ports instead waited
        # out its timeout whenever another process's server had taken a port since:
        # meshcat hands out ports in order from 7000 and 6000.)
        if not self._thread.is_alive():  # else its socket may still be in use there
            bridge.context.destroy(linger=0)

    def __enter__(self) -> LiveReplay:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _run_server(ready: queue.Queue) -> None:
    asyncio.set_event_loop(asyncio.new_event_loop())
    try:
        bridge = _LoopbackBridge(host=LOOPBACK)
    except Exception as exc:  # reported to the caller's thread
        ready.put(exc)
        return
    ready.put(bridge)
    bridge.run()
    bridge.zmq_socket.close(linger=0)


def serve(robot: SpaceRobot, traj: Trajectory, **options) -> LiveReplay:
    """Start a meshcat server on 127.0.0.1 in a background thread and draw the replay.

    Args:
        robot, traj: As :func:`build_scene`.
        **options: Keywords of :func:`build_scene`.

    Returns:
        The running server; its ``url`` is the page to open.

    Raises:
        InputError: As :func:`build_scene` (the server is stopped again).
        RuntimeError: The server could not start (no free port).
    """
    check_robot(robot, traj)
    ready: queue.Queue = queue.Queue()
    thread = threading.Thread(target=_run_server, args=(ready,), name="meshcat-server", daemon=True)
    thread.start()
    bridge = ready.get(timeout=30)
    if isinstance(bridge, Exception):
        raise RuntimeError(f"the meshcat server did not start: {bridge}") from bridge
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
        vis = meshcat.Visualizer(zmq_url=bridge.zmq_url)
    live = LiveReplay(bridge, thread, vis, None)
    try:
        live.scene = build_scene(vis, robot, traj, **options)
    except BaseException:
        live.close()
        raise
    return live
