"""Scenario in, checked trajectory out: the path the command line and notebooks share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from . import __version__
from .capture import solve_capture
from .collision import CollisionModel
from .errors import UnsafeTrajectory
from .planner import PlannerSettings, PlanResult, plan
from .robot import SpaceRobot
from .robot_data import package_dirs
from .scenario import Scenario, limits_for, load_scenario, scenario_to_dict, validate_against
from .trajectory import CheckReport, Trajectory


@dataclass
class Outcome:
    """A planned scenario: the trajectory, the planner's statistics and the check report."""

    scenario: Scenario
    robot: SpaceRobot
    plan: PlanResult
    trajectory: Trajectory
    report: CheckReport

    def summary(self, out: str | None = None) -> dict:
        """Statistics for ``--json``."""
        return {
            "scenario": self.scenario.name,
            "out": out,
            "planner": self.plan.summary(),
            "check": self.report.to_dict(),
        }

    def format(self, out: str | None = None) -> str:
        """Human-readable summary."""
        p = self.plan
        head = (
            f"planned {self.scenario.name}: {p.nodes} nodes, {p.iterations} extensions "
            f"({p.rejected} cut by collisions) in {p.elapsed:.3f} s"
        )
        lines = [head]
        if out:
            lines.append(f"wrote {out}")
        return "\n".join(lines + [self.report.format()])


def collision_model(sc: Scenario, robot: SpaceRobot) -> CollisionModel:
    """Self-collision and the scenario's obstacles, with its margin and ignored pairs."""
    return CollisionModel.from_robot(
        robot,
        obstacles=sc.obstacles,
        margin=sc.collision.margin,
        ignore_pairs=sc.collision.ignore_pairs,
        package_dirs=package_dirs(),
    )


def plan_scenario(
    scenario: str | Path | Scenario,
    seed: int | None = None,
    progress: Callable[[int, float, float], None] | None = None,
) -> Outcome:
    """Load (if needed), validate, plan and check a scenario.

    Args:
        scenario: A scenario file, a built-in name, or a loaded :class:`Scenario`.
        seed: Overrides ``planner.seed``.
        progress: Progress callback of :func:`reactionless_pin.planner.plan`.

    With ``[timing] duration`` the planned trajectory is retimed to arrive at
    the capture state at exactly that time (paper Section IV).

    Raises:
        ScenarioError: The scenario is invalid.
        CaptureUnreachable: The capture state cannot be attained.
        CollisionError: The start or capture configuration is in collision.
        PlanningFailed: The planner ran out of budget.
        UnsafeTrajectory: The (retimed) result comes closer to a collision than the margin.
        InfeasibleDuration: ``[timing] duration`` is below the minimum reachable.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    robot = SpaceRobot.from_urdf(sc.robot.urdf, planar=sc.robot.planar)
    validate_against(sc, robot)
    limits = limits_for(sc, robot)
    cap = sc.capture
    frames = list(sc.robot.end_effectors)
    capture = solve_capture(
        robot,
        sc.start,
        frames,
        joints=cap.joints,
        ee_position=cap.ee_position,
        ee_orientation=cap.ee_orientation,
        ee_velocity=cap.ee_velocity,
        joint_velocity=cap.joint_velocity,
    )
    spec = sc.planner
    settings = PlannerSettings(
        seed=spec.seed if seed is None else seed,
        goal_bias=spec.goal_bias,
        goal_tolerance=spec.goal_tolerance,
        time_limit=spec.time_limit,
        exact_start=spec.exact_start,
    )
    meta = {
        "scenario": scenario_to_dict(replace(sc, planner=replace(spec, seed=settings.seed))),
        "urdf": str(robot.urdf_path),
        "planar": robot.planar,
        "end_effectors": frames,
        "seed": settings.seed,
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
        "version": __version__,
    }
    collision = collision_model(sc, robot)
    collision.check_state(sc.start, capture.com, "start")
    collision.check_state(capture.theta, capture.com, "capture")
    result = plan(
        robot,
        sc.start,
        capture,
        limits,
        settings=settings,
        collision=collision,
        progress=progress,
        meta=meta,
    )
    trajectory = result.trajectory
    if sc.timing.duration is not None:
        from .retime import retime_trajectory

        trajectory = retime_trajectory(
            robot, trajectory, sc.timing.duration, limits=limits
        ).trajectory
    report = trajectory.check(robot, limits, collision=collision)
    if report.collision_free is False:
        # Never hand out a colliding trajectory (e.g. a retimed sample between knots).
        raise UnsafeTrajectory(report.min_clearance, report.clearance_pair, collision.margin)
    return Outcome(sc, robot, result, trajectory, report)
