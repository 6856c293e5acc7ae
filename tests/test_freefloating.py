"""The joint torques as an affine map of the accelerations agree with RNEA on any state."""

from __future__ import annotations

import numpy as np
import pytest

from reactionless_pin.dynamics import joint_torques
from reactionless_pin.errors import InputError
from reactionless_pin.freefloating import (
    FreeFloatingModel,
    affine_torques,
    symmetrized,
    torque_derivatives,
    torque_terms,
)
from reactionless_pin.robot import SpaceRobot

from .test_dynamics import smooth_trajectory


def test_affine_torques_are_the_rnea_torques(planar_robot):
    """τ = Ā θ̈ + c holds for any (θ, θ̇, θ̈), reactionless or not: the base is free."""
    traj = smooth_trajectory(planar_robot, np.zeros(planar_robot.n), np.full(6, 0.8), 1.0)
    com = traj.com(planar_robot)
    affine = affine_torques(FreeFloatingModel(planar_robot), com, traj.q, traj.qd, traj.qdd)
    rnea = joint_torques(planar_robot, traj, warn=False).tau
    # two evaluation orders of the same linear algebra: round-off of |τ| ~ 10 N m
    np.testing.assert_allclose(affine, rnea, atol=1e-10 * np.abs(rnea).max())


def test_the_inertia_map_is_symmetric_positive_definite(planar_robot):
    theta = np.array([0.3, -0.4, 0.9, -1.2, 0.5, 0.1])
    A, _ = torque_terms(FreeFloatingModel(planar_robot), np.zeros(3), theta[None], 0 * theta[None])
    np.testing.assert_allclose(A[0], A[0].T, atol=1e-12)
    assert np.linalg.eigvalsh(A[0]).min() > 0


def test_torque_derivatives_are_the_finite_differences():
    """∂τ/∂θ and ∂τ/∂θ̇ from RNEA derivatives agree with central differences of τ on random
    states (away from the rest state, with a COM off the origin)."""
    robot = SpaceRobot.from_urdf("spatial_dual_arm")
    ffm, n = FreeFloatingModel(robot), robot.n
    rng = np.random.default_rng(3)
    theta, w, a = (rng.normal(scale=s, size=(3, n)) for s in (0.5, 0.5, 1.0))
    com = np.array([0.1, -0.2, 0.05])
    A, c, d_theta, d_w = torque_derivatives(ffm, com, theta, w, a)
    A0, c0 = torque_terms(ffm, com, theta, w)
    np.testing.assert_allclose(A, A0, atol=1e-12 * np.abs(A0).max())
    np.testing.assert_allclose(c, c0, atol=1e-12 * np.abs(c0).max())
    eps = 1e-6
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        fd_theta = affine_torques(ffm, com, theta + e, w, a) - affine_torques(
            ffm, com, theta - e, w, a
        )
        fd_w = affine_torques(ffm, com, theta, w + e, a) - affine_torques(ffm, com, theta, w - e, a)
        # central differences: truncation O(eps²) and round-off 1e-16 |τ| / eps ≈ 1e-10 |τ|
        np.testing.assert_allclose(
            d_theta[:, :, j], fd_theta / (2 * eps), atol=1e-7 * np.abs(d_theta).max()
        )
        np.testing.assert_allclose(d_w[:, :, j], fd_w / (2 * eps), atol=1e-7 * np.abs(d_w).max())


def test_other_inertias_make_a_copy_with_those_inertias(planar_robot):
    """The copy's bodies carry the given dynamic parameters (and its dynamics change);
    the original's model, data and inertias are left as they were."""
    ffm = FreeFloatingModel(planar_robot)
    nominal = np.concatenate(
        [ffm.model.inertias[j].toDynamicParameters() for j in range(1, ffm.model.njoints)]
    )
    heavier = nominal.copy()
    heavier[:4] *= 1.1  # the bus: 10 % more mass, the same centre of mass
    other = ffm.with_inertias(heavier)
    assert other.model is not ffm.model and other.data is not ffm.data
    np.testing.assert_allclose(other.model.inertias[1].toDynamicParameters(), heavier[:10],
                               rtol=1e-15)  # fmt: skip
    assert ffm.model.inertias[1].mass == planar_robot.model.inertias[1].mass
    q = planar_robot.configuration(np.full(planar_robot.n, 0.3))
    added = 0.1 * ffm.model.inertias[1].mass  # M[0, 0] is the total mass [kg]
    assert other.mass_matrix(q)[0, 0] == pytest.approx(ffm.mass_matrix(q)[0, 0] + added, rel=1e-12)


def test_other_inertias_need_ten_parameters_per_body(planar_robot):
    ffm = FreeFloatingModel(planar_robot)
    with pytest.raises(InputError, match="10 per body"):
        ffm.with_inertias(np.ones(10))


def test_symmetrized_is_numpys_triu_formula_to_the_bit():
    """CRBA fills the upper triangle; symmetrized must give triu(M) + triu(M, 1)ᵀ exactly
    (signed zeros included: the plans' goldens rest on these bits)."""
    rng = np.random.default_rng(0)
    for n in (6, 12, 18):
        M = rng.normal(size=(n, n))
        M[rng.random((n, n)) < 0.2] = -0.0
        assert symmetrized(M).tobytes() == (np.triu(M) + np.triu(M, 1).T).tobytes()
