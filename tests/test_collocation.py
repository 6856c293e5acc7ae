"""The collocation NLP: its hand-assembled derivatives are CasADi's exact ones."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from reactionless_pin.collocation import MotionNLP
from reactionless_pin.symbolic import SymbolicRobot

from .samples import random_motion_parameters


@pytest.fixture(scope="module", params=["planar_dual_arm", "spatial_dual_arm"])
def problem(request):
    from reactionless_pin.robot import SpaceRobot

    robot = SpaceRobot.from_urdf(request.param)
    N, E, K = 5, 2, 2
    nlp = MotionNLP(SymbolicRobot(robot), N, E, K)
    rng = np.random.default_rng(4)
    n, m = robot.n, (1 if robot.planar else 3)
    values = random_motion_parameters(rng, n, m, N, E, K)
    x = np.concatenate([[0.8], rng.normal(scale=0.5, size=nlp.nx - 1)])
    return nlp, x, nlp.layout.pack(values), values


def test_the_last_rows_are_the_reaction_rate_at_the_capture(problem):
    """R a_N + drift = 0: the derivative of R θ̇ at the capture, in the (m, n) matrix and
    the m values given, on the last acceleration (the last n variables)."""
    nlp, x, p, values = problem
    m = values["end_drift"].size
    g = np.asarray(nlp.constraints(x, p)).ravel()
    expected = values["end_reaction"] @ x[-nlp.layout.n :] + values["end_drift"]
    np.testing.assert_allclose(g[-m:], expected, rtol=1e-12, atol=1e-12)
    assert np.all(nlp.lbg[-m:] == 0) and np.all(nlp.ubg[-m:] == 0)


def test_the_torque_and_clearance_rows_are_those_of_every_knot(problem):
    """The rows built knot by knot are the formulas of the torque rows (γᵀa + Gᵀw/τ +
    (Dᵀθ + β)/τ² - cap, knot-major) and the clearance rows (gᵀθ(σ) - rhs, segment-major)
    on the whole knot matrices, to the bit, with their bounds."""
    from reactionless_pin import collocation

    nlp, x, p, values = problem
    n, N, E, K = nlp.layout.n, nlp.layout.N, nlp.layout.E, nlp.layout.K
    Th, W, A, tau = (ca.DM(m) for m in collocation.knot_matrices(
        ca.DM(x), nlp.layout.split(ca.DM(p)), n, N, ca.DM))  # fmt: skip
    torque = collocation._torque_rows(Th, W, A, tau, ca.DM(values["torque"].T), N, E)
    clearance = collocation._clearance_rows(Th, W, A, tau, ca.DM(values["clearance"].T), N, K)
    g = np.asarray(nlp.constraints(x, p)).ravel()
    start = 2 * n * N + (N - 1) * values["end_drift"].size + 2 * n * N
    np.testing.assert_array_equal(g[start : start + N * E], np.asarray(torque).ravel())
    np.testing.assert_array_equal(
        g[start + N * E : start + N * (E + K)], np.asarray(clearance).ravel()
    )
    assert np.all(nlp.ubg[start : start + N * E] == 0)
    assert np.all(nlp.lbg[start + N * E : start + N * (E + K)] == 0)


def test_an_nlp_without_torque_or_clearance_rows_has_exact_derivatives():
    from reactionless_pin.robot import SpaceRobot

    robot = SpaceRobot.from_urdf("planar_dual_arm")
    bare = MotionNLP(SymbolicRobot(robot), 4, 0, 0)
    rng = np.random.default_rng(6)
    values = random_motion_parameters(rng, robot.n, 1, 4, 0, 0)
    x = np.concatenate([[0.9], rng.normal(scale=0.5, size=bare.nx - 1)])
    X, p = ca.MX.sym("x", bare.nx), bare.layout.pack(values)
    exact = ca.Function("J", [X], [ca.jacobian(bare.constraints(X, p), X)])(x)
    np.testing.assert_allclose(ca.DM(bare.jacobian(x, p)[1]).full(), ca.DM(exact).full(),
                               atol=1e-12 * np.abs(ca.DM(exact)).max())  # fmt: skip


def test_the_jacobian_is_the_exact_one(problem):
    nlp, x, p, _ = problem
    X = ca.MX.sym("x", nlp.nx)
    exact = ca.Function("J", [X], [ca.jacobian(nlp.constraints(X, p), X)])(x)
    g, J = nlp.jacobian(x, p)
    np.testing.assert_allclose(np.asarray(g).ravel(), np.asarray(nlp.constraints(x, p)).ravel())
    # the same derivatives in another evaluation order: round-off relative to their size
    np.testing.assert_allclose(
        ca.DM(J).full(), ca.DM(exact).full(), rtol=1e-10, atol=1e-10 * np.abs(ca.DM(exact)).max()
    )


def test_the_hessian_is_the_exact_one(problem):
    nlp, x, p, _ = problem
    rng = np.random.default_rng(5)
    lam_f, lam_g = 0.7, rng.normal(size=nlp.lbg.size)
    X = ca.MX.sym("x", nlp.nx)
    lagrangian = lam_f * nlp.objective(X, p) + ca.dot(lam_g, nlp.constraints(X, p))
    exact = ca.Function("H", [X], [ca.triu(ca.hessian(lagrangian, X)[0])])(x)
    H = nlp.hessian(x, p, lam_f, lam_g)
    scale = np.abs(ca.DM(exact)).max()
    np.testing.assert_allclose(ca.DM(H).full(), ca.DM(exact).full(), rtol=1e-10, atol=1e-10 * scale)
