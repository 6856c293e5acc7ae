"""Replay scene, static page, live server, figures and the replay/plot commands."""

from __future__ import annotations

import base64
import contextlib
import os
import re
import signal
import subprocess
import sys
import textwrap
import urllib.request
from dataclasses import replace
from pathlib import Path

import matplotlib.image
import numpy as np
import pinocchio as pin
import pytest
import trimesh
import umsgpack

from reactionless_pin.cli import build_parser
from reactionless_pin.errors import FrameNotFound, InputError, TrajectoryFileError
from reactionless_pin.extend import Extender, KnotState
from reactionless_pin.limits import Limits
from reactionless_pin.record import PlanRecord
from reactionless_pin.retime import retime_trajectory
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.trajectory import Trajectory
from reactionless_pin.viz import (
    arm_groups,
    configuration,
    end_effectors,
    figures,
    frame_paths,
    obstacles,
    poses_at,
    replay,
    robot_for,
)

from .conftest import TABLE1_CAPTURE, TABLE1_START

#: Start of the spatial robot (robots/urdf/spatial_dual_arm.urdf, its comment) and a target.
SPATIAL_START = np.array([2.3562, -0.2618, -2.8798, 0.7854, -0.2618, -0.2618])
SPATIAL_TARGET = SPATIAL_START + np.array([0.3, 0.3, 0.3, -0.3, 0.3, 0.3])

OBSTACLES = [
    {"shape": "box", "size": [0.4, 0.4, 0.4], "position": [2.0, 1.0, 0.0], "name": "crate"},
    {"shape": "sphere", "size": [0.3], "position": [-2.0, 2.0, 0.0], "name": "ball"},
    {
        "shape": "cylinder",
        "size": [0.2, 1.0],
        "position": [-2.0, -1.5, 0.0],
        "orientation": [0.3826834, 0.0, 0.0, 0.9238795],  # 45° about x
        "name": "post",
    },
]


def reactionless_file(robot: SpaceRobot, start, target, steps: int, path: Path) -> Path:
    """A forward-time trajectory file: rest at ``start``, extend knots toward ``target``."""
    limits = Limits.for_robot(robot, 1.0, 10.0)
    zero = np.zeros(robot.n)
    edge = Extender(robot, limits).extend(KnotState(start, zero, zero), target, steps=steps)
    assert len(edge) == steps, edge.stopped  # the fixture needs the whole edge
    theta = np.vstack([start, edge.theta])
    w = np.vstack([zero, edge.w])
    a = np.vstack([zero, edge.a])
    com = robot.com_offset(start)
    meta = {
        "urdf": str(robot.urdf_path),
        "planar": robot.planar,
        "end_effectors": ["arm1_ee", "arm2_ee"],
        "scenario": {"obstacles": OBSTACLES},
        "start": list(start),
        "com": com.tolist(),
        "limits": {
            "acceleration": limits.acceleration.tolist(),
            "jerk": limits.jerk.tolist(),
            "velocity": limits.velocity.tolist(),
        },
    }
    traj = Trajectory.from_knots(robot, 0.01 * np.arange(len(theta)), theta, w, a, com, meta)
    return traj.save(path)


def write_planar_file(path: Path) -> Path:
    """Planar Table-1 robot: 3 s from rest at the Table-1 start toward its capture configuration."""
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    return reactionless_file(robot, TABLE1_START, TABLE1_CAPTURE, 300, path)


@pytest.fixture(scope="module")
def planar_path(tmp_path_factory) -> Path:
    return write_planar_file(tmp_path_factory.mktemp("viz") / "planar.npz")


@pytest.fixture(scope="module")
def planar(planar_path):
    traj = Trajectory.load(planar_path)
    return robot_for(traj), traj


@pytest.fixture(scope="module")
def spatial(tmp_path_factory):
    robot = SpaceRobot.from_urdf("spatial_dual_arm")
    path = tmp_path_factory.mktemp("viz") / "spatial.npz"
    reactionless_file(robot, SPATIAL_START, SPATIAL_TARGET, 200, path)
    traj = Trajectory.load(path)
    return robot_for(traj), traj


@pytest.fixture(scope="module")
def retimed(planar, planar_path):
    robot, traj = planar
    result = retime_trajectory(robot, traj, 1.5 * traj.duration, k=4, original=planar_path)
    path = result.trajectory.save(planar_path.parent / "planar_retimed.npz")
    return Trajectory.load(path), result.scaling


def decode_commands(html: str) -> list[dict]:
    """The meshcat commands a static page replays (msgpack in data: URIs)."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]*)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def last_transform(cmds: list[dict], path: str) -> np.ndarray:
    matrices = [c["matrix"] for c in cmds if c["type"] == "set_transform" and c["path"] == path]
    return np.asarray(matrices[-1], dtype=float).reshape(4, 4).T  # meshcat sends column-major


def geometry_placements(robot, traj, j: int, geometry) -> dict[str, np.ndarray]:
    data = geometry.createData()
    q = configuration(robot, traj.q[j], traj.base[j])
    pin.forwardKinematics(robot.model, robot.data, q)
    pin.updateGeometryPlacements(robot.model, robot.data, geometry, data)
    return {g.name: data.oMg[i].homogeneous for i, g in enumerate(geometry.geometryObjects)}


# ------------------------------------------------------------------ helpers
def test_end_effectors_default_to_the_tips_of_the_leaf_joints(planar):
    robot, traj = planar
    bare = replace(traj, record=PlanRecord())
    assert end_effectors(robot, bare) == ["arm1_ee", "arm2_ee"]
    wrong = replace(traj, record=PlanRecord(end_effectors=("x",)))
    with pytest.raises(FrameNotFound, match="'x'"):
        end_effectors(robot, wrong)


def test_arm_groups_follow_the_kinematic_tree(planar):
    robot, _ = planar
    assert arm_groups(robot) == [["joint1", "joint2", "joint3"], ["joint4", "joint5", "joint6"]]


def test_poses_at_interpolates_between_samples(planar):
    _, traj = planar
    theta, base = poses_at(traj, traj.t[[0, 10, -1]])
    np.testing.assert_array_equal(theta, traj.q[[0, 10, -1]])
    np.testing.assert_allclose(base, traj.base[[0, 10, -1]], rtol=0, atol=1e-15)
    mid = 0.5 * (traj.t[4] + traj.t[5])
    theta, base = poses_at(traj, [mid])
    # Linear interpolation: the midpoint of the two samples, to round-off.
    np.testing.assert_allclose(theta[0], 0.5 * (traj.q[4] + traj.q[5]), rtol=0, atol=1e-15)
    assert abs(np.linalg.norm(base[0, 3:]) - 1.0) < 1e-15


def test_obstacles_from_metadata_and_their_errors(planar):
    _, traj = planar
    specs = obstacles(traj)
    assert [o.name for o in specs] == ["crate", "ball", "post"]
    np.testing.assert_allclose(np.linalg.norm(specs[2].orientation), 1.0, rtol=0, atol=1e-15)
    cone = {"shape": "cone", "size": [1], "position": [0, 0, 0]}
    bad = replace(traj, record=PlanRecord(scenario_table={"obstacles": [cone]}))
    with pytest.raises(TrajectoryFileError, match=r"obstacles\[0\]\.shape"):
        obstacles(bad, "f.npz")
    box = {**cone, "shape": "box"}
    bad = replace(traj, record=PlanRecord(scenario_table={"obstacles": [box]}))
    with pytest.raises(TrajectoryFileError, match=r"obstacles\[0\]\.size' must be 3") as info:
        obstacles(bad, "f.npz")
    assert (info.value.path, info.value.key) == ("f.npz", "meta.scenario.obstacles[0].size")


# ------------------------------------------------------------------- replay
def test_static_page_is_self_contained(planar, tmp_path):
    robot, traj = planar
    scene = replay.export_html(robot, traj, tmp_path / "replay.html")
    html = (tmp_path / "replay.html").read_text()
    viewer_js = Path(sys.modules["meshcat"].__file__).parent / "viewer" / "dist" / "main.min.js"
    assert viewer_js.read_text()[:2000] in html  # the viewer is inlined, not linked
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", html)
    tail = html.split("new MeshCat.Viewer", 1)[1]
    assert re.findall(r"fetch\(", tail) and not re.findall(r'fetch\("(?!data:)', tail)
    assert scene.frames == len(replay.frame_times(traj.duration)) == 91  # 3 s at 30 fps, +1


def test_scene_holds_robot_obstacles_paths_targets_and_base_frame(planar):
    robot, traj = planar
    html, scene = replay.scene_html(robot, traj)
    cmds = decode_commands(html)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    geometry = replay.visual_model(robot)
    names = [g.name for g in geometry.geometryObjects]
    assert names == ["base_0"] + [f"arm{a}_link{k}_0" for a in (1, 2) for k in (1, 2, 3)]
    assert {f"/meshcat/robot/visuals/{n}" for n in names} <= objects
    for name in ("crate", "ball", "post"):
        assert f"/meshcat/obstacles/{name}" in objects
    for ee in ("arm1_ee", "arm2_ee"):
        assert {f"/meshcat/paths/{ee}", f"/meshcat/targets/{ee}"} <= objects
    assert "/meshcat/base_frame" in objects
    assert scene.geometry == [f"robot/visuals/{n}" for n in names]

    # Capture targets at the final end-effector positions (exact copies of the FK values).
    final = frame_paths(robot, traj, ["arm1_ee", "arm2_ee"], [traj.t.size - 1])[0]
    for i, ee in enumerate(("arm1_ee", "arm2_ee")):
        np.testing.assert_allclose(
            last_transform(cmds, f"/meshcat/targets/{ee}")[:3, 3], final[i], rtol=0, atol=1e-12
        )
    # The cylinder's meshcat y axis is the obstacle's z axis (45° about x here).
    post = last_transform(cmds, "/meshcat/obstacles/post")
    c = np.cos(np.pi / 4)
    np.testing.assert_allclose(post[:3, 1], [0.0, -c, c], rtol=0, atol=1e-6)  # quaternion 7 digits


def test_animation_key_frames_are_the_robot_poses(planar):
    robot, traj = planar
    html, scene = replay.scene_html(robot, traj)
    cmds = decode_commands(html)
    (animation,) = [c for c in cmds if c["type"] == "set_animation"]
    assert animation["options"]["play"] is True
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    assert set(scene.geometry) | {"base_frame"} <= {p.removeprefix("/meshcat/") for p in clips}
    geometry = replay.visual_model(robot)
    expected = geometry_placements(robot, traj, traj.t.size - 1, geometry)
    clip = clips["/meshcat/robot/visuals/arm1_link3_0"]
    assert clip["fps"] == replay.FPS
    tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
    assert [k["time"] for k in tracks[".position"]] == list(range(scene.frames))
    # The last key frame is the last sample (t = 3 s is exactly frame 90).
    np.testing.assert_allclose(
        tracks[".position"][-1]["value"], expected["arm1_link3_0"][:3, 3], rtol=0, atol=1e-12
    )
    first = geometry_placements(robot, traj, 0, geometry)
    np.testing.assert_allclose(
        last_transform(cmds, "/meshcat/robot/visuals/arm1_link3_0"),
        first["arm1_link3_0"],
        rtol=0,
        atol=1e-12,
    )


def test_at_time_shows_that_pose_with_the_animation_paused(planar):
    robot, traj = planar
    html, scene = replay.scene_html(robot, traj, at_time=traj.duration)
    cmds = decode_commands(html)
    (animation,) = [c for c in cmds if c["type"] == "set_animation"]
    assert animation["options"]["play"] is False
    final = geometry_placements(robot, traj, traj.t.size - 1, replay.visual_model(robot))
    np.testing.assert_allclose(
        last_transform(cmds, "/meshcat/robot/visuals/arm2_link3_0"),
        final["arm2_link3_0"],
        rtol=0,
        atol=1e-12,
    )
    with pytest.raises(InputError, match="outside the trajectory"):
        replay.scene_html(robot, traj, at_time=traj.duration + 1.0)


def test_spatial_scene(spatial):
    robot, traj = spatial
    html, scene = replay.scene_html(robot, traj)
    objects = {c["path"] for c in decode_commands(html) if c["type"] == "set_object"}
    assert {f"/meshcat/{g}" for g in scene.geometry} <= objects
    assert len(scene.geometry) == 7


def test_collision_geometry_and_sticks_where_the_urdf_has_no_visuals(other_planar_urdf, tmp_path):
    robot = SpaceRobot.from_urdf(other_planar_urdf)  # collision boxes, no visuals
    names = [g.name for g in replay.visual_model(robot).geometryObjects]
    assert names == ["bus_0"] + [f"{s}_l{k}_0" for s in ("left", "right") for k in range(3)]

    bare = tmp_path / "bare.urdf"  # no geometry at all
    bare.write_text(
        re.sub(r"<collision>.*?</collision>", "", other_planar_urdf.read_text(), flags=re.S)
    )
    robot = SpaceRobot.from_urdf(bare)
    geometry = replay.visual_model(robot)
    names = [g.name for g in geometry.geometryObjects]
    # A ball per joint (free flyer included) and a stick per child joint or tip frame.
    assert names.count("root_joint_ball") == 1 and "left_j0_stick0" in names
    assert len([n for n in names if "_stick" in n]) == 2 + 3 + 3  # base: 2 mounts; 3 per arm
    traj = Trajectory.from_knots(
        robot,
        np.array([0.0, 0.01]),
        np.zeros((2, robot.n)),
        np.zeros((2, robot.n)),
        np.zeros((2, robot.n)),
        np.zeros(3),
        {},
    )
    placements = geometry_placements(robot, traj, 0, geometry)
    tip = frame_paths(robot, traj, ["left_gripper"], [0])[0, 0]
    stick = geometry.geometryObjects[geometry.getGeometryId("left_j2_stick0")]
    # The stick's far end (half its length along its z axis) is the tip frame.
    end = placements["left_j2_stick0"] @ np.array([0, 0, stick.geometry.halfLength, 1.0])
    np.testing.assert_allclose(end[:3], tip, rtol=0, atol=1e-12)


def test_meshes_resolve_in_the_package_dirs(tmp_path):
    package = tmp_path / "pkgs" / "boxmesh" / "meshes"
    package.mkdir(parents=True)
    trimesh.creation.box(extents=[1.0, 0.5, 0.25]).export(package / "link.stl")
    urdf = tmp_path / "mesh_robot.urdf"
    urdf.write_text(
        textwrap.dedent(
            """\
            <?xml version="1.0"?>
            <robot name="mesh_robot">
              <link name="base"><inertial><mass value="100"/>
                <inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/></inertial>
                <visual><geometry><mesh filename="package://boxmesh/meshes/link.stl"/></geometry>
                </visual></link>
              <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
                <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
                <limit lower="-3" upper="3" velocity="1" effort="10"/></joint>
              <link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="5"/>
                <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/></inertial></link>
              <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
                <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
                <limit lower="-3" upper="3" velocity="1" effort="10"/></joint>
              <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="5"/>
                <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/></inertial></link>
            </robot>
            """
        )
    )
    robot = SpaceRobot.from_urdf(urdf)
    traj = Trajectory.from_knots(
        robot, np.array([0.0, 0.01]), np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)),
        np.zeros(3), {},
    )  # fmt: skip
    with pytest.raises(InputError, match="package://"):
        replay.visual_model(robot, package_dirs=[tmp_path / "nowhere"])
    html, scene = replay.scene_html(robot, traj, package_dirs=[tmp_path / "pkgs"])
    (base,) = [
        c
        for c in decode_commands(html)
        if c["type"] == "set_object" and c["path"] == "/meshcat/robot/visuals/base_0"
    ]
    mesh = base["object"]["geometries"][0]
    assert (mesh["type"], mesh["format"]) == ("_meshfile", "stl")
    assert "robot/visuals/j1_stick0" in scene.geometry  # l1 has no geometry: a stick


def test_default_package_dirs_start_with_the_urdf_folder(planar):
    robot, _ = planar
    dirs = replay.default_package_dirs(robot)
    assert dirs[0] == robot.urdf_path.parent


def _listening(port: int) -> list[str]:
    """Local addresses (hex, /proc/net format) where a socket of this process listens on
    a TCP port, IPv4 and IPv6 (another process's server, e.g. of a parallel test worker,
    may take the port once it is released)."""
    ours = set()
    for fd in Path("/proc/self/fd").iterdir():
        with contextlib.suppress(OSError):  # fds close while we look
            target = os.readlink(fd)
            if target.startswith("socket:["):
                ours.add(target[8:-1])
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].rsplit(":", 1)
            listens = fields[3] == "0A"  # LISTEN
            if listens and int(hex_port, 16) == port and fields[9] in ours:  # 9: inode
                found.append(address)
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net/tcp")
def test_live_server_listens_on_loopback_only(planar):
    robot, traj = planar
    with replay.serve(robot, traj) as live:
        assert live.url.startswith("http://127.0.0.1:") and live.zmq_url.startswith(
            "tcp://127.0.0.1:"
        )
        page = urllib.request.urlopen(live.url, timeout=10).read().decode()
        assert "MeshCat" in page
        ports = [int(live.url.split(":")[2].split("/")[0]), int(live.zmq_url.rsplit(":", 1)[1])]
        for port in ports:
            assert _listening(port) == ["0100007F"]  # 127.0.0.1, and nothing on IPv6
    for port in ports:
        assert _listening(port) == []


# ------------------------------------------------------------------ figures
def _dashed_levels(ax) -> set[float]:
    return {
        round(float(line.get_ydata()[0]), 12)
        for line in ax.get_lines()
        if line.get_linestyle() == "--" and len(set(np.ravel(line.get_ydata()))) == 1
    }


def _check_labels(fig) -> None:
    for ax in fig.axes:
        assert ax.get_title(), "every axes has a title"
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert re.search(r"\[.+\]", label), f"no unit in {label!r} ({ax.get_title()})"


def _check_png(path: Path) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = matplotlib.image.imread(path)
    assert image.shape[0] > 500 and image.std() > 0.05  # drawn, not blank


def test_planar_figure_set(planar, tmp_path):
    robot, traj = planar
    fig = figures.figure_set(robot, traj)
    _check_labels(fig)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("Initial (dashed) and final (solid)") and fig.axes[0].name != "3d"
    assert fig.axes[0].get_xlabel() == "x [m]" and fig.axes[0].get_ylabel() == "y [m]"
    assert "Base angular rate" in titles[1]
    assert sum("joint velocities" in t for t in titles) == 2  # arm by arm
    for ax in fig.axes[2:]:
        assert _dashed_levels(ax) == {1.0, -1.0}  # the 1 rad/s and 1 rad/s² limits
    assert _dashed_levels(fig.axes[1]) == {figures.BASE_RATE_BOUND}
    out = figures.save_figure(fig, tmp_path / "fig.png")
    _check_png(out)
    assert not list(tmp_path.glob(".*.tmp"))


def test_configuration_plot_draws_the_final_pose(planar):
    robot, traj = planar
    ax = figures.plot_configurations(robot, traj)
    final = frame_paths(robot, traj, ["arm1_ee", "arm2_ee"], [traj.t.size - 1])[0]
    solid = [line for line in ax.get_lines() if line.get_linestyle() == "-"]
    ends = np.vstack([np.column_stack(line.get_data()) for line in solid])
    for point in final[:, :2]:  # the tip of each final arm is on a solid line
        assert np.min(np.linalg.norm(ends - point, axis=1)) < 1e-12
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "arm1_ee path" in legend and "initial configuration" in legend
    assert len(ax.patches) == 3 + 2  # three obstacles, two base outlines


def test_base_rate_plot_is_the_crba_rate(planar):
    robot, traj = planar
    ax = figures.plot_base_rates(robot, traj)
    (rate,) = [line for line in ax.get_lines() if line.get_linestyle() == "-"]
    expected = np.abs(traj.base_angular_velocity(robot) @ robot.plane_normal)
    y = rate.get_ydata()
    np.testing.assert_array_equal(np.nan_to_num(y), expected)
    assert ax.get_yscale() == "log" and np.nanmax(y) < figures.BASE_RATE_BOUND


def test_spatial_figure_set(spatial, tmp_path):
    robot, traj = spatial
    fig = figures.figure_set(robot, traj)
    _check_labels(fig)
    assert fig.axes[0].name == "3d" and fig.axes[0].get_zlabel() == "z [m]"
    labels = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert labels[:3] == ["about base x", "about base y", "about base z"]
    _check_png(figures.save_figures(robot, traj, tmp_path / "spatial.png"))
    with pytest.raises(InputError, match="3-D axes"):
        figures.plot_configurations(robot, traj, ax=figures._new_axes())


def test_retimed_figure_set(planar, retimed, tmp_path):
    robot, original = planar
    traj, scaling = retimed
    assert traj.record.time_scaling.boundaries == tuple(scaling.boundaries.tolist())
    fig = figures.figure_set(robot, traj, original=original)
    _check_labels(fig)
    scale_ax, vel_ax, acc_ax = fig.axes[-3:]
    assert scale_ax.get_title().startswith("Time scaling dt/dτ")
    (curve,) = [line for line in scale_ax.get_lines() if line.get_linestyle() == "-"]
    t, s = curve.get_data()
    # The plotted function is timescale's own s(t) (same local-time convention).
    np.testing.assert_allclose(s, scaling.scale(t), rtol=1e-12, atol=0)
    assert abs(s[-1] - 1.0) < 1e-6  # s2 = 1 keeps the capture velocity (IPOPT tolerance)
    boundaries = [ln for ln in scale_ax.get_lines() if ln.get_linestyle() == ":"]
    assert len(boundaries) == scaling.k
    assert _dashed_levels(vel_ax) == {1.0, -1.0} and _dashed_levels(acc_ax) == {1.0, -1.0}
    # Original (dotted) over the original duration, scaled (solid) over the new one.
    dotted = [ln for ln in vel_ax.get_lines() if ln.get_linestyle() == ":"]
    assert dotted[0].get_xdata()[-1] == pytest.approx(original.duration, abs=1e-12)
    _check_png(figures.save_figure(fig, tmp_path / "retimed.png"))

    alone = figures.figure_set(robot, traj)  # no original: the scaling function only
    assert alone.axes[-1].get_title().startswith("Time scaling")
    assert len(alone.axes) == len(fig.axes) - 2


def test_time_scaling_rejects_constants_of_another_file(planar, retimed, spatial):
    _, original = planar
    traj, scaling = retimed
    with pytest.raises(InputError, match="duration"):
        figures.plot_time_scaling(original, traj, scaling.a, 2 * scaling.b, scaling.boundaries)
    with pytest.raises(InputError, match="span"):
        figures.plot_time_scaling(original, traj, scaling.a, scaling.b, scaling.boundaries * 2)
    with pytest.raises(InputError, match="needs k-1"):
        figures.scaling_constants({"a": [1.0], "b": [1.0, 2.0], "boundaries": [0, 1]})
    with pytest.raises(InputError, match="> 0"):
        figures.scaling_constants({"a": [-2.0], "b": [1.0], "boundaries": [0, 1]})


# ----------------------------------------------------------------- commands
def _run(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


def test_plot_command(planar_path, retimed, tmp_path, capsys):
    retimed_path = planar_path.parent / "planar_retimed.npz"  # its original: planar_path
    assert _run(["plot", str(retimed_path), "--out", str(tmp_path / "b.png")]) == 0
    assert "wrote" in capsys.readouterr().out
    _check_png(tmp_path / "b.png")

    moved = Trajectory.load(retimed_path)  # its recorded original is a file that is gone
    moved = replace(moved, record=replace(moved.record, original=str(tmp_path / "gone.npz")))
    moved.save(tmp_path / "moved.npz")
    assert _run(["plot", str(tmp_path / "moved.npz"), "--out", str(tmp_path / "c.png")]) == 0
    assert "gone.npz" in capsys.readouterr().err
    assert _run(["plot", str(tmp_path / "moved.npz"), "--out", str(tmp_path / "d.png"),
                 "--original", str(planar_path)]) == 0  # fmt: skip


def test_replay_html_command(planar_path, tmp_path, capsys):
    out = tmp_path / "replay.html"
    assert _run(["replay", str(planar_path), "--html", str(out), "--at", "1.5"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    (animation,) = [c for c in decode_commands(out.read_text()) if c["type"] == "set_animation"]
    assert animation["options"]["play"] is False


def test_replay_command_serves_until_interrupted(planar_path):
    """`reactionless replay` serves until Ctrl-C, which is its normal end: exit 0, no
    "interrupted" line. Through the CLI's entry point, as a user runs it (its own signal
    handler; a child of a pytest worker may inherit SIGINT ignored)."""
    script = textwrap.dedent(
        f"""
        import sys
        from reactionless_pin.cli import main
        sys.exit(main(["replay", {str(planar_path)!r}]))
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        line = proc.stdout.readline()
        url = re.search(r"http://127\.0\.0\.1:\d+/static/", line)
        assert url, line + proc.stderr.read()
        assert "MeshCat" in urllib.request.urlopen(url.group(0), timeout=10).read().decode()
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            pytest.fail(f"the replay did not stop on SIGINT: {out!r} {err!r}")
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "replay stopped" in out and "interrupted" not in err


# ---------------------------------------------------------------- bad input
def test_missing_output_folder(planar, planar_path, tmp_path):
    robot, traj = planar
    missing = tmp_path / "no_such_folder"
    for call in (
        lambda: figures.save_figures(robot, traj, missing / "fig.png"),
        lambda: replay.export_html(robot, traj, missing / "replay.html"),
        lambda: _run(["plot", str(planar_path), "--out", str(missing / "fig.png")]),
        lambda: _run(["replay", str(planar_path), "--html", str(missing / "r.html")]),
    ):
        with pytest.raises(InputError, match=f"output folder {re.escape(str(missing))} does not"):
            call()
    assert not missing.exists()
    with pytest.raises(InputError, match=r"unknown figure format '\.xyz'.*\.png"):
        figures.save_figures(robot, traj, tmp_path / "fig.xyz")


def test_robot_that_does_not_match_the_file(planar, planar_path, other_planar_urdf, tmp_path):
    _, traj = planar
    for call in (
        lambda: robot_for(traj, other_planar_urdf),
        lambda: _run(["plot", str(planar_path), "--out", str(tmp_path / "f.png"),
                      "--robot", str(other_planar_urdf)]),
        lambda: _run(["replay", str(planar_path), "--html", str(tmp_path / "r.html"),
                      "--robot", str(other_planar_urdf)]),
    ):  # fmt: skip
        with pytest.raises(InputError, match=r"missing in robot: \['joint1', 'joint2'"):
            call()
    assert list(tmp_path.iterdir()) == []
    robot = SpaceRobot.from_urdf(other_planar_urdf)
    with pytest.raises(InputError, match="joint1"):
        figures.figure_set(robot, traj)
    with pytest.raises(InputError, match="joint1"):
        replay.scene_html(robot, traj)


def test_file_that_violates_the_contract_or_names_no_urdf(planar, tmp_path):
    _, traj = planar
    broken = tmp_path / "broken.npz"
    np.savez(broken, t=traj.t, q=traj.q)
    with pytest.raises(TrajectoryFileError, match="missing keys"):
        _run(["plot", str(broken), "--out", str(tmp_path / "f.png")])
    anonymous = replace(traj, record=PlanRecord())
    anonymous.save(tmp_path / "anonymous.npz")
    with pytest.raises(InputError, match="--robot"):
        _run(["replay", str(tmp_path / "anonymous.npz"), "--html", str(tmp_path / "r.html")])
    assert _run(["replay", str(tmp_path / "anonymous.npz"), "--html", str(tmp_path / "r.html"),
                 "--robot", "planar_dual_arm"]) == 0  # fmt: skip
