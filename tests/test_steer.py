"""Exact reactionless steering (steer.py), checked independently of the solver.

Every result is verified here with numpy and Pinocchio only: the two update
equations of the discrete model, the roll-out distance to the target, R(θ) w at
every knot, the base angular velocity from the CRBA momentum equations, and
every limit without any relaxation.
"""

import time

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.errors import InputError, SteeringFailed
from reactionless_pin.extend import Extender
from reactionless_pin.knots import advance, defects
from reactionless_pin.limits import Limits
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.settings import ExtendSettings, SteerSettings
from reactionless_pin.steer import (
    _NLP,
    HORIZONS,
    KnotState,
    SteeringCollided,
    SteeringInexact,
    SteeringSolvers,
    _guess,
    _Steering,
    _usage,
    steer,
)

START = np.array([2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708])
H = 0.01


def orthogonal_pair_urdf(length=0.8, mass=10.0, base_mass=350.0, half=0.7) -> str:
    """Two orthogonal 3R arms (axes z, then y, then z after a 90° twist) on a cubic bus."""
    ixx = mass * 2 * 0.1**2 / 12
    iyy = mass * (length**2 + 0.1**2) / 12
    ib = base_mass * 2 * (2 * half) ** 2 / 12

    def link(name):
        return (
            f'  <link name="{name}"><inertial><origin xyz="{length / 2} 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" '
            f'iyz="0" izz="{iyy:.6g}"/></inertial></link>\n'
        )

    def joint(name, parent, child, xyz, rpy, axis):
        return (
            f'  <joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
            f'<limit lower="-3.1416" upper="3.1416" velocity="1.0" effort="50"/></joint>\n'
        )

    text = (
        '<?xml version="1.0"?>\n<robot name="orthogonal_pair">\n'
        f'  <link name="bus"><inertial><origin xyz="0 0 0"/><mass value="{base_mass}"/>'
        f'<inertia ixx="{ib:.6g}" ixy="0" ixz="0" iyy="{ib:.6g}" iyz="0" izz="{ib:.6g}"/>'
        "</inertial></link>\n"
    )
    for arm, (y, yaw) in {"left": (half, 0.0), "right": (-half, np.pi)}.items():
        text += joint(f"{arm}_1", "bus", f"{arm}_l1", f"0 {y} 0", f"0 0 {yaw}", "0 0 1")
        text += link(f"{arm}_l1")
        text += joint(f"{arm}_2", f"{arm}_l1", f"{arm}_l2", f"{length} 0 0", "0 -1.5708 0", "0 1 0")
        text += link(f"{arm}_l2")
        text += joint(f"{arm}_3", f"{arm}_l2", f"{arm}_l3", f"{length} 0 0", "0 0 1.5708", "0 0 1")
        text += link(f"{arm}_l3")
    return text + "</robot>\n"


@pytest.fixture(scope="module")
def planar():
    """The robot, its limits and its steering solvers (built once for the module)."""
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    return robot, Limits.for_robot(robot, 1.0, 10.0), SteeringSolvers(robot)


@pytest.fixture(scope="module")
def spatial(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "orthogonal_pair.urdf"
    path.write_text(orthogonal_pair_urdf())
    robot = SpaceRobot.from_urdf(path)
    return robot, Limits.for_robot(robot, 1.0, 10.0), SteeringSolvers(robot)


def at_rest(theta):
    return KnotState(np.asarray(theta, float), np.zeros(len(theta)), np.zeros(len(theta)))


def base_angular_velocity(robot, theta, w):
    """Base twist with zero momentum from the CRBA 6x6 base block (independent of R)."""
    q = robot.configuration(theta)
    M = pin.crba(robot.model, robot.data, q)
    idx = [robot.model.joints[robot.model.getJointId(j)].idx_v for j in robot.joint_names]
    twist = -np.linalg.solve(M[:6, :6], M[:6, idx] @ w)
    return twist[3:]


def check(robot, limits, result, target, end: KnotState):
    """Every property of a steering result, recomputed here; returns the relative R w residual."""
    theta, w, a = result.theta, result.w, result.a
    # The rest end and the tree end are exact: they are not variables of the solve.
    assert np.array_equal(theta[0], target)
    assert not np.any(w[0]) and not np.any(a[0])
    assert np.array_equal(theta[-1], end.theta)
    assert np.array_equal(w[-1], -end.w) and np.array_equal(a[-1], end.a)
    # Model equations: after the Gauss-Newton refinement and the projection they
    # hold to round-off of the positions (|θ| ~ 3 rad: ~1e-15); 1e-10 leaves room.
    e_theta, e_w = defects(theta, w, a, H)
    assert H * np.abs(e_theta).max() < 1e-10 and np.abs(e_w).max() < 1e-10
    # Roll the model back from the tree state with the accelerations alone: it
    # arrives at the target at rest (errors accumulate over N ~ 500 knots: 1e-8).
    th, back = theta[-1].copy(), -w[-1]
    for k in range(len(a) - 2, -1, -1):
        th, back = advance(th, back, a[k + 1], a[k], H)
    vel = -back
    assert np.abs(th - target).max() < 1e-8 and np.abs(vel).max() < 1e-8
    # Reactionless at every knot: w_k is projected exactly on the null space of
    # Pinocchio's R(θ_k), so |R w| is round-off of ‖R‖ ‖w‖ (~1e-16); 1e-10 leaves
    # room for the conditioning of the projection.
    wmax = np.linalg.norm(w, axis=1).max()
    rel = max(
        np.abs(robot.reaction_matrix(t) @ v).max()
        / (np.linalg.norm(robot.reaction_matrix(t), 2) * wmax)
        for t, v in zip(theta, w, strict=True)
    )
    assert rel < 1e-10
    # The base does not rotate (full momentum equations, not R): round-off again.
    omega = max(
        np.abs(base_angular_velocity(robot, t, v)).max() for t, v in zip(theta, w, strict=True)
    )
    assert omega < 1e-12
    # Limits, exactly as given (no relaxation).
    assert np.all(np.abs(a) <= limits.acceleration)
    assert np.all(np.abs(np.diff(a, axis=0)) <= limits.jerk * H)
    assert np.all(np.abs(w) <= limits.velocity)
    assert np.all(theta >= limits.lower) and np.all(theta <= limits.upper)
    assert result.residual < 1e-9 and result.model_residual < 1e-10
    assert result.reactionless_residual < 1e-12
    return rel


def test_forbidden_displacement_needs_a_loop_and_is_reached_exactly(planar):
    robot, limits, solvers = planar
    R = robot.reaction_matrix(START)[0]
    state = at_rest(START + 0.15 * R / np.linalg.norm(R))
    # Projected descent cannot start: the error lies (almost) along the forbidden direction.
    error = START - state.theta
    assert np.linalg.norm(robot.null_space_projector(state.theta) @ error) < 0.05 * np.linalg.norm(
        error
    )
    result = steer(robot, limits, state, START, solvers=solvers)
    check(robot, limits, result, START, state)
    # It had to move far away from the straight line: a loop.
    assert np.abs(result.theta - START).max() > 0.2


def test_moving_tree_state(planar):
    """A node of the planner's reverse-time tree: moving, accelerating, reactionless."""
    robot, limits, solvers = planar
    rng = np.random.default_rng(2)
    d = rng.normal(size=robot.n)
    node = at_rest(START + 0.3 * d / np.linalg.norm(d))
    extender = Extender(robot, limits, settings=ExtendSettings(h=H))
    for _ in range(3):
        node = extender.extend(node, START).last()
    assert np.abs(node.w).max() > 0.05 and np.abs(node.a).max() > 0.05
    result = steer(robot, limits, node, START, solvers=solvers)
    check(robot, limits, result, START, node)


def test_a_state_no_guess_fits_starts_the_ladder_where_the_guess_uses_the_limits_least(planar):
    """A state accelerating at 0.9 of its limit: every horizon's guess uses at least
    that (the guess keeps the state's rates at its end), here above it by round-off, so
    no horizon fits; the ladder starts at the shortest horizon within 1 % of the least
    usage (it used to start at the longest, a 34 s motion that a tree node of a
    generated problem steered for 10 s before it collided)."""
    robot, limits, solvers = planar
    rng = np.random.default_rng(1)
    d = rng.normal(size=robot.n)
    theta = START + 0.3 * d / np.linalg.norm(d)
    w = robot.null_space_projector(theta) @ rng.normal(size=robot.n)
    a = rng.normal(size=robot.n)
    state = KnotState(
        theta, 0.5 * w / np.abs(w).max(), 0.9 * limits.acceleration * a / np.abs(a).max()
    )
    steering = _Steering(
        robot, limits, state, START, SteerSettings(h=H), solvers, None, float("inf")
    )
    ends, spacing = steering.ends, steering.grid.H
    usage = [
        _usage(_guess(ends.start, ends.end, N, spacing, ends.loop), limits, spacing)
        for N in HORIZONS
    ]
    assert min(usage) > 0.9  # nothing fits max(GUESS_USAGE, the state's own 0.9)
    ladder = steering.ladder()
    first = HORIZONS.index(ladder[0])
    assert usage[first] <= 1.01 * min(usage) and all(u > 1.01 * min(usage) for u in usage[:first])
    assert ladder[0] < HORIZONS[-1]


def test_forward_time_state_and_determinism(planar):
    robot, limits, solvers = planar
    rng = np.random.default_rng(3)
    d = rng.normal(size=robot.n)
    node = at_rest(START + 0.05 * d / np.linalg.norm(d))
    node = Extender(robot, limits, settings=ExtendSettings(h=H)).extend(node, START).last()
    forward = KnotState(node.theta, -node.w, node.a)
    first = steer(robot, limits, node, START, solvers=solvers)
    forward_settings = SteerSettings(reverse_time=False)
    again = steer(robot, limits, forward, START, settings=forward_settings, solvers=solvers)
    for name in ("theta", "w", "a"):
        assert np.array_equal(getattr(first, name), getattr(again, name))


def test_fine_grid_solve_without_coarse_stage(planar):
    robot, limits, solvers = planar
    rng = np.random.default_rng(4)
    d = rng.normal(size=robot.n)
    state = at_rest(START + 0.05 * d / np.linalg.norm(d))
    settings = SteerSettings(coarse=False, horizon=185, attempts=1)
    result = steer(robot, limits, state, START, settings=settings, solvers=solvers)
    check(robot, limits, result, START, state)
    assert result.n_knots == 186


def test_refinement_past_a_limit_falls_back_to_the_fine_grid(planar, monkeypatch):
    """Without coarse margins the exact refinement of a limit-saturating coarse motion
    leaves the limits; steer then solves on the h grid from the refined knots."""
    import reactionless_pin.steer as steer_module

    robot, limits, solvers = planar
    monkeypatch.setattr(steer_module, "COARSE_MARGIN", 0.0)
    spacings = []
    solve = steer_module._NLP.solve

    def spy(self, *args, **kwargs):
        spacings.append(self.H)
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(steer_module._NLP, "solve", spy)
    R = robot.reaction_matrix(START)[0]
    state = at_rest(START + 0.05 * R / np.linalg.norm(R))
    settings = SteerSettings(horizon=250, attempts=1)
    result = steer(robot, limits, state, START, settings=settings, solvers=solvers)
    assert spacings == [0.05, H]
    check(robot, limits, result, START, state)
    assert np.abs(result.a).max() > 0.999  # the motion does use the whole acceleration range


def test_deadline_does_not_change_a_solve_that_ends_before_it(planar):
    robot, limits, solvers = planar
    state = at_rest(START + 0.03)
    free = steer(robot, limits, state, START, solvers=solvers)
    later = time.perf_counter() + 3600.0
    bounded = steer(robot, limits, state, START, deadline=later, solvers=solvers)
    for name in ("theta", "w", "a"):
        assert np.array_equal(getattr(free, name), getattr(bounded, name))
    assert free.iterations == bounded.iterations


def test_deadline_already_passed_raises_before_any_solve(planar, monkeypatch):
    import reactionless_pin.steer as steer_module

    robot, limits, solvers = planar
    solves = []
    monkeypatch.setattr(steer_module._NLP, "solve", lambda *a, **k: solves.append(a))
    with pytest.raises(SteeringFailed, match="deadline.*before the horizon") as info:
        steer(
            robot,
            limits,
            at_rest(START + 0.03),
            START,
            deadline=time.perf_counter() - 1.0,
            solvers=solvers,
        )
    assert info.value.status.startswith("deadline") and not solves


def test_deadline_stops_ipopt_at_its_next_iteration(planar, monkeypatch):
    """The deadline passes during the solve (after IPOPT's third iteration here, made
    deterministic by moving the deadline from the callback): IPOPT stops at once and
    no further horizon is tried."""
    from reactionless_pin.ipopt import Deadline

    robot, limits, solvers = planar
    calls = []
    original = Deadline.eval

    def clock(self, arg):
        calls.append(1)
        if len(calls) == 3:
            self.deadline = -np.inf
        return original(self, arg)

    monkeypatch.setattr(Deadline, "eval", clock)
    R = robot.reaction_matrix(START)[0]
    state = at_rest(START + 0.15 * R / np.linalg.norm(R))  # needs a loop: many iterations
    with pytest.raises(SteeringFailed, match=r"IPOPT stopped after [23] iterations"):
        steer(robot, limits, state, START, deadline=time.perf_counter() + 3600.0, solvers=solvers)
    assert len(calls) == 3  # one solve, stopped at the callback that saw the passed deadline


def test_spatial_robot_from_ten_degrees(spatial):
    robot, limits, solvers = spatial
    assert not robot.planar and robot.null_space_dimension() == 3
    start = np.array([2.3562, -0.2618, -2.8798, 0.7854, -0.2618, -0.2618])
    rng = np.random.default_rng(0)
    d = rng.normal(size=robot.n)
    state = at_rest(start + np.deg2rad(10) * d / np.linalg.norm(d))
    result = steer(robot, limits, state, start, solvers=solvers)
    check(robot, limits, result, start, state)


def test_stop_within_radius(planar):
    """The paper's tolerance (planner option): rest anywhere within the radius."""
    robot, limits, solvers = planar
    rng = np.random.default_rng(5)
    d = rng.normal(size=robot.n)
    node = at_rest(START + 0.02 * d / np.linalg.norm(d))
    node = Extender(robot, limits, settings=ExtendSettings(h=H)).extend(node, START).last()
    settings = SteerSettings(target_radius=0.03)
    result = steer(robot, limits, node, START, settings=settings, solvers=solvers)
    assert np.abs(result.theta[0] - START).max() <= 0.03
    assert not np.any(result.w[0]) and not np.any(result.a[0])
    assert result.residual == 0.0


def test_collision_checker_sees_every_knot_and_rejects(planar):
    robot, limits, solvers = planar
    state = at_rest(START + 0.02)

    class Recorder:
        """A collision check: positions (k, n) -> first invalid knot; records its calls."""

        def __init__(self, hit):
            self.hit, self.calls = hit, []

        def __call__(self, thetas):
            self.calls.append(thetas.copy())
            return self.hit

    free = Recorder(None)
    result = steer(robot, limits, state, START, collision=free, solvers=solvers)
    assert np.array_equal(free.calls[-1], result.theta)
    blocked = Recorder(7)
    with pytest.raises(SteeringCollided, match="collision at knot 7") as info:
        steer(robot, limits, state, START, collision=blocked, solvers=solvers)
    assert len(blocked.calls) == 3  # one per attempted horizon
    # it carries the first (shortest) horizon's motion, exact but colliding, to repair
    motion = info.value.motion
    assert np.array_equal(motion.theta, blocked.calls[0])
    assert motion.residual <= 1e-9 and motion.reactionless_residual <= 1e-12
    # a caller that repairs colliding motions stops at the first one
    first = Recorder(7)
    with pytest.raises(SteeringCollided) as info:
        settings = SteerSettings(stop_at_collision=True)
        steer(robot, limits, state, START, settings=settings, collision=first, solvers=solvers)
    assert len(first.calls) == 1
    assert np.array_equal(info.value.motion.theta, motion.theta)


def test_a_motion_that_misses_only_the_tolerance_is_raised_with_it(planar):
    """A refined motion whose only fault is a residual above ``tol`` (here a tolerance
    below round-off; in planning, a Gauss-Newton stalled on a long horizon) is raised as
    SteeringInexact carrying the first such motion, for a caller to repair."""
    robot, limits, solvers = planar
    state = at_rest(START + 0.02)
    exact = steer(robot, limits, state, START, solvers=solvers)
    strict = SteerSettings(tol=1e-300)
    assert max(exact.residual, exact.model_residual) > strict.tol  # it cannot pass
    with pytest.raises(SteeringInexact, match="exceeds tol") as info:
        steer(robot, limits, state, START, settings=strict, solvers=solvers)
    motion = info.value.motion
    # the first horizon's motion: the same refinement as the exact plan's, unverified
    np.testing.assert_array_equal(motion.theta, exact.theta)
    assert info.value.residual == max(motion.residual, motion.model_residual)
    assert isinstance(info.value, SteeringFailed)


def test_solvers_of_another_robot_are_refused(planar, spatial):
    robot, limits, _ = planar
    with pytest.raises(InputError, match="another robot"):
        steer(robot, limits, at_rest(START + 0.02), START, solvers=spatial[2])


def test_target_outside_joint_limits_raises(planar):
    robot, limits, solvers = planar
    target = START.copy()
    target[0] = 3.2  # beyond the URDF limit pi
    with pytest.raises(SteeringFailed, match="target outside the limits"):
        steer(robot, limits, at_rest(START), target, solvers=solvers)


def test_horizon_too_short_for_tiny_limits_raises(planar):
    robot, _, solvers = planar
    tiny = Limits.for_robot(robot, 0.01, 0.1)
    settings = SteerSettings(horizon=50, attempts=1)
    with pytest.raises(SteeringFailed) as info:
        steer(robot, tiny, at_rest(START + 0.05), START, settings=settings, solvers=solvers)
    assert info.value.residual > 1e-6


def test_state_that_rotates_the_base_raises(planar):
    robot, limits, solvers = planar
    R = robot.reaction_matrix(START)[0]
    with pytest.raises(SteeringFailed, match="not reactionless"):
        steer(
            robot,
            limits,
            KnotState(START + 0.01, 0.01 * R / np.linalg.norm(R), np.zeros(6)),
            START,
            solvers=solvers,
        )


def test_block_derivatives_equal_casadi_automatic(spatial):
    """The block-assembled Jacobian and Hessian given to IPOPT are CasADi's own derivatives."""
    robot, _, solvers = spatial
    nlp = _NLP(solvers.symbolic, 12, 0.05)
    oracle = nlp.solver.oracle()  # (x, p) -> (f, g)
    x, p = ca.MX.sym("x", oracle.size1_in(0)), ca.MX.sym("p", oracle.size1_in(1))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", oracle.size1_out(1))
    f, g = oracle(x, p)
    lagrangian = lam_f * f + ca.dot(lam_g, g)
    hessian = ca.Function("h", [x, p, lam_f, lam_g], [ca.triu(ca.hessian(lagrangian, x)[0])])
    jacobian = ca.Function("j", [x, p], [g, ca.jacobian(g, x)])
    rng = np.random.default_rng(7)
    xv, pv = rng.normal(size=x.shape[0]), rng.uniform(0.5, 2, p.shape[0])
    args = (xv, pv, 0.7, rng.normal(size=g.shape[0]))
    pairs = [
        (nlp.solver.get_function("nlp_hess_l")(*args), hessian(*args)),
        (nlp.solver.get_function("nlp_jac_g")(xv, pv)[1], jacobian(xv, pv)[1]),
        (nlp.solver.get_function("nlp_jac_g")(xv, pv)[0], jacobian(xv, pv)[0]),
    ]
    for ours, ref in pairs:
        ours, ref = np.asarray(ca.densify(ours)), np.asarray(ca.densify(ref))
        # same derivatives, evaluated in a different order: round-off apart
        assert np.abs(ours - ref).max() <= 1e-12 * np.abs(ref).max()
        assert np.abs(ref).max() > 0


def test_refiner_jacobian_matches_central_differences_of_its_residual(spatial):
    """The refiner's assembled Jacobian (scipy model rows, θ_0's column, the per-knot R w
    blocks) is the derivative of its residual: central differences agree to within their
    truncation and round-off, and the residual is the NLP's own equation rows."""
    robot, _, solvers = spatial
    N, h, n = 6, 0.05, robot.n
    refiner = solvers.refiner(N, h)
    rng = np.random.default_rng(3)
    knots = rng.uniform(-1.0, 1.0, (N + 1, 3 * n))
    knots[0, n:] = 0.0  # the rest end
    J = refiner.jacobian(knots).toarray()
    free = [(0, j) for j in range(n)] + [(k, j) for k in range(1, N) for j in range(3 * n)]
    step = 1e-6
    numeric = np.empty_like(J)
    for col, (k, j) in enumerate(free):
        up, down = knots.copy(), knots.copy()
        up[k, j] += step
        down[k, j] -= step
        numeric[:, col] = (refiner.residual(up) - refiner.residual(down)) / (2 * step)
    # O(step²) truncation of the quadratic-in-θ R w rows, and 1e-16/step round-off
    assert np.abs(J - numeric).max() <= 1e-8 * max(1.0, np.abs(J).max())
    assert np.abs(J).max() > 0
    nlp = solvers.nlp(N, h)
    x = np.concatenate([knots[0, :n], knots[1:-1].ravel()])
    p = np.concatenate([knots[-1], np.ones(n)])
    g = np.asarray(nlp.solver.oracle()(x, p)[1]).ravel()[: nlp.n_eq]
    assert np.abs(g - refiner.residual(knots)).max() <= 1e-12 * np.abs(g).max()


def test_refinement_reaches_round_off_and_keeps_the_ends(spatial):
    """From knots near the model (the NLP's own solution, disturbed), the Gauss-Newton
    steps reach the round-off floor; the end knot and the rest at θ_0 are kept."""
    robot, _, solvers = spatial
    N, h, n = 8, 0.05, robot.n
    refiner = solvers.refiner(N, h)
    rng = np.random.default_rng(5)
    theta = np.linspace(0.0, 0.05, N + 1)[:, None] * rng.uniform(0.5, 1.0, n)
    knots = np.hstack([theta, np.gradient(theta, h, axis=0), np.zeros((N + 1, n))])
    knots[0, n:] = 0.0
    knots += 1e-6 * rng.normal(size=knots.shape) * (np.arange(N + 1) > 0)[:, None]
    end = knots[-1].copy()
    start = knots[0, :n].copy()
    refiner.refine(knots, end, free_start=False)
    assert np.abs(refiner.residual(knots)).max() <= 1e-12
    assert np.array_equal(knots[-1], end)
    assert np.array_equal(knots[0, :n], start) and not knots[0, n:].any()
