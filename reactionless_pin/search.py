"""The search stage: grow the reverse-time tree until a node connects to the start.

:class:`Search` chooses a target (the start with probability :class:`GoalBias`'s
share, else a uniform sample of the box around the start and capture
configurations), extends the nearest node toward it with the extend step
(:class:`~reactionless_pin.extend.Extender`), and asks the
:class:`~reactionless_pin.connect.Connector` to connect the node
:class:`SteeringSchedule` chooses. It stops with a
:class:`~reactionless_pin.connect.Connection`, or raises
:class:`~reactionless_pin.errors.PlanningFailed` when a budget is spent, no node
admits a step, or (``goal_bias`` 1) every descent stalled. The algorithm is
described in :mod:`reactionless_pin.planner`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .capture import CaptureState
from .connect import Connection, Connector, PlanningProblem, search_trajectory
from .errors import PlanningFailed
from .extend import COLLISION, INFEASIBLE, Edge, Extender, KnotState
from .limits import Limits
from .robot import SpaceRobot
from .settings import PlannerSettings
from .trajectory import Trajectory
from .tree import Tree

#: Progress a goal-directed extension must make [rad] to count as progress.
_MIN_PROGRESS = 1e-5
#: Speed [rad/s] under which a node that makes no progress counts as stalled.
_REST_SPEED = 1e-3
#: Factor on the share of goal-directed extensions per one that does not improve
#: the best connection score, and the smallest share.
BIAS_DECAY = 0.8
MIN_BIAS = 0.05
#: Weight of the allowed (null-space) part of the displacement in the connection score.
ALLOWED_WEIGHT = 0.1
#: Factor on the loop radius of a forbidden direction that no Lie bracket at the
#: start reaches (far beyond any connect_radius).
UNREACHABLE = 1e3
#: A node closer to the node of a failed attempt than DIVERSITY times that node's
#: distance to the start [rad, 2-norm] poses nearly the same steering problem: it
#: is only tried if it improves the best failed score by the factor IMPROVEMENT.
DIVERSITY = 0.5
IMPROVEMENT = 0.7
#: Factor on the extensions between scheduled steering attempts per failed attempt.
BACKOFF = 1.5
#: The best connection score has reached a plateau when it has not improved by the
#: fraction PLATEAU_GAIN over PLATEAU extensions: that counts as a stalled descent (the
#: descent's exponential tail and the exploration around it no longer bring a node
#: that steering would find easier).
PLATEAU = 20
PLATEAU_GAIN = 0.05
#: ... when that score is at most this [rad]: a loop of radius ~1 rad needs a horizon of
#: ~11 s (notes/search.md); from a larger one an attempt mostly runs into its cap.
PLATEAU_RADIUS = 1.0
#: Closest nodes steered from once every descent has stalled (goal_bias = 1).
_STALLED_TRIES = 5

#: Advice of PlanningFailed for each reason the search stops.
ADVICE = {
    "time limit": "raise planner.time_limit",
    "node limit": "raise planner.max_nodes",
    "goal-biased descent stalled": (
        "lower planner.goal_bias below 1 so that the search explores when the descent stalls"
    ),
    "dead end": "no tree node admits a collision-free step within the limits: relax the jerk "
    "or acceleration limits, check the capture velocity, or clear the obstacles the capture "
    "motion runs into",
    "no step found": "no step was found from any node left: at some, the extend step's QP was "
    "certified empty for R frozen at the knot reached (a linearisation: the exact step is not "
    "proved impossible); relax the jerk or acceleration limits or check the capture velocity",
}


class GoalBias:
    """The share of goal-directed extensions: ``goal_bias`` while the descent improves,
    decaying by BIAS_DECAY per goal-directed extension that does not (to MIN_BIAS);
    constant 1 in the paper's setting."""

    def __init__(self, goal_bias: float):
        self.base = float(goal_bias)
        self.misses = 0

    @property
    def share(self) -> float:
        """Probability that the next extension targets the start."""
        if self.base >= 1.0:
            return 1.0
        return max(MIN_BIAS, self.base * BIAS_DECAY**self.misses)

    def record(self, improved: bool) -> None:
        """Note whether a goal-directed extension improved the best connection score."""
        self.misses = 0 if improved else self.misses + 1


class SteeringSchedule:
    """Connection scores of the nodes and the choice of the next steering attempt.

    The score [rad] of θ is ``r(b) + ALLOWED_WEIGHT |d - F d|`` for d = θ - θ_s:
    r is the radius of the closed null-space loop at θ_s that produces the
    forbidden part b = R(θ_s) d to first order, the joint amplitude a
    connection needs. With K_r = Vᵀ Ω_r V the curvature of reaction row r on a
    null-space basis V (:meth:`SymbolicRobot.curvature`) and G_rs = <K_r, K_s>,
    the least-norm loop bivector has the area ``A = 2 sqrt(bᵀ G⁻¹ b)`` [rad²]
    and r = sqrt(A / π). Weak Lie brackets (small G) make even a small forbidden
    part expensive; a forbidden direction no bracket reaches (G singular) gets
    a radius about :data:`UNREACHABLE` times larger than a reachable one.
    """

    def __init__(self, robot: SpaceRobot, start: np.ndarray, settings: PlannerSettings, symbolic):
        R = robot.reaction_matrix(start)
        m = R.shape[0]
        # F = R⁺R: the forbidden directions at the start (row space of R)
        self.R, self.forbidden = R, np.linalg.pinv(R) @ R
        V = np.linalg.svd(R)[2][m:].T
        K = np.einsum("ia,rij,jb->rab", V, symbolic.curvature(start), V)
        G = np.einsum("rab,sab->rs", K, K)
        # regularised inverse: a part of b outside the brackets' span gets a huge area
        scale = max(float(np.trace(G)) / m, 1e-300)
        self.G_inv = np.linalg.inv(G + UNREACHABLE**-4 * scale * np.eye(m))
        self.start, self.settings = start, settings
        #: failed attempts: (θ [rad], exclusion radius [rad], score [rad])
        self.failed: list[tuple[np.ndarray, float, float]] = []
        # iteration of the last attempt: the first waits for a stalled descent, a
        # plateau of the best score or connect_every extensions (a node straight from
        # the capture state is rarely worth seconds of steering)
        self.last = 0
        # the best score so far and the iteration at which it last improved by PLATEAU_GAIN
        self.best, self.improved = np.inf, 0

    def score(self, theta: np.ndarray) -> float:
        """Connection score [rad] of a node at θ (class docstring)."""
        d = theta - self.start
        b = self.R @ d
        area = 2.0 * np.sqrt(max(float(b @ self.G_inv @ b), 0.0))
        allowed = d - self.forbidden @ d
        return float(np.sqrt(area / np.pi) + ALLOWED_WEIGHT * np.linalg.norm(allowed))

    def interval(self) -> float:
        """Extensions between scheduled attempts: connect_every, times BACKOFF per failure."""
        return self.settings.connect_every * BACKOFF ** len(self.failed)

    def choose(self, tree: Tree, iteration: int, stalled: bool) -> int | None:
        """The node to steer from now, or None (rationed, or no eligible node).

        An attempt is due every :meth:`interval` extensions, and when a descent
        stalls or the best score has reached a plateau (:data:`PLATEAU`) if no attempt
        failed yet. Eligible: not tried, score ≤
        connect_radius, and away from every failed attempt (DIVERSITY). A node
        that improves the best failed score by the factor IMPROVEMENT is
        eligible anyway, and is tried at once when a descent stalls. Chosen: the
        best score.
        """
        scores = tree.score[: tree.size]
        best = float(scores.min())
        if best < (1.0 - PLATEAU_GAIN) * self.best:
            self.best, self.improved = best, iteration
        plateau = iteration - self.improved >= PLATEAU and self.best <= PLATEAU_RADIUS
        stalled = stalled or plateau
        due = iteration - self.last >= self.interval()
        if not (due or stalled):
            return None
        ok = ~tree.tried[: tree.size] & (scores <= self.settings.connect_radius)
        if self.failed:
            better = scores < IMPROVEMENT * min(score for _, _, score in self.failed)
            near = np.zeros_like(ok)
            for theta, radius, _ in self.failed:
                near |= np.linalg.norm(tree.theta[: tree.size] - theta, axis=1) < radius
            ok &= (~near & due) | better
        if not ok.any():
            return None
        node = int(np.argmin(np.where(ok, scores, np.inf)))
        tree.tried[node] = True
        self.last = iteration
        return node

    def record_failure(self, tree: Tree, node: int) -> None:
        """Note a failed attempt from ``node``."""
        theta = tree.theta[node].copy()
        radius = DIVERSITY * float(np.linalg.norm(theta - self.start))
        self.failed.append((theta, radius, float(tree.score[node])))


@dataclass
class SearchStats:
    """Counters of a search.

    Attributes:
        iterations: Extensions attempted.
        explorations: Extensions toward a random target.
        rejected: Extensions cut short by a collision.
        infeasible: Extensions stopped because no admissible acceleration existed
            (proven for the exact step: its bounds cross).
        unresolved: Extensions stopped without an admissible acceleration or a proof
            that none exists for the exact step.
        parked: Nodes not extended again because their next step's first linearised
            QP, which the target does not enter, was certified empty.
        discarded: Connections whose plan could not be flown (effort), searched on.
        steer_attempts: Exact connection attempts.
        steer_time: Wall time of the exact connection attempts [s] (repairs included).
    """

    iterations: int = 0
    explorations: int = 0
    rejected: int = 0
    infeasible: int = 0
    unresolved: int = 0
    parked: int = 0
    discarded: int = 0
    steer_attempts: int = 0
    steer_time: float = 0.0

    def count(self, edge: Edge) -> None:
        """Count why an edge stopped early."""
        if edge.stopped == COLLISION:
            self.rejected += 1
        elif edge.stopped == INFEASIBLE:
            self.infeasible += 1
        elif edge.stopped:
            self.unresolved += 1


class Budget:
    """The planning budget: wall time from the start of planning, and tree nodes.

    Attributes:
        t0: :func:`time.perf_counter` at the start [s].
        deadline: ``t0 + time_limit`` [s].
    """

    def __init__(self, settings: PlannerSettings):
        self.t0 = time.perf_counter()
        # Steering stops at the budget too: time_limit bounds the whole search.
        self.deadline = self.t0 + settings.time_limit
        self.time_limit, self.max_nodes = settings.time_limit, settings.max_nodes

    def elapsed(self) -> float:
        """Time since planning started [s]."""
        return time.perf_counter() - self.t0

    def spent(self, nodes: int) -> str | None:
        """The budget spent with ``nodes`` in the tree ("time limit", "node limit"), or None."""
        if self.elapsed() > self.time_limit:
            return "time limit"
        if nodes >= self.max_nodes:
            return "node limit"
        return None


class Sampler:
    """The search's random stream: whether to aim at the start, and random targets.

    Args:
        seed: Seed of the stream.
        box: (lower, upper) (n,) [rad] of the random targets (:func:`sample_box`).
    """

    def __init__(self, seed: int, box: tuple[np.ndarray, np.ndarray]):
        self.rng = np.random.default_rng(seed)
        self.box = box

    def goal_directed(self, share: float) -> bool:
        """Whether the next extension aims at the start (probability ``share``)."""
        return self.rng.random() < share

    def target(self) -> np.ndarray:
        """A uniform sample of the box [rad]."""
        return self.rng.uniform(*self.box)


@dataclass
class Closest:
    """How close the tree came to the start.

    Attributes:
        distance: Smallest max-norm distance of a node [rad].
        norm: Smallest Euclidean distance of a node [rad] (the descent's metric).
    """

    distance: float
    norm: float


class Search:
    """The reverse-time search of one plan (module docstring).

    Each :meth:`iterate` chooses a target, extends the tree toward it and may
    attempt a connection; :meth:`run` iterates until the connector connects a node.

    Args:
        problem: The planning problem.
        settings: The planner's settings.
        connector: The connection stage (it also holds the robot's solvers).
        budget: The planning budget, started.
    """

    def __init__(
        self,
        problem: PlanningProblem,
        settings: PlannerSettings,
        connector: Connector,
        budget: Budget,
    ):
        robot, start, capture = problem.robot, problem.start, problem.capture
        self.problem, self.settings, self.budget = problem, settings, budget
        self.extender = Extender(robot, problem.limits, settings=settings.for_extend())
        self.connector = connector
        symbolic = connector.solvers.steering.symbolic
        self.schedule = SteeringSchedule(robot, start, settings, symbolic)
        self.bias = GoalBias(settings.goal_bias)
        root = self.root(capture)
        self.tree = Tree(root, self.schedule.score(root.theta))
        box = sample_box(start, capture.theta, problem.limits, settings.sample_margin)
        self.sampler = Sampler(settings.seed, box)
        self.closest = Closest(self.distance(root.theta), float(np.linalg.norm(root.theta - start)))
        self.stats = SearchStats()
        self.connection: Connection | None = None

    def root(self, capture: CaptureState) -> KnotState:
        """The capture state in reverse time (w = -θ̇), with its departure acceleration."""
        w = -capture.theta_dot
        a = self.extender.departure_acceleration(capture.theta, w)
        return KnotState(capture.theta.copy(), w, np.zeros(w.size) if a is None else a)

    def distance(self, theta: np.ndarray) -> float:
        """Distance to the start [rad, max-norm]."""
        return float(np.abs(theta - self.problem.start).max())

    def run(self, progress: Callable[[int, float, float], None] | None) -> Connection:
        """Iterate until connected; the connection.

        Raises:
            PlanningFailed: A budget is spent, no node admits a step, or every
                descent stalled (``goal_bias`` 1).
        """
        while self.connection is None:
            spent = self.budget.spent(self.tree.size)
            if spent:
                raise self.failed(spent)
            self.iterate(progress)
        return self.connection

    def failed(self, reason: str) -> PlanningFailed:
        """The error of a search that stops unconnected, with the best distance reached."""
        elapsed = self.budget.elapsed()
        return PlanningFailed(
            self.closest.distance, self.tree.size, elapsed, reason, ADVICE[reason]
        )

    def trajectory(self, connection: Connection) -> Trajectory:
        """The forward-time plan of a steered connection: steering, then the tree path."""
        return search_trajectory(
            self.problem, self.tree, connection.node, connection.motion, self.settings.h
        )

    def iterate(self, progress) -> None:
        """One extension toward a chosen target, then maybe a connection attempt."""
        self.stats.iterations += 1
        node, target, to_goal = self.choose_target()
        if node is None:
            return
        new, stalled = self.extend(node, target, to_goal)
        if new is not None and progress is not None:
            progress(self.tree.size, self.closest.distance, self.budget.elapsed())
        if not self.settings.exact_start:
            if (
                new is not None
                and self.distance(self.tree.theta[new]) <= self.settings.goal_tolerance
            ):
                self.connect(new, radius=self.settings.goal_tolerance)
            return
        chosen = self.schedule.choose(self.tree, self.stats.iterations, stalled)
        if chosen is not None:
            self.connect_exactly(chosen)

    def choose_target(self) -> tuple[int | None, np.ndarray, bool]:
        """(node to extend, target [rad], toward the start?): the start, from the nearest
        node whose descent is open, with probability ``bias.share``; else a uniform sample
        of the box, from its nearest node. Node None after steering from the best nodes
        when every descent stalled in the paper's setting."""
        tree, start = self.tree, self.problem.start
        if self.sampler.goal_directed(self.bias.share):
            node = tree.nearest(start, tree.open_goal & tree.alive)
            if node is not None:
                return node, start, True
            if self.settings.goal_bias >= 1.0:
                self.connect_stalled()  # raises unless connected
                return None, start, True
            self.bias.record(improved=False)
        self.stats.explorations += 1
        target = self.sampler.target()
        node = tree.nearest(target, tree.alive)
        if node is None:
            raise self.failed("no step found" if self.stats.parked else "dead end")
        return node, target, False

    def extend(self, node: int, target: np.ndarray, to_goal: bool) -> tuple[int | None, bool]:
        """Extend ``node`` toward ``target``: (new node or None, whether a descent stalled)."""
        source = self.tree.states[node]
        edge = self.extender.extend(source, target, valid=self.connector.valid)
        if to_goal:
            # The goal-directed extension is deterministic: from this node it
            # would only be repeated. The descent continues from the new node.
            self.tree.open_goal[node] = False
        self.stats.count(edge)
        if len(edge) == 0:
            self.end_node(node, edge, to_goal)
            return None, False
        return self.add(node, source, edge, to_goal)

    def end_node(self, node: int, edge: Edge, to_goal: bool) -> None:
        """After an edge without a first knot: kill or park ``node`` where that is proved."""
        # The step's feasible set does not depend on the target, and neither, to within
        # h³ j_max / 3 [rad], does the first knot's position (θ_1 = θ + h w + h²/3 a +
        # h²/6 a_1 with |a_1 - a| ≤ j_max h): a node whose first knot collides would only
        # collide again. A proof about the step (crossing bounds) ends the node; a
        # certificate about the linearisation does not, but one that repeats for every
        # target parks it.
        if edge.stopped in (INFEASIBLE, COLLISION):
            self.tree.alive[node] = False
        elif edge.repeats:
            self.tree.alive[node] = False
            self.stats.parked += 1
        if to_goal:
            self.bias.record(improved=False)

    def add(self, node: int, source: KnotState, edge: Edge, to_goal: bool) -> tuple[int, bool]:
        """Add the end of ``edge`` (from ``node``) to the tree: (new node, descent stalled)."""
        start, closest = self.problem.start, self.closest
        end = edge.theta[-1]
        new = self.tree.add(edge.last(), node, edge, self.schedule.score(end))
        if edge.stopped == COLLISION:
            # its first knot would be the knot that collided (see end_node); it stays a
            # node to steer from
            self.tree.alive[new] = False
        norm = float(np.linalg.norm(end - start))
        # Progress in the metric the QP descends (Euclidean, eq. 7-8); the
        # max-norm can grow while the Euclidean distance shrinks.
        progress_made = np.linalg.norm(source.theta - start) - norm
        # Stalled: no progress although nearly at rest. (A moving node may first
        # have to brake and turn: no progress then is not a stall.)
        stalled = (
            to_goal and progress_made < _MIN_PROGRESS and np.abs(edge.w[-1]).max() < _REST_SPEED
        )
        if stalled:
            self.tree.open_goal[new] = False
        if to_goal:
            self.bias.record(improved=norm < closest.norm - _MIN_PROGRESS)
        closest.norm = min(closest.norm, norm)
        closest.distance = min(closest.distance, self.distance(end))
        return new, stalled

    def connect_stalled(self) -> None:
        """Every node's biased descent has stalled (paper's setting): steer from the
        best-scoring untried nodes, then raise PlanningFailed unless connected."""
        tree = self.tree
        scores = np.where(tree.tried[: tree.size], np.inf, tree.score[: tree.size])
        for candidate in np.argsort(scores, kind="stable")[:_STALLED_TRIES]:
            if scores[candidate] <= self.settings.connect_radius:
                tree.tried[candidate] = True
                self.connect_exactly(int(candidate))
                if self.connection is not None:
                    return
        raise self.failed("goal-biased descent stalled")

    def discard(self, node: int) -> None:
        """Drop the connection from ``node`` (its plan cannot be flown) and search on."""
        self.connection = None
        self.stats.discarded += 1
        self.schedule.record_failure(self.tree, node)

    def connect_exactly(self, node: int) -> None:
        """Steer ``node`` to rest exactly at the start; on failure the schedule notes it."""
        self.stats.steer_attempts += 1
        t = time.perf_counter()
        self.connect(node, radius=0.0)
        self.stats.steer_time += time.perf_counter() - t
        if self.connection is None:
            self.schedule.record_failure(self.tree, node)

    def connect(self, node: int, radius: float) -> None:
        """Connect ``node`` to the start within ``radius`` [rad, max-norm] (the connector)."""
        self.connection = self.connector.connect(self.tree, node, radius)


def sample_box(start, capture_theta, limits: Limits, margin: float):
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
