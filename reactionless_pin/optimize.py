"""Whole-motion optimization: the shortest reactionless motion from rest to the capture state.

The motion is found by direct collocation (:mod:`reactionless_pin.collocation`):
minimise the duration T (plus a little squared jerk) subject to the knot model,
R(θ) θ̇ = 0 at every knot (eq. 2), the acceleration, jerk, velocity and position
limits (eq. 9, 10), the joint torque limits (the URDF's ``effort``) and clearance
≥ the margin, with both ends fixed exactly: rest at the start, the capture state at
the end.

The torque and clearance rows are linear in the variables with coefficients taken
at a reference motion (sequential linearisation): each round solves the NLP with
rows linearised at the previous round's motion, inside a trust region, refines the
solution onto the file's grid (:mod:`reactionless_pin.refine`) and checks it with
Pinocchio and python-fcl, independently of the symbolic model: model defects, R w
at every sample, every limit, torques at every sample, clearance at every sample
and every sample midpoint. The coarse grid is uniform: N = T/spacing segments of
the initial motion, within the settings' range.

*Robust stage* (issue 26.4: settings with a robust stage,
:class:`~reactionless_pin.settings.RobustOptimizeSettings`, the scenario's
``[planner.optimizer.robust]``). After the shortest motion is found, the rounds run again from it on
the robust variant of the NLP (:mod:`reactionless_pin.collocation`): the same rows,
checks and refinement, so the motion stays reactionless on the nominal model and within
every limit, but the objective is the expected squared first-order attitude change at
capture under the stated mass-property errors (:mod:`reactionless_pin.robust`), the
duration bounded by ``1 + slack`` times the shortest's, and the trust region on from the
first round. Its verified motion with the smallest variance (on the fine samples) is
returned if it turns the base less than the shortest; otherwise the shortest is, and the
:class:`RobustReport` says why: no room (the null space leaves a single path from rest),
no gain, or the stage failed.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from .collocation import CLEARANCE_EXTRA, MotionNLP, torque_width
from .errors import InputError, SolverError
from .freefloating import FreeFloatingModel, affine_torques, torque_derivatives
from .ipopt import STOPPED, worth_refining
from .knots import Boundary, KnotState, Motion, defects, sample, split
from .limits import Limits, urdf_effort
from .protocols import ClearanceModel
from .refine import FineRefiner, fine_grid
from .robot import SpaceRobot
from .robust import ErrorSensitivity
from .settings import OptimizeSettings, RobustSettings
from .steer import SteeringSolvers, initial_motion
from .symbolic import SymbolicRobot
from .verdict import Tolerances, interval_rates

#: Largest sample spacing of the result [s] (the trajectory file's).
FINE_SPACING = 0.01
#: The verdict's bound of the base rate between the samples of an own plan [rad/s].
RATE_BETWEEN = Tolerances.own().base_rate_between


class OptimizationFailed(SolverError):
    """The whole-motion optimization found no motion that passes every check.

    Attributes:
        reason: What failed (IPOPT's status, or the check that did not hold).
        duration: Duration of the last motion tried [s] (nan if none).
        deadline: Whether the wall-clock deadline stopped it before any motion passed.
    """

    def __init__(self, reason: str, duration: float = math.nan, deadline: bool = False):
        self.reason = reason
        self.duration = float(duration)
        self.deadline = bool(deadline)
        super().__init__(f"whole-motion optimization failed: {reason}")


class RobustStatus(enum.Enum):
    """Outcome of the robust stage."""

    IMPROVED = "improved"  # a motion that turns the base less is returned
    NO_ROOM = "no room"  # one reactionless direction: the path from rest is fixed
    NO_GAIN = "no gain"  # no verified motion turned the base less than the shortest
    FAILED = "failed"  # no robust round passed every check (or the deadline came first)


@dataclass(frozen=True)
class RobustReport:
    """What the robust stage did (module docstring).

    Attributes:
        status: Its outcome.
        nominal_rms: √E|φ|² of the shortest motion [rad]: the root mean square
            first-order attitude change at capture under the errors.
        rms: √E|φ|² of the returned motion [rad].
        nominal_duration: Duration of the shortest motion [s].
        duration: Duration of the returned motion [s].
        max_duration: The bound of the robust motions' duration [s].
        rounds: Rounds of the robust stage.
        reason: Why no robust motion is returned (None if one is).
    """

    status: RobustStatus
    nominal_rms: float
    rms: float
    nominal_duration: float
    duration: float
    max_duration: float
    rounds: int = 0
    reason: str | None = None

    def to_dict(self) -> dict:
        """JSON values: the fields that are set, ``status`` its name."""
        out = {k: v for k, v in vars(self).items() if v is not None}
        out["status"] = self.status.value
        return out


@dataclass(frozen=True)
class MotionResult:
    """A verified motion from rest at the start to the capture state, forward time.

    Attributes:
        t: Sample times (K+1,) [s] from 0; spacing ≤ :data:`FINE_SPACING`.
        theta: Positions (K+1, n) [rad]; ``theta[0]`` is the start.
        w: Velocities (K+1, n) [rad/s]; ``w[0] = 0``, ``w[-1]`` the capture velocity.
        a: Accelerations (K+1, n) [rad/s²]; ``a[0] = 0``.
        segments: Collocation segments N.
        status: IPOPT's status of the accepted round.
        iterations: IPOPT iterations over all rounds.
        rounds: Linearise-and-solve rounds.
        solve_time: Wall time [s], solver construction excluded.
        model_residual: Largest defect of the knot model (h·e_θ [rad], e_w [rad/s]).
        reactionless_residual: max_k |R(θ_k) w_k| / (‖R(θ_k)‖₂ max_k ‖w_k‖), Pinocchio's R.
        effort_ratio: Largest |τ|/τ_max over the samples (0 without effort limits).
        robust: What the robust stage did (None without one).
        stopped: The deadline ended the rounds before they settled: the motion is the
            best verified one so far, and more rounds may shorten it.
    """

    t: np.ndarray
    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray
    segments: int
    status: str
    iterations: int
    rounds: int
    solve_time: float
    model_residual: float
    reactionless_residual: float
    effort_ratio: float
    robust: RobustReport | None = None
    stopped: bool = False

    @property
    def duration(self) -> float:
        """Duration [s]."""
        return float(self.t[-1])

    @property
    def motion(self) -> Motion:
        """Its knots as a :class:`~reactionless_pin.knots.Motion` (forward time)."""
        return Motion(self.t, self.theta, self.w, self.a)


class MotionSolvers:
    """The symbolic model, the dynamics and the built solvers of one robot.

    Building an NLP costs more than most solves, so a planner keeps one of these per
    robot and passes it to every :func:`optimize_motion` call.

    Args:
        robot: The robot.
        symbolic: Its symbolic model; built here if None.

    Attributes:
        build_time: Wall time spent building solvers so far [s].

    Raises:
        InputError: ``symbolic`` was built from another robot.
    """

    def __init__(self, robot: SpaceRobot, symbolic: SymbolicRobot | None = None):
        if symbolic is not None and symbolic.robot is not robot:
            raise InputError("MotionSolvers: the symbolic model was built from another robot")
        self.robot = robot
        self.symbolic = SymbolicRobot(robot) if symbolic is None else symbolic
        self.dynamics = FreeFloatingModel(robot)
        self.refiner = FineRefiner(self.symbolic)
        th, w = ca.SX.sym("theta", robot.n), ca.SX.sym("w", robot.n)
        rw = self.symbolic.reaction(th) @ w / self.symbolic.reaction_scale
        self.reaction_rate = ca.Function(
            "reaction_rate", [th, w], [ca.jacobian(rw, w), ca.jacobian(rw, th) @ w]
        )
        self.steering = SteeringSolvers(robot, self.symbolic)
        self.build_time = 0.0
        self._built: dict = {}
        self._sensitivities: dict[RobustSettings, ErrorSensitivity] = {}

    def nlp(self, N: int, E: int, K: int, robust: ErrorSensitivity | None = None) -> MotionNLP:
        """The NLP on N segments, E torque rows per knot and K clearance rows per segment;
        its robust variant for the errors of ``robust``."""
        key = (N, E, K) if robust is None else (N, E, K, id(robust))
        if key not in self._built:
            tic = time.perf_counter()
            self._built[key] = MotionNLP(self.symbolic, N, E, K, robust)
            self.build_time += time.perf_counter() - tic
        return self._built[key]

    def sensitivity(self, settings: RobustSettings) -> ErrorSensitivity:
        """The first-order attitude rate under the errors of ``settings`` (built once)."""
        if settings not in self._sensitivities:
            self._sensitivities[settings] = ErrorSensitivity(self.symbolic, settings)
        return self._sensitivities[settings]


# ------------------------------------------------------------------------ driver
@dataclass
class _CoarseMotion:
    """A motion on a coarse grid: duration [s], segment fractions (N,) and physical knots."""

    T: float
    spacing: np.ndarray
    knots: np.ndarray


@dataclass
class _Tightening:
    """How far the coarse limits are held back, grown by the rounds' overshoots.

    Attributes:
        margin: Share of the velocity and acceleration limits held back.
        jerk_keep: Share of the jerk limit kept.
        torque_keep: Share of the effort limits the torque rows keep.
        loaded: Joints with torque rows (their torque came above :data:`EFFORT_BAND`).
        position: Held back from the position limits [rad]: in the robust stage, whose
            objective drives the motion onto them, twice every refined overshoot.
    """

    margin: float
    jerk_keep: float
    torque_keep: float
    loaded: set[int] = field(default_factory=set)
    position: float = 0.0


@dataclass
class _ClearanceRows:
    """The clearance rows of the rounds.

    Attributes:
        rows: Whether the rounds linearise clearance rows (from the first motion of
            this optimization that came closer than the margin).
        safety: Added to the margin in the rows [m].
        band: Pairs within margin + band of each other get rows [m].
    """

    rows: bool
    safety: float
    band: float


@dataclass
class _Progress:
    """Where the rounds stand.

    Attributes:
        trust: Trust radius around the reference's positions [rad].
        rounds: Rounds begun.
        iterations: IPOPT iterations over the rounds.
        status: IPOPT's status of the last solve.
        last_solve: The last solve's NLP and multipliers, the warm start of the next
            solve of the same NLP after round 1.
    """

    trust: float
    rounds: int = 0
    iterations: int = 0
    status: str = ""
    last_solve: _Multipliers | None = None


@dataclass(frozen=True)
class _Multipliers:
    """An IPOPT solve's NLP and its multipliers (of the bounds on x, and of g)."""

    nlp: MotionNLP
    lam_x: np.ndarray
    lam_g: np.ndarray


@dataclass
class _RobustStage:
    """The robust stage's objective and bound.

    Attributes:
        sensitivity: The errors' attitude rate.
        scale: σ of the NLP [1/rad]: 1/√E|φ|² of the shortest motion.
        max_duration: Longest duration of a robust motion [s].
        last: E|φ|² [rad²] of the last verified round's motion (inf before one).
    """

    sensitivity: ErrorSensitivity
    scale: float
    max_duration: float
    last: float = math.inf

    def variance(self, result: MotionResult) -> float:
        """E|φ|² [rad²] of a verified motion's samples."""
        return self.sensitivity.variance(result.t, result.theta, result.w)


@dataclass(frozen=True)
class _Problem:
    """One optimization: its fixed inputs, and the parts its rounds change.

    Attributes:
        robot: The robot.
        limits: Its limits.
        ends: Rest at the start and the capture state (float arrays).
        effort: Joint torque limits (n,) [N m] (``inf``: unbounded).
        collision: The clearance model, or None.
        settings: The optimization's settings.
        solvers: The solver cache of the robot.
        deadline: :func:`time.perf_counter` value [s] after which IPOPT stops.
        fix_first: Whether the first round first solves at the guess's own duration.
        caps: The tightening of the coarse limits.
        clearance: The clearance rows.
        progress: The trust region and the counters.
        robust: The robust stage's objective (None: the shortest motion).
    """

    robot: SpaceRobot
    limits: Limits
    ends: Boundary
    effort: np.ndarray
    collision: ClearanceModel | None
    settings: OptimizeSettings
    solvers: MotionSolvers
    deadline: float
    fix_first: bool
    caps: _Tightening
    clearance: _ClearanceRows
    progress: _Progress
    robust: _RobustStage | None = None

    @classmethod
    def new(
        cls, robot, limits, ends, effort, collision, settings, solvers, deadline, fix_first=True
    ) -> _Problem:
        """A new run between the ``ends`` (a :class:`Boundary`); effort None takes the
        URDF's, deadline None is none; margins and trust from the settings."""
        start, theta_end, w_end, com = (
            np.asarray(x, float) for x in (ends.start, ends.theta, ends.theta_dot, ends.com)
        )
        return cls(
            robot,
            limits,
            Boundary(start, theta_end, w_end, com),
            urdf_effort(robot) if effort is None else np.asarray(effort, dtype=float),
            collision,
            settings,
            solvers,
            math.inf if deadline is None else float(deadline),
            fix_first,
            _Tightening(settings.margin, 1.0 - settings.jerk_margin, 1.0 - settings.margin),
            _ClearanceRows(False, settings.clearance_safety, settings.clearance_band),
            _Progress(settings.trust_radius),
        )


def optimize_motion(
    robot: SpaceRobot,
    limits: Limits,
    ends: Boundary,
    *,
    initial: Motion,
    effort: np.ndarray | None = None,
    collision: ClearanceModel | None = None,
    settings: OptimizeSettings = OptimizeSettings(),
    solvers: MotionSolvers | None = None,
    deadline: float | None = None,
    feasible: bool = False,
) -> MotionResult:
    """The shortest reactionless motion from rest at ``start`` to the capture state; with a
    robust stage (``settings.robust``), the one that turns the base least under
    mass-property errors within its slack.

    Args:
        robot: The robot.
        limits: Acceleration, jerk, velocity and position limits (eq. 9, 10).
        ends: Rest at the start, the capture state (configuration, velocity, COM).
        initial: A motion to start from, forward in time, from rest at the start to the
            capture state; it need not satisfy the constraints.
        effort: Joint torque limits (n,) [N m]; the URDF's if None; ``inf``: unbounded.
        collision: The collision model (a :class:`ClearanceModel`, e.g. a
            :class:`~reactionless_pin.collision.CollisionModel`), or None: no clearance.
        settings: Optimization settings (with a robust stage: module docstring).
        solvers: Solver cache for this robot (built if None).
        deadline: :func:`time.perf_counter` value [s] after which IPOPT stops.
        feasible: Whether ``initial`` already keeps every constraint (a plan): the first
            round then frees the duration at once; otherwise it first makes the guess
            feasible at its own duration.

    Returns:
        The verified motion: the shortest over the rounds, or the robust stage's (its
        ``robust`` report says which, and how far each turns the base).

    Raises:
        OptimizationFailed: No round gave a motion that passes every check, or the
            deadline passed first.
        SettingError: A setting is out of its range.
    """
    settings.validate()
    solvers = solvers or MotionSolvers(robot)
    problem = _Problem.new(
        robot, limits, ends, effort, collision, settings, solvers, deadline, not feasible
    )
    t0, built0 = time.perf_counter(), solvers.build_time
    reference = _initial_motion(initial, settings)
    problem.caps.loaded = _loaded(_effort_ratios(problem, *split(reference.knots, robot.n)))
    if collision is not None:  # a colliding guess needs clearance rows from the first round
        problem.clearance.rows = (
            collision.first_collision(reference.knots[:, : robot.n], problem.ends.com) is not None
        )
    best = _rounds(problem, reference)
    rounds = problem.progress.rounds
    if settings.robust.enabled:
        best, problem = _robust_stage(problem, best, settings.robust)
        rounds += best.robust.rounds
    elapsed = time.perf_counter() - t0 - (solvers.build_time - built0)
    return replace(
        best,
        iterations=problem.progress.iterations,
        rounds=rounds,
        solve_time=elapsed,
    )


def _robust_stage(
    problem: _Problem, shortest: MotionResult, settings: RobustSettings
) -> tuple[MotionResult, _Problem]:
    """The rounds again from the shortest motion, on the robust variant of the NLP
    (module docstring); the motion to return with its report, and the stage's problem
    (for its counters)."""
    sensitivity = problem.solvers.sensitivity(settings)
    nominal = sensitivity.variance(shortest.t, shortest.theta, shortest.w)
    cap = (1.0 + settings.slack) * shortest.duration
    report = RobustReport(
        RobustStatus.NO_ROOM, math.sqrt(nominal), math.sqrt(nominal), shortest.duration,
        shortest.duration, cap,
    )  # fmt: skip
    if not sensitivity.room:
        m = 1 if problem.robot.planar else 3
        reason = f"{problem.robot.n} joints and {m} reaction rows leave one reactionless path"
        return replace(shortest, robust=replace(report, reason=reason)), problem
    if nominal == 0.0:
        reason = "the errors do not turn the base along the shortest motion"
        return replace(
            shortest, robust=replace(report, status=RobustStatus.NO_GAIN, reason=reason)
        ), problem
    stage = _RobustStage(sensitivity, 1.0 / math.sqrt(nominal), cap)
    robust_problem = replace(
        problem,
        fix_first=False,
        progress=_Progress(problem.settings.trust_radius, iterations=problem.progress.iterations),
        robust=stage,
    )
    try:
        best = _rounds(robust_problem, _initial_motion(shortest.motion, problem.settings))
    except OptimizationFailed as exc:
        done = replace(report, status=RobustStatus.FAILED, rounds=robust_problem.progress.rounds,
                       reason=exc.reason)  # fmt: skip
        return replace(shortest, robust=done), robust_problem
    variance = stage.variance(best)
    rounds = robust_problem.progress.rounds
    if variance >= nominal:
        reason = f"the least-turning verified motion turns it {math.sqrt(variance):.3g} rad rms"
        done = replace(report, status=RobustStatus.NO_GAIN, rounds=rounds, reason=reason)
        return replace(shortest, robust=done), robust_problem
    done = replace(report, status=RobustStatus.IMPROVED, rms=math.sqrt(variance),
                   duration=best.duration, rounds=rounds)  # fmt: skip
    return replace(best, robust=done), robust_problem


def direct_guess(
    robot: SpaceRobot,
    limits: Limits,
    ends: Boundary,
    *,
    solvers: MotionSolvers,
    stretch: float = 2.0,
) -> Motion:
    """A motion from rest at the start to the capture state to optimize from when there
    is no plan yet: steering's initial guess (a quintic between the two states plus one
    null-space loop for the forbidden part of the displacement), over ``stretch`` times
    the shortest time the velocity and acceleration limits allow for the largest move
    (at least 2 s).
    """
    n = robot.n
    move = np.abs(np.asarray(ends.theta) - np.asarray(ends.start))
    v, a = limits.velocity, limits.acceleration
    bang = np.where(move < v * v / a, 2 * np.sqrt(move / a), move / v + v / a)
    T = max(stretch * float(bang.max()), 2.0)
    N = 60
    knots = initial_motion(
        robot,
        solvers.symbolic,
        KnotState(np.asarray(ends.start, float), np.zeros(n), np.zeros(n)),
        KnotState(np.asarray(ends.theta, float), np.asarray(ends.theta_dot, float), 0 * v),
        T,
        N,
    )
    return Motion.from_packed(np.linspace(0.0, T, N + 1), knots, n)


#: Longest coarse segment [s] a long initial motion is cut into, past ``max_segments``
#: (up to twice as many): on 40 segments of ~1 s, a 25-39 s plan's shape is lost and
#: every round's optimum came out 2-6x longer than the plan (a generated servicer,
#: notes/optimization.md, session 16). Shorter plans keep ``max_segments``.
LONGEST_SEGMENT = 0.5


def _initial_motion(initial: Motion, settings: OptimizeSettings) -> _CoarseMotion:
    """The initial motion on a uniform grid of N = T/spacing segments (within
    ``[min_segments, max_segments]``, or more for a motion longer than ``max_segments``
    segments of :data:`LONGEST_SEGMENT`)."""
    t = np.asarray(initial.t, dtype=float)
    T = float(t[-1] - t[0])
    N = _segments(T, settings)
    spacing = np.full(N, 1.0 / N)
    times = T * np.concatenate([[0], np.cumsum(spacing)])
    return _CoarseMotion(T, spacing, _resample(initial, times))


def _segments(T: float, settings: OptimizeSettings) -> int:
    """Segments of a motion of duration T [s] (:func:`_initial_motion`)."""
    N = int(np.clip(round(T / settings.spacing), settings.min_segments, settings.max_segments))
    return max(N, min(math.ceil(T / LONGEST_SEGMENT), 2 * settings.max_segments))


def _next_reference(
    problem: _Problem, candidate: _CoarseMotion, result: MotionResult
) -> _CoarseMotion:
    """A verified round's motion as the next round's reference: on its own grid, unless
    it came out longer than that grid holds (:func:`_segments`), when it is cut anew
    from its verified samples like an initial motion. (A generated arm whose search plan
    broke its torque limits verified 40 s on the 49 segments of its 24 s plan: on
    0.82 s segments the overshoot terms of the bounds left its own reference outside
    them, and the nine rounds after failed in IPOPT at every trust radius.)"""
    if _segments(candidate.T, problem.settings) <= candidate.spacing.size:
        return candidate
    return _initial_motion(result, problem.settings)


def _rounds(problem: _Problem, reference: _CoarseMotion) -> MotionResult:
    """Linearise, solve, refine, check until a round's motion passes and T has settled.

    The trust region shrinks when a round's NLP fails or its motion breaks a linearised
    limit (torque, clearance), and grows back after a motion that passes. A round whose
    motion is much longer than the best verified one (:data:`LONGER_THAN_BEST`) fails
    like a failed NLP, unrefined: it cannot become the result, and refining it costs
    time in proportion to its duration, past the deadline (the refinement is not
    interruptible).
    """
    best, best_score, failure = None, math.inf, OptimizationFailed("no round finished")
    while problem.progress.rounds < problem.settings.rounds:
        problem.progress.rounds += 1
        radius = problem.progress.trust  # this round's trust region
        try:
            candidate = _solve_round(problem, reference)
            _check_not_longer(problem, candidate, best)
            result = _refine_and_check(problem, candidate)
        except _RoundFailed as exc:
            failure, problem.progress.trust = exc, problem.progress.trust * 0.5
            continue
        except OptimizationFailed:
            if best is not None and time.perf_counter() > problem.deadline:
                return replace(best, stopped=True)  # the best verified motion so far
            raise
        except _Retry as retry:
            failure = OptimizationFailed(retry.reason, candidate.T)
            reference = retry.next_reference or reference
            problem.progress.trust *= 0.7
            continue
        problem.progress.trust = min(problem.progress.trust * 1.5, problem.settings.trust_radius)
        score = result.duration if problem.robust is None else problem.robust.variance(result)
        if best is None or score < best_score:
            best, best_score = result, score
        if _settled(problem, reference, candidate, radius, score):
            break
        reference = _next_reference(problem, candidate, result)
    if best is None:
        raise failure
    return best


#: A round of the shortest-motion rounds whose coarse duration exceeds the best verified
#: duration by more than this factor is not refined (:func:`_rounds`). Rounds that
#: converge change the duration by ~``settle``; one measured case (a generated 6-joint
#: arm whose search plan broke its torque limits) went 56 -> 252 s, and refining and
#: checking its 25 000 samples took 38 and 83 s past a 60 s limit.
LONGER_THAN_BEST = 1.1


def _check_not_longer(problem: _Problem, candidate: _CoarseMotion, best) -> None:
    """Raise _RoundFailed if a shortest-motion round ends :data:`LONGER_THAN_BEST` times
    longer than the best verified motion ``best`` (None: no motion verified yet)."""
    shortest_rounds = problem.robust is None and best is not None
    limit = LONGER_THAN_BEST * best.duration if shortest_rounds else math.inf
    duration = candidate.T
    if duration > limit:
        raise _RoundFailed(
            f"round {problem.progress.rounds} ended at {duration:.4g} s, longer than "
            f"the best verified {best.duration:.4g} s",
            duration,
        )


#: A verified round whose positions moved less than this share of its trust radius was
#: not held back by the trust region: the next round would only relinearise.
INSIDE_TRUST = 0.9


def _settled(
    problem: _Problem,
    reference: _CoarseMotion,
    candidate: _CoarseMotion,
    radius: float,
    score: float,
) -> bool:
    """Whether a verified round ends the rounds: its duration (in the robust stage: its
    variance ``score``) changed by less than ``settle`` from the round before, or (after
    round 1, the first with a trust region) no position moved as far as
    :data:`INSIDE_TRUST` of the trust radius [rad], so the linearised problem's own
    optimum was reached and another round changes it only to second order."""
    stage, settle = problem.robust, problem.settings.settle
    if stage is not None:
        last, stage.last = stage.last, score
        if abs(score - last) <= settle * score:
            return True
    elif abs(candidate.T - reference.T) <= settle * candidate.T:
        return True
    n = problem.robot.n
    moved = np.abs(candidate.knots[1:-1, :n] - reference.knots[1:-1, :n]).max(initial=0.0)
    return problem.progress.rounds > 1 and moved < INSIDE_TRUST * radius


class _RoundFailed(OptimizationFailed):
    """IPOPT found no nearly feasible point in a round (the next round tries a smaller
    trust region)."""


class _Retry(Exception):
    """A round's motion failed a check: why, and the motion the next round starts from
    (None: the round's own reference again)."""

    def __init__(self, reason: str, next_reference: _CoarseMotion | None):
        self.reason = reason
        self.next_reference = next_reference
        super().__init__(reason)


def _resample(initial: Motion, times: np.ndarray) -> np.ndarray:
    """Knots (len(times), 3n) of a motion of the knot model at the given times [s] from
    its start."""
    t, theta, w, a = (
        np.asarray(x, dtype=float) for x in (initial.t, initial.theta, initial.w, initial.a)
    )
    knots = np.hstack(sample(t - t[0], theta, w, a, times))
    knots[0, theta.shape[1] :] = 0.0  # rest at the start, exactly
    return knots


def _solve_round(problem: _Problem, reference: _CoarseMotion) -> _CoarseMotion:
    """IPOPT with every row linearised at ``reference``; the new motion (physical knots)."""
    lim, N = problem.limits, reference.spacing.size
    T, knots, ds = reference.T, reference.knots, reference.spacing
    torque = _torque_table(problem, reference)
    clearance = _clearance_table(problem, reference)
    stage = problem.robust
    rows = (N, torque.shape[0] // N, clearance.shape[0] // N)
    nlp = problem.solvers.nlp(*rows, None if stage is None else stage.sensitivity)
    # d/dt (R θ̇) = R a + (∂(R θ̇)/∂θ) θ̇ = 0 at the capture, linear in a_N (scaled as R w)
    end_reaction, end_drift = problem.solvers.reaction_rate(
        problem.ends.theta, problem.ends.theta_dot
    )
    values = {
        "start": problem.ends.start,
        "theta_end": problem.ends.theta,
        "w_end": problem.ends.theta_dot,
        "t_ref": [T],
        "spacing": ds,
        "jerk": lim.jerk * problem.caps.jerk_keep,
        "jerk_weight": np.sqrt(ds)[None, :] / (lim.jerk[:, None] * ds[None, :] * T),
        "smoothness": [problem.settings.smoothness],
        "torque": torque,
        "clearance": clearance,
        "end_reaction": np.asarray(end_reaction),
        "end_drift": np.asarray(end_drift).ravel(),
    }
    if stage is not None:
        values["robust_scale"] = [stage.scale]
    lbx, ubx = _variable_bounds(problem, reference, nlp)
    params = nlp.layout.pack(values)
    x0 = np.clip(nlp.pack(1.0, knots, params), lbx, ubx)
    if problem.progress.rounds == 1 and problem.fix_first:
        # a duration-free start from a guess that is far from feasible crawls: first
        # make the guess feasible at its own duration, then let the duration go
        fixed_lbx, fixed_ubx = lbx.copy(), ubx.copy()
        fixed_lbx[0] = fixed_ubx[0] = 1.0
        x0 = _ipopt(problem, nlp, x0, params, fixed_lbx, fixed_ubx)
    x = _ipopt(problem, nlp, x0, params, lbx, ubx)
    tau, motion = nlp.unpack(x, problem.ends.start, problem.ends.theta, problem.ends.theta_dot)
    return _CoarseMotion(tau * T, ds, motion)


def _ipopt(problem: _Problem, nlp: MotionNLP, x0, params, lbx, ubx) -> np.ndarray:
    """One IPOPT solve; the solution, or a nearly feasible last iterate.

    Raises:
        OptimizationFailed: The deadline passed, or IPOPT failed far from feasibility.
    """
    nlp.deadline.deadline = problem.deadline
    solver, warm, last = nlp.solver, {}, problem.progress.last_solve
    if problem.progress.rounds > 1 and last is not None and last.nlp is nlp:
        # x0 is the last round's optimum, relinearised: start from its multipliers too
        solver, warm = nlp.warm_solver, {"lam_x0": last.lam_x, "lam_g0": last.lam_g}
    sol = solver(x0=x0, p=params, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg, **warm)
    stats = solver.stats()
    problem.progress.last_solve = _Multipliers(
        nlp, np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()
    )
    problem.progress.iterations += int(stats["iter_count"])
    problem.progress.status = stats["return_status"]
    if problem.progress.status == STOPPED:
        raise OptimizationFailed("deadline: the planning budget is spent", deadline=True)
    g = np.asarray(sol["g"]).ravel()
    violation = float(max(np.max(nlp.lbg - g, initial=0.0), np.max(g - nlp.ubg, initial=0.0)))
    if not worth_refining(problem.progress.status, violation):
        # A failed round is retried with a smaller trust region. So is round 1 from a
        # feasible start (a plan, or the robust stage's shortest motion): it has none, and
        # its unbounded steps can keep IPOPT from converging where bounded ones do. From an
        # infeasible guess (a repair) round 1's failure ends the optimization.
        retry = problem.progress.rounds > 1 or not problem.fix_first
        raise (_RoundFailed if retry else OptimizationFailed)(
            f"IPOPT: {problem.progress.status}, constraint violation {violation:.3g} "
            f"(round {problem.progress.rounds})"
        )
    return np.asarray(sol["x"]).ravel()


def _variable_bounds(problem: _Problem, reference: _CoarseMotion, nlp: MotionNLP):
    """lbx, ubx: the rate limits tightened by the margin and by the overshoot between knots,
    the position limits less their overshoot, and after the first round (in the robust
    stage from the first) a trust region around the reference's positions; τ within
    (0.05, 20), in the robust stage up to its longest duration."""
    n, lim, N = problem.robot.n, problem.limits, reference.spacing.size
    H = reference.T * reference.spacing.max()
    # (on a grid too coarse for the overshoot term, 5 % of the limit: the checks decide)
    keep = 1.0 - problem.caps.margin
    velocity = np.maximum(lim.velocity * keep - lim.jerk * H**2 / 8, 0.05 * lim.velocity)
    acceleration = lim.acceleration * keep
    dq = lim.acceleration * H**2 / 8 + 1e-9 + problem.caps.position
    lo = np.tile(np.concatenate([lim.lower + dq, -velocity, -acceleration]), (N - 1, 1))
    hi = np.tile(np.concatenate([lim.upper - dq, velocity, acceleration]), (N - 1, 1))
    if problem.progress.rounds > 1 or problem.robust is not None:
        inner, radius = reference.knots[1:-1, :n], problem.progress.trust
        # a reference knot inside the overshoot band stays allowed
        lo[:, :n] = np.minimum(np.maximum(lo[:, :n], inner - radius), inner)
        hi[:, :n] = np.maximum(np.minimum(hi[:, :n], inner + radius), inner)
    longest = 20.0 if problem.robust is None else problem.robust.max_duration / reference.T
    return nlp.bounds(lo, hi, (0.05, longest))


#: Joints whose torque exceeds this fraction of their effort limit get torque rows.
EFFORT_BAND = 0.8


def _torque_table(problem: _Problem, reference: _CoarseMotion) -> np.ndarray:
    """Torque rows (N E, 3n + 2) [γ, G, D, β, cap] at the reference's knots 1..N.

    Every joint whose torque came above :data:`EFFORT_BAND` of its limit in a motion of
    this optimization (the initial one included) gets both rows ``±τ_i ≤ keep τ_max,i``
    at every knot, τ_i expanded to first order about the time-scaled reference
    (:mod:`reactionless_pin.collocation`; :func:`~reactionless_pin.freefloating.
    torque_derivatives`), so the set of rows only grows.
    """
    n, N = problem.robot.n, reference.spacing.size
    joints = sorted(problem.caps.loaded)
    if not joints:
        return np.zeros((0, torque_width(n)))
    theta, w, a = split(reference.knots[1:], n)
    A, c, d_theta, d_w = torque_derivatives(problem.solvers.dynamics, problem.ends.com, theta, w, a)
    E = 2 * len(joints)
    table = np.zeros((N, E, torque_width(n)))
    for r, i in enumerate(joints):
        cap = problem.caps.torque_keep * problem.effort[i]
        beta = -c[:, i] - np.einsum("kj,kj->k", d_theta[:, i], theta)
        for side, row in ((1.0, 2 * r), (-1.0, 2 * r + 1)):
            table[:, row, :n] = side * A[:, i]
            table[:, row, n : 2 * n] = side * d_w[:, i]
            table[:, row, 2 * n : 3 * n] = side * d_theta[:, i]
            table[:, row, 3 * n] = side * beta
            table[:, row, 3 * n + 1] = cap
    return table.reshape(N * E, torque_width(n))


#: Fractions of a coarse segment at which the reference's clearance is linearised.
_CLEARANCE_SAMPLES = (0.0, 0.25, 0.5, 0.75)


def _clearance_table(problem: _Problem, reference: _CoarseMotion) -> np.ndarray:
    """Clearance rows (N K, n + 5) [g, c0..c3, rhs], linearised at the reference.

    At a few points of every coarse segment the pairs closer than the margin plus the
    band get ``∇dᵀ θ(s) ≥ margin + safety - d̄ + ∇dᵀ θ̄(s)`` (θ(s) is linear in the
    segment's knot variables); per segment the K closest (distinct pairs first) are
    kept. K = 0 until a motion of this optimization has come closer than the margin (or
    when no pair comes near); unused rows read ``0 ≥ -1``.
    """
    n, N, settings = problem.robot.n, reference.spacing.size, problem.settings
    if problem.collision is None or not problem.clearance.rows:
        return np.zeros((0, n + CLEARANCE_EXTRA))
    rows = [_segment_rows(problem, reference, k) for k in range(N)]
    if not any(rows):
        return np.zeros((0, n + CLEARANCE_EXTRA))
    K = settings.rows_per_segment
    table = np.zeros((N, K, n + CLEARANCE_EXTRA))
    table[:, :, -1] = -1.0
    for k, candidates in enumerate(rows):
        for r, row in enumerate(_pick(candidates, K)):
            table[k, r] = row[2]
    return table.reshape(N * K, n + CLEARANCE_EXTRA)


def _segment_rows(problem: _Problem, reference: _CoarseMotion, k: int) -> list:
    """(distance, pair, row) of the near pairs at the sample points of coarse segment k."""
    n, collision, com = problem.robot.n, problem.collision, problem.ends.com
    H = reference.T * reference.spacing[k]
    start, end = reference.knots[k], reference.knots[k + 1]
    theta, w, a = start[:n], start[n : 2 * n], start[2 * n :]
    jerk = (end[2 * n :] - a) / H
    within = collision.margin + problem.clearance.band
    out = []
    for sigma in _CLEARANCE_SAMPLES:
        u = sigma * H  # time into the segment [s]
        point = theta + u * w + u * u / 2 * a + u**3 / 6 * jerk
        weights = [1.0, u, u * u / 2 - u**3 / (6 * H), u**3 / (6 * H)]
        for near in collision.proximities(point, com, within):
            g = collision.distance_gradient(point, com, near)
            rhs = collision.margin + problem.clearance.safety - near.distance + g @ point
            out.append((near.distance, near.pair, np.concatenate([g, weights, [rhs]])))
    return out


def _pick(candidates: list, K: int) -> list:
    """The K closest candidates, the closest of every pair first."""
    ordered = sorted(candidates, key=lambda c: c[0])
    firsts, seen = [], set()
    for c in ordered:
        if c[1] not in seen:
            seen.add(c[1])
            firsts.append(c)
    rest = [c for c in ordered if not any(c is f for f in firsts)]
    return (firsts + rest)[:K]


def _refine_and_check(problem: _Problem, candidate: _CoarseMotion) -> MotionResult:
    """The candidate on the fine grid, exact and checked; raises _Retry or OptimizationFailed.

    The coarse knots are subdivided and refined (:mod:`reactionless_pin.refine`); if the
    refined motion leaves a rate limit, the coarse limits are tightened by the excess and
    the round is solved again, from this motion when it keeps its position limits and
    clearance. (Polishing such a motion on the fine grid instead, an IPOPT solve of
    hundreds of knots, cost 1-16 s a time and could break the torques again; a round costs
    0.2-2 s.) Clearance is checked before torques: a motion that breaks a torque limit
    becomes the next round's reference, so it must be collision-free.
    """
    robot, n = problem.robot, problem.robot.n
    t, fine, spacing, _ = fine_grid(candidate.knots, candidate.T * candidate.spacing, FINE_SPACING)
    residual = problem.solvers.refiner.refine(fine, spacing, problem.limits)
    theta, w, a = split(fine, n)
    excess = _rate_excess(problem.limits, theta, w, a, spacing) if residual <= 1e-9 else None
    if excess is None or max(excess.values()) > 1.0:
        _tighten(problem, excess)
        if excess is not None and excess["position"] > 1.0 and problem.robust is not None:
            lim = problem.limits
            problem.caps.position += 2.0 * max((lim.lower - theta).max(), (theta - lim.upper).max())
        worst = "refinement" if excess is None else max(excess, key=excess.get)
        # a motion over its rate limits but inside its position limits and clear is a
        # better reference than the last one: the next round starts from its duration
        closer = excess is not None and excess["position"] <= 1.0
        if closer and problem.collision is not None:
            both = _samples_and_midpoints(theta, w, a, spacing)
            closer = problem.collision.first_collision(both, problem.ends.com) is None
        raise _Retry(f"the refined motion leaves the {worst} limit", candidate if closer else None)
    _check_clearance(problem, theta, w, a, spacing)
    effort_ratio = _check_effort(problem, theta, w, a, candidate)
    w[1:-1] = robot.project_motion(theta[1:-1], w[1:-1])
    _check_rate_between(problem, t, theta, w)
    e_theta, e_w = defects(theta, w, a, spacing[:, None])
    return MotionResult(
        t=t,
        theta=theta,
        w=w,
        a=a,
        segments=candidate.spacing.size,
        status=problem.progress.status,
        iterations=problem.progress.iterations,
        rounds=problem.progress.rounds,
        solve_time=0.0,
        model_residual=float(max((spacing[:, None] * np.abs(e_theta)).max(), np.abs(e_w).max())),
        reactionless_residual=robot.reactionless_residual(theta, w),
        effort_ratio=effort_ratio,
    )


def _check_rate_between(problem: _Problem, t, theta, w) -> None:
    """Raise unless the base turns between the fine knots within the verdict's bound
    (:data:`RATE_BETWEEN`), as the check measures it on the saved samples.

    The refinement makes R w vanish at the knots; between them the cubic leaves the null
    space by O(h²) and by what its accelerations carry across it (notes/verdict.md). The
    round is retried like one that leaves a limit; when no round passes, the best
    verified motion so far, else the search's plan (smooth at the knot spacing), is kept.

    Raises:
        _Retry: The rate between the knots exceeds the bound.
    """
    robot = problem.robot
    rate = float(interval_rates(robot, list(robot.joint_names), t, theta, w).max())
    if rate > RATE_BETWEEN:
        raise _Retry(
            f"the refined motion turns the base at {rate:.3g} rad/s between its samples, "
            f"above the verdict's {RATE_BETWEEN:g} rad/s",
            None,
        )


def _rate_excess(limits: Limits, theta, w, a, spacing) -> dict[str, float]:
    """Largest ratio to its limit of the jerk, velocity and acceleration over the samples
    (position: 1 inside the limits, 2 outside)."""
    jerk = np.abs(np.diff(a, axis=0)) / (limits.jerk * spacing[:, None])
    inside = np.all(theta >= limits.lower) and np.all(theta <= limits.upper)
    return {
        "jerk": float(jerk.max()),
        "velocity": float((np.abs(w) / limits.velocity).max()),
        "acceleration": float((np.abs(a) / limits.acceleration).max()),
        "position": 1.0 if inside else 2.0,
    }


def _tighten(problem: _Problem, excess: dict[str, float] | None) -> None:
    """Tighten the coarse rate limits by the refinement's overshoot."""
    if excess is not None:
        rates = max(excess["velocity"], excess["acceleration"], 1.0)
        problem.caps.margin = min(1.0 - (1.0 - problem.caps.margin) / rates, 0.5)
        problem.caps.jerk_keep = _tightened_jerk(problem.caps.jerk_keep, excess["jerk"])


def _tightened_jerk(keep: float, excess: float) -> float:
    """The share of the jerk limit the coarse grid keeps after a refined motion left it by
    ``excess`` (its largest jerk over the limit).

    The refinement adds a correction c to the coarse jerk, which sits at ``keep`` of the
    limit: excess ≈ keep + c. Dividing ``keep`` by the excess leaves c, so the excess
    shrinks only by keep (1 - 1/excess) a round, and a small one does not reach 1 (a
    generated servicer: 1.006, 1.003, ..., 1.0001 after 12 rounds). Where that additive
    model leaves room (``keep - 1.1 (excess - 1)`` at least half of ``keep / excess``),
    ``keep`` drops by the excess itself, 10 % to spare; a large excess (the correction
    grows with the motion's speed) divides it as before.
    """
    if excess <= 1.0:
        return keep
    scaled, additive = keep / excess, keep - 1.1 * (excess - 1.0)
    return additive if additive >= 0.5 * scaled else scaled


def _check_effort(problem: _Problem, theta, w, a, candidate) -> float:
    """Largest |τ|/τ_max over the samples; the joints above :data:`EFFORT_BAND` get torque
    rows from now on, and above 1 the round is retried (with tighter caps if they had rows).
    """
    ratios = _effort_ratios(problem, theta, w, a)
    over, ratio = _loaded(ratios), float(ratios.max())
    if ratio > 1.0:
        if over <= problem.caps.loaded:
            problem.caps.torque_keep *= max(0.9, min(0.99, 1.0 / ratio))
        problem.caps.loaded |= over
        raise _Retry(f"a joint torque exceeds its effort limit ({ratio:.4g} of it)", candidate)
    problem.caps.loaded |= over
    return ratio


def _effort_ratios(problem: _Problem, theta, w, a) -> np.ndarray:
    """Largest |τ_i|/τ_max,i over the samples (n,); zeros without effort limits."""
    if not np.isfinite(problem.effort).any():
        return np.zeros(problem.robot.n)
    tau = affine_torques(problem.solvers.dynamics, problem.ends.com, theta, w, a)
    return (np.abs(tau) / problem.effort).max(axis=0)


def _loaded(ratios: np.ndarray) -> set[int]:
    """The joints above :data:`EFFORT_BAND` of their limit."""
    return {int(i) for i in np.flatnonzero(ratios > EFFORT_BAND)}


def _check_clearance(problem: _Problem, theta, w, a, spacing) -> None:
    """Raise _Retry if a sample or a sample midpoint comes closer than the margin."""
    if problem.collision is None:
        return
    both = _samples_and_midpoints(theta, w, a, spacing)
    hit = problem.collision.first_collision(both, problem.ends.com)
    if hit is not None:
        worst = problem.collision.clearance(both[hit], problem.ends.com)
        reason = f"clearance {worst.distance:.4g} m ({' / '.join(worst.pair)}) below the margin"
        # Linearised at a colliding motion the rows may not reach a free one: the next
        # round starts from this round's reference (free unless the guess was not). A
        # miss with rows means the linearisation (or the fine samples between the rows)
        # lost more than the safety, or a pair outside the band came near: add the
        # deficit to the safety and double the band.
        if problem.clearance.rows:
            problem.clearance.safety += max(problem.collision.margin - worst.distance, 0.0)
            problem.clearance.band *= 2.0
        problem.clearance.rows = True
        raise _Retry(reason, None)


def _samples_and_midpoints(theta, w, a, spacing) -> np.ndarray:
    """The samples and the knot model's positions halfway between them (2K+1, n) [rad]."""
    h = spacing[:, None]
    mid = theta[:-1] + h / 2 * w[:-1] + h * h / 8 * a[:-1] + h * h / 48 * (a[1:] - a[:-1])
    both = np.empty((2 * len(theta) - 1, theta.shape[1]))
    both[0::2], both[1::2] = theta, mid
    return both
