"""Extend QP (eq. 7-10): knots of an edge obey the model, the null space and the limits."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from reactionless_pin.extend import Extender, KnotState
from reactionless_pin.knots import advance
from reactionless_pin.limits import Limits
from reactionless_pin.settings import ExtendSettings

from .conftest import TABLE1_CAPTURE, TABLE1_START


def rest_at(theta):
    return KnotState(np.asarray(theta, float), np.zeros(theta.size), np.zeros(theta.size))


def run(extender, state, target, edges):
    knots = [state]
    for _ in range(edges):
        edge = extender.extend(knots[-1], target)
        knots += [KnotState(*k) for k in zip(edge.theta, edge.w, edge.a, strict=True)]
        if edge.stopped:
            break
    return knots


def test_edge_knots_obey_the_model_null_space_and_limits(planar_robot, planar_limits):
    ext = Extender(planar_robot, planar_limits)
    knots = run(ext, rest_at(TABLE1_CAPTURE), TABLE1_START, 30)
    h = ext.h
    for k0, k1 in zip(knots[:-1], knots[1:], strict=True):
        # Model equations: exact up to the round-off of a few additions.
        theta1, w1 = advance(k0.theta, k0.w, k0.a, k1.a, h)
        np.testing.assert_allclose(k1.theta, theta1, atol=1e-14)
        np.testing.assert_allclose(k1.w, w1, atol=1e-14)
        assert np.all(np.abs(k1.a) <= planar_limits.acceleration)
        assert np.all(np.abs(k1.a - k0.a) <= planar_limits.jerk * h)
        assert np.all(np.abs(k1.w) <= planar_limits.velocity)
        R = planar_robot.reaction_matrix(k1.theta)
        # Exactly projected: |R w| at round-off of |R| |w|.
        assert abs(R @ k1.w).max() <= 1e-13 * np.abs(R).max() * max(np.abs(k1.w).max(), 1e-3)
    # the descent makes progress toward the target
    assert np.linalg.norm(knots[-1].theta - TABLE1_START) < 0.5 * np.linalg.norm(
        TABLE1_CAPTURE - TABLE1_START
    )
    # and saturates the acceleration limit at the departure (the limit is active)
    assert max(np.abs(k.a).max() for k in knots) > 0.99 * planar_limits.acceleration.max()


def test_lookahead_zero_is_eq7_projection(planar_robot):
    """Without active limits and lookahead 0, w_{k+1} is the null-space projection of θ̇_req."""
    limits = Limits.build(6, 1e6, 1e9, 1e6)
    ext = Extender(planar_robot, limits, settings=ExtendSettings(lookahead=0.0, speed_fraction=1.0))
    state = rest_at(TABLE1_CAPTURE)
    nxt = ext.step(state, TABLE1_START)
    w_req = ext.required_velocity(state.theta, TABLE1_START)
    np.testing.assert_allclose(nxt.w, planar_robot.project(nxt.theta, w_req), atol=1e-9)


def test_collision_hook_sees_every_knot_and_cuts_the_edge(planar_robot, planar_limits):
    ext = Extender(planar_robot, planar_limits, settings=ExtendSettings(steps=20))
    seen = []
    wall = TABLE1_CAPTURE[0] - 0.002  # fake obstacle: joint 1 may not go below this

    def valid(thetas):
        seen.append(len(thetas))
        bad = np.flatnonzero(thetas[:, 0] < wall)
        return int(bad[0]) if bad.size else None

    state = KnotState(TABLE1_CAPTURE, np.array([-0.1, 0, 0, 0, 0, 0]), np.zeros(6))
    state = KnotState(state.theta, planar_robot.project(state.theta, state.w), state.a)
    edge = ext.extend(state, TABLE1_CAPTURE - 1.0, valid=valid)
    assert seen == [20]  # all knots of the edge were handed to the check
    assert edge.stopped == "collision"
    assert 0 < len(edge) < 20
    assert np.all(edge.theta[:, 0] >= wall)


def test_deterministic(planar_robot, planar_limits):
    a = run(Extender(planar_robot, planar_limits), rest_at(TABLE1_CAPTURE), TABLE1_START, 5)
    b = run(Extender(planar_robot, planar_limits), rest_at(TABLE1_CAPTURE), TABLE1_START, 5)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.theta, y.theta) and np.array_equal(x.w, y.w)


# ------------------------------------------------------------ trusting the QP
#: A generated robot (the problem 012-spatial-1arm of the suite of seed 100): a
#: 7-joint spatial arm whose very first extend QP from the capture state (at
#: rest acceleration) ProxQP declares PRIMAL_INFEASIBLE although it is feasible.
FALSE_CERTIFICATE_PROBLEM = dict(seed=2303174609, arms=1, planar=False, obstacle=False)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """(robot, limits, start [rad], capture) of FALSE_CERTIFICATE_PROBLEM."""
    from reactionless_pin.capture import solve_capture
    from reactionless_pin.problems import Family, generate_problem, write_problem
    from reactionless_pin.robot import SpaceRobot
    from reactionless_pin.scenario import limits_for, load_scenario

    spec = dict(FALSE_CERTIFICATE_PROBLEM)
    problem = generate_problem(spec.pop("seed"), family=Family(**spec))
    folder = write_problem(problem, tmp_path_factory.mktemp("generated") / "problem")
    sc = load_scenario(folder / "scenario.toml")
    robot = SpaceRobot.from_urdf(sc.robot.urdf, planar=sc.robot.planar)
    limits = limits_for(sc, robot)
    cap = sc.capture
    capture = solve_capture(
        robot,
        sc.start,
        list(sc.robot.end_effectors),
        joints=cap.joints,
        joint_velocity=cap.joint_velocity,
    )
    return robot, limits, sc.start, capture


def test_a_qp_proxqp_misjudges_is_answered_by_the_exact_dual_solve(generated, monkeypatch):
    """ProxQP declares this step's QP primal infeasible, HiGHS finds a point: the step does
    not depend on ProxQP (without torque rows it is not asked), the exact dual solve
    answers, and the knot is verified independently."""
    import proxsuite
    from scipy.optimize import linprog

    import reactionless_pin.boxqp as boxqp
    from reactionless_pin.extend import _qp

    robot, limits, start, capture = generated
    # the QP of {A x = b} ∩ box alone (no torque rows): the set ProxQP misjudges
    ext = Extender(robot, replace(limits, effort=np.full(robot.n, np.inf)))
    seen = []
    original = boxqp.project

    def spy(v, A, b, lo, hi, tol):
        seen.append((v, A, b, lo, hi))
        return original(v, A, b, lo, hi, tol)

    monkeypatch.setattr(boxqp, "project", spy)
    root = KnotState(capture.theta, -capture.theta_dot, np.zeros(robot.n))
    knot = ext.step(root, start)
    v, A, b, lo, hi = seen[0]
    assert A.shape[0] == 3  # spatial: three reaction rows
    # ProxQP on the same QP still returns its false certificate ...
    qp = _qp(robot.n, A.shape[0])
    qp.init(np.eye(robot.n), -v, A, b, None, None, None, lo, hi)
    qp.solve()
    assert qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE
    # ... an independent solver finds a point of the same set: the certificate is false
    lp = linprog(
        np.zeros(lo.size), A_eq=A, b_eq=b, bounds=list(zip(lo, hi, strict=True)), method="highs"
    )
    assert lp.status == 0 and np.abs(A @ lp.x - b).max() <= 1e-12
    assert ext.stats.dual == ext.stats.solves and ext.stats.rejected == 0
    assert ext.stats.proven_infeasible == 0 and ext.stats.unresolved == 0
    # The knot is verified independently: model, null space, limits.
    theta1, w1 = advance(root.theta, root.w, root.a, knot.a, ext.h)
    np.testing.assert_allclose(knot.theta, theta1, atol=1e-14)
    np.testing.assert_allclose(knot.w, w1, atol=1e-14)
    R = robot.reaction_matrix(knot.theta)
    assert np.abs(R @ knot.w).max() <= 1e-13 * np.abs(R).max() * np.abs(knot.w).max()
    assert np.all(np.abs(knot.a) <= limits.acceleration)
    assert np.all(np.abs(knot.a - root.a) <= limits.jerk * ext.h)


def test_departure_acceleration_keeps_the_first_interval_reactionless(generated):
    """R(θ₁)(w + h a) = 0 after one interval of constant acceleration, within the limit."""
    robot, limits, _, capture = generated
    ext = Extender(robot, limits)
    w = -capture.theta_dot
    a = ext.departure_acceleration(capture.theta, w)
    assert a is not None and np.all(np.abs(a) <= limits.acceleration)
    assert np.abs(a).max() > 0  # at this speed rest acceleration is not consistent
    R = robot.reaction_matrix(capture.theta + ext.h * w + 0.5 * ext.h**2 * a)
    # relinearised to round-off: |R w₁| at the QP's tolerance, relative to |R| |w|
    assert np.abs(R @ (w + ext.h * a)).max() <= 1e-9 * np.abs(R).max() * np.abs(w).max()


def test_infeasible_when_no_acceleration_can_stop_before_the_limit(planar_robot):
    """Crossing bounds (no stop possible before the limit) is a proof: 'infeasible'."""
    limits = Limits.build(6, 0.01, 0.1, 1.0, planar_robot.lower, planar_robot.upper)
    ext = Extender(planar_robot, limits)
    theta = TABLE1_START.copy()
    theta[0] = planar_robot.upper[0] - 1e-4
    w = planar_robot.project(theta, np.array([0.5, 0, 0, 0, 0, 0]))
    edge = ext.extend(KnotState(theta, w, np.zeros(6)), theta + 1.0)
    assert edge.stopped == "infeasible" and edge.repeats  # whatever the target
    assert np.all(edge.theta <= planar_robot.upper)
    assert ext.stats.proven_infeasible == 1 and ext.stats.unresolved == 0
    assert ext.stats.linearisation_infeasible == 0


def test_a_certified_linearisation_is_unresolved_while_the_exact_step_exists(planar_robot):
    """The Farkas certificate proves the QP of one pass empty, R frozen at the knot that
    holding the current acceleration reaches; the step's own R is at the knot it reaches.
    Built backward from a step that exists: at θ₁ the column of joint 3 in R vanishes,
    so w₁ = joint 3 alone is reactionless there, reached with a₁ = 0 from a = -1 rad/s²
    on joint 3 (jerk room 1 rad/s² on joint 3, 1e-9 on the others). The frozen R, at the
    knot a = -1 reaches (1.7e-5 rad away on joint 3), has that column nonzero, and the
    narrow box cannot make up the difference: certified empty, although a₁ = 0 is an
    exact step. The step is "unresolved", not "infeasible"."""
    from scipy.optimize import brentq

    from reactionless_pin.knots import Step
    from reactionless_pin.limits import SOLVER_TIGHTENING

    theta1 = TABLE1_CAPTURE.copy()

    def column3(q):
        theta1[1] = q
        return planar_robot.reaction_matrix(theta1)[0, 2]

    theta1[1] = brentq(column3, 2.0, 3.0, xtol=1e-15)
    w1 = planar_robot.project(theta1, np.array([0, 0, 0.5, 0, 0, 0]))
    h, a1, a = 0.01, np.zeros(6), np.array([0, 0, -1.0, 0, 0, 0])
    theta, minus_w = advance(theta1, -w1, a1, a, h)  # the model run backward (knots.py)
    keep = 1.0 - SOLVER_TIGHTENING
    jerk = np.where(np.arange(6) == 2, 1.0, 1e-9) / (h * keep)  # tightened room per step
    limits = Limits.build(6, 10.0, jerk, None, planar_robot.lower, planar_robot.upper)
    ext = Extender(planar_robot, limits)
    state = KnotState(theta, -minus_w, a)
    # the exact step exists: a₁ = 0 is within the (tightened) bounds and reactionless to
    # round-off (|R| |w| ≈ 40 kg m²/s; measured 2e-32)
    lo, hi = ext._bounds(Step.from_knot(state.theta, state.w, state.a, h), state.a)
    assert np.all(lo <= a1) and np.all(a1 <= hi)
    reached, w_reached = advance(state.theta, state.w, state.a, a1, h)
    R = planar_robot.reaction_matrix(reached)
    assert abs(R @ w_reached).max() <= 1e-14 * np.abs(R).max() * np.abs(w_reached).max()
    # ... and the QP of the first pass is certified empty
    edge = ext.extend(state, TABLE1_START, steps=1)
    assert len(edge) == 0 and edge.stopped == "unresolved"
    assert edge.repeats  # the first pass: the target does not enter its QP
    stats = ext.stats
    assert stats.linearisation_infeasible == 1 and stats.unresolved == 1
    assert stats.proven_infeasible == 0
    # the same certificate, whatever the target
    assert len(ext.extend(state, -TABLE1_START, steps=1)) == 0
    assert ext.stats.linearisation_infeasible == 2


def _peak_torques(robot, knots) -> np.ndarray:
    """Largest |τ_i| [N m] over the knots, from the free-floating dynamics (CRBA, RNEA)."""
    from reactionless_pin.freefloating import FreeFloatingModel, affine_torques

    theta, w, a = (np.array([getattr(k, key) for k in knots]) for key in ("theta", "w", "a"))
    return np.abs(affine_torques(FreeFloatingModel(robot), np.zeros(3), theta, w, a)).max(axis=0)


def test_torque_rows_hold_the_effort_limits_at_every_knot(planar_robot, planar_limits):
    free = replace(planar_limits, effort=np.full(planar_robot.n, np.inf))
    unbounded = _peak_torques(
        planar_robot, run(Extender(planar_robot, free), rest_at(TABLE1_CAPTURE), TABLE1_START, 30)
    )
    # half of what the descent uses without rows: the rows must be active
    effort = 0.5 * unbounded.max() * np.ones(planar_robot.n)
    ext = Extender(planar_robot, replace(planar_limits, effort=effort))
    knots = run(ext, rest_at(TABLE1_CAPTURE), TABLE1_START, 30)
    assert len(knots) > 100, "the descent stopped: the rows made it infeasible"
    peak = _peak_torques(planar_robot, knots[1:])
    # rows at 0.99 of the limit, linearised within a step (O(h² jerk) change of c)
    assert np.all(peak <= effort), (peak, effort)
    assert peak.max() > 0.9 * effort.max(), "the rows were never active"
    assert ext.stats.unresolved == 0


def test_steps_with_torque_rows_are_bit_reproducible(planar_robot, planar_limits):
    """ProxQP's point with inequality rows varies in its last bits between identical solves;
    the step returns the solution on the point's active set, a function of the inputs."""
    edges = set()
    for _ in range(12):
        ext = Extender(planar_robot, planar_limits)
        assert np.isfinite(planar_limits.effort).all()  # the rows are on
        knots = run(ext, rest_at(TABLE1_CAPTURE), TABLE1_START, 20)
        edges.add(np.array([k.a for k in knots]).tobytes())
    assert len(edges) == 1


def _random_qp(seed: int, n: int = 7, m: int = 3):
    """min ½|y|² + gᵀy s.t. A y = b (unit rows), |y| ≤ 1, |C y| ≤ 2: a strong linear term
    puts several bounds and rows on their limits."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((m, n))
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    b = A @ rng.uniform(-0.3, 0.3, n)
    C = rng.standard_normal((n, n))
    g = 3.0 * rng.standard_normal(n)
    return g, A, b, -np.ones(n), np.ones(n), (C, -2.0 * np.ones(n), 2.0 * np.ones(n))


@pytest.mark.parametrize("seed", range(6))
def test_the_active_set_solve_gives_the_minimiser_bit_for_bit_from_noisy_points(seed):
    """ProxQP meets its active bounds only to ~1e-9 and its last bits vary between runs:
    from any such point the step's QP answer must be the same minimiser, to the bit."""
    from reactionless_pin.extend import _on_active_set, _qp

    g, A, b, lo, hi, torque = _random_qp(seed)
    n, effort = g.size, 2.0 * np.ones(g.size)
    qp = _qp(n, A.shape[0], n)
    qp.init(np.eye(n), g, A, b, *torque, lo, hi)
    qp.solve()
    reference = qp.results.x.copy()  # ProxQP at 1e-12: the minimiser to ~1e-9
    tau = torque[0] @ reference
    active = np.sum(np.isclose(np.abs(reference), 1.0, atol=1e-8)) + np.sum(
        np.isclose(np.abs(tau), 2.0, atol=1e-8)
    )
    assert active >= 1, "the instance has no active inequality: it would test nothing"
    answers = set()
    rng = np.random.default_rng(100 + seed)
    for scale in (0.0, 1e-12, 1e-9, 1.5e-9, 1e-8, 1e-7):
        # a point off the minimiser by `scale`, bounds with slack of that order
        noisy = np.clip(reference + scale * rng.uniform(-1, 1, n), lo, hi)
        y = _on_active_set(noisy, g, A, b, lo, hi, torque, effort)
        assert y is not None
        answers.add(y.tobytes())
        np.testing.assert_allclose(y, reference, atol=1e-8)
        np.testing.assert_allclose(A @ y, b, atol=1e-12)
        assert np.all(y >= lo - 1e-12) and np.all(y <= hi + 1e-12)
        assert np.all(np.abs(torque[0] @ y) <= 2.0 + 1e-9)
    assert len(answers) == 1, "the answer depends on the last bits of the starting point"


@pytest.mark.parametrize("seed", range(6))
def test_the_dual_answer_is_the_minimiser_when_it_keeps_the_torque_rows(seed):
    """The projection onto {A y = b} ∩ box (the exact dual solve), when it keeps the torque
    rows, is the minimiser of the whole QP: the active-set solve from it, which checks the
    multipliers of every constraint, the rows included, returns the same point."""
    import reactionless_pin.boxqp as boxqp
    from reactionless_pin.extend import _on_active_set

    g, A, b, lo, hi, (C, _, _) = _random_qp(seed)
    y = boxqp.project(-g, A, b, lo, hi, 1e-12)
    tau = C @ y
    wide = (C, tau - 1.0, tau + 1.0)  # rows the projection keeps with room to spare
    exact = _on_active_set(y, g, A, b, lo, hi, wide, np.ones(g.size))
    np.testing.assert_allclose(y, exact, rtol=0, atol=1e-10)
