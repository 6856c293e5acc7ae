"""The knot model (knots.py) against an exact cubic, time reversal, and its CasADi form."""

from __future__ import annotations

import casadi as ca
import numpy as np

from reactionless_pin.knots import (
    Boundary,
    Motion,
    Step,
    advance,
    cubic,
    defects,
    hermite,
    split,
    subdivide,
)

H = 0.01
#: Round-off of a few operations on values of order 1 [rad, rad/s]: 1e-14 leaves room
#: for cancellation without hiding a wrong coefficient (an error in h²/3 or h²/6 is of
#: order h² |a| ~ 1e-4 here).
ROUND_OFF = 1e-14


def exact_cubic(theta0, w0, a0, jerk, t):
    """θ(t), w(t), a(t) of a constant-jerk motion, from the polynomial's coefficients."""
    coeffs = np.stack([theta0, w0, a0 / 2, jerk / 6])  # powers 0..3 of t
    theta = sum(c * t**p for p, c in enumerate(coeffs))
    w = sum(p * c * t ** (p - 1) for p, c in enumerate(coeffs) if p)
    a = sum(p * (p - 1) * c * t ** (p - 2) for p, c in enumerate(coeffs) if p > 1)
    return theta, w, a


def random_knots(rng, count, n=4, h=H):
    """Knots of the model: random accelerations, positions and velocities by the recurrence."""
    a = rng.uniform(-1, 1, (count, n))
    theta, w = np.empty((count, n)), np.empty((count, n))
    theta[0], w[0] = rng.uniform(-2, 2, n), rng.uniform(-0.5, 0.5, n)
    for k in range(count - 1):
        theta[k + 1], w[k + 1] = advance(theta[k], w[k], a[k], a[k + 1], h)
    return theta, w, a


def test_one_step_is_the_constant_jerk_cubic():
    rng = np.random.default_rng(0)
    theta, w, a, a_next = rng.uniform(-2, 2, (4, 5))
    jerk = (a_next - a) / H
    exact = exact_cubic(theta, w, a, jerk, H)
    theta1, w1 = advance(theta, w, a, a_next, H)
    np.testing.assert_allclose(theta1, exact[0], rtol=0, atol=ROUND_OFF)
    np.testing.assert_allclose(w1, exact[1], rtol=0, atol=ROUND_OFF)
    # cubic() is that polynomial at any time inside the interval
    for t in (0.0, 0.3 * H, H):
        for ours, ref in zip(
            cubic(theta, w, a, jerk, t), exact_cubic(theta, w, a, jerk, t), strict=True
        ):
            np.testing.assert_allclose(ours, ref, rtol=0, atol=ROUND_OFF)


def test_step_is_affine_in_the_next_acceleration_and_inverts():
    rng = np.random.default_rng(1)
    theta, w, a, a_next = rng.uniform(-2, 2, (4, 3))
    step = Step.from_knot(theta, w, a, H)
    np.testing.assert_array_equal(step.position(np.zeros(3)), step.theta)
    np.testing.assert_array_equal(step.velocity(np.zeros(3)), step.w)
    # The inverses give back the acceleration, to the round-off of θ̄ and w̄ (|θ̄| ~ 2,
    # |w̄| ~ 2) amplified by 6/h² and 2/h: ~3e-11 and ~1e-13.
    np.testing.assert_allclose(step.acceleration(step.velocity(a_next)), a_next, atol=1e-12)
    np.testing.assert_allclose(step.acceleration_to(step.position(a_next)), a_next, atol=1e-9)


def test_time_reversal_maps_the_next_knot_back():
    """Knot k+1 with w → -w and the accelerations swapped advances to knot k (w → -w)."""
    rng = np.random.default_rng(2)
    theta, w, a = random_knots(rng, 50)
    back_theta, back_w = theta[-1], -w[-1]
    for k in range(len(a) - 2, -1, -1):
        back_theta, back_w = advance(back_theta, back_w, a[k + 1], a[k], H)
    # 49 steps of round-off on values of order 1
    np.testing.assert_allclose(back_theta, theta[0], rtol=0, atol=50 * ROUND_OFF)
    np.testing.assert_allclose(-back_w, w[0], rtol=0, atol=50 * ROUND_OFF)


def test_defects_vanish_on_the_model_and_see_a_wrong_knot():
    rng = np.random.default_rng(3)
    theta, w, a = random_knots(rng, 30)
    e_theta, e_w = defects(theta, w, a, H)
    assert e_theta.shape == e_w.shape == (29, 4)
    # e_θ is a position difference divided by h: round-off / h
    assert np.abs(e_theta).max() < ROUND_OFF / H and np.abs(e_w).max() < ROUND_OFF
    theta[10, 2] += 1e-6
    e_theta, _ = defects(theta, w, a, H)
    bad = np.argwhere(np.abs(e_theta) > 1e-6 / H / 2)
    np.testing.assert_array_equal(bad, [[9, 2], [10, 2]])  # the intervals on either side


def test_defects_take_the_time_axis_and_a_nonuniform_spacing():
    rng = np.random.default_rng(4)
    theta, w, a = random_knots(rng, 12)
    rows = defects(theta, w, a, H)
    columns = defects(theta.T, w.T, a.T, H, axis=1)
    for r, c in zip(rows, columns, strict=True):
        np.testing.assert_array_equal(r, c.T)
    spacing = np.full((11, 1), H)
    for r, s in zip(rows, defects(theta, w, a, spacing), strict=True):
        np.testing.assert_array_equal(r, s)


def test_subdivision_obeys_the_fine_model_and_keeps_the_coarse_knots():
    rng = np.random.default_rng(5)
    M = 5
    theta, w, a = random_knots(rng, 8, h=M * H)
    fine = subdivide(theta, w, a, M, H)
    assert all(x.shape == (7 * M + 1, 4) for x in fine)
    for x, y in zip(fine, (theta, w, a), strict=True):
        np.testing.assert_allclose(x[::M], y, rtol=0, atol=ROUND_OFF)
    e_theta, e_w = defects(*fine, H)
    assert np.abs(e_theta).max() < 10 * ROUND_OFF / H and np.abs(e_w).max() < 10 * ROUND_OFF


def test_numpy_and_casadi_defects_agree_bit_for_bit():
    rng = np.random.default_rng(6)
    # (n, N+1): time along columns; perturbed off the model, so that the defects are not 0
    theta, w, a = (x.T + rng.normal(scale=1e-3, size=x.T.shape) for x in random_knots(rng, 9, 3))
    symbols = [ca.MX.sym(name, *theta.shape) for name in ("theta", "w", "a")]
    function = ca.Function("defects", symbols, list(defects(*symbols, H, axis=1)))
    for ours, theirs in zip(defects(theta, w, a, H, axis=1), function(theta, w, a), strict=True):
        assert np.abs(ours).max() > 1e-4  # perturbed: far from round-off
        np.testing.assert_array_equal(ours, np.asarray(theirs))


def test_sample_is_the_cubic_between_knots():
    """At the knots of the model the samples are the knots; in between, the cubic."""
    from reactionless_pin.knots import advance, cubic, sample

    rng = np.random.default_rng(7)
    t = np.array([0.0, 0.4, 1.0, 1.3])
    a = rng.normal(size=(4, 2))
    theta, w = [rng.normal(size=2)], [rng.normal(size=2)]
    for k in range(3):
        th, v = advance(theta[-1], w[-1], a[k], a[k + 1], t[k + 1] - t[k])
        theta.append(th)
        w.append(v)
    theta, w = np.array(theta), np.array(w)
    for got, want in zip(sample(t, theta, w, a, t), (theta, w, a), strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-14)
    inside = sample(t, theta, w, a, np.array([0.7]))
    jerk = (a[2] - a[1]) / 0.6
    expected = cubic(theta[1], w[1], a[1], jerk, 0.3)
    for got, want in zip(inside, expected, strict=True):
        np.testing.assert_allclose(got[0], want, rtol=1e-14)


def test_split_cuts_packed_knots_into_views():
    packed = np.arange(30.0).reshape(3, 10)[:, :9]  # (3, 3n) with n = 3, not contiguous
    theta, w, a = split(packed, 3)
    assert theta.tolist() == packed[:, :3].tolist() and a.tolist() == packed[:, 6:].tolist()
    assert w.tolist() == [[3.0, 4.0, 5.0], [13.0, 14.0, 15.0], [23.0, 24.0, 25.0]]
    w[1] = -1.0  # a view: the packed knots change with it
    assert packed[1, 3:6].tolist() == [-1.0, -1.0, -1.0]


def test_a_motion_reversed_twice_is_itself_and_keeps_the_model():
    """Reversal flips w and keeps θ and a: a chain of the knot model stays one (the model
    is time-reversible), and a uniform motion keeps t = h k exactly."""
    rng = np.random.default_rng(3)
    theta, w, a = np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2))
    for _ in range(6):  # a chain of the knot model from rest
        a_next = rng.uniform(-1, 1, 2)
        theta_next, w_next = advance(theta[-1], w[-1], a[-1], a_next, H)
        theta, w = np.vstack([theta, theta_next]), np.vstack([w, w_next])
        a = np.vstack([a, a_next])
    forward = Motion.uniform(H, theta, w, a)
    back = forward.reversed()
    assert np.array_equal(back.t, forward.t) and back.h == H
    assert np.array_equal(back.theta, theta[::-1]) and np.array_equal(back.w, -w[::-1])
    e_theta, e_w = defects(back.theta, back.w, back.a, H)
    assert np.abs(e_theta).max() <= ROUND_OFF and np.abs(e_w).max() <= ROUND_OFF
    again = back.reversed()
    assert all(np.array_equal(x, y) for x, y in zip(
        (again.theta, again.w, again.a), (theta, w, a), strict=True
    ))  # fmt: skip
    timed = Motion(np.array([0.0, 0.5, 2.0]), theta[:3], w[:3], a[:3])
    assert np.array_equal(timed.reversed().t, [0.0, 1.5, 2.0])


def test_motions_join_at_their_shared_knot():
    one = Motion.uniform(0.1, np.zeros((3, 1)), np.ones((3, 1)), np.zeros((3, 1)))
    two = Motion.uniform(0.1, np.full((4, 1), 5.0), np.ones((4, 1)), np.zeros((4, 1)))
    joined = one.then(two)
    assert joined.theta[:, 0].tolist() == [0.0, 0.0, 5.0, 5.0, 5.0, 5.0]  # one knot dropped
    assert joined.h == 0.1 and np.array_equal(joined.t, 0.1 * np.arange(6))
    uneven = Motion(np.array([1.0, 3.0]), two.theta[:2], two.w[:2], two.a[:2])
    assert np.array_equal(one.then(uneven).t, [0.0, 0.1, 0.2, 2.2]) and one.then(uneven).h is None


def test_packed_knots_round_trip_and_the_boundary_starts_at_rest():
    motion = Motion.uniform(H, np.ones((2, 3)), 2 * np.ones((2, 3)), 3 * np.ones((2, 3)))
    packed = motion.packed()
    assert packed.shape == (2, 9) and packed[0].tolist() == [1.0] * 3 + [2.0] * 3 + [3.0] * 3
    again = Motion.from_packed(motion.t, packed, 3)
    assert np.array_equal(again.w, motion.w) and again.state(1).a.tolist() == [3.0] * 3
    ends = Boundary(np.ones(3), np.zeros(3), np.zeros(3), np.zeros(3))
    first = ends.first()
    assert first.theta.tolist() == [1.0] * 3 and not first.w.any() and not first.a.any()


def test_hermite_is_the_knot_models_cubic_and_scipys():
    """Between two knots of the constant-jerk model the Hermite cubic of their positions
    and velocities is the model's cubic; for any two states it is scipy's
    CubicHermiteSpline, to round-off."""
    from scipy.interpolate import CubicHermiteSpline

    theta0, w0, a0, a1 = np.array([0.3]), np.array([-0.2]), np.array([0.5]), np.array([-0.4])
    theta1, w1 = advance(theta0, w0, a0, a1, H)
    s = np.linspace(0.0, 1.0, 7)
    got, got_dot = hermite(theta0, w0, theta1, w1, H, s)
    jerk = (a1 - a0) / H
    want = cubic(theta0, w0, a0, jerk, s * H)
    np.testing.assert_allclose(got, want[0], rtol=0, atol=ROUND_OFF)
    np.testing.assert_allclose(got_dot, want[1], rtol=0, atol=ROUND_OFF)
    spline = CubicHermiteSpline([0.0, 2.0], [1.0, -0.5], [0.7, 3.0])
    q, qd = hermite(1.0, 0.7, -0.5, 3.0, 2.0, s)
    np.testing.assert_allclose(q, spline(2.0 * s), rtol=0, atol=ROUND_OFF)
    np.testing.assert_allclose(qd, spline(2.0 * s, 1), rtol=0, atol=ROUND_OFF)
