"""The shortening stage: the whole-motion optimization of the search's plan.

:func:`shorten` runs :func:`~reactionless_pin.optimize.optimize_motion` from the
search's plan: the shortest motion within every limit, effort and clearance
included. Its motion replaces the plan when it is shorter (with a robust stage: when
the shortest motion the robust one was chosen against is), or when the plan breaks
an effort limit (which the search does not model); otherwise, or when it fails,
the plan stays and the :class:`~reactionless_pin.connect.OptimizationReport` says
why. :func:`shorten_repair` does the same for a repaired connection whose rounds its
attempt's cap ended: the repair is the plan, but not yet a settled one.
"""

from __future__ import annotations

import time
from dataclasses import replace

from .connect import (
    OptimizationReport,
    OptimizationStatus,
    PlanningProblem,
    SolverCache,
    motion_trajectory,
)
from .settings import PlannerSettings
from .trajectory import Trajectory


def shorten(
    problem: PlanningProblem, settings: PlannerSettings, solvers: SolverCache, plan: Trajectory
) -> tuple[Trajectory, OptimizationReport]:
    """The whole-motion optimization from the search's plan (module docstring).

    Args:
        problem: The planning problem.
        settings: The planner's settings (``optimizer``, ``optimize_time_limit``).
        solvers: The robot's solvers.
        plan: The search's plan, forward in time.

    Returns:
        The plan to keep (the optimized motion or ``plan``) and the report.
    """
    from . import optimize  # CasADi

    robot, limits = problem.robot, problem.limits
    t0 = time.perf_counter()
    effort = plan.effort_ratio(robot, limits) or 0.0
    start = {"search_duration": float(plan.t[-1]), "search_effort_ratio": effort}
    if problem.collision is not None and not problem.gives_distances():
        reason = "the collision hook gives no distances (a CollisionModel does)"
        status = OptimizationStatus.SKIPPED
        return plan, OptimizationReport(status, **start, time=0.0, reason=reason)
    try:
        motion = optimize.optimize_motion(
            robot,
            limits,
            problem.boundary(),
            initial=plan.motion(),
            effort=limits.effort,
            collision=problem.collision,
            settings=settings.optimizer,
            solvers=solvers.motion(),
            deadline=t0 + settings.optimize_time_limit,
            feasible=effort <= 1.0,
        )
    except optimize.OptimizationFailed as exc:
        status, elapsed = OptimizationStatus.FAILED, time.perf_counter() - t0
        return plan, OptimizationReport(status, **start, time=elapsed, reason=str(exc))
    found = {
        "duration": float(motion.t[-1]),
        "rounds": motion.rounds,
        "iterations": motion.iterations,
        "time": time.perf_counter() - t0,
        "robust": None if motion.robust is None else motion.robust.to_dict(),
    }
    # a robust motion is kept when the shortest motion it was chosen against is shorter
    # than the plan (it may itself be up to its slack longer)
    shortest = motion.t[-1] if motion.robust is None else motion.robust.nominal_duration
    if shortest >= plan.t[-1] and effort <= 1.0:
        return plan, OptimizationReport(OptimizationStatus.KEPT, **start, **found)
    trajectory = motion_trajectory(problem, motion, plan.record)
    return trajectory, OptimizationReport(OptimizationStatus.OPTIMIZED, **start, **found)


def shorten_repair(
    problem: PlanningProblem,
    settings: PlannerSettings,
    solvers: SolverCache,
    repaired: Trajectory,
    repair: OptimizationReport,
) -> tuple[Trajectory, OptimizationReport]:
    """:func:`shorten` of a repaired connection whose rounds its attempt's cap ended
    (``steer_time_limit``): the rounds go on from it within ``optimize_time_limit``.

    Args:
        problem: The planning problem.
        settings: The planner's settings.
        solvers: The robot's solvers.
        repaired: The repair's verified motion, forward in time.
        repair: The repair's report.

    Returns:
        The plan to keep and one report of both: the repair's start, the rounds and
        time of both, ``repaired`` set.
    """
    plan, report = shorten(problem, settings, solvers, repaired)
    if report.status is not OptimizationStatus.OPTIMIZED:  # the repair's motion stays
        return repaired, replace(repair, time=repair.time + report.time)
    return plan, replace(
        report,
        search_duration=repair.search_duration,
        search_effort_ratio=repair.search_effort_ratio,
        time=repair.time + report.time,
        rounds=(repair.rounds or 0) + (report.rounds or 0),
        iterations=(repair.iterations or 0) + (report.iterations or 0),
        repaired=True,
    )
