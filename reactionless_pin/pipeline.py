"""Scenario in, checked trajectory out: the path the command line and notebooks share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from . import __version__
from .capture import CaptureState, solve_capture
from .collision import CollisionModel
from .connect import OptimizationStatus
from .errors import CheckFailed, LimitsExceeded, UnsafeTrajectory
from .limits import Limits
from .planner import PlanResult, plan
from .record import PlanRecord
from .retime import retime_trajectory
from .robot import SpaceRobot
from .scenario import (
    Scenario,
    collision_model,
    joint_order_hints,
    limits_for,
    load_scenario,
    scenario_to_dict,
    validate_against,
)
from .settings import PlannerSettings
from .trajectory import LIMIT_GATES, CheckReport, Trajectory
from .verdict import Tolerances

__all__ = [
    "Outcome",
    "Prepared",
    "capture_state",
    "collision_model",
    "plan_scenario",
    "prepare",
    "verify_trajectory",
]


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
        opt = p.optimization
        shortened = (OptimizationStatus.OPTIMIZED, OptimizationStatus.KEPT)
        if opt is not None and opt.status in shortened:
            lines.append(
                f"optimized: {opt.search_duration:.3f} s -> {self.trajectory.duration:.3f} s "
                f"in {opt.time:.3f} s ({opt.rounds} rounds)"
            )
        elif opt is not None:
            lines.append(f"optimization {opt.status.value}: {opt.reason} (the search's plan)")
        if opt is not None and opt.robust is not None:
            lines.append(robust_line(opt.robust))
        if out:
            lines.append(f"wrote {out}")
        return "\n".join(lines + [self.report.format()])


def robust_line(robust: dict) -> str:
    """One line on the robust stage's report (``RobustReport.to_dict()``): how much less
    the returned motion turns the base under the stated errors (first order, root mean
    square at capture) and at what duration, or why the shortest motion was kept."""
    nominal, rms = robust["nominal_rms"], robust["rms"]
    if robust["status"] == "improved":
        return (
            f"robust: rms attitude change at capture under the errors {nominal:.3e} -> "
            f"{rms:.3e} rad ({nominal / rms:.2f}x lower), duration "
            f"{robust['nominal_duration']:.3f} -> {robust['duration']:.3f} s "
            f"(at most {robust['max_duration']:.3f} s)"
        )
    return (
        f"robust stage {robust['status']}: {robust.get('reason', '')}; the shortest motion "
        f"is kept (rms attitude change at capture under the errors {nominal:.3e} rad)"
    )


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
    the capture state at exactly that time (paper Section IV). The result must
    pass the independent check (:func:`verify_trajectory`).

    Raises:
        ScenarioError: The scenario is invalid.
        CaptureUnreachable: The capture state is proved unattainable (a bound or an
            exact refusal at the given configuration; exit code 2).
        CaptureNotFound: The local solve found no capture configuration, or none at
            which the velocity is attainable (exit code 1).
        CollisionError: The start or capture configuration is in collision.
        PlanningFailed: The planner ran out of budget.
        UnsafeTrajectory: The (retimed) result comes closer to a collision than the margin.
        LimitsExceeded: The (retimed) result exceeds a limit on its samples.
        InfeasibleDuration: ``[timing] duration`` is below the proved lower bound of
            every scaling (exit code 2).
        DurationNotFound: ``[timing] duration`` is above that bound but below the
            shortest scaling found (exit code 1).
        CheckFailed: The (retimed) result fails another gate of the verdict.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    settings = sc.planner if seed is None else replace(sc.planner, seed=seed)
    p = prepare(sc)
    result = p.plan(
        sc.start,
        settings,
        progress=progress,
        record=_origin(replace(sc, planner=settings), p.robot),
    )
    trajectory = result.trajectory
    if sc.timing.duration is not None:
        trajectory = retime_trajectory(
            p.robot, trajectory, sc.timing.duration, limits=p.limits
        ).trajectory
    report = verify_trajectory(trajectory, p.robot, limits=p.limits, collision=p.collision)
    return Outcome(sc, p.robot, result, trajectory, report)


@dataclass(frozen=True)
class Prepared:
    """What planning needs of a scenario, validated (:func:`prepare`).

    Attributes:
        robot: The robot, with the scenario's planar flag.
        limits: Per-joint limits.
        capture: The capture state.
        collision: The collision model (obstacles, margin, ignored pairs).
    """

    robot: SpaceRobot
    limits: Limits
    capture: CaptureState
    collision: CollisionModel

    def plan(
        self,
        start: np.ndarray,
        settings: PlannerSettings,
        *,
        progress: Callable[[int, float, float], None] | None = None,
        record: PlanRecord | None = None,
    ) -> PlanResult:
        """:func:`~reactionless_pin.planner.plan` from rest at ``start`` [rad] to this
        capture state, within these limits and collision model, with its ``progress``
        and ``record``. The result is not checked (:func:`verify_trajectory` does)."""
        return plan(
            self.robot,
            start,
            self.capture,
            self.limits,
            settings=settings,
            collision=self.collision,
            progress=progress,
            record=record,
        )


def prepare(sc: Scenario) -> Prepared:
    """Robot, limits, capture state and collision model of a scenario, start and capture free.

    Raises:
        ScenarioError: The scenario does not fit its robot (joints, frames).
        RobotError: The URDF does not load.
        CaptureUnreachable: The capture state is proved unattainable (a bound or an
            exact refusal at the given configuration; exit code 2).
        CaptureNotFound: The local solve found no capture configuration, or none at
            which the velocity is attainable (exit code 1).
        LimitViolation: The start or capture state lies outside the joint limits.
        CollisionError: The start or capture configuration is in collision.

    An error that a per-joint list in the wrong order can cause says so
    (:func:`~reactionless_pin.scenario.joint_order_hints`).
    """
    robot = SpaceRobot.from_urdf(sc.robot.urdf, planar=sc.robot.planar)
    with joint_order_hints(sc, robot):
        validate_against(sc, robot)
        limits = limits_for(sc, robot)
        capture = capture_state(sc, robot)
        collision = collision_model(sc, robot)
        collision.check_state(sc.start, capture.com, "start")
        collision.check_state(capture.theta, capture.com, "capture")
    return Prepared(robot, limits, capture, collision)


def capture_state(sc: Scenario, robot: SpaceRobot) -> CaptureState:
    """The capture state a scenario describes (:func:`~reactionless_pin.capture.solve_capture`).

    Raises:
        CaptureUnreachable: The capture state is proved unattainable (a bound or an
            exact refusal at the given configuration; exit code 2).
        CaptureNotFound: The local solve found no capture configuration, or none at
            which the velocity is attainable (exit code 1).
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


def verify_trajectory(
    trajectory: Trajectory,
    robot: SpaceRobot,
    *,
    limits: Limits | None = None,
    collision: CollisionModel | None = None,
) -> CheckReport:
    """The independent check (:meth:`Trajectory.check`), which a result must pass.

    A trajectory the toolkit computed is handed out only if it passes every gate
    of the verdict at the toolkit's own bounds: reactionless at the samples
    (≤ 1e-12 rad/s) and between them (≤ 1e-6 rad/s), its samples consistent,
    within every limit on its samples and their finite differences, at rest at the
    start and exactly at the capture state, and (with a collision model) no sample
    or interpolated midpoint closer than the margin.

    Args:
        trajectory: The computed trajectory.
        robot: Its robot.
        limits: The limits; the trajectory's recorded ones if None.
        collision: The collision model; clearance is not checked if None.

    Returns:
        The report (it passed every gate at the toolkit's own bounds,
        :meth:`~reactionless_pin.verdict.Tolerances.own`).

    Raises:
        UnsafeTrajectory: A sample comes closer to a collision than the margin.
        LimitsExceeded: A limit is exceeded (each one named with its ratio).
        CheckFailed: Another gate fails (named, with its figure and bound): the base
            rate at or between the samples, the attitude, the consistency of the
            samples, the start or the capture state.
        InputError: No limits given or recorded; the robot does not match.
    """
    report = trajectory.check(
        robot, limits=limits, collision=collision, tolerances=Tolerances.own()
    )
    if report.ok:
        return report
    failed = {g.key: g for g in report.failed}
    if "clearance" in failed:
        raise UnsafeTrajectory(report.min_clearance, report.clearance_pair, collision.margin)
    limits_failed = [failed[key] for key in LIMIT_GATES if key in failed]
    if limits_failed:
        exceeded = {
            g.label if g.key != "effort" else f"joint torque (effort) of {g.where}": g.value
            for g in limits_failed
            if g.key != "joint_limits"
        }
        raise LimitsExceeded(exceeded, "joint_limits" in failed)
    raise CheckFailed({k: (g.value, g.bound) for k, g in failed.items()}, report.reason())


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
