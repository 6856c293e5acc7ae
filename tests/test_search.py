"""Parts of the search stage: the goal share, the connection score, the steering schedule."""

from __future__ import annotations

import numpy as np
import pytest

from reactionless_pin.settings import PlannerSettings

from .conftest import TABLE1_CAPTURE, TABLE1_START


def test_goal_share_decays_while_the_descent_stalls_and_recovers():
    from reactionless_pin.search import BIAS_DECAY, MIN_BIAS, GoalBias

    bias = GoalBias(0.5)
    assert bias.share == 0.5
    bias.record(improved=False)
    bias.record(improved=False)
    assert bias.share == pytest.approx(0.5 * BIAS_DECAY**2)
    for _ in range(200):
        bias.record(improved=False)
    assert bias.share == MIN_BIAS
    bias.record(improved=True)
    assert bias.share == 0.5
    paper = GoalBias(1.0)  # the paper's setting never explores
    for _ in range(10):
        paper.record(improved=False)
    assert paper.share == 1.0


def test_connection_score_separates_allowed_and_forbidden_displacements(planar_robot):
    """Allowed (null-space) displacements cost ALLOWED_WEIGHT per rad; a forbidden one
    costs the radius of the loop that makes it, which grows like its square root."""
    from reactionless_pin.search import ALLOWED_WEIGHT, SteeringSchedule
    from reactionless_pin.symbolic import SymbolicRobot

    start = TABLE1_START
    schedule = SteeringSchedule(planar_robot, start, PlannerSettings(), SymbolicRobot(planar_robot))
    assert schedule.score(start) == 0.0
    R = planar_robot.reaction_matrix(start)
    allowed = planar_robot.project(start, np.array([0.3, -0.2, 0.1, 0.0, 0.2, -0.1]))
    # R d of a null-space d is round-off, ≤ 1e-14 |R| |d| here, and the loop radius
    # grows like its square root: that much loop is allowed on top
    b_max = 1e-14 * np.abs(R).max() * np.linalg.norm(allowed)
    roundoff = np.sqrt(2 * np.sqrt(b_max**2 * schedule.G_inv[0, 0]) / np.pi)
    assert roundoff < 1e-6
    assert abs(schedule.score(start + allowed) - ALLOWED_WEIGHT * np.linalg.norm(allowed)) <= (
        roundoff + 1e-15
    )
    forbidden = np.linalg.pinv(R) @ np.array([1.0])  # a pure row-space displacement
    small, large = (
        schedule.score(start + 1e-3 * forbidden),
        schedule.score(start + 4e-3 * forbidden),
    )
    assert small > 0 and large == pytest.approx(2 * small, rel=1e-9)  # √4 = 2
    # a forbidden part needs a loop much wider than itself
    assert small > 10 * np.linalg.norm(1e-3 * forbidden)


def test_a_plateau_of_the_best_score_triggers_the_first_attempt(planar_robot):
    """The first steering attempt comes when the best score has not improved by
    PLATEAU_GAIN for PLATEAU extensions, long before connect_every, but only from a score
    within PLATEAU_RADIUS (a wider loop mostly runs into its cap)."""
    from reactionless_pin.extend import KnotState
    from reactionless_pin.search import PLATEAU, PLATEAU_RADIUS, SteeringSchedule
    from reactionless_pin.symbolic import SymbolicRobot
    from reactionless_pin.tree import Tree

    settings = PlannerSettings()
    assert settings.connect_every > 2 * PLATEAU
    n = planar_robot.n
    for score, fires in ((0.5 * PLATEAU_RADIUS, True), (2.0 * PLATEAU_RADIUS, False)):
        schedule = SteeringSchedule(
            planar_robot, TABLE1_START, settings, SymbolicRobot(planar_robot)
        )
        tree = Tree(KnotState(TABLE1_CAPTURE, np.zeros(n), np.zeros(n)), score)
        chosen = [schedule.choose(tree, i, stalled=False) for i in range(1, 2 * PLATEAU)]
        if fires:
            # the best score was set at iteration 1: the plateau is complete PLATEAU later
            assert chosen.index(0) == PLATEAU and chosen.count(0) == 1
        else:
            assert chosen == [None] * len(chosen)
