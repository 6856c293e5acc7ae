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

import numpy as np

from .capture import CaptureState
from .errors import InputError, PlanningFailed, SteeringFailed
from .extend import Edge, Extender, KnotState
from .limits import Limits
from .robot import SpaceRobot
from .trajectory import Trajectory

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


def plan(
    robot: SpaceRobot,
    start: np.ndarray,
    capture: CaptureState,
    limits: Limits,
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
        progress: Called as ``progress(nodes, best_distance, elapsed)`` after
            every extension.
        meta: Metadata stored in the trajectory (scenario, settings, ...).

    Returns:
        The plan.

    Raises:
        PlanningFailed: Time or node budget exhausted, or (with ``goal_bias`` 1)
            the biased descent stalled everywhere; with the best distance.
    """
    settings.validate()
    t0 = time.perf_counter()
    # Steering stops at the budget too: time_limit bounds the whole search.
    deadline = t0 + settings.time_limit
    start = np.asarray(start, float)
    rng = np.random.default_rng(settings.seed)
    extender = Extender(
        robot,
        limits,
        h=settings.h,
        steps=settings.edge_steps,
        gain=settings.gain,
        lookahead=settings.lookahead,
    )
    com = capture.com
    valid = None if collision is None else (lambda thetas: collision.first_collision(thetas, com))
    # Reverse time: the velocity flips sign, the acceleration does not.
    root = KnotState(capture.theta.copy(), -capture.theta_dot, np.zeros(robot.n))
    tree = _Tree(root)
    lo = np.maximum(
        np.minimum(start, capture.theta) - settings.sample_margin,
        np.where(np.isfinite(limits.lower), limits.lower, -np.inf),
    )
    hi = np.minimum(
        np.maximum(start, capture.theta) + settings.sample_margin,
        np.where(np.isfinite(limits.upper), limits.upper, np.inf),
    )

    def dist(theta):
        return float(np.abs(theta - start).max())

    best = dist(root.theta)
    iterations = rejected = infeasible = steer_attempts = 0
    steered: set[int] = set()
    finish = None  # (node, steer result or None)

    def try_steer(node: int):
        nonlocal steer_attempts
        steered.add(node)
        state = tree.states[node]
        if np.linalg.norm(state.theta - start) > settings.connect_radius:
            return None
        steer_attempts += 1
        return _steer_to_start(robot, limits, state, start, settings, collision, com, deadline)

    while finish is None:
        elapsed = time.perf_counter() - t0
        if elapsed > settings.time_limit or tree.size >= settings.max_nodes:
            reason = "time limit" if elapsed > settings.time_limit else "node limit"
            raise PlanningFailed(best, tree.size, elapsed, reason)
        iterations += 1
        to_goal = rng.random() < settings.goal_bias
        target = start if to_goal else rng.uniform(lo, hi)
        node = tree.nearest(target, skip_blocked=to_goal)
        if node is None:
            # Every node's biased descent has stalled: steer from the closest ones.
            order = np.argsort(np.abs(tree.theta[: tree.size] - start).max(axis=1))
            for candidate in order[:5]:
                if int(candidate) in steered:
                    continue
                result = try_steer(int(candidate))
                if result is not None:
                    finish = (int(candidate), result)
                    break
            if finish is not None:
                break
            if settings.goal_bias >= 1.0:
                raise PlanningFailed(
                    best, tree.size, time.perf_counter() - t0, "goal-biased descent stalled"
                )
            continue
        source = tree.states[node]
        edge = extender.extend(source, target, valid=valid)
        if to_goal:
            # The goal-directed extension is deterministic: from this node it
            # would only be repeated. The descent continues from the new node.
            tree.blocked[node] = True
        if edge.stopped == "collision":
            rejected += 1
        elif edge.stopped == "infeasible":
            infeasible += 1
        if len(edge) == 0:
            continue
        new = tree.add(edge.last(), node, edge)
        d_new = dist(edge.theta[-1])
        # Progress in the metric the QP descends (Euclidean, eq. 7-8); the
        # max-norm can grow while the Euclidean distance shrinks.
        progress_made = np.linalg.norm(source.theta - start) - np.linalg.norm(
            edge.theta[-1] - start
        )
        # Stalled: no progress although nearly at rest. (A moving node may first
        # have to brake and turn: no progress then is not a stall.)
        if to_goal and progress_made < _MIN_PROGRESS and np.abs(edge.w[-1]).max() < _REST_SPEED:
            tree.blocked[new] = True
        if d_new < best:
            best = d_new
        if progress is not None:
            progress(tree.size, best, time.perf_counter() - t0)
        if not settings.exact_start:
            if d_new <= settings.goal_tolerance:
                result = _steer_to_start(
                    robot,
                    limits,
                    edge.last(),
                    start,
                    settings,
                    collision,
                    com,
                    deadline,
                    radius=settings.goal_tolerance,
                )
                if result is not None:
                    finish = (new, result)
            continue
        if tree.blocked[new] and new not in steered:
            result = try_steer(new)
            if result is not None:
                finish = (new, result)

    node, steer_result = finish
    elapsed = time.perf_counter() - t0
    trajectory = _assemble(robot, tree, node, steer_result, settings.h, com, capture, start, limits)
    trajectory.meta.update(meta or {})
    trajectory.meta["planning_time"] = elapsed
    return PlanResult(
        trajectory=trajectory,
        nodes=tree.size,
        iterations=iterations,
        rejected=rejected,
        infeasible=infeasible,
        steer_attempts=steer_attempts,
        elapsed=elapsed,
        best_distance=min(best, dist(trajectory.q[0])),
        start_error=dist(trajectory.q[0]),
        steer=_steer_summary(steer_result),
    )


def _steer_to_start(robot, limits, state, start, settings, collision, com, deadline, radius=0.0):
    """Steering to rest at the start (within ``radius`` [rad, max-norm]) before the
    ``deadline`` (a perf_counter value [s]); None on failure."""
    from .steer import steer  # CasADi is only needed once a node is close

    try:
        return steer(
            robot,
            limits,
            state,
            start,
            h=settings.h,
            collision=collision,
            com=com,
            target_radius=radius,
            deadline=deadline,
        )
    except SteeringFailed:
        return None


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
