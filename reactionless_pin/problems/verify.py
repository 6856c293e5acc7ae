"""The independent check of a problem folder: its scenario is valid, its witness feasible."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..collision import CollisionModel
from ..dynamics import joint_torques
from ..pipeline import prepare
from ..robot import SpaceRobot
from ..scenario import Scenario, collision_model, load_scenario
from ..trajectory import CheckReport, Trajectory
from .folder import SCENARIO_FILE, WITNESS_FILE

#: Largest base angular rate [rad/s] a witness may show at its samples (DESIGN.md).
BASE_RATE_TOL = 1e-12
#: Largest capture error [rad, rad/s] between the witness's last sample and the
#: scenario (both written with full precision: 0 in practice).
CAPTURE_TOL = 1e-12


@dataclass(frozen=True)
class Verification:
    """Independent check of a problem folder (:func:`verify_problem`).

    Attributes:
        report: :meth:`Trajectory.check` of the witness against the scenario's
            limits, start, capture and collision model.
        torque_ratio: Largest witness torque over the URDF effort limit, any joint.
        blocked_at: First s on a grid of the straight path ``(1-s) θ0 + s θT``
            where the robot penetrates an obstacle; None if it never does (or
            there is no obstacle).
        failures: What is wrong; empty when the witness proves the problem feasible.
    """

    report: CheckReport
    torque_ratio: float
    blocked_at: float | None
    failures: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """Whether the witness proves the problem feasible (and any obstacle blocks)."""
        return not self.failures


def verify_problem(folder: str | Path) -> Verification:
    """Verify a problem folder from its files: the scenario is valid, the witness feasible.

    Loads ``scenario.toml`` (and the URDF it names) as the planner would
    (:func:`~reactionless_pin.pipeline.prepare`), and
    ``witness.npz``; requires: base rate ≤ ``BASE_RATE_TOL`` at every sample
    (base twist from the CRBA base block, not from the reaction matrix), every
    limit respected (finite differences, at rest before t = 0), clearance ≥ the
    margin at every sample (python-fcl, obstacles included), the first sample
    exactly the start, the last the capture state (≤ ``CAPTURE_TOL``), torques
    within the URDF effort limits, and every obstacle problem's straight path
    blocked by an obstacle.

    Args:
        folder: A folder written by :func:`~reactionless_pin.problems.write_problem`.

    Returns:
        The verification; ``ok`` tells whether it passed.

    Raises:
        ScenarioError: The scenario is invalid.
        CaptureUnreachable: The capture velocity rotates the base.
        LimitViolation: The start or capture state lies outside the joint limits.
        CollisionError: The start or capture state is in collision.
        TrajectoryFileError: The witness file violates the contract.
    """
    folder = Path(folder)
    sc = load_scenario(folder / SCENARIO_FILE)
    p = prepare(sc)
    witness = Trajectory.load(folder / WITNESS_FILE)
    report = witness.check(
        p.robot,
        limits=p.limits,
        start=sc.start,
        capture=(p.capture.theta, p.capture.theta_dot),
        collision=p.collision,
    )
    torque = joint_torques(p.robot, witness, warn=False)
    blocked = _blocked_at(sc, p.robot, p.collision, p.capture.com) if sc.obstacles else None
    checks = {
        f"base rate {report.max_base_rate:.3g} rad/s > {BASE_RATE_TOL:g}": (
            report.max_base_rate <= BASE_RATE_TOL
        ),
        "the witness violates a limit": report.limits_ok,
        f"the witness comes within {report.min_clearance:.4g} m of collision": bool(
            report.collision_free
        ),
        f"the witness starts {report.start_error:.3g} rad off the start": report.start_error == 0,
        f"the witness ends {report.capture_error:.3g} off the capture state": (
            report.capture_error <= CAPTURE_TOL
        ),
        f"witness torques exceed the URDF effort: {torque.exceeded}": not torque.exceeded,
        "the obstacles do not block the straight path": not sc.obstacles or blocked is not None,
    }
    failures = tuple(why for why, ok in checks.items() if not ok)
    return Verification(report, float(torque.ratio.max()), blocked, failures)


def _blocked_at(
    sc: Scenario, robot: SpaceRobot, collision: CollisionModel, com: np.ndarray
) -> float | None:
    """First s in 0, 0.01, ..., 1 where the straight path penetrates an obstacle."""
    links = sorted(set(collision.links))
    only_obstacles = replace(
        sc.collision, margin=0.0, ignore_pairs=tuple(itertools.combinations(links, 2))
    )
    model = collision_model(replace(sc, collision=only_obstacles), robot)
    start, capture = sc.start, sc.capture.joints
    for s in np.linspace(0.0, 1.0, 101):
        if model.clearance((1 - s) * start + s * capture, com).distance < 0:
            return float(s)
    return None
