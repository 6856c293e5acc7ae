"""Algorithm 1: a reverse-time, goal-biased RRT of reactionless edges.

The tree is rooted at the capture state and grown backward in time toward the
start configuration. A fraction ``goal_bias`` of the extensions targets the
start (eq. 8 with θ_desired = θ_start, the paper's bias); the others target a
uniformly random configuration. Nodes are chosen by Euclidean joint distance,
vectorised over the tree. Every knot of every edge passes the collision check.

Because null-space descent alone stalls at some distance from the start (the
reactionless constraint is non-holonomic), the planner finishes with the
optimisation-based steering of :mod:`reactionless_pin.steer`: from promising
nodes it solves for a reactionless motion that reaches the start *exactly*, at
rest. With ``exact_start=False`` the paper's behaviour is kept instead: the
plan starts at rest anywhere within ``goal_tolerance`` of the start.

The returned trajectory runs in forward time: rest at t = 0, capture at the end.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .capture import CaptureState
from .errors import InputError, PlanningFailed, SteeringFailed
from .extend import Edge, Extender, ExtendSettings, KnotState
from .limits import Limits
from .robot import SpaceRobot
from .trajectory import Trajectory

if TYPE_CHECKING:
    from .steer import SteeringSolvers, SteerResult

#: Progress a goal-directed extension must make [rad] to count as progress.
_MIN_PROGRESS = 1e-5
#: Speed [rad/s] under which a node that makes no progress counts as stalled.
_REST_SPEED = 1e-3


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of :func:`plan`.

    Attributes:
        seed: Seed of the random sampler (same seed → same trajectory, bit for bit).
        goal_bias: Fraction of extensions that target the start, in (0, 1].
        goal_tolerance: Distance [rad, max-norm] at which a node counts as
            arrived when ``exact_start`` is False.
        time_limit: Planning time budget [s], wall clock. It bounds the whole
            search, steering included: IPOPT stops at its next iteration once it
            is spent (a plan found before it does not depend on it).
        max_nodes: Node budget.
        exact_start: Steer to the start exactly (default) instead of stopping
            within ``goal_tolerance``.
        h: Knot spacing [s] (≤ 0.01 so that the knots are the file's samples).
        edge_steps: Knots per edge.
        gain: λ of eq. (8) [1/s].
        lookahead: Horizon of the extend tracking cost [s].
        connect_radius: Largest distance [rad, 2-norm] from which steering to
            the start is attempted.
        sample_margin: Random targets are drawn uniformly from the box spanned by
            the start and capture configurations, grown by this much [rad] on
            every side and clipped to the joint limits.
    """

    seed: int = 0
    goal_bias: float = 1.0
    goal_tolerance: float = 0.01
    time_limit: float = 60.0
    max_nodes: int = 200_000
    exact_start: bool = True
    h: float = 0.01
    edge_steps: int = 10
    gain: float = 1.0
    lookahead: float = 0.25
    connect_radius: float = 1.0
    sample_margin: float = 0.5

    def validate(self) -> None:
        """Raise :class:`InputError` for settings out of range."""
        if not 0.0 < self.goal_bias <= 1.0:
            raise InputError(f"planner.goal_bias must be in (0, 1], got {self.goal_bias}")
        if not self.goal_tolerance > 0.0:
            raise InputError(f"planner.goal_tolerance must be > 0 rad, got {self.goal_tolerance}")
        if not self.time_limit > 0.0:
            raise InputError(f"planner.time_limit must be > 0 s, got {self.time_limit}")
        if not 0.0 < self.h <= 0.01:
            raise InputError(f"knot spacing h must be in (0, 0.01] s, got {self.h}")


@dataclass
class PlanResult:
    """What :func:`plan` returns.

    Attributes:
        trajectory: The trajectory, forward in time.
        nodes: Tree nodes (the root included).
        iterations: Extensions attempted.
        rejected: Extensions cut short by a collision.
        infeasible: Extensions stopped because no admissible acceleration existed.
        steer_attempts: Steering solves attempted.
        elapsed: Planning time [s].
        best_distance: Closest the tree came to the start [rad, max-norm].
        start_error: Distance of the trajectory's first sample to the start [rad, max-norm].
        steer: Summary of the successful steering solve, if any.
    """

    trajectory: Trajectory
    nodes: int
    iterations: int
    rejected: int
    infeasible: int
    steer_attempts: int
    elapsed: float
    best_distance: float
    start_error: float
    steer: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-serialisable statistics (no arrays)."""
        out = asdict(self)
        out.pop("trajectory")
        return out


class _Tree:
    """Nodes with their incoming edges; positions kept in one array for nearest queries."""

    def __init__(self, root: KnotState, capacity: int = 1024):
        self.n = root.theta.size
        self.theta = np.empty((capacity, self.n))
        self.size = 0
        self.states: list[KnotState] = []
        self.parent: list[int] = []
        self.edges: list[Edge | None] = []
        self.blocked: list[bool] = []
        self.add(root, -1, None)

    def add(self, state: KnotState, parent: int, edge: Edge | None) -> int:
        if self.size == self.theta.shape[0]:
            self.theta = np.concatenate([self.theta, np.empty_like(self.theta)])
        self.theta[self.size] = state.theta
        self.states.append(state)
        self.parent.append(parent)
        self.edges.append(edge)
        self.blocked.append(False)
        self.size += 1
        return self.size - 1

    def nearest(self, target: np.ndarray, skip_blocked: bool) -> int | None:
        d = np.sum((self.theta[: self.size] - target) ** 2, axis=1)
        if skip_blocked:
            d[np.array(self.blocked)] = np.inf
            if not np.isfinite(d).any():
                return None
        return int(np.argmin(d))

    def path_knots(self, node: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Knots from the root to ``node`` in the tree's (reverse) time."""
        chain = []
        while node >= 0:
            chain.append(node)
            node = self.parent[node]
        chain.reverse()
        root = self.states[chain[0]]
        thetas, ws, accs = [root.theta[None]], [root.w[None]], [root.a[None]]
        for i in chain[1:]:
            edge = self.edges[i]
            thetas.append(edge.theta)
            ws.append(edge.w)
            accs.append(edge.a)
        return np.vstack(thetas), np.vstack(ws), np.vstack(accs)


class _Search:
    """The reverse-time search of one plan: the tree, its counters, the random stream.

    Each :meth:`iterate` chooses a target, extends the tree toward it and decides
    whether to connect the new node to the start; :meth:`run` iterates until a
    connection is found (:attr:`connection`) and raises :class:`PlanningFailed`
    when a budget is spent or the search stalled.
    """

    def __init__(self, robot, start, capture, limits, settings: PlannerSettings, collision):
        self.t0 = time.perf_counter()
        # Steering stops at the budget too: time_limit bounds the whole search.
        self.deadline = self.t0 + settings.time_limit
        self.robot, self.limits, self.settings = robot, limits, settings
        self.start = start
        self.rng = np.random.default_rng(settings.seed)
        self.extender = Extender(
            robot,
            limits,
            settings=ExtendSettings(
                h=settings.h,
                steps=settings.edge_steps,
                gain=settings.gain,
                lookahead=settings.lookahead,
            ),
        )
        com = capture.com
        self.valid = (
            None if collision is None else (lambda thetas: collision.first_collision(thetas, com))
        )
        # Reverse time: the velocity flips sign, the acceleration does not.
        root = KnotState(capture.theta.copy(), -capture.theta_dot, np.zeros(robot.n))
        self.tree = _Tree(root)
        self.box = _sample_box(start, capture.theta, limits, settings.sample_margin)
        self.best = self.distance(root.theta)
        self.iterations = self.rejected = self.infeasible = self.steer_attempts = 0
        self.steered: set[int] = set()
        self.solvers: SteeringSolvers | None = None  # built at the first steering attempt
        #: (node, steering result) once the tree is connected to the start.
        self.connection: tuple[int, SteerResult] | None = None

    def distance(self, theta: np.ndarray) -> float:
        """Distance to the start [rad, max-norm]."""
        return float(np.abs(theta - self.start).max())

    def elapsed(self) -> float:
        """Time since the search started [s]."""
        return time.perf_counter() - self.t0

    def run(self, progress) -> tuple[int, SteerResult]:
        """Iterate until connected; the (node, steering result) of the connection."""
        while self.connection is None:
            self.check_budget()
            self.iterate(progress)
        return self.connection

    def check_budget(self) -> None:
        """Raise PlanningFailed once the time or node budget is spent."""
        elapsed = self.elapsed()
        if elapsed > self.settings.time_limit:
            raise self.failed("time limit", elapsed)
        if self.tree.size >= self.settings.max_nodes:
            raise self.failed("node limit", elapsed)

    def failed(self, reason: str, elapsed: float) -> PlanningFailed:
        """The error of a search that stops unconnected, with the best distance reached."""
        return PlanningFailed(self.best, self.tree.size, elapsed, reason)

    def iterate(self, progress) -> None:
        """One extension toward a chosen target, then maybe a connection attempt."""
        self.iterations += 1
        to_goal, target = self.choose_target()
        node = self.tree.nearest(target, skip_blocked=to_goal)
        if node is None:
            self.connect_stalled()
            return
        new = self.extend(node, target, to_goal)
        if new is None:
            return
        if progress is not None:
            progress(self.tree.size, self.best, self.elapsed())
        self.decide_connection(new)

    def choose_target(self) -> tuple[bool, np.ndarray]:
        """(toward the start?, target [rad]): the start with probability goal_bias,
        else a uniform sample of the box."""
        to_goal = self.rng.random() < self.settings.goal_bias
        return to_goal, self.start if to_goal else self.rng.uniform(*self.box)

    def extend(self, node: int, target: np.ndarray, to_goal: bool) -> int | None:
        """Extend ``node`` toward ``target``; the new node, or None if the edge is empty."""
        source = self.tree.states[node]
        edge = self.extender.extend(source, target, valid=self.valid)
        if to_goal:
            # The goal-directed extension is deterministic: from this node it
            # would only be repeated. The descent continues from the new node.
            self.tree.blocked[node] = True
        if edge.stopped == "collision":
            self.rejected += 1
        elif edge.stopped == "infeasible":
            self.infeasible += 1
        if len(edge) == 0:
            return None
        new = self.tree.add(edge.last(), node, edge)
        # Progress in the metric the QP descends (Euclidean, eq. 7-8); the
        # max-norm can grow while the Euclidean distance shrinks.
        progress_made = np.linalg.norm(source.theta - self.start) - np.linalg.norm(
            edge.theta[-1] - self.start
        )
        # Stalled: no progress although nearly at rest. (A moving node may first
        # have to brake and turn: no progress then is not a stall.)
        if to_goal and progress_made < _MIN_PROGRESS and np.abs(edge.w[-1]).max() < _REST_SPEED:
            self.tree.blocked[new] = True
        self.best = min(self.best, self.distance(edge.theta[-1]))
        return new

    def decide_connection(self, new: int) -> None:
        """Connect a new node: within goal_tolerance (``exact_start`` False), or once its
        goal-directed descent has stalled (exactly, within connect_radius)."""
        if not self.settings.exact_start:
            if self.distance(self.tree.theta[new]) <= self.settings.goal_tolerance:
                self.connect(new, radius=self.settings.goal_tolerance)
        elif self.tree.blocked[new] and new not in self.steered:
            self.connect_exactly(new)

    def connect_stalled(self) -> None:
        """Every node's biased descent has stalled: steer from the closest ones."""
        order = np.argsort(np.abs(self.tree.theta[: self.tree.size] - self.start).max(axis=1))
        for candidate in order[:5]:
            if int(candidate) not in self.steered:
                self.connect_exactly(int(candidate))
                if self.connection is not None:
                    return
        if self.settings.goal_bias >= 1.0:
            raise self.failed("goal-biased descent stalled", self.elapsed())

    def connect_exactly(self, node: int) -> None:
        """Steer ``node`` to rest exactly at the start if it is within connect_radius."""
        self.steered.add(node)
        theta = self.tree.states[node].theta
        if np.linalg.norm(theta - self.start) > self.settings.connect_radius:
            return
        self.steer_attempts += 1
        self.connect(node, radius=0.0)

    def connect(self, node: int, radius: float) -> None:
        """Steer ``node`` to rest at the start (within ``radius`` [rad, max-norm]) before
        the deadline; on success the search is connected."""
        from . import steer  # CasADi is only needed once a node is close

        if self.solvers is None:
            self.solvers = steer.SteeringSolvers(self.robot)
        try:
            result = steer.steer(
                self.robot,
                self.limits,
                self.tree.states[node],
                self.start,
                settings=steer.SteerSettings(h=self.settings.h, target_radius=radius),
                collision=self.valid,
                deadline=self.deadline,
                solvers=self.solvers,
            )
        except SteeringFailed:
            return
        self.connection = (node, result)


def plan(
    robot: SpaceRobot,
    start: np.ndarray,
    capture: CaptureState,
    limits: Limits,
    *,
    settings: PlannerSettings = PlannerSettings(),
    collision=None,
    progress: Callable[[int, float, float], None] | None = None,
    meta: dict | None = None,
) -> PlanResult:
    """Plan a reactionless trajectory from rest at ``start`` to the capture state.

    Args:
        robot: The robot.
        start: Start configuration (n,) [rad]; the robot is at rest there.
        capture: The capture state (see :func:`reactionless_pin.capture.solve_capture`).
        limits: Joint limits.
        settings: Planner settings.
        collision: Optional collision model with ``first_collision(thetas, com)``
            (index of the first invalid knot or None); every knot is checked.
        progress: Called as ``progress(nodes, best_distance [rad], elapsed [s])``
            after every extension that adds a node.
        meta: Metadata stored in the trajectory (scenario, settings, ...).

    Returns:
        The plan.

    Raises:
        InputError: Settings out of range.
        PlanningFailed: Time or node budget exhausted, or (with ``goal_bias`` 1)
            the biased descent stalled everywhere; with the best distance.
    """
    settings.validate()
    start = np.asarray(start, float)
    search = _Search(robot, start, capture, limits, settings, collision)
    node, steer_result = search.run(progress)
    elapsed = search.elapsed()
    trajectory = _assemble(
        robot, search.tree, node, steer_result, settings.h, capture.com, capture, start, limits
    )
    trajectory.meta.update(meta or {})
    trajectory.meta["planning_time"] = elapsed
    start_error = search.distance(trajectory.q[0])
    return PlanResult(
        trajectory=trajectory,
        nodes=search.tree.size,
        iterations=search.iterations,
        rejected=search.rejected,
        infeasible=search.infeasible,
        steer_attempts=search.steer_attempts,
        elapsed=elapsed,
        best_distance=min(search.best, start_error),
        start_error=start_error,
        steer=_steer_summary(steer_result),
    )


def _sample_box(start, capture_theta, limits: Limits, margin: float):
    """(lo, hi) [rad] of the random targets: the box spanned by the start and capture
    configurations, grown by ``margin`` on every side and clipped to the joint limits."""
    lo = np.maximum(
        np.minimum(start, capture_theta) - margin,
        np.where(np.isfinite(limits.lower), limits.lower, -np.inf),
    )
    hi = np.minimum(
        np.maximum(start, capture_theta) + margin,
        np.where(np.isfinite(limits.upper), limits.upper, np.inf),
    )
    return lo, hi


def _steer_summary(result) -> dict:
    if result is None:
        return {}
    return {
        "knots": int(result.theta.shape[0]),
        "duration": float(result.duration),
        "residual": float(result.residual),
        "model_residual": float(result.model_residual),
        "reactionless_residual": float(result.reactionless_residual),
        "status": result.status,
        "iterations": int(result.iterations),
        "solve_time": float(result.solve_time),
    }


def _assemble(robot, tree, node, steer_result, h, com, capture, start, limits) -> Trajectory:
    """Forward-time knots: steering segment (rest first), then the tree path reversed."""
    theta, w, a = tree.path_knots(node)
    theta, w, a = theta[::-1], -w[::-1], a[::-1]
    if steer_result is not None:
        # The steering segment ends at the node's state: drop the duplicate knot.
        theta = np.vstack([steer_result.theta[:-1], theta])
        w = np.vstack([steer_result.w[:-1], w])
        a = np.vstack([steer_result.a[:-1], a])
    t = h * np.arange(theta.shape[0])
    meta = {
        "start": start.tolist(),
        "capture": {"theta": capture.theta.tolist(), "theta_dot": capture.theta_dot.tolist()},
        "com": com.tolist(),
        "limits": {
            "acceleration": limits.acceleration.tolist(),
            "jerk": limits.jerk.tolist(),
            "velocity": limits.velocity.tolist(),
        },
        "knot_spacing": h,
    }
    return Trajectory.from_knots(robot, t, theta, w, a, com, meta)
