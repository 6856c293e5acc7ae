"""Tests of reactionless_pin.timescale (paper Section IV, eq. 11-19)."""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin.errors import (
    DurationNotFound,
    InfeasibleDuration,
    InputError,
    TimeScalingFailed,
)
from reactionless_pin.limits import Limits
from reactionless_pin.path import PathEvaluator
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.settings import TimeScaleSettings
from reactionless_pin.timescale import (
    TimeScaling,
    minimum_duration,
    minimum_time_scaling,
    retime_samples,
    select_boundaries,
    time_scale,
)

_BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "compare_toppra.py"
_spec = importlib.util.spec_from_file_location("compare_toppra", _BENCH)
compare_toppra = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare_toppra)

H = 0.01  # knot spacing of the discrete model [s]


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def robot():
    return SpaceRobot.from_urdf("planar_dual_arm")


@pytest.fixture(scope="module")
def path(robot):
    """Synthetic reactionless path (discrete model), 4 s, rest → nonzero end velocity."""
    return compare_toppra.synthetic_path(robot, knots=401, h=H)


@pytest.fixture(scope="module")
def limits(robot):
    return Limits.for_robot(robot, acceleration=1.0, jerk=10.0)


def cubic_path(knots=101, h=H):
    """θ(t) = θ0 + c t³: starts at rest, constant jerk 6c, so the knots obey the model."""
    t = np.arange(knots) * h
    c = np.array([0.05, -0.02, 0.01])
    q0 = np.array([0.3, -0.1, 0.2])

    def exact(tt, order=0):
        tt = np.asarray(tt)[:, None]
        return [q0 + c * tt**3, 3 * c * tt**2, 6 * c * tt, 6 * c + 0 * tt][order]

    return PathEvaluator(t, exact(t), exact(t, 1), exact(t, 2)), exact


def both_sides_acceleration(path, scaling, t):
    """θ_ττ = (θ'' ρ - θ' a)/ρ³ with the a, ρ of the segment on each side of every t."""
    _, d1, d2 = path(t)
    out = []
    for side in ("left", "right"):
        r = np.clip(np.searchsorted(scaling.boundaries, t, side=side) - 1, 0, scaling.k - 2)
        a = scaling.a[r][:, None]
        rho = a * (t - scaling.boundaries[r])[:, None] + scaling.b[r][:, None]
        out.append((d2 * rho - d1 * a) / rho**3)
    return out


def check_grid(path, scaling):
    """Spacing H/20: 20x denser than the knots and far denser than the uniform points the
    solver adds per segment, i.e. more than 10x denser than the solver's grid."""
    return np.union1d(np.arange(path.t_start, path.t_end, H / 20), scaling.boundaries)


# ------------------------------------------------------------- PathEvaluator
def test_evaluator_reproduces_knots(path):
    theta, d1, d2 = path(path.t)
    # Round-off of Horner's sum at u = 0 (exact) and u = h (6 terms of size ~|q|).
    np.testing.assert_allclose(theta, path.q, atol=1e-12)
    np.testing.assert_allclose(d1, path.qd, atol=1e-11)
    np.testing.assert_allclose(d2, path.qdd, atol=1e-9)


def test_evaluator_is_the_model_cubic():
    ev, exact = cubic_path()
    assert ev.model_residual() < 1e-9  # knots of the model: round-off / h²
    t = np.linspace(0, ev.t_end, 977)  # between knots
    for order, value in enumerate(ev.evaluate(t, order=3)):
        # Exact polynomial: only round-off (amplified by 1/h^order in the coefficients).
        np.testing.assert_allclose(value, exact(t, order), atol=1e-12 / H**order)


def test_evaluator_derivatives_match_finite_differences(path):
    t = np.linspace(0.1, path.t_end - 0.1, 37) + 0.0031  # off the knots
    e = 1e-5
    theta_p, d1_p, d2_p = path(t + e)
    theta_m, d1_m, d2_m = path(t - e)
    _, d1, d2, d3 = path.evaluate(t, order=3)
    # Central differences: error e²/6 |next derivative| ≈ 1e-11 · O(1).
    np.testing.assert_allclose((theta_p - theta_m) / (2 * e), d1, atol=1e-9)
    np.testing.assert_allclose((d1_p - d1_m) / (2 * e), d2, atol=1e-8)
    np.testing.assert_allclose((d2_p - d2_m) / (2 * e), d3, atol=1e-6)


@pytest.mark.parametrize(
    "t, q",
    [
        (np.array([0.0]), np.zeros((1, 2))),
        (np.array([0.0, 0.0, 1.0]), np.zeros((3, 2))),
        (np.array([0.0, 1.0, 2.0]), np.zeros((2, 2))),
        (np.array([0.0, 1.0]), np.array([[0.0, np.nan], [0.0, 0.0]])),
    ],
)
def test_evaluator_rejects_bad_arrays(t, q):
    with pytest.raises(InputError):
        PathEvaluator(t, q, np.zeros_like(q), np.zeros_like(q))


# ------------------------------------------------------------- TimeScaling maths
@pytest.fixture(scope="module")
def up(path, limits):
    """Scaled up: 0.9x the path's own duration."""
    return time_scale(path, 0.9 * path.duration, limits)


@pytest.fixture(scope="module")
def down(path, limits):
    """Scaled down: 1.3x the path's own duration."""
    return time_scale(path, 1.3 * path.duration, limits)


@pytest.fixture(scope="module")
def bent(path, limits):
    """0.5x with k = 6 (minimum 0.42x): the acceleration limit binds, the rate bends."""
    return time_scale(path, 0.5 * path.duration, limits, TimeScaleSettings(k=6))


@pytest.fixture(params=["up", "down", "bent"])
def scaling(request):
    return request.getfixturevalue(request.param)


def test_scaling_maths_is_consistent(path, scaling: TimeScaling):
    t = np.linspace(path.t_start, path.t_end, 3001)
    tau = scaling.tau_of_t(t)
    # Round trip of the stable quadratic root: round-off only.
    np.testing.assert_allclose(scaling.t_of_tau(tau), t, atol=1e-12)
    assert np.all(np.diff(tau) > 0)
    assert tau[0] == 0.0
    # eq. (18) is the integral of dτ/dt: τ(t_k) = T (round-off).
    assert abs(scaling.tau_of_t(path.t_end) - scaling.T) < 1e-12
    # Continuity of τ and of s at interior boundaries (eq. 19), to round-off.
    tb = scaling.boundaries[1:-1]
    eps = 1e-9
    np.testing.assert_allclose(scaling.tau_of_t(tb - eps), scaling.tau_of_t(tb + eps), atol=1e-8)
    np.testing.assert_allclose(scaling.scale(tb - eps), scaling.scale(tb + eps), atol=1e-7)
    # dτ/dt = 1/s and ds/dt by central differences inside segments (error e² · O(1)).
    inside = np.linspace(path.t_start, path.t_end, 200)[1:-1] + 1e-4
    inside = inside[np.min(np.abs(inside[:, None] - scaling.boundaries), axis=1) > 1e-3]
    e = 1e-6
    fd_tau = (scaling.tau_of_t(inside + e) - scaling.tau_of_t(inside - e)) / (2 * e)
    np.testing.assert_allclose(fd_tau, 1 / scaling.scale(inside), rtol=1e-8)
    fd_s = (scaling.scale(inside + e) - scaling.scale(inside - e)) / (2 * e)
    np.testing.assert_allclose(fd_s, scaling.dscale(inside), atol=1e-7)


# ------------------------------------------------------------------ time_scale
def test_duration_is_met(path, scaling: TimeScaling):
    assert scaling.success
    assert abs(scaling.T - scaling.requested) < 1e-9
    tau, *_ = retime_samples(path, scaling)
    assert abs(tau[-1] - scaling.requested) < 1e-9
    assert np.diff(tau).max() <= 0.01 + 1e-12


def test_capture_velocity_is_kept(path, scaling: TimeScaling):
    assert abs(scaling.s2 - 1.0) < 1e-12
    _, q, qd, _ = retime_samples(path, scaling)
    np.testing.assert_allclose(q[-1], path.q[-1], atol=1e-12)
    np.testing.assert_allclose(qd[-1], path.qd[-1], atol=1e-9)
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-15)  # still from rest


def test_acceleration_within_limits_on_dense_grid(path, limits, scaling: TimeScaling):
    t = check_grid(path, scaling)
    for acc in both_sides_acceleration(path, scaling, t):
        excess = np.abs(acc) / limits.acceleration - 1.0
        assert excess.max() <= 1e-6  # VIOLATION_TOL: the relative excess a scaling may have
    assert scaling.max_violation <= 1e-6


def test_bent_scaling_uses_the_acceleration_limit(bent):
    # The limit is active (otherwise the smoothest solution is a single straight rate).
    assert bent.acceleration_ratio > 1 - 1e-6
    assert bent.acceleration_jump > 0


def test_unconstrained_scaling_is_a_straight_rate(up, down):
    # With the limits inactive the smoothest scaling has no slope change at all.
    for scaling in (up, down):
        np.testing.assert_allclose(scaling.a, scaling.a[0], rtol=1e-6, atol=1e-12)
        assert scaling.acceleration_jump < 1e-8


def test_joint_path_is_unchanged(path, scaling: TimeScaling):
    tau, q, _, _ = retime_samples(path, scaling)
    theta, *_ = path(scaling.t_of_tau(tau))
    assert np.abs(q - theta).max() <= 1e-9


def test_retimed_positions_follow_the_exact_geometric_path():
    ev, exact = cubic_path()
    lim = Limits.build(3, acceleration=1.0, jerk=10.0)
    scaling = time_scale(ev, 0.8, lim, TimeScaleSettings(k=4))
    tau, q, qd, qdd = retime_samples(ev, scaling, dt=0.003)
    t = scaling.t_of_tau(tau)
    # Independent of the evaluator: the analytic cubic at t(τ), round-off only.
    np.testing.assert_allclose(q, exact(t), atol=1e-12)
    s, ds = scaling.scale(t)[:, None], scaling.dscale(t)[:, None]
    np.testing.assert_allclose(qd, exact(t, 1) * s, atol=1e-12)
    np.testing.assert_allclose(qdd, exact(t, 2) * s**2 + exact(t, 1) * s * ds, atol=1e-12)


def test_chain_rule_matches_finite_differences(path, scaling: TimeScaling):
    tau, q, qd, qdd = retime_samples(path, scaling, dt=2e-4)
    step = tau[1] - tau[0]
    t_mid = scaling.t_of_tau(tau[1:-1])
    near = np.min(np.abs(t_mid[:, None] - scaling.boundaries[1:-1]), axis=1, initial=np.inf)
    away = near > 2 * step * scaling.scale(t_mid).max()  # stencil does not cross a boundary
    fd_v = (q[2:] - q[:-2]) / (2 * step)
    fd_a = (qd[2:] - qd[:-2]) / (2 * step)
    # Central differences inside a segment. qd: error ≤ step²/6 max|q_τττ| ≤ 4e-8/6 · 30
    # < 1e-6. qdd: q_ττ has kinks at the knots, where the path's jerk jumps by Δj and
    # q_τττ by Δj s³; a kink in the stencil adds ≤ step/4 · max|Δj| s_max³, the smooth part
    # step²/6 max|q_ττττ| (≤ 600 rad/s⁴ at the 5x faster start) < 1e-5. A wrong chain rule
    # (qd = θ', or qdd without the θ' s ds/dt term) errs by |θ'| |s - 1| or |θ'| |a| ≥ 1e-2.
    jerk_jump = np.abs(np.diff(np.diff(path.qdd, axis=0) / H, axis=0)).max()
    s_max = scaling.scale(path.t).max()
    assert np.abs(fd_v - qd[1:-1])[away].max() < 1e-6
    assert np.abs(fd_a - qdd[1:-1])[away].max() < step / 4 * jerk_jump * s_max**3 + 1e-5
    # Across a boundary qd stays continuous (s is C0): the jump of q_ττ only enters the
    # difference by step/4 |jump|.
    assert np.abs(fd_v - qd[1:-1]).max() < step / 4 * max(scaling.acceleration_jump, 1e-6) + 1e-5


def test_reported_jerk_matches_finite_differences(path, limits, bent):
    tau, _, _, qdd = retime_samples(path, bent, dt=2e-4)
    jerk = np.diff(qdd, axis=0) / np.diff(tau)[:, None]
    t_lo, t_hi = bent.t_of_tau(tau[:-1]), bent.t_of_tau(tau[1:])
    crosses = np.any(
        (t_lo[:, None] < bent.boundaries[1:-1]) & (t_hi[:, None] >= bent.boundaries[1:-1]), axis=1
    )
    fd = (np.abs(jerk[~crosses]) / limits.jerk).max()
    # Finite differences average the jerk over 2e-4 s: agreement to 1 % of the ratio.
    assert abs(fd - bent.jerk_ratio) <= 1e-2 * bent.jerk_ratio


def test_reactionless_after_retiming(path, robot, scaling: TimeScaling):
    _, q, qd, _ = retime_samples(path, scaling, dt=0.005, project=robot.project)
    for theta, w in zip(q, qd, strict=True):
        R = robot.reaction_matrix(theta)
        # Relative to |R| |qd|: the projection is exact to round-off.
        assert np.abs(R @ w).max() <= 1e-9 * np.linalg.norm(R) * max(np.linalg.norm(w), 1e-300)


def test_velocity_limit_and_general_constraint(path, robot):
    # The path peaks at 0.215 rad/s per joint and 0.466 in the sum, and ends at 0.18 / 0.17.
    slow = Limits.for_robot(robot, acceleration=1.0, jerk=10.0, velocity=0.19)
    A = np.ones((1, path.n))
    scaling = time_scale(
        path,
        1.2 * path.duration,
        slow,
        TimeScaleSettings(k=8),
        velocity_constraint=(lambda th: A, [0.3]),
    )
    t = check_grid(path, scaling)
    _, d1, _ = path(t)
    v = d1 * scaling.scale(t)[:, None]
    ratio_v = np.abs(v).max() / 0.19
    ratio_a = (v @ A.T).max() / 0.3
    assert max(ratio_v, ratio_a) - 1 <= 1e-6
    assert max(ratio_v, ratio_a) > 1 - 1e-4  # a bound is active: there was something to do


def test_jerk_can_be_enforced(path, limits):
    scaling = time_scale(
        path, 0.6 * path.duration, limits, TimeScaleSettings(k=8, enforce_jerk=True)
    )
    assert scaling.jerk_ratio <= 1 + 1e-6
    assert scaling.violations.jerk <= 1e-6


def test_given_boundaries_and_fixed_start(path, limits):
    boundaries = np.linspace(path.t_start, path.t_end, 5)
    scaling = time_scale(
        path, 0.95 * path.duration, limits, TimeScaleSettings(boundaries=boundaries, s1=1.2)
    )
    np.testing.assert_array_equal(scaling.boundaries, boundaries)
    assert abs(scaling.s1 - 1.2) < 1e-12
    assert abs(scaling.T - 0.95 * path.duration) < 1e-9


# ------------------------------------------------------------- minimum duration
@pytest.fixture(scope="module")
def fastest(path, limits):
    return minimum_time_scaling(path, limits, TimeScaleSettings(k=6))


def test_minimum_duration_is_tight(path, limits, fastest):
    assert 0.7 * path.duration > fastest.T
    assert fastest.max_violation <= 1e-6
    # A minimum touches a limit somewhere.
    assert max(fastest.acceleration_ratio, 1 - fastest.violations.velocity) > 1 - 1e-6
    assert abs(minimum_duration(path, limits, TimeScaleSettings(k=6)) - fastest.T) < 1e-9
    slightly_longer = time_scale(path, 1.01 * fastest.T, limits, TimeScaleSettings(k=6))
    assert slightly_longer.max_violation <= 1e-6


@pytest.fixture(scope="module")
def bound(path, limits):
    """The proved lower bound of the path's duration (topp, without the jerk limit)."""
    from reactionless_pin.topp import minimum_duration_bound

    return minimum_duration_bound(path, limits)


def test_a_duration_below_the_proved_bound_is_infeasible(path, limits, bound):
    with pytest.raises(InfeasibleDuration) as info:
        time_scale(path, 0.98 * bound.bound, limits, TimeScaleSettings(k=6))
    # The refusal's bound is the same program on the limits relaxed by the check's
    # tolerance (1e-6 relative), which moves it by at most that much.
    assert info.value.bound == pytest.approx(bound.bound, rel=2e-6)
    text = str(info.value)
    assert f"{info.value.bound:.6g} s (proved without the jerk limit" in text
    assert "set by the acceleration of joint " in text and "\n" not in text


def test_a_duration_between_the_bound_and_the_shortest_found_is_not_found(
    path, limits, fastest, bound
):
    assert bound.bound < fastest.T
    with pytest.raises(DurationNotFound) as info:
        time_scale(path, (bound.bound + fastest.T) / 2, limits, TimeScaleSettings(k=6))
    assert info.value.shortest == pytest.approx(fastest.T, rel=1e-12)  # the same solve
    assert info.value.bound == pytest.approx(bound.bound, rel=2e-6)
    assert f"{fastest.T:.6g}" in str(info.value) and f"{info.value.bound:.6g}" in str(info.value)


def test_a_bound_that_a_scaling_beats_refuses_nothing(monkeypatch, path, limits, fastest):
    """The minimum-time solve checks the bound: one above a scaling found is not a proof."""
    from reactionless_pin import topp

    solve = topp.minimum_duration_bound

    def inflated(*args, **kwargs):
        found = solve(*args, **kwargs)
        return replace(found, bound=1.01 * fastest.T)

    monkeypatch.setattr(topp, "minimum_duration_bound", inflated)
    with pytest.raises(TimeScalingFailed, match="exceeds the scaling found"):
        time_scale(path, 0.99 * fastest.T, limits, TimeScaleSettings(k=6))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"duration": 0.0},
        {"duration": -1.0},
        {"duration": np.nan},
        {"duration": 3.0, "k": 1},
        {"duration": 3.0, "k": 2.5},
        {"duration": 3.0, "k": None},
        {"duration": 3.0, "s2": 0.0},
        {"duration": 3.0, "boundaries": [0.5, 4.0]},
        {"duration": 3.0, "boundaries": [0.0, 2.0, 1.0, 4.0]},
        {"duration": 3.0, "velocity_constraint": (lambda th: np.ones((1, 6)), [0.0])},
    ],
)
def test_bad_input_raises_one_line(path, limits, kwargs):
    duration = kwargs.pop("duration")
    constraint = kwargs.pop("velocity_constraint", None)
    with pytest.raises(InputError) as info:
        time_scale(
            path, duration, limits, TimeScaleSettings(**kwargs), velocity_constraint=constraint
        )
    assert "\n" not in str(info.value)


def test_path_beyond_limits_at_its_end_fails():
    # θ = t³ (t - 1)²: from rest, ends at θ' = 0 with θ'' = 2 > a_max = 1. With s2 = 1 the
    # end acceleration is θ''/ρ² = 2 whatever the slope: no scaling can meet it.
    t = np.linspace(0.0, 1.0, 101)
    q = t**3 * (t - 1) ** 2
    qd = 3 * t**2 * (t - 1) ** 2 + 2 * t**3 * (t - 1)
    qdd = 6 * t * (t - 1) ** 2 + 12 * t**2 * (t - 1) + 2 * t**3
    ev = PathEvaluator(t, q[:, None], qd[:, None], qdd[:, None])
    lim = Limits.build(1, acceleration=1.0, jerk=10.0)
    with pytest.raises(TimeScalingFailed) as info:
        time_scale(ev, 1.5, lim, TimeScaleSettings(k=4))
    assert info.value.status != "Solve_Succeeded"
    assert "\n" not in str(info.value)


def test_retime_rejects_bad_input(path, up):
    with pytest.raises(InputError):
        retime_samples(path, up, dt=0.0)
    ev, _ = cubic_path()
    with pytest.raises(InputError):
        retime_samples(ev, up)


def test_free_start_needs_rest(limits):
    t = np.arange(50) * H
    q = np.outer(t, np.ones(6)) * 0.1
    moving = PathEvaluator(t, q, np.full_like(q, 0.1), np.zeros_like(q))
    with pytest.raises(InputError, match="rest"):
        time_scale(moving, 0.4, limits)
    assert (
        pytest.approx(0.45, abs=1e-9)
        == time_scale(moving, 0.45, limits, TimeScaleSettings(s1=1.0)).T
    )


# ----------------------------------------------------------- boundary choice
def test_boundaries_prefer_velocity_maxima():
    t = np.arange(1001) * H
    omega = np.pi / 1.25  # |cos| peaks every 1.25 s, at 0.3 + 1.25 m
    phase = omega * (t - 0.3)
    q = np.column_stack([np.sin(phase) / omega, 0.5 * t])
    qd = np.column_stack([np.cos(phase), np.full_like(t, 0.5)])
    qdd = np.column_stack([-omega * np.sin(phase), np.zeros_like(t)])
    ev = PathEvaluator(t, q, qd, qdd)
    b = select_boundaries(ev, 9)  # targets every 1.25 s; each has a peak 0.3 s later
    assert b.size == 9 and b[0] == 0.0 and b[-1] == t[-1]
    np.testing.assert_allclose(b[1:-1], 1.25 * np.arange(1, 8) + 0.3, atol=H / 2)
    np.testing.assert_array_equal(select_boundaries(ev, 2), [0.0, t[-1]])


def test_boundaries_are_spread_without_maxima():
    t = np.arange(201) * H
    ev = PathEvaluator(t, np.outer(t**2, [1.0]), np.outer(2 * t, [1.0]), np.full((201, 1), 2.0))
    np.testing.assert_allclose(select_boundaries(ev, 5), np.linspace(0, 2, 5), atol=1e-12)


def test_single_segment_k2_solves_or_fails_cleanly(planar_robot):
    """k = 2 is one segment with a linear rate (it crashed CasADi's indexing once)."""
    from reactionless_pin.extend import Extender, KnotState
    from reactionless_pin.limits import Limits

    limits = Limits.for_robot(planar_robot, 1.0, 10.0)
    ext = Extender(planar_robot, limits)
    theta = np.array([2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708])
    knots = [KnotState(theta, np.zeros(6), np.zeros(6))]
    for _ in range(8):
        edge = ext.extend(knots[-1], theta - 0.3)
        knots += [KnotState(*k) for k in zip(edge.theta, edge.w, edge.a, strict=True)]
    t = 0.01 * np.arange(len(knots))
    path = PathEvaluator(
        t, *(np.array([getattr(k, f) for k in knots]) for f in ("theta", "w", "a"))
    )
    # The descent starts at the acceleration limit: only slowing down is feasible for a
    # linear rate with s2 = 1; without the jerk limit the path could be faster.
    scaling = time_scale(path, 1.2 * path.duration, limits, TimeScaleSettings(k=2))
    assert scaling.k == 2 and abs(scaling.T - 1.2 * path.duration) < 1e-9
    with pytest.raises(DurationNotFound) as info:
        time_scale(path, 0.9 * path.duration, limits, TimeScaleSettings(k=2))
    assert info.value.bound < 0.9 * path.duration < info.value.shortest


def _rnea_torques(robot, q, qd, qdd):
    """Joint torques of samples by Pinocchio's RNEA of the free-flyer model with the base
    twist of zero momentum and the base acceleration of free fall (no gravity: the COM
    position does not matter), independent of the Schur complement of the torque map."""
    from reactionless_pin.freefloating import FreeFloatingModel

    model = FreeFloatingModel(robot)
    return np.array(
        [
            model.inverse_dynamics(
                robot.configuration(th, robot.base_position(th, np.zeros(3))), w, a
            )[2]
            for th, w, a in zip(q, qd, qdd, strict=True)
        ]
    )


@pytest.fixture(scope="module")
def torque_limited(robot, path, limits):
    """The fastest scaling without effort limits, its peak torques, and the fastest with
    every joint's effort limited to 0.7 of that peak."""
    from reactionless_pin.retime import torque_map

    free = replace(limits, effort=np.full(robot.n, np.inf))
    fastest = minimum_time_scaling(path, free, TimeScaleSettings(k=10))
    peak = np.abs(_rnea_torques(robot, *retime_samples(path, fastest, dt=H)[1:])).max(axis=0)
    limited = replace(free, effort=0.7 * peak)
    torque = torque_map(robot, np.zeros(3))
    return (
        fastest,
        limited,
        torque,
        minimum_time_scaling(path, limited, TimeScaleSettings(k=10), torque=torque),
    )


def test_torque_limits_hold_on_the_retimed_samples(robot, path, torque_limited):
    """τ = (P ρ - Q a_r) / ρ³ with the map's P, Q is the torque of the retimed motion: the
    limits bind (ratio ~1 somewhere) and hold (RNEA on the samples, not the map)."""
    fastest, limited, _, slower = torque_limited
    assert slower.T > fastest.T and slower.violations.effort <= 1e-6
    ratio = np.abs(_rnea_torques(robot, *retime_samples(path, slower, dt=H)[1:])) / limited.effort
    assert ratio.max() <= 1.0 + 1e-6  # the scaling's accuracy on its check grid
    assert ratio.max() >= 0.99, "the effort limits do not bind: nothing was tested"


def test_a_refused_duration_names_the_effort_that_sets_it(path, torque_limited):
    """Below the torque-limited bound the proof names the effort; between it and the
    shortest scaling found, the minimum-time solve does."""
    from reactionless_pin.topp import minimum_duration_bound

    _, limited, torque, slower = torque_limited
    bound = minimum_duration_bound(path, limited, torque=torque).bound
    assert bound < slower.T
    with pytest.raises(InfeasibleDuration, match="set by the effort of joint ") as info:
        time_scale(path, 0.95 * bound, limited, TimeScaleSettings(k=10), torque=torque)
    assert info.value.bound == pytest.approx(bound, rel=2e-6)  # the check's tolerance
    with pytest.raises(DurationNotFound, match="set by the effort of joint ") as found:
        time_scale(path, (bound + slower.T) / 2, limited, TimeScaleSettings(k=10), torque=torque)
    assert found.value.shortest == pytest.approx(slower.T, rel=1e-12)  # the same solve
