"""Connecting a tree node to the start: exact steering, or the repair of its motion.

A :class:`Connector` turns a node of the search tree into a :class:`Connection`:
the exact steering motion from rest at the start to the node's state
(:func:`~reactionless_pin.steer.steer`), or, when that motion collides or misses the
tolerance only by its refinement (``SteeringInexact``) and the collision model gives
distances, the whole-motion optimization of that motion
followed by the tree path (:func:`~reactionless_pin.optimize.optimize_motion`,
linearised clearance and torque rows): the repaired motion is then the whole plan.
Each attempt is capped in wall time (``steer_time_limit``, multiplied by
:data:`CAP_GROWTH` after an attempt that reached it), so that one hard solve cannot
eat the budget. The stage's inputs are one :class:`PlanningProblem`; its reports
(:class:`SteerReport`, :class:`OptimizationReport`) are typed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from .capture import CaptureState
from .errors import SteeringFailed
from .knots import Boundary, Motion
from .limits import Limits
from .protocols import ClearanceModel, CollisionCheck
from .record import PlanRecord
from .robot import SpaceRobot
from .settings import PlannerSettings
from .trajectory import Trajectory
from .tree import Tree

if TYPE_CHECKING:
    from .optimize import MotionResult, MotionSolvers
    from .steer import SteeringSolvers, SteerResult

#: Factor on the wall-time cap of a connection attempt after an attempt that reached it.
CAP_GROWTH = 2.0


@dataclass(frozen=True)
class PlanningProblem:
    """What every planning stage plans for: the robot, its boundary states and limits.

    Attributes:
        robot: The robot.
        start: Start configuration (n,) [rad]; the robot is at rest there.
        capture: The capture state (configuration, velocity, system COM).
        limits: Joint limits.
        collision: The collision model (a :class:`~reactionless_pin.protocols.
            CollisionCheck`; a :class:`~reactionless_pin.protocols.ClearanceModel`
            lets the optimization keep clearance too), or None: no collision checks.
    """

    robot: SpaceRobot
    start: np.ndarray
    capture: CaptureState
    limits: Limits
    collision: CollisionCheck | None = None

    def validity(self) -> Callable[[np.ndarray], int | None] | None:
        """The check of positions (k, n) [rad] → index of the first invalid one or None,
        at the capture state's COM; None without a collision model."""
        collision, com = self.collision, self.capture.com
        if collision is None:
            return None
        return lambda thetas: collision.first_collision(thetas, com)

    def gives_distances(self) -> bool:
        """Whether the collision model gives the distances the optimization linearises."""
        return isinstance(self.collision, ClearanceModel)

    def boundary(self) -> Boundary:
        """Rest at the start, the capture state at the end."""
        c = self.capture
        return Boundary(self.start, c.theta, c.theta_dot, c.com)

    def record(self, knot_spacing: float) -> PlanRecord:
        """The record of a plan of this problem with knots ``knot_spacing`` [s] apart."""
        capture = self.capture
        return PlanRecord.for_plan(
            start=self.start,
            capture=capture,
            com=capture.com,
            limits=self.limits,
            knot_spacing=knot_spacing,
        )


class SolverCache:
    """The planning NLPs of one robot, built once and shared by the stages.

    Attributes:
        steering: Steering's solvers (built at once: the search's scores need their
            symbolic model).
    """

    def __init__(self, robot: SpaceRobot):
        from . import steer  # CasADi: loaded only when a plan is made

        self.robot = robot
        self.steering: SteeringSolvers = steer.SteeringSolvers(robot)
        self._motion: MotionSolvers | None = None

    def motion(self) -> MotionSolvers:
        """The whole-motion optimization's solvers, built at the first call."""
        if self._motion is None:
            from . import optimize  # CasADi

            self._motion = optimize.MotionSolvers(self.robot, self.steering.symbolic)
        return self._motion


@dataclass(frozen=True)
class SteerReport:
    """What the successful steering solve did.

    Attributes:
        knots: Knots of its motion.
        duration: Its duration [s].
        residual: Distance of its end to the target [rad].
        model_residual: Largest defect of the knot model.
        reactionless_residual: Largest relative |R w| over its knots.
        status: IPOPT's status.
        iterations: IPOPT iterations.
        solve_time: Wall time [s], solver construction excluded.
    """

    knots: int
    duration: float
    residual: float
    model_residual: float
    reactionless_residual: float
    status: str
    iterations: int
    solve_time: float

    @classmethod
    def of(cls, result: SteerResult) -> SteerReport:
        """The report of a steering result."""
        return cls(
            knots=int(result.theta.shape[0]),
            duration=float(result.duration),
            residual=float(result.residual),
            model_residual=float(result.model_residual),
            reactionless_residual=float(result.reactionless_residual),
            status=result.status,
            iterations=int(result.iterations),
            solve_time=float(result.solve_time),
        )

    def to_dict(self) -> dict:
        """JSON-serialisable fields."""
        return asdict(self)


class OptimizationStatus(str, Enum):
    """What the whole-motion optimization did with the search's plan."""

    #: Its motion replaced the plan (shorter, or the plan broke an effort limit).
    OPTIMIZED = "optimized"
    #: The plan was shorter and within every limit: it stays.
    KEPT = "kept"
    #: No verified motion (the plan stays, unless it breaks an effort limit).
    FAILED = "failed"
    #: Not run: the collision model gives no distances.
    SKIPPED = "skipped"


@dataclass(frozen=True)
class OptimizationReport:
    """What the whole-motion optimization did.

    Attributes:
        status: Its outcome.
        search_duration: Duration of the motion it started from [s] (the search's
            plan, or the colliding steering motion and tree path of a repair).
        search_effort_ratio: Largest |τ|/τ_max of that motion (0 without effort limits).
        time: Wall time [s].
        duration: Duration of its motion [s] (None if it has none).
        rounds: Linearise-and-solve rounds (None if none finished).
        iterations: IPOPT iterations over the rounds (None if none finished).
        reason: Why it failed or was skipped (None otherwise).
        repaired: Whether it connected the search (the repair of a colliding steering
            motion) rather than shortened a plan.
        robust: The robust stage's report (``RobustReport.to_dict()``), None without one.
    """

    status: OptimizationStatus
    search_duration: float
    search_effort_ratio: float
    time: float
    duration: float | None = None
    rounds: int | None = None
    iterations: int | None = None
    reason: str | None = None
    repaired: bool = False
    robust: dict | None = None

    @property
    def unflyable(self) -> bool:
        """Whether the search's plan breaks an effort limit and the optimization failed."""
        return self.status is OptimizationStatus.FAILED and self.search_effort_ratio > 1.0

    def to_dict(self) -> dict:
        """The fields that are set, as JSON values (``status`` its name, a repair as
        ``connection: "repaired"``)."""
        out = {k: v for k, v in asdict(self).items() if v is not None and k != "repaired"}
        out["status"] = self.status.value
        if self.repaired:
            out["connection"] = "repaired"
        return out


class ConnectionKind(Enum):
    """How the search reached the start."""

    #: Exact steering from rest at the start to the node; the tree path follows.
    STEERED = "steered"
    #: The whole-motion optimization of a colliding steering motion: the whole plan.
    REPAIRED = "repaired"


@dataclass(frozen=True)
class Connection:
    """A connection of a tree node to the start.

    Attributes:
        node: The tree node.
        kind: Steered or repaired.
        motion: The steering motion (STEERED: rest at the start to the node), or the
            repaired motion (REPAIRED: rest at the start to the capture state).
        report: The optimization's report of a repair (None when steered).
    """

    node: int
    kind: ConnectionKind
    motion: SteerResult | MotionResult
    report: OptimizationReport | None = None


def search_trajectory(
    problem: PlanningProblem, tree: Tree, node: int, steering: SteerResult | None, h: float
) -> Trajectory:
    """Forward-time plan: the steering motion (rest at the start first), then the tree
    path from ``node`` to the root (the capture state) reversed; knots ``h`` [s] apart.
    ``steering`` None: the tree path alone (it starts at rest near the start)."""
    path = Motion.uniform(h, *tree.path_knots(node)).reversed()
    motion = path if steering is None else steering.motion.then(path)
    return Trajectory.from_motion(problem.robot, motion, problem.capture.com, problem.record(h))


def motion_trajectory(problem: PlanningProblem, motion: MotionResult, record: PlanRecord):
    """The trajectory of an optimized motion, its largest knot spacing in the record."""
    record = replace(record, knot_spacing=float(np.max(np.diff(motion.t))))
    return Trajectory.from_motion(problem.robot, motion.motion, problem.capture.com, record)


class Connector:
    """Connects tree nodes to the start, each attempt within its wall-time cap.

    Args:
        problem: The planning problem.
        settings: The planner's settings (knot spacing, caps, optimizer).
        solvers: The robot's solvers.
        deadline: :func:`time.perf_counter` value [s] of the planning budget's end.

    Attributes:
        repairs: Repairs attempted (colliding steering motions optimized).
    """

    def __init__(
        self,
        problem: PlanningProblem,
        settings: PlannerSettings,
        solvers: SolverCache,
        deadline: float,
    ):
        self.problem, self.settings, self.solvers = problem, settings, solvers
        self.deadline = deadline
        self.valid = problem.validity()
        self.cap = settings.steer_time_limit  # [s], grows when reached
        # a colliding exact steering motion is repaired (clearance rows) rather than
        # steered again on longer horizons, which mostly collide too
        self.repairable = settings.optimize and problem.gives_distances()
        self.repairs = 0

    def connect(self, tree: Tree, node: int, radius: float) -> Connection | None:
        """Steer ``node`` to rest at the start (within ``radius`` [rad, max-norm]) before
        the deadline; a colliding exact motion is repaired. None: no connection."""
        from . import steer

        p = self.problem
        deadline = self._attempt_deadline()
        try:
            result = steer.steer(
                p.robot,
                p.limits,
                tree.states[node],
                p.start,
                settings=self.settings.for_steer(radius, self.repairable and radius == 0.0),
                collision=self.valid,
                deadline=deadline,
                solvers=self.solvers.steering,
            )
        except steer.SteeringRepairable as exc:
            if radius == 0.0 and self.repairable:
                return self.repair(tree, node, exc.motion)
            return None
        except SteeringFailed as exc:
            self._grow_cap(exc.deadline, deadline)
            return None
        return Connection(node, ConnectionKind.STEERED, result)

    def repair(self, tree: Tree, node: int, motion: SteerResult) -> Connection | None:
        """The whole-motion optimization (clearance and torque rows) from a colliding or
        inexact steering motion followed by the tree path, within the cap. None: it
        failed."""
        from . import optimize  # CasADi

        p, solvers = self.problem, self.solvers.motion()
        self.repairs += 1
        t0 = time.perf_counter()
        guess = search_trajectory(p, tree, node, motion, self.settings.h)
        deadline = self._attempt_deadline()
        try:
            result = optimize.optimize_motion(
                p.robot,
                p.limits,
                p.boundary(),
                initial=guess.motion(),
                effort=p.limits.effort,
                collision=p.collision,
                settings=self.settings.optimizer,
                solvers=solvers,
                deadline=deadline,
            )
        except optimize.OptimizationFailed as exc:
            self._grow_cap(exc.deadline, deadline)
            return None
        report = OptimizationReport(
            status=OptimizationStatus.OPTIMIZED,
            search_duration=float(guess.t[-1]),
            search_effort_ratio=guess.effort_ratio(p.robot, p.limits) or 0.0,
            time=time.perf_counter() - t0,
            duration=result.duration,
            rounds=result.rounds,
            iterations=result.iterations,
            repaired=True,
            robust=None if result.robust is None else result.robust.to_dict(),
        )
        return Connection(node, ConnectionKind.REPAIRED, result, report)

    def _attempt_deadline(self) -> float:
        """The end of an attempt starting now: its cap, or the budget's end if sooner."""
        return min(self.deadline, time.perf_counter() + self.cap)

    def _grow_cap(self, stopped_by_deadline: bool, deadline: float) -> None:
        """After an attempt cut short by its cap (not by the budget): a longer cap."""
        if stopped_by_deadline and deadline < self.deadline:
            self.cap *= CAP_GROWTH
