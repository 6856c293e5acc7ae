"""Tests of reactionless_pin.collision on the planar dual-arm robot and tiny URDFs.

Planar robot geometry (robots/urdf/planar_dual_arm.urdf), base at the origin
when ``com = robot.com_offset(theta)``: the base box spans |x|, |y| ≤ 0.75,
|z| ≤ 0.25; arm k's joint 1 sits at (0, ±0.75, 0); every link box is
0.8 x 0.12 x 0.12 m centred 0.55 m along its link's x axis, so at θ = 0 arm 1's
first box spans x ∈ [0.15, 0.95], y ∈ [0.69, 0.81].

Distance tolerance 1e-6 m: box–box (triangle distances), sphere–box and
sphere–cylinder (closed forms) and box penetration depths (separating axes) are
exact to round-off (1e-15 m, forward kinematics included); 1e-6 m is the
distance tolerance of fcl's GJK solver (libccd), which measures the cylinder
cases here. A wrong pose, axis, offset or pair is off by 1e-2 m or more.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from reactionless_pin.collision import CONTACT_DEPTH, Clearance, CollisionModel, _PairBounds
from reactionless_pin.errors import CollisionError, InputError, RobotError
from reactionless_pin.obstacles import ObstacleSpec
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.robot_data import package_dirs

from .urdf_factory import OTHER_PLANAR, dual_arm_urdf

TOL = 1e-6  # m, fcl's GJK distance tolerance; see the module docstring
HALF_PI = math.pi / 2
START = np.array([2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708])
ZERO = np.zeros(6)
#: Arm 1 folded back over its first link: link 2 lies along the base's +y face
#: (y ∈ [0.69, 0.81] against the face at y = 0.75: 0.06 m deep), link 3 points +y.
FOLDED_INTO_BASE = np.array([0.0, math.pi, -HALF_PI, 0.0, 0.0, 0.0])
#: Both second links vertical at x = 1, overlapping on y ∈ [-0.2, 0.2] (0.12 m wide).
ARMS_CROSSED = np.array([0.0, -HALF_PI, HALF_PI, 0.0, HALF_PI, -HALF_PI])
LINK_HALF_WIDTH = 0.06
LINK_BOX = (0.8, 0.12, 0.12)
LINK_OFFSET = 0.55
LINKS = [f"arm{a}_link{k}" for a in (1, 2) for k in (1, 2, 3)]


@pytest.fixture(scope="module")
def robot() -> SpaceRobot:
    return SpaceRobot.from_urdf("planar_dual_arm")


def at_origin(robot: SpaceRobot, theta: np.ndarray) -> np.ndarray:
    """The COM that puts the base at the world origin for θ."""
    return robot.com_offset(theta)


def sphere(position, radius: float, name: str = "") -> ObstacleSpec:
    return ObstacleSpec("sphere", np.array([radius]), np.asarray(position, dtype=float), name=name)


def quat_z(angle: float) -> np.ndarray:
    """[qx, qy, qz, qw] of a rotation about z."""
    return np.array([0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)])


def quat_x(angle: float) -> np.ndarray:
    return np.array([math.sin(angle / 2), 0.0, 0.0, math.cos(angle / 2)])


# ---------------------------------------------------------------- pairs
def test_checked_pairs_exclude_adjacent_links(robot):
    model = CollisionModel.from_robot(robot)
    expected = set()
    bodies = ["base", *LINKS]
    adjacent = {("base", "arm1_link1"), ("base", "arm2_link1")} | {
        (f"arm{a}_link{k}", f"arm{a}_link{k + 1}") for a in (1, 2) for k in (1, 2)
    }
    for i, a in enumerate(bodies):
        for b in bodies[i + 1 :]:
            if (a, b) not in adjacent:
                expected.add(tuple(sorted((a, b))))
    assert set(model.checked_pairs) == expected
    assert len(model.checked_pairs) == 15
    assert model.links == ["base", *LINKS]  # the ee links carry no geometry


def test_start_state_is_free_with_positive_clearance(robot):
    model = CollisionModel.from_robot(robot)
    c = model.clearance(START, at_origin(robot, START))
    assert isinstance(c, Clearance)
    assert c.distance > 0.1
    assert model.is_free(START, at_origin(robot, START))


class _Interrupting:
    """Stands in for the checked-pair table: the first look-up raises, as a signal handler would."""

    def __getitem__(self, i):
        raise KeyboardInterrupt


def test_an_exception_in_an_fcl_callback_reaches_the_caller(robot, monkeypatch):
    # python-fcl's Cython callbacks print and drop what they raise ("Exception ignored
    # in: 'fcl.fcl.CollisionCallBack'"): a SIGTERM met inside one printed two
    # tracebacks. Each callback now stops its query and the exception is raised after.
    # (The distance query is the one with callbacks: the free-state test goes pair by
    # pair in Python.)
    dropped = []
    monkeypatch.setattr("sys.unraisablehook", dropped.append)
    model = CollisionModel.from_robot(robot)
    model._elements = dataclasses.replace(model._elements, checked=_Interrupting())
    with pytest.raises(KeyboardInterrupt):
        model.clearance(ARMS_CROSSED, at_origin(robot, ARMS_CROSSED))
    assert dropped == []
    assert model._query.raised is None  # raised once, not again by the next query


# ---------------------------------------------------------------- known distances
def test_sphere_distance_to_link_box_matches_geometry(robot):
    gap, radius = 0.05, 0.1
    top = 0.75 + LINK_HALF_WIDTH  # arm 1 link 1's +y face at θ = 0
    obstacle = sphere([0.55, top + radius + gap, 0.0], radius, name="ball")
    model = CollisionModel.from_robot(robot, [obstacle])
    c = model.clearance(ZERO, at_origin(robot, ZERO))
    assert c.pair == ("arm1_link1", "ball")
    assert abs(c.distance - gap) < TOL


def test_parallel_faces_distance_is_exact(robot):
    """θ = 0: both arms straight along +x, link 2's end face 0.4 m from the base's.

    fcl's GJK box–box distance over-estimates this kind of pose (fcl issue
    #508); the model must not.
    """
    c = CollisionModel.from_robot(robot).clearance(ZERO, at_origin(robot, ZERO))
    assert c.pair in {("base", "arm1_link2"), ("base", "arm2_link2")}
    assert abs(c.distance - 0.4) < TOL


def test_distance_follows_base_placed_by_the_com(robot):
    """Any COM and any θ: the link box sits where robot.frame_positions says."""
    theta = np.array([0.4, -0.9, 0.7, -0.3, 0.8, -0.5])
    com = np.array([0.3, -0.2, 0.1])
    position = robot.frame_positions(theta, ["arm1_link2"], com)[0]
    rotation = robot.frame_rotations(theta, ["arm1_link2"])[0]
    gap, radius = 0.03, 0.05
    centre = position + rotation @ [LINK_OFFSET, LINK_HALF_WIDTH + radius + gap, 0.0]
    model = CollisionModel.from_robot(robot, [sphere(centre, radius)])
    c = model.clearance(theta, com)
    assert c.pair == ("arm1_link2", "obstacle0")
    assert abs(c.distance - gap) < TOL


def test_rotated_box_obstacle_orientation(robot):
    """A box [1.0, 0.1, 0.1] turned 30° about z, its lowest corner 0.1 m above link 1.

    Its lowest point is the corner at (x_c - 0.5 cos30 + 0.05 sin30,
    y_c - 0.5 sin30 - 0.05 cos30); putting it above arm 1 link 1's top face
    makes the distance the vertical gap. Reading the quaternion in fcl's
    (w, x, y, z) order would turn the box about another axis and change it.
    """
    angle, gap = math.radians(30.0), 0.1
    half_l, half_w = 0.5, 0.05
    corner_dx = -half_l * math.cos(angle) + half_w * math.sin(angle)
    corner_dy = -half_l * math.sin(angle) - half_w * math.cos(angle)
    top = 0.75 + LINK_HALF_WIDTH
    centre = np.array([0.55 - corner_dx, top + gap - corner_dy, 0.0])
    box = ObstacleSpec("box", np.array([1.0, 0.1, 0.1]), centre, quat_z(angle), "plank")
    model = CollisionModel.from_robot(robot, [box])
    c = model.clearance(ZERO, at_origin(robot, ZERO))
    assert c.pair == ("arm1_link1", "plank")
    assert abs(c.distance - gap) < TOL
    # Without the rotation the plank's lowest face is higher: the gap grows.
    flat = ObstacleSpec("box", np.array([1.0, 0.1, 0.1]), centre, name="plank")
    d_flat = CollisionModel.from_robot(robot, [flat]).clearance(ZERO, at_origin(robot, ZERO))
    assert abs(d_flat.distance - (centre[1] - half_w - top)) < TOL


def test_cylinder_obstacle_axis_is_z_and_rotates(robot):
    radius, length, gap = 0.1, 0.5, 0.04
    top = 0.75 + LINK_HALF_WIDTH
    upright = ObstacleSpec("cylinder", np.array([radius, length]), np.array([0.55, 0, 0.0]))
    # Upright (axis z): the side faces the link.
    centre = np.array([0.55, top + radius + gap, 0.0])
    spec = ObstacleSpec("cylinder", upright.size, centre)
    c = CollisionModel.from_robot(robot, [spec]).clearance(ZERO, at_origin(robot, ZERO))
    assert c.pair == ("arm1_link1", "obstacle0")
    assert abs(c.distance - gap) < TOL
    # Turned 90° about x (axis along y): the flat end faces the link.
    centre = np.array([0.55, top + length / 2 + gap, 0.0])
    spec = ObstacleSpec("cylinder", upright.size, centre, quat_x(HALF_PI))
    c = CollisionModel.from_robot(robot, [spec]).clearance(ZERO, at_origin(robot, ZERO))
    assert abs(c.distance - gap) < TOL


def test_obstacle_penetration_depth_and_all_shapes_collide(robot):
    top = 0.75 + LINK_HALF_WIDTH
    depth = 0.02
    shapes = [
        ObstacleSpec("sphere", np.array([0.1]), np.array([0.55, top + 0.1 - depth, 0.0])),
        ObstacleSpec("box", np.array([0.2, 0.2, 0.2]), np.array([0.55, top + 0.1 - depth, 0.0])),
        ObstacleSpec("cylinder", np.array([0.1, 0.3]), np.array([0.55, top + 0.1 - depth, 0.0])),
    ]
    for spec in shapes:
        model = CollisionModel.from_robot(robot, [spec])
        c = model.clearance(ZERO, at_origin(robot, ZERO))
        assert c.pair == ("arm1_link1", "obstacle0"), spec.shape
        assert abs(c.distance + depth) < TOL, spec.shape  # fcl's contact depth
        assert not model.is_free(ZERO, at_origin(robot, ZERO)), spec.shape


@pytest.mark.parametrize("margin", [0.0, 0.05])
@pytest.mark.parametrize(
    "shape, size",
    [("box", [0.2, 0.2, 0.2]), ("sphere", [0.1]), ("cylinder", [0.1, 0.2])],
)
def test_obstacle_inside_the_base_is_detected(robot, shape, size, margin):
    """An obstacle wholly inside the base box: no surfaces cross, still a collision."""
    spec = ObstacleSpec(shape, np.array(size), np.zeros(3))
    model = CollisionModel.from_robot(robot, [spec], margin=margin)
    c = model.clearance(ZERO, at_origin(robot, ZERO))
    assert c.pair == ("base", "obstacle0")
    assert c.distance < 0
    if shape != "cylinder":  # fcl's cylinder depth is an MPR estimate
        assert abs(c.distance + 0.35) < TOL  # out through the z faces: 0.25 + 0.1
    assert not model.is_free(ZERO, at_origin(robot, ZERO))


@pytest.mark.parametrize(
    "spec",
    [
        ObstacleSpec("sphere", np.array([0.1]), np.array([0.55, 0.81 + 0.1 + 0.05, 0.0])),
        ObstacleSpec("box", np.array([0.3, 0.1, 0.2]), np.array([0.55, 0.81 + 0.05 + 0.05, 0.0])),
        ObstacleSpec(  # the box turned 90° about z: now 0.3 m along y
            "box",
            np.array([0.3, 0.1, 0.2]),
            np.array([0.55, 0.81 + 0.15 + 0.05, 0.0]),
            quat_z(HALF_PI),
        ),
        ObstacleSpec("cylinder", np.array([0.1, 0.4]), np.array([0.55, 0.81 + 0.1 + 0.05, 0.0])),
        ObstacleSpec(  # the cylinder turned 90° about x: its axis along y
            "cylinder",
            np.array([0.1, 0.4]),
            np.array([0.55, 0.81 + 0.2 + 0.05, 0.0]),
            quat_x(HALF_PI),
        ),
    ],
    ids=["sphere", "box", "box-turned", "cylinder", "cylinder-turned"],
)
def test_margin_for_each_obstacle_shape(robot, spec):
    """Each obstacle 0.05 m above arm 1 link 1's top face (y = 0.81) at θ = 0."""
    com = at_origin(robot, ZERO)
    assert abs(CollisionModel.from_robot(robot, [spec]).clearance(ZERO, com).distance - 0.05) < TOL
    assert CollisionModel.from_robot(robot, [spec], margin=0.049).is_free(ZERO, com)
    assert not CollisionModel.from_robot(robot, [spec], margin=0.051).is_free(ZERO, com)


# ---------------------------------------------------------------- self-collision
def test_arm_folded_into_base_is_detected(robot):
    model = CollisionModel.from_robot(robot)
    com = at_origin(robot, FOLDED_INTO_BASE)
    c = model.clearance(FOLDED_INTO_BASE, com)
    # Links 1 and 2 overlap completely too, but they are adjacent: not reported.
    assert c.pair == ("base", "arm1_link2")
    assert abs(c.distance + 0.06) < TOL
    assert not model.is_free(FOLDED_INTO_BASE, com)


def test_arm_against_other_arm_is_detected(robot):
    model = CollisionModel.from_robot(robot)
    com = at_origin(robot, ARMS_CROSSED)
    c = model.clearance(ARMS_CROSSED, com)
    assert c.pair == ("arm1_link2", "arm2_link2")
    assert abs(c.distance + 0.12) < TOL
    assert not model.is_free(ARMS_CROSSED, com)


def test_ignore_pairs_honoured_in_either_order(robot):
    com = at_origin(robot, FOLDED_INTO_BASE)
    for pair in [("arm1_link2", "base"), ("base", "arm1_link2")]:
        model = CollisionModel.from_robot(robot, ignore_pairs=[pair])
        assert ("arm1_link2", "base") not in model.checked_pairs
        assert model.is_free(FOLDED_INTO_BASE, com)
        c = model.clearance(FOLDED_INTO_BASE, com)
        # Next closest: link 3's lower corners (x = ±0.06, y = 0.9) to link 1's
        # (x = 0.15, y = 0.81): 0.09 m in x and y.
        assert c.pair == ("arm1_link1", "arm1_link3")
        assert abs(c.distance - 0.09 * math.sqrt(2)) < TOL


def test_ignore_pairs_unknown_link_is_an_error(robot):
    with pytest.raises(InputError, match="arm1_lnk2"):
        CollisionModel.from_robot(robot, ignore_pairs=[("arm1_lnk2", "base")])


# ---------------------------------------------------------------- margin
def test_margin_behaviour(robot):
    gap, radius = 0.05, 0.1
    obstacle = sphere([0.55, 0.75 + LINK_HALF_WIDTH + radius + gap, 0.0], radius)
    com = at_origin(robot, ZERO)
    assert CollisionModel.from_robot(robot, [obstacle], margin=0.04).is_free(ZERO, com)
    tight = CollisionModel.from_robot(robot, [obstacle], margin=0.06)
    assert not tight.is_free(ZERO, com)
    with pytest.raises(CollisionError) as info:
        tight.check_state(ZERO, com, "start")
    assert info.value.what == "start"
    assert info.value.pair == ("arm1_link1", "obstacle0")
    assert abs(info.value.depth - 0.01) < TOL
    assert "\n" not in str(info.value)
    CollisionModel.from_robot(robot, [obstacle], margin=0.04).check_state(ZERO, com, "start")


@pytest.mark.parametrize("margin", [-0.01, math.nan, math.inf])
def test_bad_margin_is_an_input_error(robot, margin):
    with pytest.raises(InputError, match="margin") as info:
        CollisionModel.from_robot(robot, margin=margin)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "spec",
    [
        ObstacleSpec("box", np.array([0.4, 0.0, 0.4]), np.zeros(3)),
        ObstacleSpec("box", np.array([0.4, 0.4]), np.zeros(3)),
        ObstacleSpec("sphere", np.array([-0.1]), np.zeros(3)),
        ObstacleSpec("cylinder", np.array([0.1, 0.0]), np.zeros(3)),
        ObstacleSpec("cylinder", np.array([0.1, math.inf]), np.zeros(3)),
        ObstacleSpec("cone", np.array([0.1, 0.2]), np.zeros(3)),
        ObstacleSpec("sphere", np.array([0.1]), np.array([0.0, 1.0])),
        ObstacleSpec("sphere", np.array([0.1]), np.zeros(3), np.array([0.0, 0.0, 0.0, 2.0])),
    ],
)
def test_bad_obstacles_are_input_errors(robot, spec):
    with pytest.raises(InputError) as info:
        CollisionModel.from_robot(robot, [spec])
    assert "\n" not in str(info.value)


def test_obstacle_names_must_be_unique_and_not_links(robot):
    with pytest.raises(InputError, match="unique"):
        CollisionModel.from_robot(robot, [sphere([5, 0, 0], 0.1, "a"), sphere([6, 0, 0], 0.1, "a")])
    with pytest.raises(InputError, match="base"):
        CollisionModel.from_robot(robot, [sphere([5, 0, 0], 0.1, "base")])


def test_wrong_state_shapes_are_input_errors(robot):
    model = CollisionModel.from_robot(robot)
    with pytest.raises(InputError):
        model.is_free(np.zeros(5), np.zeros(3))
    with pytest.raises(InputError):
        model.clearance(ZERO, np.zeros(2))
    with pytest.raises(InputError):
        model.first_collision(ZERO, np.zeros(3))


# ---------------------------------------------------------------- sequences
def test_first_collision_on_a_sequence(robot):
    obstacle = ObstacleSpec("box", np.array([0.3, 0.3, 0.3]), np.array([2.0, 2.0, 0.0]))
    model = CollisionModel.from_robot(robot, [obstacle], margin=0.01)
    com = at_origin(robot, ZERO)
    s = np.linspace(0.0, 1.0, 41)[:, None]
    thetas = (1 - s) * ZERO + s * FOLDED_INTO_BASE
    expected = next(k for k, theta in enumerate(thetas) if not model.is_free(theta, com))
    assert 0 < expected < len(thetas) - 1
    assert model.first_collision(thetas, com) == expected
    assert model.first_collision(thetas[:expected], com) is None
    assert model.first_collision(thetas[expected:], com) == 0


def _brute_min(model: CollisionModel, thetas: np.ndarray, com: np.ndarray):
    """The smallest per-state clearance and the first state attaining it."""
    per_state = [model.clearance(theta, com) for theta in thetas]
    k = int(np.argmin([c.distance for c in per_state]))  # argmin: the first minimum
    return per_state[k], k


def _assert_same_minimum(model: CollisionModel, thetas: np.ndarray, com: np.ndarray):
    """min_clearance equals the brute-force minimum; returns it.

    Both measure the same fcl distance of the same pair at the same poses, only
    possibly with the two objects in the other order: that changes a triangle
    distance by round-off (1e-15 m here) and fcl's GJK distance of a pair with
    a cylinder by up to its tolerance (TOL).
    """
    fast = model.min_clearance(thetas, com)
    brute, k = _brute_min(model, thetas, com)
    names, elements = set(brute.pair), model._elements
    gjk = any(
        allowance > 0
        for (i, j), allowance in zip(elements.pairs, elements.allowance, strict=True)
        if {elements.names[i], elements.names[j]} == names
    )
    assert abs(fast.distance - brute.distance) <= (TOL if gjk else 1e-15), (fast, brute)
    assert (fast.pair, fast.sample) == (brute.pair, k), (fast, brute, k)
    return fast


def _path(start: np.ndarray, end: np.ndarray, count: int, seed: int) -> np.ndarray:
    """States from start to end with a random wiggle (no two equal, no symmetry)."""
    s = np.linspace(0.0, 1.0, count)[:, None]
    wiggle = np.random.default_rng(seed).normal(0.0, 0.05, (count, start.size))
    return (1 - s) * start + s * end + wiggle * np.sin(math.pi * s)


@pytest.mark.parametrize(
    ("post", "target", "expected"),
    [
        ((0.8, -2.6), START - 0.4, "free"),
        ((0.8, -2.6), FOLDED_INTO_BASE, "base"),  # box into box: exact depth
        ((0.5, -2.2), START - 0.4, "post"),  # box into cylinder: fcl's estimated depth
    ],
)
def test_min_clearance_is_the_brute_force_minimum_on_primitives(robot, post, target, expected):
    """Boxes, a sphere and a cylinder, on a path that stays free or ends penetrating."""
    obstacles = [
        sphere([1.5, 1.5, 0.0], 0.3, "ball"),
        ObstacleSpec("box", np.array([0.5, 0.3, 0.4]), np.array([-1.6, -1.2, 0.0]), quat_z(0.7)),
        ObstacleSpec("cylinder", np.array([0.2, 1.0]), np.array([*post, 0.0]), name="post"),
    ]
    model = CollisionModel.from_robot(robot, obstacles, margin=0.01)
    thetas = _path(START + 0.1, target, 60, seed=3)
    com = at_origin(robot, thetas[0])
    fast = _assert_same_minimum(model, thetas, com)
    if expected == "free":
        assert fast.distance > 0 and 0 < fast.sample < len(thetas) - 1
    else:
        assert fast.distance < 0 and expected in fast.pair
    # Every state a jump from the last: the motion bounds are weak, the balls prune.
    _assert_same_minimum(model, np.random.default_rng(4).permutation(thetas), com)


def test_min_clearance_first_state_of_a_tie_and_bad_input(robot):
    model = CollisionModel.from_robot(robot)
    com = at_origin(robot, START)
    a, b = START, START + np.array([0.3, -0.2, 0.1, 0.0, 0.2, -0.1])
    for thetas in (np.array([a, b, b, a, b, a]), np.array([b, a, a, b, a, b])):
        distances = [model.clearance(theta, com).distance for theta in thetas]
        assert distances.count(min(distances)) >= 3  # a tie between states
        assert model.min_clearance(thetas, com).sample == int(np.argmin(distances))
    with pytest.raises(InputError, match="at least one state"):
        model.min_clearance(np.empty((0, 6)), com)
    with pytest.raises(InputError, match="finite"):
        model.min_clearance(np.full((2, 6), np.nan), com)
    with pytest.raises(InputError, match="shape"):
        model.min_clearance(np.zeros((3, 5)), com)


@pytest.fixture(scope="module")
def z1_model() -> tuple[CollisionModel, np.ndarray]:
    """The built-in dual Z1 (meshes, cylinders, a box) with a probe sphere on arm 1's path."""
    robot = SpaceRobot.from_urdf("dual_z1")
    com = robot.com_offset(_Z1_START + 0.5 * (_Z1_CAPTURE - _Z1_START))
    probe = sphere([0.26, 0.518, 0.079], 0.02, "probe")  # met by the gripper (a mesh)
    model = CollisionModel.from_robot(robot, [probe], margin=0.005, package_dirs=package_dirs())
    return model, com


_Z1_START = np.array([-0.1, 0.8, -0.6, 0.8, -0.4, -1.5, -0.1, 0.8, -0.6, 0.8, -0.4, -1.5])
_Z1_CAPTURE = np.array(
    [-0.1156, 1.1185, -0.9504, 0.5523, -0.2677, -1.0213]
    + [-0.1573, 1.198, -0.9981, 1.0695, 0.0195, -1.9803]
)


def test_min_clearance_is_the_brute_force_minimum_on_meshes(z1_model):
    """Dual Z1 from its start to its capture: the gripper meets the probe on the way."""
    model, com = z1_model
    thetas = _path(_Z1_START, _Z1_CAPTURE, 21, seed=5)
    fast = _assert_same_minimum(model, thetas, com)
    assert fast.distance == -CONTACT_DEPTH and "probe" in fast.pair  # mesh contact
    free = CollisionModel.from_robot(model.robot, margin=0.005, package_dirs=package_dirs())
    assert _assert_same_minimum(free, thetas, com).distance > 0


def test_pair_bounds_never_exceed_fcl_distances(z1_model):
    """Every lower bound after one measurement is below fcl's distance at every state."""
    model, com = z1_model
    thetas = _path(_Z1_START, _Z1_CAPTURE, 9, seed=6)
    count, m = len(thetas), len(model.links)
    elements, placed = model._elements, model._placed
    rotations = np.empty((count, *placed.rotations.shape))
    positions = np.empty((count, *placed.positions.shape))
    rotations[:], positions[:] = placed.rotations, placed.positions  # obstacles
    distances = np.empty((len(elements.pairs), count))
    for c, theta in enumerate(thetas):
        model._place(theta, com)
        rotations[c, :m], positions[c, :m] = placed.rotations[:m], placed.positions[:m]
        distances[:, c] = [model._measure(int(i), int(j)) for i, j in elements.pairs]
    rotations = np.ascontiguousarray(rotations.transpose(1, 0, 2, 3))
    positions = np.ascontiguousarray(positions.transpose(1, 0, 2))
    for k in (0, count // 2):
        bounds = _PairBounds(
            elements.pairs,
            elements.centres,
            elements.radii,
            elements.allowance,
            rotations,
            positions,
        )
        assert np.all(bounds.lower <= distances)
        for p in range(len(elements.pairs)):
            bounds.record(p, k, distances[p, k])
        assert np.all(bounds.lower[:, k] == np.inf)
        others = np.arange(count) != k
        assert np.all(bounds.lower[:, others] <= distances[:, others])
        assert np.any(bounds.lower[:, others] > 0.0)  # the motion bounds are not vacuous


@pytest.fixture(scope="module")
def ur5_model(tmp_path_factory) -> CollisionModel:
    """A composed dual UR5: meshes and a box only (no cylinder), margin 13.5 mm.

    Its start pose below has several pairs 13.9-15 mm apart: they are measured at
    every state and decide where a sequence first comes closer than the margin.
    """
    from reactionless_pin.compose import compose_dual_arm

    path = compose_dual_arm("ur5", out=tmp_path_factory.mktemp("ur5") / "dual_ur5.urdf")
    robot = SpaceRobot.from_urdf(path)
    return CollisionModel.from_robot(robot, margin=0.0135, package_dirs=package_dirs())


def test_first_collision_is_the_first_state_that_is_not_free_on_meshes(ur5_model, monkeypatch):
    """Skipping pairs whose motion bound keeps them beyond the margin changes no answer.

    Coarse paths to random poses, and a fine path (0.1 mm steps) across each
    first collision, where a bound too high by 0.1 mm skips the pair
    that comes closer than the margin.
    """
    model = ur5_model
    arm = np.array([0.0, -1.0, 1.4, -0.4, 1.2, 0.0])
    start = np.concatenate([arm, arm])
    com = model.robot.com_offset(start)
    measured = {"sequence": 0, "states": 0}
    signed_distance = CollisionModel._signed_distance
    counting = None

    def count(self, i, j, d=None):
        measured[counting] += 1
        return signed_distance(self, i, j, d)

    def first_not_free(thetas: np.ndarray) -> int | None:
        nonlocal counting
        counting = "states"
        return next((k for k, theta in enumerate(thetas) if not model.is_free(theta, com)), None)

    def first_collision(thetas: np.ndarray) -> int | None:
        nonlocal counting
        counting = "sequence"
        return model.first_collision(thetas, com)

    monkeypatch.setattr(CollisionModel, "_signed_distance", count)
    rng = np.random.default_rng(8)
    crossings = 0
    for _ in range(7):
        thetas = start + np.linspace(0.0, 1.0, 60)[:, None] * rng.normal(0.0, 0.6, 12)
        k = first_not_free(thetas)
        assert first_collision(thetas) == k
        if k:
            fine = np.linspace(thetas[k - 1], thetas[k], 40)
            assert first_collision(fine) == first_not_free(fine)
            crossings += 1
    assert crossings == 2  # both outcomes occur
    assert measured["sequence"] < measured["states"], measured  # and pairs were skipped


@pytest.mark.parametrize("margin", [0.0, 0.0135])
def test_is_free_agrees_with_the_distance_query_on_meshes(ur5_model, margin):
    """The free-state test (the checked pairs within their bounding balls, pair by pair)
    against the distance query (every pair the broadphase finds, the unchecked ones
    skipped in its callback): free iff the clearance is at least the margin, at random
    states of the UR5 meshes where both outcomes occur."""
    model = CollisionModel.from_robot(ur5_model.robot, margin=margin, package_dirs=package_dirs())
    arm = np.array([0.0, -1.0, 1.4, -0.4, 1.2, 0.0])
    start = np.concatenate([arm, arm])
    rng = np.random.default_rng(3)
    outcomes = set()
    for _ in range(40):
        theta = start + rng.normal(0.0, 0.5, 12)
        com = model.robot.com_offset(theta)
        free = model.is_free(theta, com)
        assert free == (model.clearance(theta, com).distance >= margin), theta
        outcomes.add(free)
    assert outcomes == {True, False}


def test_is_free_agrees_with_clearance_and_exact_planar_geometry(robot):
    """300 random states: the fast path, the distance query and exact geometry agree.

    Every element of the planar robot is a z-aligned box centred in the plane
    z = 0, and so are the obstacles (a sphere, a box turned about z, an upright
    cylinder). The reference is exact plane geometry: the distance between
    separated rectangles / a circle and a rectangle, and for intersecting boxes
    the separating-axis depth (in-plane axes and z). fcl's contact depth for a
    cylinder is an estimate, so there only the sign is compared.
    """
    obstacles = [
        sphere([1.5, 1.5, 0.0], 0.3, "ball"),
        ObstacleSpec("box", np.array([0.5, 0.3, 0.4]), np.array([-1.6, -1.2, 0.0]), quat_z(0.7)),
        ObstacleSpec("cylinder", np.array([0.2, 1.0]), np.array([0.5, -2.2, 0.0]), name="post"),
    ]
    round_obstacles = {
        "ball": (np.array([1.5, 1.5]), 0.3, 0.3),
        "post": (np.array([0.5, -2.2]), 0.2, 0.5),
    }
    box_obstacle = (_rect(np.array([-1.6, -1.2]), 0.7, np.array([0.5, 0.3])), 0.2)
    pairs = CollisionModel.from_robot(robot).checked_pairs
    models = {m: CollisionModel.from_robot(robot, obstacles, margin=m) for m in (0.0, 0.1)}
    com = np.array([0.2, -0.1, 0.0])
    rng = np.random.default_rng(7)
    outcomes = {0.0: set(), 0.1: set()}
    for _ in range(300):
        theta = rng.uniform(-math.pi, math.pi, 6)
        boxes = _planar_rects(robot, theta, com)  # name -> (corners, half height)
        reference = []  # (signed distance, pair, exact)
        for a, b in pairs:
            reference.append((_box_box(boxes[a], boxes[b]), (a, b), True))
        for link, box in boxes.items():
            reference.append((_box_box(box, box_obstacle), (link, "obstacle1"), True))
            for name, (centre, radius, half_height) in round_obstacles.items():
                d = _circle_rect(centre, radius, half_height, box)
                reference.append((d, (link, name), d > 0 or name == "ball"))
        ref, ref_pair, _ = min(reference, key=lambda r: r[0])
        c = models[0.0].clearance(theta, com)
        if all(exact for d, _, exact in reference if d < 0):
            assert abs(c.distance - ref) < TOL, (theta, c, ref_pair, ref)
            runner_up = sorted(d for d, _, _ in reference)[1]
            assert set(c.pair) == set(ref_pair) or runner_up - ref < TOL  # ties: either pair
        else:  # a cylinder penetrates: fcl's depth is an estimate
            assert c.distance < 0 and ref < 0
        for margin, model in models.items():
            free = model.is_free(theta, com)
            assert free == (c.distance >= margin)
            outcomes[margin].add(free)
    # Both outcomes occur, so the agreement is not vacuous.
    assert outcomes == {0.0: {True, False}, 0.1: {True, False}}


def _rect(centre: np.ndarray, angle: float, extents: np.ndarray) -> np.ndarray:
    """Corners (4, 2) of a rectangle [m], counter-clockwise."""
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * extents / 2
    return centre + signs @ R.T


def _planar_rects(robot: SpaceRobot, theta: np.ndarray, com: np.ndarray) -> dict:
    """Every robot box as (corners, half height), from frame poses (not collision.py)."""
    names = ["base", *LINKS]
    positions = robot.frame_positions(theta, names, com)
    rotations = robot.frame_rotations(theta, names)
    out = {}
    for name, p, R in zip(names, positions, rotations, strict=True):
        assert abs(p[2]) < 1e-12 and abs(R[2, 2] - 1.0) < 1e-12  # planar, as assumed
        angle = math.atan2(R[1, 0], R[0, 0])
        if name == "base":
            out[name] = (_rect(p[:2], angle, np.array([1.5, 1.5])), 0.25)
        else:
            centre = p[:2] + R[:2, 0] * LINK_OFFSET
            out[name] = (_rect(centre, angle, np.array(LINK_BOX[:2])), LINK_BOX[2] / 2)
    return out


def _points_to_edges(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Distances (k,) from points (k, 2) to the boundary of a rectangle."""
    a = corners[None, :, :]
    ab = np.roll(corners, -1, axis=0)[None, :, :] - a
    ap = points[:, None, :] - a
    u = np.clip(np.sum(ap * ab, axis=2) / np.sum(ab * ab, axis=2), 0.0, 1.0)
    return np.linalg.norm(ap - u[:, :, None] * ab, axis=2).min(axis=1)


def _box_box(box1, box2) -> float:
    """Signed distance of two z-aligned boxes centred at z = 0 (exact)."""
    (P, h1), (Q, h2) = box1, box2
    overlap = math.inf  # smallest overlap over the separating axes
    for A, B in ((P, Q), (Q, P)):
        edges = np.roll(A, -1, axis=0) - A
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        a, b = A @ normals.T, B @ normals.T
        overlap = min(overlap, np.minimum(a.max(0) - b.min(0), b.max(0) - a.min(0)).min())
    if overlap > 0:  # intersecting: depth is the smallest overlap, z included
        return -min(overlap, h1 + h2)
    return float(min(_points_to_edges(P, Q).min(), _points_to_edges(Q, P).min()))


def _circle_rect(centre: np.ndarray, radius: float, half_height: float, box) -> float:
    """Signed distance of a sphere / upright cylinder centred at z = 0 and a box."""
    P, h = box
    edges, offsets = np.roll(P, -1, axis=0) - P, centre - P
    inside = np.all(edges[:, 0] * offsets[:, 1] - edges[:, 1] * offsets[:, 0] > 0)  # CCW
    edge = float(_points_to_edges(centre[None, :], P)[0])
    if not inside:
        return edge - radius
    return -min(edge + radius, h + half_height)


# ---------------------------------------------------------------- tiny URDFs
_INERTIA = '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
_LINK1_BOX = (
    '<collision><origin xyz="0.2 0 0" rpy="0 0 0"/>'
    '<geometry><box size="0.6 0.1 0.1"/></geometry></collision>'
)


def _tiny_urdf(folder: Path, link1_collision: str = _LINK1_BOX) -> Path:
    """Base box (0.4 m cube) and a 2-joint planar chain along x, all axes z.

    link1 (joint at x = 0.2) spans x ∈ [0.1, 0.7] at θ = 0: it overlaps the base
    (adjacent). link2 (joint at x = 0.7) spans x ∈ [0.6, 1.25]: it overlaps
    link1 (adjacent). A sphere (r = 0.08) on ``tip``, fixed to link2 at
    x = 1.2, overlaps link2 (same rigid body).
    """
    folder.mkdir(parents=True, exist_ok=True)
    link = (
        '<link name="{name}"><inertial><origin xyz="0.3 0 0"/><mass value="2.0"/>'
        + _INERTIA
        + "</inertial>{collision}</link>"
    )
    urdf = f"""<?xml version="1.0"?>
<robot name="tiny">
  <link name="base"><inertial><mass value="100.0"/>{_INERTIA}</inertial>
    <collision><geometry><box size="0.4 0.4 0.4"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" velocity="1" effort="10"/></joint>
  {link.format(name="link1", collision=link1_collision)}
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" velocity="1" effort="10"/></joint>
  {
        link.format(
            name="link2",
            collision=(
                '<collision><origin xyz="0.225 0 0"/>'
                '<geometry><box size="0.65 0.1 0.1"/></geometry></collision>'
            ),
        )
    }
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>
    <origin xyz="0.5 0 0"/></joint>
  <link name="tip"><collision><geometry><sphere radius="0.08"/></geometry></collision></link>
</robot>
"""
    path = folder / "tiny.urdf"
    path.write_text(urdf)
    return path


def _mesh_collision(filename: str, scale: str = "") -> str:
    scale_attr = f' scale="{scale}"' if scale else ""
    return (
        '<collision><origin xyz="0.2 0 0" rpy="0 0 0"/>'
        f'<geometry><mesh filename="{filename}"{scale_attr}/></geometry></collision>'
    )


def test_tiny_robot_adjacent_and_fixed_links_not_checked(tmp_path):
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path))
    model = CollisionModel.from_robot(robot)
    # base-link1, link1-link2 adjacent; link2-tip one body; tip is adjacent to link1
    # through link2's movable joint.
    assert model.checked_pairs == [("base", "link2"), ("base", "tip")]
    theta = np.zeros(2)
    com = robot.com_offset(theta)
    assert model.is_free(theta, com)
    c = model.clearance(theta, com)
    assert c.pair == ("base", "link2")
    assert abs(c.distance - 0.4) < TOL  # link2 starts at x = 0.6, the base ends at 0.2
    # Folding link2 back (θ2 = π) puts it 0.05 m into the base and the tip's
    # centre on the base's face (0.08 m deep, the deepest): both are checked.
    folded = np.array([0.0, math.pi])
    c = model.clearance(folded, robot.com_offset(folded))
    assert c.pair == ("base", "tip")
    assert abs(c.distance + 0.08) < TOL
    ignoring_tip = CollisionModel.from_robot(robot, ignore_pairs=[("tip", "base")])
    assert ignoring_tip.checked_pairs == []  # tip stands for its body, link2 included
    assert ignoring_tip.is_free(folded, robot.com_offset(folded))


def test_collision_origin_rotation_is_applied(tmp_path):
    """A link box turned 90° by its <origin rpy>: it lies along y, not x."""
    turned = (
        '<collision><origin xyz="0.2 0 0" rpy="0 0 1.5707963267948966"/>'
        '<geometry><box size="0.6 0.1 0.1"/></geometry></collision>'
    )
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path, turned))
    theta = np.zeros(2)
    # The box spans y ∈ [-0.3, 0.3] at x ∈ [0.35, 0.45]; a sphere above it on y.
    gap, radius = 0.02, 0.05
    model = CollisionModel.from_robot(robot, [sphere([0.4, 0.3 + radius + gap, 0.0], radius)])
    c = model.clearance(theta, robot.com_offset(theta))
    assert c.pair == ("link1", "obstacle0")
    assert abs(c.distance - gap) < TOL


def test_urdf_cylinder_and_sphere_elements(tmp_path):
    """A link cylinder pitched 90° by its <origin> lies along the link's x axis."""
    cylinder = (
        '<collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>'
        '<geometry><cylinder radius="0.05" length="0.6"/></geometry></collision>'
    )
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path, cylinder))
    theta = np.zeros(2)
    com = robot.com_offset(theta)
    # The cylinder spans x ∈ [0.1, 0.7] (radius 0.05 about the x axis); a sphere
    # 0.07 m above its side. Left along z, it would be 0.147 m away.
    model = CollisionModel.from_robot(robot, [sphere([0.6, 0.05 + 0.1 + 0.07, 0.0], 0.1)])
    c = model.clearance(theta, com)
    assert c.pair == ("link1", "obstacle0")
    assert abs(c.distance - 0.07) < TOL
    # The tip sphere (r = 0.08, at x = 1.2) against an obstacle sphere.
    model = CollisionModel.from_robot(robot, [sphere([1.2, 0.08 + 0.1 + 0.03, 0.0], 0.1)])
    c = model.clearance(theta, com)
    assert c.pair == ("tip", "obstacle0")
    assert abs(c.distance - 0.03) < TOL


def _write_box_mesh(path: Path, shift: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Path:
    """A 0.6 x 0.1 x 0.1 m box mesh, centred at ``shift`` in its own frame."""
    path.parent.mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=(0.6, 0.1, 0.1))
    box.apply_translation(shift)
    box.export(str(path))
    return path


@pytest.mark.parametrize("form", ["relative", "absolute", "file", "package"])
def test_mesh_forms_resolve_and_measure(tmp_path, form):
    urdf_dir = tmp_path / "robot"
    package_root = tmp_path / "pkgs"
    if form == "package":
        _write_box_mesh(package_root / "mypkg" / "meshes" / "link1.stl")
        filename = "package://mypkg/meshes/link1.stl"
    else:
        mesh = _write_box_mesh(
            urdf_dir / "meshes" / ("link1.obj" if form != "relative" else "link1.stl")
        )
        filename = {
            "relative": "meshes/link1.stl",
            "absolute": str(mesh),
            "file": f"file://{mesh}",
        }[form]
    robot = SpaceRobot.from_urdf(_tiny_urdf(urdf_dir, _mesh_collision(filename)))
    # Mesh box spans x ∈ [0.1, 0.7], |y| ≤ 0.05; a sphere 0.07 m above it.
    obstacle = sphere([0.4, 0.05 + 0.1 + 0.07, 0.0], 0.1)
    model = CollisionModel.from_robot(robot, [obstacle], package_dirs=[package_root])
    theta = np.zeros(2)
    c = model.clearance(theta, robot.com_offset(theta))
    assert c.pair == ("link1", "obstacle0")
    assert abs(c.distance - 0.07) < TOL


def test_mesh_scale_is_honoured(tmp_path):
    _write_box_mesh(tmp_path / "meshes" / "link1.stl")
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path, _mesh_collision("meshes/link1.stl", "1 2 1")))
    obstacle = sphere([0.4, 0.05 + 0.1 + 0.07, 0.0], 0.1)
    theta = np.zeros(2)
    c = CollisionModel.from_robot(robot, [obstacle]).clearance(theta, robot.com_offset(theta))
    assert abs(c.distance - 0.02) < TOL  # |y| ≤ 0.1 now


def test_margin_with_an_off_centre_mesh(tmp_path):
    """Mesh vertices centred at x = 0.3 in the file, placed back by the <origin>.

    The margin test grows the mesh's bounding box, which must follow the
    off-centre vertices.
    """
    _write_box_mesh(tmp_path / "meshes" / "link1.stl", shift=(0.3, 0.0, 0.0))
    element = (
        '<collision><origin xyz="-0.1 0 0" rpy="0 0 0"/>'
        '<geometry><mesh filename="meshes/link1.stl"/></geometry></collision>'
    )
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path, element))
    obstacle = sphere([0.4, 0.05 + 0.1 + 0.07, 0.0], 0.1)
    theta = np.zeros(2)
    com = robot.com_offset(theta)
    c = CollisionModel.from_robot(robot, [obstacle]).clearance(theta, com)
    assert c.pair == ("link1", "obstacle0")
    assert abs(c.distance - 0.07) < TOL
    assert CollisionModel.from_robot(robot, [obstacle], margin=0.069).is_free(theta, com)
    assert not CollisionModel.from_robot(robot, [obstacle], margin=0.071).is_free(theta, com)


def test_mesh_penetration_has_unknown_depth(tmp_path):
    _write_box_mesh(tmp_path / "meshes" / "link1.stl")
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path, _mesh_collision("meshes/link1.stl")))
    obstacle = sphere([0.4, 0.1, 0.0], 0.1)  # 0.05 m into the mesh box
    theta = np.zeros(2)
    com = robot.com_offset(theta)
    for margin in (0.0, 0.01):
        model = CollisionModel.from_robot(robot, [obstacle], margin=margin)
        c = model.clearance(theta, com)
        assert c.pair == ("link1", "obstacle0")
        assert c.distance == -CONTACT_DEPTH
        assert not model.is_free(theta, com)
        with pytest.raises(CollisionError):
            model.check_state(theta, com, "capture")


@pytest.mark.parametrize(
    "filename, match",
    [
        ("meshes/missing.stl", "not found"),
        ("../../etc/x.stl", "outside the allowed folders"),
        ("package://mypkg/link1.stl", "package"),
    ],
)
def test_bad_mesh_paths_raise_one_line(tmp_path, filename, match):
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path / "robot", _mesh_collision(filename)))
    with pytest.raises(RobotError, match=match) as info:
        CollisionModel.from_robot(robot)
    message = str(info.value)
    assert "\n" not in message
    assert "link1" in message and filename in message and str(tmp_path / "robot") in message


def test_absolute_mesh_outside_every_allowed_folder_raises(tmp_path):
    outside = _write_box_mesh(tmp_path / "elsewhere" / "link1.stl")
    robot = SpaceRobot.from_urdf(_tiny_urdf(tmp_path / "robot", _mesh_collision(str(outside))))
    with pytest.raises(RobotError, match="outside the allowed folders"):
        CollisionModel.from_robot(robot)
    # Declared as a package folder, the same file is allowed.
    model = CollisionModel.from_robot(robot, package_dirs=[tmp_path / "elsewhere"])
    assert "link1" in model.links


# ---------------------------------------------------------------- proximities
def _suite_like_robot(tmp_path):
    """A planar two-arm robot with a sphere near its first arm (box links, sphere obstacle)."""
    path = tmp_path / "near.urdf"
    path.write_text(dual_arm_urdf(**OTHER_PLANAR))
    robot = SpaceRobot.from_urdf(path)
    theta = np.array([0.4, -0.9, 0.7, -0.3, 1.1, -0.6])
    com = robot.com_offset(theta) + np.array([0.1, -0.2, 0.0])
    tip = robot.frame_positions(theta, ["left_gripper"], com)[0]
    sphere = ObstacleSpec("sphere", np.array([0.15]), tip + np.array([0.25, 0.1, 0.0]))
    return robot, CollisionModel.from_robot(robot, [sphere], margin=0.02), theta, com


def test_distance_gradients_match_finite_differences(tmp_path):
    robot, model, theta, com = _suite_like_robot(tmp_path)
    near = model.proximities(theta, com, within=0.6)
    assert any("obstacle0" in p.pair for p in near) and len(near) >= 2
    for prox in near:
        grad = model.distance_gradient(theta, com, prox)
        fd = np.empty(robot.n)
        for k in range(robot.n):
            step = np.zeros(robot.n)
            step[k] = 1e-6

            def distance(th, prox=prox):
                (match,) = [
                    p for p in model.proximities(th, com, 5.0) if p.elements == prox.elements
                ]
                return match.distance

            fd[k] = (distance(theta + step) - distance(theta - step)) / 2e-6
        # central differences of exact triangle/sphere distances: O(1e-6^2) truncation plus
        # round-off of 1e-15 m / 1e-6 rad; 1e-6 relative leaves room for both
        np.testing.assert_allclose(grad, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))


def test_proximity_points_attain_the_distance(tmp_path):
    _, model, theta, com = _suite_like_robot(tmp_path)
    for prox in model.proximities(theta, com, within=0.6):
        a, b = prox.points
        assert abs(np.linalg.norm(b - a) - prox.distance) <= 1e-9
        np.testing.assert_allclose(prox.normal, (b - a) / np.linalg.norm(b - a), atol=1e-12)


def test_penetrating_pair_has_a_separating_normal(tmp_path):
    robot, _, theta, com = _suite_like_robot(tmp_path)
    tip = robot.frame_positions(theta, ["left_gripper"], com)[0]
    inside = ObstacleSpec("sphere", np.array([0.1]), tip - np.array([0.2, 0.0, 0.0]))
    model = CollisionModel.from_robot(robot, [inside], margin=0.0)
    near = [p for p in model.proximities(theta, com, 0.1) if "obstacle0" in p.pair]
    assert near and all(p.distance < 0 for p in near)
    for prox in near:
        grad = model.distance_gradient(theta, com, prox)
        moved = theta + 1e-3 * grad / np.linalg.norm(grad)
        after = [p for p in model.proximities(moved, com, 1.0) if p.elements == prox.elements]
        assert after[0].distance > prox.distance  # the gradient separates the pair


def test_a_primitive_urdf_builds_without_the_mesh_library():
    """trimesh (~0.6 s to import) is loaded only for a URDF with mesh collision geometry:
    the collision model of the planar robot (boxes only) and a plan's whole import path
    leave it out (benchmarks/latency.py measures what it saves)."""
    code = (
        "import sys; from reactionless_pin import pipeline; "
        "from reactionless_pin.collision import CollisionModel; "
        "from reactionless_pin.robot import SpaceRobot; "
        "CollisionModel.from_robot(SpaceRobot.from_urdf('planar_dual_arm')); "
        "print('trimesh' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
