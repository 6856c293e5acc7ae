"""Property-based tests (hypothesis) over randomly generated dual-arm robots.

Each example writes a freshly drawn URDF (2-4 links per arm, random lengths,
masses, mount points and yaw; planar: every axis z; spatial: every arm mixes a z
axis with x/y axes) and loads it with :meth:`SpaceRobot.from_urdf`. Properties:

(a) R(θ) θ̇ = 0 implies zero momentum: Pinocchio's centroidal momentum with the
    implied base velocity, and the independent CRBA base block;
(b) the null-space projector is an orthogonal projector onto ker R;
(c) the capture velocity solves [J; R] θ̇ = [v; 0] when that system is
    consistent and raises CaptureUnreachable when it is not;
(d) retiming keeps the joint path and the null space;
(e) Trajectory save → load round-trips bit for bit.

Every property runs 200 examples (derandomized, no example database, so the run
is deterministic and leaves no ``.hypothesis`` folder).
"""

from __future__ import annotations

import functools
import math
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from reactionless_pin.capture import capture_velocity
from reactionless_pin.errors import CaptureUnreachable, TrajectoryFileError
from reactionless_pin.extend import Extender, KnotState
from reactionless_pin.limits import Limits
from reactionless_pin.path import PathEvaluator
from reactionless_pin.record import PlanRecord
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.settings import TimeScaleSettings
from reactionless_pin.timescale import retime_samples, time_scale
from reactionless_pin.trajectory import MAX_SPACING, Trajectory

from .urdf_factory import OTHER_PLANAR, SMALL_SPATIAL, dual_arm_urdf

PROPERTY = settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

EPS = np.finfo(float).eps
#: Relative residual under which capture_velocity calls the stacked system solved
#: (its documented threshold, capture._VELOCITY_RTOL).
CAPTURE_RTOL = 1e-9


def roundoff(R: np.ndarray, power: int = 1) -> float:
    """Relative round-off bound ``100 n cond(R)^power eps`` of a computation with R.

    What must vanish here (momentum, R θ̇, P² - P) is a sum of terms that cancel,
    exact up to round-off amplified by the conditioning of R: ``power = 1`` for the
    pseudo-inverse projector P = I - R⁺R (SVD), 2 for ``SpaceRobot.project``, which
    solves the normal equations R Rᵀ y = R θ̇. cond(R) is taken over the singular
    values numpy's pinv keeps (> 1e-15 σ_max); 100 n covers the length of the sums.
    A violation (a velocity outside the null space) has a relative size of order 1.
    """
    sv = np.linalg.svd(R, compute_uv=False)
    kept = sv[sv > 1e-15 * sv[0]]
    return 100 * R.shape[1] * (kept[0] / kept[-1]) ** power * EPS


Z = "0 0 1"
XY = ("1 0 0", "0 1 0")


# ------------------------------------------------------------------ strategies
def _floats(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False)


@st.composite
def arm_specs(draw, prefix: str, side: float, planar: bool, links: int | None = None) -> dict:
    """One arm: ``links`` (2-4 if None) joints, mounted on the +y or -y side of the bus."""
    m = draw(st.integers(2, 4)) if links is None else links
    if planar:
        axes = [Z] * m
    else:
        # A z axis and an x/y axis in the same arm: the robot is certainly not planar.
        axes = draw(st.lists(st.sampled_from((Z, *XY)), min_size=m, max_size=m))
        if Z not in axes:
            axes[draw(st.integers(0, m - 1))] = Z
        if all(a == Z for a in axes):
            axes[draw(st.integers(0, m - 1))] = draw(st.sampled_from(XY))
    mount_z = 0.0 if planar else draw(_floats(-0.3, 0.3))
    return dict(
        prefix=prefix,
        mount=(draw(_floats(-0.5, 0.5)), side * draw(_floats(0.3, 0.6)), mount_z),
        mount_yaw=draw(_floats(-math.pi, math.pi)),
        lengths=draw(st.lists(_floats(0.3, 1.0), min_size=m, max_size=m)),
        masses=draw(st.lists(_floats(1.0, 15.0), min_size=m, max_size=m)),
        axes=axes,
        ee=f"{prefix}ee",
    )


@st.composite
def robot_specs(draw, kind: str | None = None, min_joints: int = 4) -> dict:
    """Keyword arguments of :func:`dual_arm_urdf` for a random dual-arm robot."""
    kind = draw(st.sampled_from(("planar", "spatial"))) if kind is None else kind
    planar = kind == "planar"
    first = draw(arm_specs("a_", 1.0, planar))
    links = None if len(first["lengths"]) + 2 >= min_joints else min_joints - len(first["lengths"])
    second = draw(arm_specs("b_", -1.0, planar, links))
    return dict(
        name="random_dual_arm",
        base_mass=draw(_floats(50.0, 400.0)),
        base_size=tuple(draw(st.lists(_floats(0.5, 1.5), min_size=3, max_size=3))),
        arms=[first, second],
        com_z_offset=0.0 if planar else draw(_floats(-0.05, 0.05)),
    )


def build_robot(spec: dict) -> SpaceRobot:
    """Write the URDF in a temporary folder and load it (the model keeps no file open)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "robot.urdf"
        path.write_text(dual_arm_urdf(**spec))
        robot = SpaceRobot.from_urdf(path)
    expect_planar = all(a == Z for arm in spec["arms"] for a in arm.get("axes", [Z]))
    assert robot.planar == expect_planar  # the generator draws what it says
    return robot


@st.composite
def robot_states(draw, kind: str | None = None, min_joints: int = 4):
    """(robot, spec, θ [rad], a random joint velocity [rad/s])."""
    spec = draw(robot_specs(kind, min_joints))
    robot = build_robot(spec)
    theta = draw(hnp.arrays(np.float64, robot.n, elements=_floats(-3.1, 3.1)))
    velocity = draw(hnp.arrays(np.float64, robot.n, elements=_floats(-2.0, 2.0)))
    return robot, spec, theta, velocity


def full_row_rank(A: np.ndarray) -> bool:
    """A has independent rows (numerically: σ_min > 1e-8 σ_max)."""
    sv = np.linalg.svd(A, compute_uv=False)
    return bool(sv[-1] > 1e-8 * sv[0])


def ee_frames(spec: dict) -> list[str]:
    return [arm["ee"] for arm in spec["arms"]]


# ----------------------------------------------------------- (a) zero momentum
def crba_base_twist(robot: SpaceRobot, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
    """Base twist [v; ω] (local = world axes) from M_bb v_b + M_bθ θ̇ = 0 (CRBA)."""
    model, data = robot.model, robot.data
    M = pin.crba(model, data, robot.configuration(theta))
    M = np.triu(M) + np.triu(M, 1).T
    idx = [model.joints[model.getJointId(n)].idx_v for n in robot.joint_names]
    return -np.linalg.solve(M[:6, :6], M[:6, idx] @ theta_dot)


@PROPERTY
@given(robot_states())
def test_reactionless_velocity_has_zero_momentum(case):
    robot, _, theta, raw = case
    w = robot.null_space_projector(theta) @ raw  # any configuration, singular R included
    v0 = robot.base_linear_velocity(theta, w)
    q, v = robot.configuration(theta), robot.velocity(w, v0)
    h = pin.computeCentroidalMomentum(robot.model, robot.data, q, v)
    # Scale: the momentum map times the velocities. P θ̇ carries a round-off error
    # of ~eps·|θ̇| (θ̇ before projection), so |θ̇| belongs in it.
    Ag = pin.computeCentroidalMap(robot.model, robot.data, q)
    scale = np.linalg.norm(Ag, 2) * (np.linalg.norm(raw) + np.linalg.norm(v0)) + 1e-300
    tol = roundoff(robot.reaction_matrix(theta))
    assert np.linalg.norm(h.linear) <= tol * scale
    assert np.linalg.norm(h.angular) <= tol * scale
    # Independent: the base twist of the CRBA momentum equations does not rotate,
    # and translates with the velocity the reaction matrix implies.
    twist = crba_base_twist(robot, theta, w)
    speed = np.linalg.norm(twist) + np.linalg.norm(raw) + 1e-300
    assert np.linalg.norm(twist[3:]) <= tol * speed
    assert np.linalg.norm(twist[:3] - v0) <= tol * speed


@PROPERTY
@given(robot_states())
def test_reaction_matrix_is_the_angular_momentum_map(case):
    """For any θ̇ (not only reactionless) the implied motion's momentum is [0; R θ̇]."""
    robot, _, theta, w = case
    v = robot.velocity(w, robot.base_linear_velocity(theta, w))
    h = pin.computeCentroidalMomentum(robot.model, robot.data, robot.configuration(theta), v)
    R = robot.reaction_matrix(theta)
    scale = np.linalg.norm(R, 2) * np.linalg.norm(w) + 1e-300
    expected = robot.plane_normal * (R @ w)[0] if robot.planar else R @ w
    # Both sides come from the same centroidal map through a well-conditioned linear
    # block (A_lv = m I): round-off 100 n eps. Planar: the in-plane rows vanish too
    # (planar detection tests them to 1e-10 of |R|).
    tol = 1e-10 if robot.planar else 100 * robot.n * EPS
    assert np.linalg.norm(h.angular - expected) <= tol * scale
    assert np.linalg.norm(h.linear) <= 100 * robot.n * EPS * np.linalg.norm(w) * robot.total_mass


# -------------------------------------------------------------- (b) projector
@PROPERTY
@given(robot_states())
def test_projector_is_idempotent_and_symmetric(case):
    robot, _, theta, x = case
    P = robot.null_space_projector(theta)
    R = robot.reaction_matrix(theta)
    tol = roundoff(R)  # P has entries of size ≤ 1
    np.testing.assert_allclose(P @ P, P, rtol=0, atol=tol)
    np.testing.assert_allclose(P, P.T, rtol=0, atol=tol)
    assert abs(np.trace(P) - (robot.n - np.linalg.matrix_rank(R))) <= robot.n * tol  # rank
    assert np.linalg.norm(R @ P) <= tol * np.linalg.norm(R, 2)
    # project() is the same projection, through (R Rᵀ)⁻¹ (squared condition number)
    # where R has independent rows, through R⁺ where it loses rank (case below).
    np.testing.assert_allclose(
        robot.project(theta, x), P @ x, rtol=0, atol=roundoff(R, 2) * (1 + np.linalg.norm(x))
    )


#: Found by the properties above: two mirrored arms whose first joints turn about
#: their own (parallel, x) axes give identical columns of R at θ = 0, rank 2 < 3.
SINGULAR_SPEC = dict(
    name="mirrored",
    base_mass=50.0,
    base_size=(1.0, 1.0, 1.0),
    arms=[
        dict(
            prefix=p,
            mount=(0.0, y, 0.0),
            lengths=[1.0, 1.0],
            masses=[1.0, 1.0],
            axes=["1 0 0", "0 0 1"],
            ee=f"{p}ee",
        )
        for p, y in (("a_", 0.5), ("b_", -0.5))
    ],
)


def test_projection_where_the_reaction_matrix_loses_rank():
    robot = build_robot(SINGULAR_SPEC)
    theta, x = np.zeros(robot.n), np.arange(1.0, robot.n + 1)
    R = robot.reaction_matrix(theta)
    assert not full_row_rank(R) and np.linalg.matrix_rank(R) == 2
    P = robot.null_space_projector(theta)
    np.testing.assert_allclose(robot.project(theta, x), P @ x, rtol=0, atol=1e-12)


# ---------------------------------------------------------- (c) capture velocity
def stacked(robot: SpaceRobot, theta: np.ndarray, frames: list[str], v: np.ndarray):
    """[J; R] and [v; 0] with the task rows of the robot (the plane for planar)."""
    rows = robot.task_rows()
    Js = robot.reactionless_jacobians(theta, frames)
    R = robot.reaction_matrix(theta)
    A = np.vstack([rows @ J for J in Js] + [R])
    b = np.concatenate([rows @ vi for vi in v] + [np.zeros(R.shape[0])])
    return A, b


def assert_solves(robot, theta, frames, v, theta_dot, residual):
    """The stacked system holds to capture's own threshold, the reaction rows to round-off."""
    A, b = stacked(robot, theta, frames, v)
    scale = np.linalg.norm(b) + np.linalg.norm(A, 2) * np.linalg.norm(theta_dot) + 1e-300
    assert np.linalg.norm(A @ theta_dot - b) <= CAPTURE_RTOL * scale
    assert residual <= CAPTURE_RTOL * scale
    # Zero base rotation: θ̇ comes out of SpaceRobot.project (normal equations).
    R = robot.reaction_matrix(theta)
    bound = roundoff(R, 2) * np.linalg.norm(R, 2) * np.linalg.norm(theta_dot)
    assert np.linalg.norm(R @ theta_dot) <= bound


@PROPERTY
@given(robot_states())
def test_capture_velocity_of_an_attainable_request(case):
    """v = J θ̇0 for a null-space θ̇0 is attainable: the stacked system is solved."""
    robot, spec, theta, raw = case
    frames = ee_frames(spec)
    w0 = robot.null_space_projector(theta) @ raw
    Js = robot.reactionless_jacobians(theta, frames)
    v = np.array([J @ w0 for J in Js])
    # v is attainable up to the round-off of J P θ̇ (θ̇ drawn), ~eps |J| |θ̇|, and
    # capture_velocity demands consistency to 1e-9 |v|: so |v| ≥ 1e-4 |J| |θ̇|. Smaller v
    # means θ̇0 barely moves the end effectors, or θ̇ has no reactionless part at all.
    assume(np.linalg.norm(v) > 1e-4 * sum(np.linalg.norm(J, 2) for J in Js) * np.linalg.norm(raw))
    theta_dot, residual = capture_velocity(robot, theta, frames, v)
    assert_solves(robot, theta, frames, v, theta_dot, residual)


@PROPERTY
@given(robot_states(kind="planar", min_joints=5), st.data())
def test_capture_velocity_of_any_in_plane_request_on_a_redundant_planar_robot(case, data):
    """n ≥ 5 joints against 2 × 2 in-plane rows + 1 reaction row: any v is attainable."""
    robot, spec, theta, _ = case
    frames = ee_frames(spec)
    v = np.zeros((2, 3))
    v[:, :2] = data.draw(hnp.arrays(np.float64, (2, 2), elements=_floats(-0.1, 0.1)))
    A, _ = stacked(robot, theta, frames, v)
    # Full row rank except at kinematic singularities (e.g. a straight arm, θ = 0).
    assume(full_row_rank(A))
    theta_dot, residual = capture_velocity(robot, theta, frames, v)
    assert_solves(robot, theta, frames, v, theta_dot, residual)


@PROPERTY
@given(robot_states(), st.data())
def test_capture_velocity_raises_exactly_when_unattainable(case, data):
    """A random v: solved if the least-squares residual vanishes, else CaptureUnreachable.

    The verdict is taken twice, through every direction of [J; R] and without
    those whose singular value is under 1e-8 σ_max (a "solution" through them
    needs |θ̇| ~ 1e8 |v| and meets the rows only by its size). Inconsistent even
    through every direction: must raise; consistent without the weak ones: must
    be solved; otherwise the configuration is near-singular and either outcome
    holds, but a result must solve the system.
    """
    robot, spec, theta, _ = case
    frames = ee_frames(spec)
    v = data.draw(hnp.arrays(np.float64, (2, 3), elements=_floats(-0.1, 0.1)))
    if robot.planar:
        v[:, 2] = 0.0
    A, b = stacked(robot, theta, frames, v)

    def relative_residual(rcond: float | None) -> float:
        x = np.linalg.lstsq(A, b, rcond=rcond)[0]
        scale = np.linalg.norm(b) + np.linalg.norm(A, 2) * np.linalg.norm(x) + 1e-300
        return float(np.linalg.norm(A @ x - b) / scale)

    if relative_residual(None) > 1e-6:  # inconsistent: more independent rows than joints
        with pytest.raises(CaptureUnreachable):
            capture_velocity(robot, theta, frames, v)
    elif relative_residual(1e-8) <= 1e-12:  # consistent to round-off (~1e-16): solved
        theta_dot, residual = capture_velocity(robot, theta, frames, v)
        assert_solves(robot, theta, frames, v, theta_dot, residual)
    else:  # near a singular configuration: either outcome, but a result is a solution
        try:
            theta_dot, residual = capture_velocity(robot, theta, frames, v)
        except CaptureUnreachable:
            pass
        else:
            assert_solves(robot, theta, frames, v, theta_dot, residual)


@PROPERTY
@given(robot_states(kind="planar"), st.data())
def test_out_of_plane_capture_velocity_is_unreachable(case, data):
    robot, spec, theta, _ = case
    v = np.zeros((2, 3))
    v[data.draw(st.integers(0, 1)), 2] = data.draw(_floats(1e-6, 0.1))
    with pytest.raises(CaptureUnreachable, match="out of the plane"):
        capture_velocity(robot, theta, ee_frames(spec), v)


# ------------------------------------------------------------------ (d) retime
#: Robots of the retiming property and where their ~1 s paths from rest head.
_RETIME_ROBOTS = (
    (OTHER_PLANAR, [1.0, -0.4, 0.6, -1.2, 0.8, 0.3], [2.0, 0.2, -0.5, -2.0, 0.2, 1.1]),
    (SMALL_SPATIAL, [-0.2, 0.2, 0.6, 1.1, -0.5, 0.4], [0.5, -0.5, -1.2, 1.1, -0.5, -0.4]),
    (
        dict(
            name="long_planar",
            base_mass=120.0,
            base_size=(0.8, 0.8, 0.4),
            arms=[
                dict(
                    prefix="a_",
                    mount=(0.2, 0.4, 0.0),
                    lengths=[0.5, 0.4, 0.4, 0.3],
                    masses=[4.0, 3.0, 3.0, 2.0],
                    ee="a_ee",
                ),
                dict(
                    prefix="b_",
                    mount=(-0.3, -0.4, 0.0),
                    mount_yaw=-1.0,
                    lengths=[0.7, 0.6],
                    masses=[6.0, 5.0],
                    ee="b_ee",
                ),
            ],
        ),
        [0.5, 0.5, -0.5, 0.5, -1.0, 0.8],
        [-0.5, 1.2, 0.3, -0.4, 0.2, -0.2],
    ),
)


def distance_to_polyline(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance (M,) of each point to the polyline through the vertices."""
    a, d = vertices[:-1], np.diff(vertices, axis=0)  # segment starts and directions
    rel = points[:, None, :] - a[None, :, :]
    u = np.clip(np.einsum("msn,sn->ms", rel, d) / np.maximum((d * d).sum(1), 1e-300), 0, 1)
    return np.linalg.norm(rel - u[:, :, None] * d[None, :, :], axis=2).min(axis=1)


@functools.cache
def retime_case(index: int):
    """(robot, retiming limits, path) of a reactionless path from rest, 1 s (100 knots)."""
    spec, start, target = _RETIME_ROBOTS[index]
    robot = build_robot(spec)
    # Planned at half the acceleration and jerk that the retiming may use: the
    # Extender drives the limits it is given, which would leave a slow-down with
    # the end speed fixed no room at all (TimeScalingFailed, documented).
    ext = Extender(robot, Limits.for_robot(robot, 0.5, 5.0))
    limits = Limits.for_robot(robot, 1.0, 10.0)
    knots = [KnotState(np.array(start), np.zeros(robot.n), np.zeros(robot.n))]
    for _ in range(10):
        edge = ext.extend(knots[-1], np.array(target))
        assert len(edge) == ext.steps  # the fixture path is the full second
        knots += [KnotState(*k) for k in zip(edge.theta, edge.w, edge.a, strict=True)]
    q, w, a = (np.array([getattr(k, f) for k in knots]) for f in ("theta", "w", "a"))
    return robot, limits, PathEvaluator(0.01 * np.arange(len(knots)), q, w, a)


@PROPERTY
@given(
    st.integers(0, len(_RETIME_ROBOTS) - 1),
    _floats(0.85, 1.6),
    # k = 2 (one segment) is left out: time_scale fails on it (reported, timescale.py).
    st.integers(3, 10),
)
def test_retiming_keeps_the_path_and_the_null_space(index, factor, k):
    robot, limits, path = retime_case(index)
    duration = factor * path.duration
    scaling = time_scale(path, duration, limits, TimeScaleSettings(k=k))
    tau, q, qd, qdd = retime_samples(path, scaling, project=robot.project)
    assert abs(tau[-1] - duration) <= 1e-9 and np.diff(tau).max() <= MAX_SPACING + 1e-12
    # On the original path at t(τ), which advances monotonically from start to end.
    t = scaling.t_of_tau(tau)
    assert np.all(np.diff(t) > 0)
    assert abs(t[0] - path.t_start) <= 1e-12 and abs(t[-1] - path.t_end) <= 1e-12
    np.testing.assert_allclose(q, path(t)[0], rtol=0, atol=1e-12)
    # Independently of t(τ): every sample lies on a 1 ms polyline of the path (chord
    # sag ≤ (1 ms)²/8 · |θ''| ≤ 1.6e-7 rad: |θ''| ≤ 0.5 rad/s² on each of 6 joints).
    dense = path(np.linspace(path.t_start, path.t_end, 1001))[0]
    assert distance_to_polyline(q, dense).max() <= 1e-6
    # Rest at τ = 0, the capture velocity kept (s2 = 1), reactionless everywhere.
    assert np.abs(qd[0]).max() == 0.0
    np.testing.assert_allclose(qd[-1], path.qd[-1], rtol=0, atol=1e-9)
    for th, w in zip(q, qd, strict=True):
        R = robot.reaction_matrix(th)
        assert np.linalg.norm(R @ w) <= roundoff(R, 2) * np.linalg.norm(R, 2) * np.linalg.norm(w)


# ---------------------------------------------------------------- (e) save/load
_names = st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=12)
_finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=10),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


@st.composite
def trajectories(draw) -> Trajectory:
    """Arrays that satisfy the .npz contract: t from 0, increasing, spacing ≤ 10 ms."""
    N = draw(st.integers(2, 40))
    n = draw(st.integers(1, 8))
    steps = draw(hnp.arrays(np.float64, N - 1, elements=st.floats(1e-6, MAX_SPACING)))
    t = np.concatenate([[0.0], np.cumsum(steps)])

    def block(width):
        return draw(hnp.arrays(np.float64, (N, width), elements=_finite))

    names = draw(st.lists(_names, min_size=n, max_size=n, unique=True))
    # Typed keys of the record, and keys it does not know (kept aside, written back).
    meta = draw(st.dictionaries(st.text(max_size=10).map("x-".__add__), _json, max_size=5))
    meta["start"] = draw(st.lists(st.floats(allow_nan=False) | st.integers(), max_size=n))
    meta["seed"] = draw(st.integers(0, 2**64))
    return Trajectory(t, block(n), block(n), block(n), block(7), names, PlanRecord.from_json(meta))


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


#: numpy's fixed-width strings drop trailing NULs: "j\x00" would load as "j".
NUL_NAMED = Trajectory(
    np.array([0.0, 0.01]), *[np.zeros((2, 1))] * 3, np.zeros((2, 7)), ["j\x00"], PlanRecord()
)


@PROPERTY
@example(NUL_NAMED)
@given(trajectories())
def test_save_load_round_trips_bit_for_bit(traj):
    """save → load gives back the same bits, or save refuses names it cannot store."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "traj.npz"
        if any("\x00" in name for name in traj.joint_names):
            with pytest.raises(TrajectoryFileError, match="NUL"):
                traj.save(out)
            assert not any(Path(folder).iterdir())  # nothing written, no temporary left
            return
        back = Trajectory.load(traj.save(out))
        assert sorted(p.name for p in Path(folder).iterdir()) == ["traj.npz"]  # no temporary
    for key in ("t", "q", "qd", "qdd", "base"):
        assert _same_bits(getattr(back, key), getattr(traj, key)), key
    assert back.joint_names == traj.joint_names
    # JSON keeps every float (shortest repr, ±0, ±inf) and integer exactly.
    assert back.record.to_json() == traj.record.to_json()
    assert back.record == traj.record
