"""The built-in spatial dual-arm robot (robots/urdf/spatial_dual_arm.urdf, paper Fig. 7).

Checks the URDF's design claims (spatial, 3-dimensional null space, mutually
perpendicular axes, a collision-free start) and, on this robot, the momentum
conventions of SpaceRobot against two independent computations: Pinocchio's
centroidal momentum and the base block of the CRBA mass matrix.
"""

from __future__ import annotations

import itertools

import fcl
import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.robot import SpaceRobot

FRAMES = ["arm1_ee", "arm2_ee"]

#: The start configuration documented in the URDF header [rad].
START = np.array(
    [3 * np.pi / 4, -np.pi / 12, -11 * np.pi / 12, np.pi / 4, -np.pi / 12, -np.pi / 12]
)


@pytest.fixture(scope="module")
def robot() -> SpaceRobot:
    return SpaceRobot.from_urdf("spatial_dual_arm")


def _configurations(robot: SpaceRobot, count: int = 4) -> list[np.ndarray]:
    """The documented start plus seeded random configurations inside the limits."""
    rng = np.random.default_rng(7)
    return [START] + [rng.uniform(robot.lower, robot.upper) for _ in range(count - 1)]


def test_loads_as_spatial_with_three_dimensional_null_space(robot):
    assert not robot.planar
    assert robot.plane_normal is None
    assert robot.n == 6
    assert robot.joint_names == [f"joint{i}" for i in range(1, 7)]
    for theta in _configurations(robot):
        R = robot.reaction_matrix(theta)
        assert R.shape == (3, 6)
        assert robot.null_space_dimension(theta) == 3


def test_urdf_limits_and_mass(robot):
    shoulder = np.array([0.4, np.pi - 0.4])
    for i in range(6):
        lo, hi = shoulder if i in (0, 3) else (-np.pi, np.pi)
        assert robot.lower[i] == pytest.approx(lo, abs=1e-8)
        assert robot.upper[i] == pytest.approx(hi, abs=1e-8)
    np.testing.assert_array_equal(robot.velocity_limit, np.ones(6))
    np.testing.assert_array_equal(robot.effort_limit, np.full(6, 60.0))
    assert robot.total_mass == pytest.approx(400.0 + 6 * 12.0)


def test_joint_axes_of_each_arm_are_mutually_perpendicular(robot):
    q = robot.configuration(np.zeros(6))
    pin.forwardKinematics(robot.model, robot.data, q)
    axes = []
    for name in robot.joint_names:
        jid = robot.model.getJointId(name)
        S = np.asarray(robot.data.joints[jid].S).reshape(6, -1)[:, 0]
        axes.append(robot.data.oMi[jid].rotation @ S[3:])
    for arm in (axes[:3], axes[3:]):
        for a, b in itertools.combinations(arm, 2):
            assert abs(a @ b) < 1e-12


def test_arm2_is_the_mirror_image_of_arm1(robot):
    # Documented in the URDF header: (θ4, θ5, θ6) = (π - θ1, θ2, π - θ3) mirrors y -> -y.
    rng = np.random.default_rng(3)
    links = ["link2", "link3", "ee"]
    for _ in range(3):
        a = rng.uniform(robot.lower[:3], robot.upper[:3])
        theta = np.concatenate([a, [np.pi - a[0], a[1], np.pi - a[2]]])
        p = robot.frame_positions(theta, [f"arm{k}_{link}" for k in (1, 2) for link in links])
        np.testing.assert_allclose(p[:3] * [1.0, -1.0, 1.0], p[3:], atol=1e-12)


def test_start_configuration_is_collision_free(robot):
    geom = pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), pin.COLLISION)
    gdata = geom.createData()
    pin.updateGeometryPlacements(robot.model, robot.data, geom, gdata, robot.configuration(START))
    objects = {}
    for obj, placement in zip(geom.geometryObjects, gdata.oMg, strict=True):
        box = fcl.Box(*(2.0 * np.asarray(obj.geometry.halfSide)))
        tf = fcl.Transform(placement.rotation.copy(), placement.translation.copy())
        objects[obj.name.rsplit("_", 1)[0]] = fcl.CollisionObject(box, tf)
    assert len(objects) == 7  # the bus and six links
    adjacent = {("base", "arm1_link1"), ("base", "arm2_link1")} | {
        (f"arm{k}_link{i}", f"arm{k}_link{i + 1}") for k in (1, 2) for i in (1, 2)
    }
    for (a, oa), (b, ob) in itertools.combinations(objects.items(), 2):
        distance = fcl.distance(oa, ob, fcl.DistanceRequest(), fcl.DistanceResult())
        # Joined bodies touch only when folded; every other pair keeps a wide gap.
        assert distance > (0.05 if (a, b) in adjacent else 0.4), (a, b, distance)


def test_reactionless_jacobian_matches_finite_differences_with_fixed_com(robot):
    # Central differences on the manifold: θ ± h e_i through pin.integrate on the
    # joint part of q, the base re-placed so that the COM stays put. Truncation
    # error h²/6 |p'''| ≈ 1e-12 m/rad for |p'''| of a few metres and h = 1e-6;
    # round-off eps |p| / h ≈ 1e-9 m/rad. Tolerance 1e-8 m/rad covers both.
    h = 1e-6
    com = np.array([0.3, -0.2, 0.1])
    for theta in _configurations(robot):
        q = robot.configuration(theta)
        analytic = robot.reactionless_jacobians(theta, FRAMES)
        numeric = np.zeros((len(FRAMES), 3, robot.n))
        for i in range(robot.n):
            dv = robot.velocity(np.eye(robot.n)[i] * h, np.zeros(3))
            plus = robot.joint_coordinates(pin.integrate(robot.model, q, dv))
            minus = robot.joint_coordinates(pin.integrate(robot.model, q, -dv))
            diff = robot.frame_positions(plus, FRAMES, com=com) - robot.frame_positions(
                minus, FRAMES, com=com
            )
            numeric[:, :, i] = diff / (2 * h)
        for J, J_fd in zip(analytic, numeric, strict=True):
            np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_null_space_velocity_has_zero_centroidal_momentum(robot):
    rng = np.random.default_rng(11)
    for theta in _configurations(robot):
        raw = rng.standard_normal(robot.n)
        theta_dot = robot.project(theta, raw)
        assert np.linalg.norm(theta_dot) > 0.1 * np.linalg.norm(raw)  # not trivially zero
        v0 = robot.base_linear_velocity(theta, theta_dot)
        q = robot.configuration(theta)
        v = robot.velocity(theta_dot, v0)
        hg = pin.computeCentroidalMomentum(robot.model, robot.data, q, v)
        # Scale of the individual momentum terms: |Ag| |v|. Relative 1e-12 is
        # round-off of the Schur complement (A_lv = m I; cond(R R^T) <= ~300 here).
        Ag = pin.computeCentroidalMap(robot.model, robot.data, q)
        scale = np.linalg.norm(Ag, 2) * np.linalg.norm(v)
        assert np.linalg.norm(hg.linear) <= 1e-12 * scale
        assert np.linalg.norm(hg.angular) <= 1e-12 * scale
        # The test can fail: the unprojected velocity with its base velocity
        # has zero linear but non-zero angular momentum.
        v_raw = robot.velocity(raw, robot.base_linear_velocity(theta, raw))
        hg_raw = pin.computeCentroidalMomentum(robot.model, robot.data, q, v_raw)
        assert np.linalg.norm(hg_raw.linear) <= 1e-12 * scale
        assert np.linalg.norm(hg_raw.angular) > 1e-3 * scale


def test_crba_base_block_gives_a_non_rotating_base(robot):
    # Independent of the centroidal map: zero momentum of the whole system is
    # M[:6, :6] v_base + M[:6, 6:] θ̇ = 0 (base twist in the base frame, which is
    # world-aligned here). For a null-space θ̇ its angular part must vanish and
    # its linear part equal base_linear_velocity.
    rng = np.random.default_rng(12)
    for theta in _configurations(robot):
        M = pin.crba(robot.model, robot.data, robot.configuration(theta))
        M = np.triu(M) + np.triu(M, 1).T  # Pinocchio fills (at least) the upper triangle
        raw = rng.standard_normal(robot.n)
        theta_dot = robot.project(theta, raw)
        v_base = -np.linalg.solve(M[:6, :6], M[:6, 6:] @ theta_dot)
        # |ω| relative to |θ̇|: round-off of a 6x6 solve with cond(M[:6, :6]) ~ 3.
        assert np.linalg.norm(v_base[3:]) <= 1e-12 * np.linalg.norm(theta_dot)
        np.testing.assert_allclose(
            v_base[:3], robot.base_linear_velocity(theta, theta_dot), atol=1e-12
        )
        w_raw = -np.linalg.solve(M[:6, :6], M[:6, 6:] @ raw)[3:]
        assert np.linalg.norm(w_raw) > 1e-3 * np.linalg.norm(raw)  # the check can fail
