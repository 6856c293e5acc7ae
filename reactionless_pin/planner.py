"""Algorithm 1: a reverse-time RRT of reactionless edges that uses its whole budget.

The tree is rooted at the capture state and grown backward in time toward the
start configuration θ_s, with two kinds of extension (eq. 7-10, :mod:`.extend`):

* *goal-directed* (the paper's bias, eq. 8 with θ_desired = θ_s), from the node
  nearest to the start whose descent has not stalled; it is deterministic, so each
  node is extended toward the start once;
* *exploring*, toward a uniform sample of the box spanned by the start and
  capture configurations, from the node nearest to the sample.

A fraction ``goal_bias`` of the extensions is goal-directed while they bring the
tree closer to the start (in the Euclidean distance that the descent reduces);
every goal-directed extension that does not lowers the fraction by the factor
:data:`BIAS_DECAY` (down to :data:`MIN_BIAS`), the next one that does restores
it, and when every node's descent has stalled the search explores. With
``goal_bias = 1`` (the paper's setting) there is no exploration: the search
stops with "goal-biased descent stalled" once every descent has stalled and
steering has failed from the best nodes.

Because null-space descent alone stalls at some distance from the start (the
reactionless constraint is non-holonomic), the planner connects with the exact
steering of :mod:`reactionless_pin.steer`: from promising nodes, moving ones
included, it solves for a reactionless motion that reaches the start *exactly*,
at rest. A node's promise is its *connection score* [rad]: the radius of the closed
null-space loop at the start that produces, to first order, the forbidden part
of its displacement d = θ - θ_s (the part in the row space of R(θ_s), which only
loops reach), plus ALLOWED_WEIGHT times the allowed part, which descent and
steering cover easily (:class:`_Connector`). Steering is rationed
(an attempt costs seconds), by counts so that plans stay reproducible: the first
attempt when a descent first stalls or the best score stops improving (or after
``connect_every`` extensions), then
one every ``connect_every`` extensions, an interval that grows by the factor
:data:`BACKOFF` with every failure; each from the best-scoring untried node that
lies away from the failed attempts, or at once (a descent stalled) from a node
that clearly improves on them. Each attempt is capped in wall time
(``steer_time_limit``, doubled whenever an attempt reaches it) so that one hard
solve cannot eat the budget. Steering has no clearance constraint: a steering motion
that is exact but collides is repaired, when ``optimize`` is on, by the whole-motion
optimization (:mod:`reactionless_pin.optimize`, linearised clearance and torque rows)
from that motion followed by the tree path, under the same cap; the repaired motion is
the plan. The first horizon whose motion collides is repaired at once: longer horizons
sweep the same loop and mostly collide too (notes/steering.md). With
``exact_start=False`` the paper's behaviour is kept instead: the plan starts at rest
anywhere within ``goal_tolerance`` of the start.

The capture state fixes θ and θ̇; the root's acceleration is the least-norm one
that keeps the first interval reactionless
(:meth:`~reactionless_pin.extend.Extender.departure_acceleration`): at rest
acceleration the reactionless constraint at the capture speed can need more than
the jerk limit allows, and the tree could not even start.

The search stops only with a plan, when the time or node budget is spent, when
no node is left to extend, or in the paper's setting as above. A node dies only on
a proof about the step it would take: its bounds cross, whatever the target
(:data:`~reactionless_pin.extend.INFEASIBLE`); or when its first knot collides. A
step whose linearised QP is certified empty is *unresolved*, and its node stays:
it is extended again, unless the certificate came from the first pass, whose QP
the target does not enter (:attr:`~reactionless_pin.extend.Edge.repeats`): every
extension would repeat it, so the node is *parked* (kept, counted, not extended
again), and a search that ends with parked nodes stops with "no step found", not
with "dead end". The returned trajectory runs in forward time: rest at t = 0,
capture at the end. Same seed, same trajectory: no decision depends on the clock
except the budget and the steering caps, so a plan found without reaching either
is the same on any machine.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from .capture import CaptureState
from .errors import PlanningFailed, SteeringFailed
from .extend import COLLISION, INFEASIBLE, Edge, Extender, KnotState, QPStats
from .limits import Limits
from .record import PlanRecord
from .robot import SpaceRobot
from .settings import PlannerSettings
from .trajectory import Trajectory

if TYPE_CHECKING:
    from .optimize import MotionResult
    from .steer import SteeringSolvers, SteerResult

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
#: Factor on the wall-time cap of a steering attempt after an attempt that reached it.
CAP_GROWTH = 2.0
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


@dataclass
class PlanResult:
    """What :func:`plan` returns.

    Attributes:
        trajectory: The trajectory, forward in time.
        nodes: Tree nodes (the root included).
        iterations: Extensions attempted.
        explorations: Extensions toward a random target.
        rejected: Extensions cut short by a collision.
        discarded: Connections whose plan broke an effort limit that the whole-motion
            optimization could not repair; the search went on after each.
        infeasible: Extensions stopped because no admissible acceleration
            existed (proven for the exact step: its bounds cross).
        unresolved: Extensions stopped without an admissible acceleration or a
            proof that none exists for the exact step (a linearised QP certified
            empty included: ``qp.linearisation_infeasible`` counts those steps).
        steer_attempts: Steering solves attempted.
        steer_time: Wall time spent steering [s] (repairs included).
        repairs: Whole-motion optimizations tried from a steering motion that collided
            (:meth:`_Search.repair`).
        parked: Nodes not extended again because their next step's first linearised
            QP, which the target does not enter, was certified empty (module
            docstring); not dead ends.
        elapsed: Planning time [s].
        best_distance: Closest the tree came to the start [rad, max-norm].
        start_error: Distance of the trajectory's first sample to the start [rad, max-norm].
        qp: How the extend QPs were resolved (:class:`~reactionless_pin.extend.QPStats`).
        steer: Summary of the successful steering solve, if any.
        optimization: What the whole-motion optimization did (empty when
            ``settings.optimize`` is False): ``status`` (``optimized``, ``kept`` when
            the search's plan was shorter, ``failed``, ``skipped`` for a collision
            hook without distances), ``search_duration`` and
            ``duration`` [s], ``rounds``, ``iterations``, ``time`` [s], ``reason``;
            ``connection: "repaired"`` when the search connected through the
            optimization of a colliding steering motion (then ``search_duration`` is
            that colliding motion's).
    """

    trajectory: Trajectory
    nodes: int
    iterations: int
    explorations: int
    rejected: int
    discarded: int
    infeasible: int
    unresolved: int
    steer_attempts: int
    steer_time: float
    elapsed: float
    best_distance: float
    start_error: float
    qp: QPStats = field(default_factory=QPStats)
    repairs: int = 0
    parked: int = 0
    steer: dict = field(default_factory=dict)
    optimization: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-serialisable statistics (no arrays)."""
        out = asdict(self)
        out.pop("trajectory")
        return out


class _Tree:
    """Nodes with their incoming edges; positions kept in one array for nearest queries.

    ``open_goal[i]``: the goal-directed descent from node i is still to be tried;
    ``alive[i]``: node i is extended further (not a dead end, not parked); ``score[i]``:
    its connection score [rad]; ``tried[i]``: steering was attempted from it.
    """

    def __init__(self, root: KnotState, score: float, capacity: int = 1024):
        self.n = root.theta.size
        self.theta = np.empty((capacity, self.n))
        self.open_goal = np.zeros(capacity, bool)
        self.alive = np.zeros(capacity, bool)
        self.score = np.zeros(capacity)
        self.tried = np.zeros(capacity, bool)
        self.size = 0
        self.states: list[KnotState] = []
        self.parent: list[int] = []
        self.edges: list[Edge | None] = []
        self.add(root, -1, None, score)

    def add(self, state: KnotState, parent: int, edge: Edge | None, score: float) -> int:
        """Append a node with its connection score [rad]; its index."""
        if self.size == self.theta.shape[0]:
            for key in ("theta", "open_goal", "alive", "score", "tried"):
                old = getattr(self, key)
                setattr(self, key, np.concatenate([old, np.zeros_like(old)]))
        i = self.size
        self.theta[i] = state.theta
        self.open_goal[i] = self.alive[i] = True
        self.score[i], self.tried[i] = score, False
        self.states.append(state)
        self.parent.append(parent)
        self.edges.append(edge)
        self.size += 1
        return i

    def nearest(self, target: np.ndarray, mask: np.ndarray) -> int | None:
        """The node nearest to ``target`` [rad, 2-norm] among those where ``mask`` holds."""
        d = np.sum((self.theta[: self.size] - target) ** 2, axis=1)
        d[~mask[: self.size]] = np.inf
        i = int(np.argmin(d))
        return i if np.isfinite(d[i]) else None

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


class _Bias:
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


class _Connector:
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

    def choose(self, tree: _Tree, iteration: int, stalled: bool) -> int | None:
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

    def record_failure(self, tree: _Tree, node: int) -> None:
        """Note a failed attempt from ``node``."""
        theta = tree.theta[node].copy()
        radius = DIVERSITY * float(np.linalg.norm(theta - self.start))
        self.failed.append((theta, radius, float(tree.score[node])))


class _Search:
    """The reverse-time search of one plan: the tree, its counters, the random stream.

    Each :meth:`iterate` chooses a target, extends the tree toward it and may
    attempt a connection; :meth:`run` iterates until a connection is found
    (:attr:`connection`) and raises :class:`PlanningFailed` when a budget is
    spent, no node admits a step, or (``goal_bias`` 1) every descent stalled.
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
            settings=settings.for_extend(),
        )
        com = capture.com
        self.capture, self.collision = capture, collision
        self.valid = (
            None if collision is None else (lambda thetas: collision.first_collision(thetas, com))
        )
        from . import steer  # CasADi: the symbolic model scores and connects the nodes

        self.solvers: SteeringSolvers = steer.SteeringSolvers(robot)
        self.connector = _Connector(robot, start, settings, self.solvers.symbolic)
        self.bias = _Bias(settings.goal_bias)
        root = self.root(capture)
        self.tree = _Tree(root, self.connector.score(root.theta))
        self.box = _sample_box(start, capture.theta, limits, settings.sample_margin)
        self.best = self.distance(root.theta)
        self.best_norm = float(np.linalg.norm(root.theta - start))
        self.iterations = self.explorations = self.steer_attempts = 0
        self.rejected = self.infeasible = self.unresolved = self.discarded = 0
        self.parked = 0
        self.steer_time = 0.0
        self.steer_cap = settings.steer_time_limit  # [s], grows when reached
        self.repairs = 0
        # a colliding exact steering motion is repaired (clearance rows) rather than
        # steered again on longer horizons, which mostly collide too
        self.repairable = settings.optimize and _gives_distances(collision)
        self.motion_solvers = None  # built at the first repair (CasADi NLPs)
        #: the optimization summary of a repaired connection ({}: none)
        self.repaired: dict = {}
        #: (node, steering result) once the tree is connected to the start, or
        #: (node, MotionResult) when a colliding steering motion was repaired.
        self.connection: tuple[int, SteerResult | MotionResult] | None = None

    def root(self, capture: CaptureState) -> KnotState:
        """The capture state in reverse time (w = -θ̇), with its departure acceleration."""
        w = -capture.theta_dot
        a = self.extender.departure_acceleration(capture.theta, w)
        return KnotState(capture.theta.copy(), w, np.zeros(self.robot.n) if a is None else a)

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
        if self.elapsed() > self.settings.time_limit:
            raise self.failed("time limit")
        if self.tree.size >= self.settings.max_nodes:
            raise self.failed("node limit")

    def failed(self, reason: str) -> PlanningFailed:
        """The error of a search that stops unconnected, with the best distance reached."""
        return PlanningFailed(self.best, self.tree.size, self.elapsed(), reason, ADVICE[reason])

    def iterate(self, progress) -> None:
        """One extension toward a chosen target, then maybe a connection attempt."""
        self.iterations += 1
        node, target, to_goal = self.choose_target()
        if node is None:
            return
        new, stalled = self.extend(node, target, to_goal)
        if new is not None and progress is not None:
            progress(self.tree.size, self.best, self.elapsed())
        if not self.settings.exact_start:
            if (
                new is not None
                and self.distance(self.tree.theta[new]) <= self.settings.goal_tolerance
            ):
                self.connect(new, radius=self.settings.goal_tolerance)
            return
        chosen = self.connector.choose(self.tree, self.iterations, stalled)
        if chosen is not None:
            self.connect_exactly(chosen)

    def choose_target(self) -> tuple[int | None, np.ndarray, bool]:
        """(node to extend, target [rad], toward the start?): the start, from the nearest
        node whose descent is open, with probability ``bias.share``; else a uniform sample
        of the box, from its nearest node. Node None after steering from the best nodes
        when every descent stalled in the paper's setting."""
        tree = self.tree
        if self.rng.random() < self.bias.share:
            node = tree.nearest(self.start, tree.open_goal & tree.alive)
            if node is not None:
                return node, self.start, True
            if self.settings.goal_bias >= 1.0:
                self.connect_stalled()  # raises unless connected
                return None, self.start, True
            self.bias.record(improved=False)
        self.explorations += 1
        target = self.rng.uniform(*self.box)
        node = tree.nearest(target, tree.alive)
        if node is None:
            raise self.failed("no step found" if self.parked else "dead end")
        return node, target, False

    def extend(self, node: int, target: np.ndarray, to_goal: bool) -> tuple[int | None, bool]:
        """Extend ``node`` toward ``target``: (new node or None, whether a descent stalled)."""
        source = self.tree.states[node]
        edge = self.extender.extend(source, target, valid=self.valid)
        if to_goal:
            # The goal-directed extension is deterministic: from this node it
            # would only be repeated. The descent continues from the new node.
            self.tree.open_goal[node] = False
        self.count(edge)
        if len(edge) == 0:
            # No first knot. The step's feasible set does not depend on the target, and
            # neither, to within h³ j_max / 3 [rad], does the first knot's position
            # (θ_1 = θ + h w + h²/3 a + h²/6 a_1 with |a_1 - a| ≤ j_max h): a node whose
            # first knot collides would only collide again. A proof about the step
            # (crossing bounds) ends the node; a certificate about the linearisation
            # does not, but one that repeats for every target parks it.
            if edge.stopped in (INFEASIBLE, COLLISION):
                self.tree.alive[node] = False
            elif edge.repeats:
                self.tree.alive[node] = False
                self.parked += 1
            if to_goal:
                self.bias.record(improved=False)
            return None, False
        end = edge.theta[-1]
        new = self.tree.add(edge.last(), node, edge, self.connector.score(end))
        if edge.stopped == COLLISION:
            # its first knot would be the knot that collided (see above); it stays a
            # node to steer from
            self.tree.alive[new] = False
        norm = float(np.linalg.norm(end - self.start))
        # Progress in the metric the QP descends (Euclidean, eq. 7-8); the
        # max-norm can grow while the Euclidean distance shrinks.
        progress_made = np.linalg.norm(source.theta - self.start) - norm
        # Stalled: no progress although nearly at rest. (A moving node may first
        # have to brake and turn: no progress then is not a stall.)
        stalled = (
            to_goal and progress_made < _MIN_PROGRESS and np.abs(edge.w[-1]).max() < _REST_SPEED
        )
        if stalled:
            self.tree.open_goal[new] = False
        if to_goal:
            self.bias.record(improved=norm < self.best_norm - _MIN_PROGRESS)
        self.best_norm = min(self.best_norm, norm)
        self.best = min(self.best, self.distance(end))
        return new, stalled

    def count(self, edge: Edge) -> None:
        """Count why an edge stopped early."""
        if edge.stopped == "collision":
            self.rejected += 1
        elif edge.stopped == INFEASIBLE:
            self.infeasible += 1
        elif edge.stopped:
            self.unresolved += 1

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
        self.discarded += 1
        self.connector.record_failure(self.tree, node)

    def connect_exactly(self, node: int) -> None:
        """Steer ``node`` to rest exactly at the start; on failure the connector notes it."""
        self.steer_attempts += 1
        t = time.perf_counter()
        self.connect(node, radius=0.0)
        self.steer_time += time.perf_counter() - t
        if self.connection is None:
            self.connector.record_failure(self.tree, node)

    def connect(self, node: int, radius: float) -> None:
        """Steer ``node`` to rest at the start (within ``radius`` [rad, max-norm]) before
        the deadline; on success the search is connected."""
        from . import steer

        deadline = min(self.deadline, time.perf_counter() + self.steer_cap)
        try:
            result = steer.steer(
                self.robot,
                self.limits,
                self.tree.states[node],
                self.start,
                settings=self.settings.for_steer(radius, self.repairable and radius == 0.0),
                collision=self.valid,
                deadline=deadline,
                solvers=self.solvers,
            )
        except steer.SteeringCollided as exc:
            if radius == 0.0 and self.repairable:
                self.repair(node, exc.motion)
            return
        except SteeringFailed as exc:
            if exc.status.startswith("deadline") and deadline < self.deadline:
                # cut short by its cap, not by the budget: the next one gets longer
                self.steer_cap *= CAP_GROWTH
            return
        self.connection = (node, result)

    def repair(self, node: int, motion: SteerResult) -> None:
        """Connect through a steering motion that collides: the whole-motion
        optimization (clearance and torque rows) from that motion followed by the tree
        path, within the steering cap; on success the search is connected."""
        from . import optimize  # CasADi

        if self.motion_solvers is None:
            self.motion_solvers = optimize.MotionSolvers(self.robot, self.solvers.symbolic)
        self.repairs += 1
        t0 = time.perf_counter()
        capture, h = self.capture, self.settings.h
        guess = _assemble(
            self.robot, self.tree, node, motion, h, capture.com, capture, self.start, self.limits
        )
        deadline = min(self.deadline, time.perf_counter() + self.steer_cap)
        try:
            result = optimize.optimize_motion(
                self.robot,
                self.limits,
                self.start,
                capture.theta,
                capture.theta_dot,
                capture.com,
                initial=(guess.t, guess.q, guess.qd, guess.qdd),
                effort=self.limits.effort,
                collision=self.collision,
                settings=self.settings.optimizer,
                solvers=self.motion_solvers,
                deadline=deadline,
            )
        except optimize.OptimizationFailed as exc:
            if exc.reason.startswith("deadline") and deadline < self.deadline:
                self.steer_cap *= CAP_GROWTH
            return
        self.connection = (node, result)
        self.repaired = {
            "status": "optimized",
            "connection": "repaired",
            "search_duration": float(guess.t[-1]),
            "search_effort_ratio": guess.effort_ratio(self.robot, self.limits) or 0.0,
            "duration": result.duration,
            "rounds": result.rounds,
            "iterations": result.iterations,
            "time": _since(t0),
        }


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
            (index of the first invalid knot or None); every knot is checked. The
            whole-motion optimization also needs its distances (a
            :class:`~reactionless_pin.collision.CollisionModel`); without them the
            search's plan is kept.
        progress: Called as ``progress(nodes, best_distance [rad], elapsed [s])``
            after every extension that adds a node.
        meta: Metadata stored in the trajectory (scenario, settings, ...).

    Returns:
        The plan.

    Raises:
        InputError: Settings out of range.
        PlanningFailed: Time or node budget exhausted, no node of the tree
            admits a step, or (with ``goal_bias`` 1) the biased descent stalled
            everywhere; with the best distance and advice for the reason.
    """
    settings.validate()
    start = np.asarray(start, float)
    search = _Search(robot, start, capture, limits, settings, collision)
    while True:
        node, link = search.run(progress)
        elapsed = search.elapsed()
        if search.repaired:  # the whole-motion optimization's motion (Search.repair)
            steer_result, optimization = None, search.repaired
            record = PlanRecord.for_plan(
                start=start,
                capture=capture,
                com=capture.com,
                limits=limits,
                knot_spacing=settings.h,
            )
            trajectory = _motion_trajectory(robot, link, capture.com, record)
            break
        steer_result, optimization = link, {}
        trajectory = _assemble(
            robot, search.tree, node, steer_result, settings.h, capture.com, capture, start, limits
        )
        if not settings.optimize:
            break
        trajectory, optimization = _optimized(search, trajectory, capture, collision)
        elapsed = search.elapsed()
        if not _unflyable(optimization):
            break
        # the plan breaks an effort limit and the optimization could not repair it: it
        # is no plan, so the search goes on (within its budget) for another connection
        search.discard(node)
    trajectory.meta.update(meta or {})
    trajectory.meta["planning_time"] = elapsed
    start_error = search.distance(trajectory.q[0])
    return PlanResult(
        trajectory=trajectory,
        nodes=search.tree.size,
        iterations=search.iterations,
        explorations=search.explorations,
        rejected=search.rejected,
        discarded=search.discarded,
        infeasible=search.infeasible,
        unresolved=search.unresolved,
        steer_attempts=search.steer_attempts,
        steer_time=search.steer_time,
        elapsed=elapsed,
        best_distance=min(search.best, start_error),
        start_error=start_error,
        qp=search.extender.stats,
        repairs=search.repairs,
        parked=search.parked,
        steer=_steer_summary(steer_result),
        optimization=optimization,
    )


def _unflyable(optimization: dict) -> bool:
    """Whether the search's plan breaks an effort limit and its optimization failed."""
    return optimization.get("status") == "failed" and optimization["search_effort_ratio"] > 1.0


def _optimized(search: _Search, plan: Trajectory, capture: CaptureState, collision):
    """The whole-motion optimization from the search's plan: (trajectory, summary).

    The optimized motion replaces the plan when it is shorter, or when the plan
    breaks an effort limit (which the search does not model); on failure the plan is
    kept and the summary says why.
    """
    from . import optimize  # CasADi

    robot, limits, settings = search.robot, search.limits, search.settings
    t0 = time.perf_counter()
    effort = plan.effort_ratio(robot, limits) or 0.0
    summary = {"search_duration": float(plan.t[-1]), "search_effort_ratio": effort}
    if collision is not None and not _gives_distances(collision):
        reason = "the collision hook gives no distances (a CollisionModel does)"
        return plan, summary | {"status": "skipped", "reason": reason, "time": 0.0}
    try:
        motion = optimize.optimize_motion(
            robot,
            limits,
            search.start,
            capture.theta,
            capture.theta_dot,
            capture.com,
            initial=(plan.t, plan.q, plan.qd, plan.qdd),
            effort=limits.effort,
            collision=collision,
            settings=settings.optimizer,
            solvers=search.motion_solvers or optimize.MotionSolvers(robot, search.solvers.symbolic),
            deadline=t0 + settings.optimize_time_limit,
            feasible=effort <= 1.0,
        )
    except optimize.OptimizationFailed as exc:
        return plan, summary | {"status": "failed", "reason": str(exc), "time": _since(t0)}
    summary |= {
        "duration": float(motion.t[-1]),
        "rounds": motion.rounds,
        "iterations": motion.iterations,
        "time": _since(t0),
    }
    if motion.t[-1] >= plan.t[-1] and effort <= 1.0:
        return plan, summary | {"status": "kept"}
    trajectory = _motion_trajectory(robot, motion, capture.com, plan.record)
    return trajectory, summary | {"status": "optimized"}


def _gives_distances(collision) -> bool:
    """Whether the collision hook gives the distances the optimization linearises (a
    :class:`~reactionless_pin.collision.CollisionModel` does; a bare hook does not)."""
    return collision is not None and hasattr(collision, "proximities")


def _motion_trajectory(robot, motion: MotionResult, com, record: PlanRecord) -> Trajectory:
    """The trajectory of an optimized motion, its knot spacing in the record."""
    record = replace(record, knot_spacing=float(np.max(np.diff(motion.t))))
    return Trajectory.from_knots(robot, motion.t, motion.theta, motion.w, motion.a, com, record)


def _since(t0: float) -> float:
    return time.perf_counter() - t0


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
    meta = PlanRecord.for_plan(start=start, capture=capture, com=com, limits=limits, knot_spacing=h)
    return Trajectory.from_knots(robot, t, theta, w, a, com, meta)
