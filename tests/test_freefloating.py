"""The joint torques as an affine map of the accelerations agree with RNEA on any state."""

from __future__ import annotations

import numpy as np

from reactionless_pin.dynamics import joint_torques
from reactionless_pin.freefloating import FreeFloatingModel, affine_torques, torque_terms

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
