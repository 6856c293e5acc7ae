"""The connection stage: the planning problem, the reports, the connector's caps."""

from __future__ import annotations

import json

import numpy as np
import pytest

from reactionless_pin.capture import CaptureState
from reactionless_pin.collision import CollisionModel
from reactionless_pin.connect import (
    CAP_GROWTH,
    ConnectionKind,
    Connector,
    OptimizationReport,
    OptimizationStatus,
    PlanningProblem,
    SolverCache,
)
from reactionless_pin.extend import KnotState
from reactionless_pin.settings import PlannerSettings
from reactionless_pin.tree import Tree

from .conftest import TABLE1_START


class FirstInvalidOnly:
    """A collision hook that gives the first invalid knot and no distances."""

    def __init__(self):
        self.seen = []

    def first_collision(self, thetas, com):
        self.seen.append(np.asarray(com))
        return None


def _problem(robot, limits, collision=None) -> PlanningProblem:
    """The start of Table 1, and a capture at rest a null-space step of 0.05 rad away."""
    start = np.array(TABLE1_START)
    step = robot.project(start, np.array([0.3, -0.2, 0.1, 0.0, 0.2, -0.1]))
    theta = start + 0.05 * step / np.abs(step).max()
    zero = np.zeros(3)
    capture = CaptureState(theta, np.zeros(robot.n), np.ones(3), zero, zero[None], zero[None], 0.0)
    return PlanningProblem(robot, start, capture, limits, collision)


def test_the_problem_checks_at_the_capture_com_and_knows_what_gives_distances(
    planar_robot, planar_limits
):
    assert _problem(planar_robot, planar_limits).validity() is None
    hook = FirstInvalidOnly()
    problem = _problem(planar_robot, planar_limits, hook)
    assert problem.validity()(np.zeros((2, planar_robot.n))) is None
    assert np.array_equal(hook.seen[0], np.ones(3))  # the capture state's COM
    assert not problem.gives_distances()
    model = CollisionModel.from_robot(planar_robot, margin=0.01)
    assert _problem(planar_robot, planar_limits, model).gives_distances()


def test_the_optimization_report_keeps_the_keys_of_the_json_summary():
    """Unset fields are left out, the status is its value, a repair is
    ``connection: "repaired"``: the keys ``--json`` and batch tables have always had."""
    skipped = OptimizationReport(OptimizationStatus.SKIPPED, 2.0, 0.5, 0.0, reason="no distances")
    assert skipped.to_dict() == {
        "status": "skipped",
        "search_duration": 2.0,
        "search_effort_ratio": 0.5,
        "time": 0.0,
        "reason": "no distances",
    }
    repaired = OptimizationReport(
        OptimizationStatus.OPTIMIZED, 3.0, 0.9, 1.5, duration=2.5, rounds=4, iterations=80,
        repaired=True,
    )  # fmt: skip
    out = repaired.to_dict()
    assert out["connection"] == "repaired" and "repaired" not in out and "reason" not in out
    assert json.loads(json.dumps(out)) == out


@pytest.mark.parametrize(
    ("status", "effort", "unflyable"),
    [
        (OptimizationStatus.FAILED, 1.2, True),
        (OptimizationStatus.FAILED, 1.0, False),  # within the limit: the plan can fly
        (OptimizationStatus.KEPT, 1.2, False),
        (OptimizationStatus.SKIPPED, 1.2, False),
    ],
)
def test_a_plan_is_unflyable_only_when_it_breaks_effort_and_the_optimization_failed(
    status, effort, unflyable
):
    assert OptimizationReport(status, 1.0, effort, 0.0).unflyable is unflyable


def test_a_deadline_failure_grows_the_cap_only_when_the_cap_cut_it(planar_robot, planar_limits):
    """The cap grows after an attempt stopped by its own cap, not after one stopped by the
    budget (a longer cap would not help), nor after a failure that was not a deadline."""
    problem = _problem(planar_robot, planar_limits)
    settings = PlannerSettings(steer_time_limit=1.0)
    connector = Connector(problem, settings, SolverCache(planar_robot), deadline=100.0)
    connector._grow_cap(True, 50.0)  # the cap (at 50 s) came before the budget (100 s)
    assert connector.cap == CAP_GROWTH
    connector._grow_cap(True, 100.0)  # the budget's end
    connector._grow_cap(False, 50.0)  # not a deadline
    assert connector.cap == CAP_GROWTH


def test_the_connector_steers_a_node_exactly_to_the_start(planar_robot, planar_limits):
    """A node near the start at rest: the connection is a steering motion from rest at
    the start to the node's state."""
    problem = _problem(planar_robot, planar_limits)
    settings = PlannerSettings()
    connector = Connector(problem, settings, SolverCache(planar_robot), deadline=np.inf)
    n = planar_robot.n
    tree = Tree(KnotState(problem.capture.theta, np.zeros(n), np.zeros(n)), 0.0)
    connection = connector.connect(tree, 0, radius=0.0)
    assert connection is not None and connection.kind is ConnectionKind.STEERED
    motion = connection.motion
    assert np.abs(motion.theta[0] - problem.start).max() <= 1e-9
    assert np.abs(motion.theta[-1] - problem.capture.theta).max() <= 1e-9
    assert connection.report is None and connector.repairs == 0
