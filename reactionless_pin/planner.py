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
steering cover easily (:class:`~reactionless_pin.search.SteeringSchedule`). Steering is rationed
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
sweep the same loop and mostly collide too (notes/steering.md). So is, once every
horizon has failed, a motion that missed the tolerance only because its refinement
stalled (:class:`~reactionless_pin.steer.SteeringInexact`: long horizons that end near
the start). With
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

:func:`plan` composes three stages over one :class:`~reactionless_pin.connect.
PlanningProblem`: the search (:mod:`reactionless_pin.search`) grows the tree until
the connector (:mod:`reactionless_pin.connect`) connects a node, by steering or by
repairing a colliding steering motion; the shortening (:mod:`reactionless_pin.
shorten`) optimizes the plan. Each reports what it did in a typed report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from .capture import CaptureState
from .connect import (
    ConnectionKind,
    Connector,
    OptimizationReport,
    PlanningProblem,
    SolverCache,
    SteerReport,
    motion_trajectory,
)
from .extend import QPStats
from .limits import Limits
from .protocols import CollisionCheck
from .record import PlanRecord
from .robot import SpaceRobot
from .search import Budget, Search
from .settings import PlannerSettings
from .shorten import shorten, shorten_repair
from .trajectory import Trajectory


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
            (:meth:`~reactionless_pin.connect.Connector.repair`).
        parked: Nodes not extended again because their next step's first linearised
            QP, which the target does not enter, was certified empty (module
            docstring); not dead ends.
        elapsed: Planning time [s].
        best_distance: Closest the tree came to the start [rad, max-norm].
        start_error: Distance of the trajectory's first sample to the start [rad, max-norm].
        qp: How the extend QPs were resolved (:class:`~reactionless_pin.extend.QPStats`).
        steer: Report of the successful steering solve (None when the search
            connected through a repair).
        optimization: What the whole-motion optimization did (None when
            ``settings.optimize`` is False); ``repaired`` when the search connected
            through the optimization of a colliding steering motion (then
            ``search_duration`` is that colliding motion's).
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
    steer: SteerReport | None = None
    optimization: OptimizationReport | None = None

    def summary(self) -> dict:
        """JSON-serialisable statistics (no arrays); ``steer`` and ``optimization`` are
        their reports' dicts ({} when there is none)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "trajectory"}
        out["qp"] = asdict(self.qp)
        out["steer"] = {} if self.steer is None else self.steer.to_dict()
        out["optimization"] = {} if self.optimization is None else self.optimization.to_dict()
        return out


def plan(
    robot: SpaceRobot,
    start: np.ndarray,
    capture: CaptureState,
    limits: Limits,
    *,
    settings: PlannerSettings = PlannerSettings(),
    collision: CollisionCheck | None = None,
    progress: Callable[[int, float, float], None] | None = None,
    record: PlanRecord | None = None,
) -> PlanResult:
    """Plan a reactionless trajectory from rest at ``start`` to the capture state.

    Args:
        robot: The robot.
        start: Start configuration (n,) [rad]; the robot is at rest there.
        capture: The capture state (see :func:`reactionless_pin.capture.solve_capture`).
        limits: Joint limits.
        settings: Planner settings.
        collision: Optional collision model with ``first_collision(thetas, com)``
            (index of the first invalid knot or None; a :class:`~reactionless_pin.
            protocols.CollisionCheck`); every knot is checked. The whole-motion
            optimization also needs its distances (a :class:`~reactionless_pin.
            protocols.ClearanceModel` such as a :class:`~reactionless_pin.collision.
            CollisionModel`); without them the search's plan is kept.
        progress: Called as ``progress(nodes, best_distance [rad], elapsed [s])``
            after every extension that adds a node.
        record: What to record of the plan's origin (scenario, settings, ...): its
            fields are set on the trajectory's record.

    Returns:
        The plan.

    Raises:
        SettingError: Settings out of range.
        PlanningFailed: Time or node budget exhausted, no node of the tree
            admits a step, or (with ``goal_bias`` 1) the biased descent stalled
            everywhere; with the best distance and advice for the reason.
    """
    settings.validate()
    problem = PlanningProblem(robot, np.asarray(start, float), capture, limits, collision)
    budget = Budget(settings)
    solvers = SolverCache(robot)
    search = Search(
        problem, settings, Connector(problem, settings, solvers, budget.deadline), budget
    )
    while True:
        connection = search.run(progress)
        if connection.kind is ConnectionKind.REPAIRED:  # the repair is the whole plan
            steering, optimization = None, connection.report
            trajectory = motion_trajectory(problem, connection.motion, problem.record(settings.h))
            if connection.motion.stopped:  # its attempt's cap ended its rounds: go on
                trajectory, optimization = shorten_repair(
                    problem, settings, solvers, trajectory, optimization
                )
            break
        steering, optimization = SteerReport.of(connection.motion), None
        trajectory = search.trajectory(connection)
        if not settings.optimize:
            break
        trajectory, optimization = shorten(problem, settings, solvers, trajectory)
        if not optimization.unflyable:
            break
        # the plan breaks an effort limit and the optimization could not repair it: it
        # is no plan, so the search goes on (within its budget) for another connection
        search.discard(connection.node)
    elapsed = budget.elapsed()
    origin = replace(record or PlanRecord(), planning_time=elapsed)
    trajectory.record = trajectory.record.merged(origin)
    return _result(search, trajectory, elapsed, steering, optimization)


def _result(search: Search, trajectory, elapsed, steering, optimization) -> PlanResult:
    """The plan with the search's counters and the stages' reports."""
    stats = search.stats
    start_error = search.distance(trajectory.q[0])
    return PlanResult(
        trajectory=trajectory,
        nodes=search.tree.size,
        iterations=stats.iterations,
        explorations=stats.explorations,
        rejected=stats.rejected,
        discarded=stats.discarded,
        infeasible=stats.infeasible,
        unresolved=stats.unresolved,
        steer_attempts=stats.steer_attempts,
        steer_time=stats.steer_time,
        elapsed=elapsed,
        best_distance=min(search.closest.distance, start_error),
        start_error=start_error,
        qp=search.extender.stats,
        repairs=search.connector.repairs,
        parked=stats.parked,
        steer=steering,
        optimization=optimization,
    )
