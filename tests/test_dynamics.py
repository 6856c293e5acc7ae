"""Inverse dynamics of planned trajectories on the free-floating system."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.dynamics import (
    EffortLimitWarning,
    FreeFloatingModel,
    free_floating_states,
    joint_torques,
    save_torques,
    torques_path,
)
from reactionless_pin.errors import InputError
from reactionless_pin.extend import Extender, KnotState
from reactionless_pin.knots import advance
from reactionless_pin.limits import Limits
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_START

H = 0.01  # knot spacing of the shared discrete model [s]


def reactionless_trajectory(robot, theta_end, target, steps) -> Trajectory:
    """Forward-time trajectory of reactionless knots ending at rest at ``theta_end``.

    Integrates the extend QP from ``theta_end`` toward ``target`` (reverse time,
    like the planner) and reverses the knots (w → -w), as ``planner._assemble``.
    """
    limits = Limits.for_robot(robot, 1.0, 10.0)
    rest = KnotState(np.asarray(theta_end, float), np.zeros(robot.n), np.zeros(robot.n))
    edge = Extender(robot, limits).extend(rest, np.asarray(target, float), steps=steps)
    assert len(edge) == steps, f"extend stopped early ({edge.stopped}): pick other test states"
    theta = np.vstack([rest.theta[None], edge.theta])[::-1]
    w = -np.vstack([rest.w[None], edge.w])[::-1]
    a = np.vstack([rest.a[None], edge.a])[::-1]
    meta = {
        "urdf": str(robot.urdf_path),
        "planar": robot.planar,
        "limits": {"acceleration": 1.0, "jerk": 10.0},
    }
    return Trajectory.from_knots(robot, H * np.arange(steps + 1), theta, w, a, np.zeros(3), meta)


def smooth_trajectory(robot, theta0, amplitude, duration) -> Trajectory:
    """Knots of the constant-jerk model with θ̈ = amplitude·sin(2πt/T): NOT reactionless."""
    N = int(round(duration / H)) + 1
    t = H * np.arange(N)
    a = np.outer(np.sin(2 * np.pi * t / duration), amplitude)
    theta = np.zeros((N, robot.n))
    w = np.zeros((N, robot.n))
    theta[0] = theta0
    for k in range(N - 1):
        theta[k + 1], w[k + 1] = advance(theta[k], w[k], a[k], a[k + 1], H)
    meta = {"urdf": str(robot.urdf_path), "planar": robot.planar}
    return Trajectory.from_knots(robot, t, theta, w, a, np.zeros(3), meta)


@pytest.fixture(scope="module")
def planar_plan(planar_robot) -> Trajectory:
    """1 s of reactionless knots from the Table 1 capture state toward the start."""
    return reactionless_trajectory(planar_robot, TABLE1_CAPTURE, TABLE1_START, 100)


@pytest.fixture(scope="module")
def spatial_robot(spatial_urdf) -> SpaceRobot:
    return SpaceRobot.from_urdf(spatial_urdf)


@pytest.fixture(scope="module")
def spatial_motion(spatial_robot) -> Trajectory:
    """A spatial motion that turns the base (arbitrary joint accelerations)."""
    return smooth_trajectory(
        spatial_robot,
        [0.5, 1.0, 0.5, -0.5, -1.0, -0.5],
        np.array([0.8, -0.6, 0.5, -0.7, 0.9, 0.4]),
        0.5,
    )


def _shifted_state(ffm, q, theta_dot, theta_ddot, delta):
    """State δ seconds along the motion through (q, v, a), to second order on the manifold."""
    v = ffm.velocity(q, theta_dot)
    a = ffm.acceleration(q, v, theta_ddot)
    q_shift = pin.integrate(ffm.model, q, delta * v + 0.5 * delta * delta * a)
    return q_shift, theta_dot + delta * theta_ddot


def test_base_twist_gives_zero_momentum_and_no_rotation(planar_robot, planar_plan):
    states = free_floating_states(planar_robot, planar_plan)
    ffm = FreeFloatingModel(planar_robot)
    for j in range(0, planar_plan.t.size, 10):
        hg = pin.computeCentroidalMomentum(ffm.model, ffm.data, states.q[j], states.v[j])
        # Scale of the momentum each link carries: mass × speed ~ 12 kg × 1 m/s; zero
        # means round-off of that.
        assert np.abs(hg.vector).max() < 1e-12 * 12.0
        # Linear base velocity of an independent formula (centroidal map Schur complement).
        v_lin = planar_robot.base_linear_velocity(planar_plan.q[j], planar_plan.qd[j])
        np.testing.assert_allclose(states.v[j, :3], v_lin, atol=1e-13)
    # Reactionless knots: the angular part of the base twist is round-off (extend
    # projects every knot velocity exactly onto the null space).
    assert np.abs(states.v[:, 3:6]).max() < 1e-12


def test_base_acceleration_is_the_rate_of_the_base_twist(spatial_robot, spatial_motion):
    """Central differences of v_b along the motion equal a_b (momentum rate zero)."""
    ffm = FreeFloatingModel(spatial_robot)
    states = free_floating_states(spatial_robot, spatial_motion)
    delta = 1e-5
    for j in (5, 17, 31, 44):
        q, qd, qdd = states.q[j], spatial_motion.qd[j], spatial_motion.qdd[j]
        v_plus = ffm.velocity(*_shifted_state(ffm, q, qd, qdd, delta))
        v_minus = ffm.velocity(*_shifted_state(ffm, q, qd, qdd, -delta))
        fd = (v_plus - v_minus) / (2 * delta)
        # Central difference: truncation O(δ²) ~ 1e-10, round-off ~ 1e-16/δ ~ 1e-11
        # (measured ~3e-12), against accelerations ~0.1.
        np.testing.assert_allclose(fd[:6], states.a[j, :6], atol=1e-9)
        assert np.abs(states.a[j, 3:6]).max() > 1e-3  # the base does turn: not a trivial check


def test_joint_power_equals_rate_of_kinetic_energy(spatial_robot, spatial_motion):
    """τ·θ̇ = dT/dt with no external force: an RNEA-free check of the torques."""
    ffm = FreeFloatingModel(spatial_robot)
    states = free_floating_states(spatial_robot, spatial_motion)
    delta = 1e-5

    def kinetic(q, theta_dot):
        v = ffm.velocity(q, theta_dot)
        return 0.5 * v @ ffm.mass_matrix(q) @ v

    for j in (5, 17, 31, 44):
        q, qd, qdd = states.q[j], spatial_motion.qd[j], spatial_motion.qdd[j]
        rate = (
            kinetic(*_shifted_state(ffm, q, qd, qdd, delta))
            - kinetic(*_shifted_state(ffm, q, qd, qdd, -delta))
        ) / (2 * delta)
        power = states.tau[j] @ qd
        # Same FD error budget as above (measured ~1e-10 on powers ~2 W).
        assert abs(rate - power) < 1e-8 * max(1.0, abs(power))


def test_forward_dynamics_of_the_torques_returns_the_plan(spatial_robot, spatial_motion):
    """ABA (a different algorithm) with [0; τ] gives back θ̈ and the base acceleration."""
    ffm = FreeFloatingModel(spatial_robot)
    states = free_floating_states(spatial_robot, spatial_motion)
    tau_full = np.zeros(ffm.model.nv)
    for j in range(0, spatial_motion.t.size, 7):
        tau_full[ffm.idx_v] = states.tau[j]
        a = pin.aba(ffm.model, ffm.data, states.q[j], states.v[j], tau_full)
        np.testing.assert_allclose(a, states.a[j], atol=1e-10)
    # No wrench on the base: its RNEA rows vanish to round-off of ~10 N m torques.
    assert np.abs(states.base_wrench).max() < 1e-11


def test_torques_do_not_depend_on_the_base_pose(spatial_robot, spatial_motion):
    """Zero gravity: the joint torques are invariant to a rigid move of the whole system."""
    moved = Trajectory(**{**spatial_motion.__dict__, "base": spatial_motion.base.copy()})
    quat = pin.Quaternion(pin.rpy.rpyToMatrix(0.4, -1.1, 2.0))
    moved.base[:, :3] += [3.0, -2.0, 1.0]
    moved.base[:, 3:7] = quat.coeffs()
    ref = joint_torques(spatial_robot, spatial_motion, warn=False)
    out = joint_torques(spatial_robot, moved, warn=False)
    np.testing.assert_allclose(out.tau, ref.tau, atol=1e-10 * np.abs(ref.tau).max())


def test_gravity_of_the_robot_model_is_untouched(planar_robot):
    gravity = planar_robot.model.gravity.linear.copy()
    ffm = FreeFloatingModel(planar_robot)
    np.testing.assert_array_equal(planar_robot.model.gravity.linear, gravity)
    assert np.abs(ffm.model.gravity.vector).max() == 0.0


def test_profile_reports_peaks_against_effort_limits(planar_robot, planar_plan):
    profile = joint_torques(planar_robot, planar_plan, warn=False)
    assert profile.tau.shape == (planar_plan.t.size, planar_robot.n)
    np.testing.assert_array_equal(profile.effort_limit, np.full(6, 60.0))  # URDF: 60 N m
    np.testing.assert_allclose(profile.peak, np.abs(profile.tau).max(axis=0))
    np.testing.assert_allclose(profile.ratio, profile.peak / 60.0)
    over = [
        n for n, col in zip(profile.joint_names, profile.tau.T, strict=True) if max(abs(col)) > 60
    ]
    assert profile.exceeded == over
    summary = profile.to_dict()
    assert [j["name"] for j in summary["joints"]] == planar_robot.joint_names


def test_warns_exactly_when_an_effort_limit_is_exceeded(spatial_robot):
    theta0 = [0.5, 1.0, 0.5, -0.5, -1.0, -0.5]
    gentle = smooth_trajectory(spatial_robot, theta0, np.full(6, 0.1), 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert joint_torques(spatial_robot, gentle).exceeded == []
    violent = smooth_trajectory(spatial_robot, theta0, np.full(6, 30.0), 0.5)
    with pytest.warns(EffortLimitWarning, match="a_j1") as caught:
        profile = joint_torques(spatial_robot, violent)
    assert "a_j1" in profile.exceeded
    for name in profile.exceeded:
        assert name in str(caught[0].message)


def test_save_beside_the_trajectory(tmp_path, planar_robot, planar_plan):
    traj_file = planar_plan.save(tmp_path / "traj.npz")
    assert torques_path(traj_file) == tmp_path / "traj_torques.npz"
    profile = joint_torques(planar_robot, planar_plan, warn=False)
    out = save_torques(torques_path(traj_file), profile)
    with np.load(out) as data:
        np.testing.assert_array_equal(data["t"], planar_plan.t)
        np.testing.assert_array_equal(data["tau"], profile.tau)
        assert list(data["joint_names"]) == planar_robot.joint_names
        np.testing.assert_array_equal(data["effort_limit"], profile.effort_limit)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.npz", "traj_torques.npz"]
    with pytest.raises(InputError, match="does not exist"):
        save_torques(tmp_path / "missing" / "t.npz", profile)


def test_mismatched_robot_names_the_missing_joints(other_planar_urdf, planar_plan):
    other = SpaceRobot.from_urdf(other_planar_urdf)
    with pytest.raises(InputError, match="joint1"):
        joint_torques(other, planar_plan)
