"""Scenario in, checked trajectory out: the path the command line and notebooks share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from . import __version__
from .capture import CaptureState, solve_capture
from .errors import UnsafeTrajectory
from .planner import PlanResult, plan
from .record import PlanRecord
from .retime import retime_trajectory
from .robot import SpaceRobot
from .scenario import (
    Scenario,
    collision_model,
    limits_for,
    load_scenario,
    scenario_to_dict,
    validate_against,
)
from .trajectory import CheckReport, Trajectory

__all__ = ["Outcome", "capture_state", "collision_model", "plan_scenario"]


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


def plan_scenario(
    scenario: str | Path | Scenario,
    *,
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
    settings = sc.planner if seed is None else replace(sc.planner, seed=seed)
    robot = SpaceRobot.from_urdf(sc.robot.urdf, planar=sc.robot.planar)
    validate_against(sc, robot)
    limits = limits_for(sc, robot)
    capture = capture_state(sc, robot)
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
        meta=_origin(replace(sc, planner=settings), robot).to_dict(),
    )
    trajectory = result.trajectory
    if sc.timing.duration is not None:
        trajectory = retime_trajectory(
            robot, trajectory, sc.timing.duration, limits=limits
        ).trajectory
    report = trajectory.check(robot, limits=limits, collision=collision)
    if report.collision_free is False:
        # Never hand out a colliding trajectory (e.g. a retimed sample between knots).
        raise UnsafeTrajectory(report.min_clearance, report.clearance_pair, collision.margin)
    return Outcome(sc, robot, result, trajectory, report)


def capture_state(sc: Scenario, robot: SpaceRobot) -> CaptureState:
    """The capture state a scenario describes (:func:`~reactionless_pin.capture.solve_capture`).

    Raises:
        CaptureUnreachable: The capture state cannot be attained.
        LimitViolation: It lies outside the joint limits.
    """
    cap = sc.capture
    return solve_capture(
        robot,
        sc.start,
        list(sc.robot.end_effectors),
        joints=cap.joints,
        ee_position=cap.ee_position,
        ee_orientation=cap.ee_orientation,
        ee_velocity=cap.ee_velocity,
        joint_velocity=cap.joint_velocity,
    )


def _origin(sc: Scenario, robot: SpaceRobot) -> PlanRecord:
    """What the pipeline records of a plan: scenario, robot, settings, seed, version."""
    return PlanRecord(
        scenario_table=scenario_to_dict(sc),
        urdf=str(robot.urdf_path),
        planar=robot.planar,
        end_effectors=tuple(sc.robot.end_effectors),
        seed=sc.planner.seed,
        settings=asdict(sc.planner),
        version=__version__,
    )
