"""Generated problems: valid scenarios, witnesses that prove feasibility, reproducible files.

The module fixture writes a 2-problem suite (a one-arm spatial robot with a
sphere on the straight path, and a two-arm spatial robot); the determinism test
regenerates the first one: three generations in all.
"""

from __future__ import annotations

import itertools
import json
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import tomllib

from reactionless_pin.collision import CollisionModel
from reactionless_pin.dynamics import joint_torques
from reactionless_pin.errors import InputError, PlanningFailed
from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.problems import (
    BASE_RATE_TOL,
    CAPTURE_TOL,
    INDEX_FILE,
    SCENARIO_FILE,
    URDF_FILE,
    WITNESS_FILE,
    Family,
    GenerationFailed,
    GeneratorError,
    GeneratorSettings,
    draw_design,
    family_plan,
    generate_problem,
    problem_seed,
    scenario_toml,
    verify_problem,
    write_suite,
)
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.scenario import limits_for, load_scenario, validate_against
from reactionless_pin.trajectory import Trajectory

SEED = 11
#: Problem 0 has a sphere (the first of an even spread at 1/2), problem 1 none.
SETTINGS = GeneratorSettings(obstacle_fraction=0.5)
FILES = (URDF_FILE, SCENARIO_FILE, WITNESS_FILE)


@pytest.fixture(scope="module")
def suite(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("suite")
    write_suite(folder, 2, SEED, settings=SETTINGS)
    return folder


@pytest.fixture(scope="module")
def index(suite) -> dict:
    return json.loads((suite / INDEX_FILE).read_text())


@pytest.fixture(scope="module")
def folders(suite, index) -> list[Path]:
    return [suite / row["name"] for row in index["problems"]]


def _load(folder: Path):
    sc = load_scenario(folder / SCENARIO_FILE)
    robot = SpaceRobot.from_urdf(sc.robot.urdf)
    return sc, robot, Trajectory.load(folder / WITNESS_FILE)


def _obstacle_only(robot: SpaceRobot, sc, margin: float = 0.0) -> CollisionModel:
    """The scenario's obstacles against the robot, no self-collision pair."""
    links = sorted(set(CollisionModel.from_robot(robot).links))
    return CollisionModel.from_robot(
        robot, sc.obstacles, margin=margin, ignore_pairs=list(itertools.combinations(links, 2))
    )


# ------------------------------------------------------------------- families
def test_family_plan_of_50_has_the_required_mix():
    plan = family_plan(50)
    arms = Counter(f.arms for f in plan)
    assert sum(not f.planar for f in plan) >= 20
    assert sum(f.obstacle for f in plan) >= 10
    assert arms[1] >= 5 and arms[3] >= 5
    combos = {(f.arms, f.planar) for f in plan}
    assert combos == {(a, p) for a in (1, 2, 3) for p in (True, False)}
    assert {f.planar for f in plan if f.obstacle} == {True, False}
    assert family_plan(50) == plan  # no randomness


@pytest.mark.parametrize("share", [0.0, 0.25, 0.3, 0.5, 2 / 3, 1.0])
def test_family_plan_rounds_every_share(share):
    settings = GeneratorSettings(spatial_fraction=share, obstacle_fraction=share)
    for count in (1, 7, 30, 50):
        plan = family_plan(count, settings)
        # round(K share) of the first K problems have an obstacle, for every K.
        assert sum(f.obstacle for f in plan) == int(np.floor(count * share + 0.5))
        rounds = len(range(0, count, 3))
        spatial_rounds = sum(not plan[3 * k].planar for k in range(rounds))
        assert spatial_rounds == int(np.floor(rounds * share + 0.5))


def test_index_lists_the_problems_with_their_fields(suite, index, folders):
    plan = family_plan(2, SETTINGS)
    rows = index["problems"]
    assert index["seed"] == SEED and index["count"] == 2
    assert [r["family"] for r in rows] == [f.tag for f in plan]
    assert [r["seed"] for r in rows] == [problem_seed(SEED, i) for i in range(2)]
    for row, folder, family in zip(rows, folders, plan, strict=True):
        assert all((folder / name).is_file() for name in FILES)
        sc, robot, witness = _load(folder)
        assert (row["arms"], row["planar"], row["has_obstacle"]) == (
            family.arms,
            family.planar,
            family.obstacle,
        )
        assert row["joints"] == robot.n == sum(row["joints_per_arm"])
        assert len(row["joints_per_arm"]) == family.arms
        assert row["null_space_dimension"] == robot.null_space_dimension(sc.start)
        assert row["witness_duration"] == witness.duration
        assert (len(sc.obstacles) == 1) == family.obstacle


# ---------------------------------------------------------------- determinism
def test_same_seed_gives_the_same_bytes(suite, folders, tmp_path):
    again = write_suite(tmp_path, 1, SEED, settings=SETTINGS)[0]
    assert again.name == folders[0].name
    for name in FILES:
        assert (again / name).read_bytes() == (folders[0] / name).read_bytes(), name
    row = json.loads((tmp_path / INDEX_FILE).read_text())["problems"][0]
    assert row == json.loads((suite / INDEX_FILE).read_text())["problems"][0]


# -------------------------------------------------------------------- witness
def test_witness_is_reactionless_within_limits_and_free(folders):
    for folder in folders:
        sc, robot, witness = _load(folder)
        validate_against(sc, robot)
        limits = limits_for(sc, robot)
        collision = CollisionModel.from_robot(robot, sc.obstacles, margin=sc.collision.margin)
        capture = (sc.capture.joints, sc.capture.joint_velocity)
        report = witness.check(
            robot, limits=limits, start=sc.start, capture=capture, collision=collision
        )
        # The base twist recomputed from the CRBA base block at every sample.
        assert report.max_base_rate <= BASE_RATE_TOL
        assert report.limits_ok and report.collision_free
        assert report.start_error == 0.0 and report.capture_error <= CAPTURE_TOL
        assert np.abs(sc.capture.joint_velocity).max() > 0  # capture while moving
        # Rest at t = 0: zero velocity and acceleration (the jerk limit spans t = 0).
        assert not witness.qd[0].any() and not witness.qdd[0].any()


def test_witness_limits_by_finite_differences(folders):
    for folder in folders:
        sc, robot, witness = _load(folder)
        limits = limits_for(sc, robot)
        dt = np.diff(witness.t)
        assert np.allclose(dt, 0.01, rtol=0, atol=1e-12)
        usage = SETTINGS.usage * (1 + 1e-9)
        acc = np.diff(witness.qd, axis=0) / dt[:, None]
        qdd = np.vstack([np.zeros(robot.n), witness.qdd])  # at rest before t = 0
        jerk = np.diff(qdd, axis=0) / 0.01
        assert np.all(np.abs(witness.qd) <= usage * limits.velocity)
        assert np.all(np.abs(acc) <= usage * limits.acceleration)
        assert np.all(np.abs(jerk) <= usage * limits.jerk)
        assert np.all(witness.q >= limits.lower) and np.all(witness.q <= limits.upper)
        # Positions agree with velocities: the trapezoidal rule errs by at most
        # dt²/12 max|θ⃛| per step, and |θ⃛| stays below the jerk limit.
        slope = np.diff(witness.q, axis=0) / dt[:, None]
        mean = 0.5 * (witness.qd[1:] + witness.qd[:-1])
        assert np.all(np.abs(slope - mean) <= 0.01**2 / 12 * limits.jerk)
        d = np.abs(witness.q[-1] - witness.q[0]).max()
        assert SETTINGS.displacement[0] <= d <= SETTINGS.displacement[1] + 0.1


def test_witness_torques_stay_under_the_urdf_effort_with_margin(folders):
    for folder in folders:
        _, robot, witness = _load(folder)
        torques = joint_torques(robot, witness, warn=False)
        assert np.all(np.isfinite(torques.effort_limit))
        # Effort limits are at least effort_factor times every peak torque.
        assert torques.ratio.max() <= 1 / SETTINGS.effort_factor


# ------------------------------------------------------------------ the robot
def test_joint_order_differs_from_the_file_order(folders):
    sc, robot, witness = _load(folders[1])  # two arms
    root = ET.parse(sc.robot.urdf).getroot()
    in_file = [j.get("name") for j in root.iter("joint") if j.get("type") == "revolute"]
    assert sorted(in_file) == sorted(robot.joint_names)
    assert in_file != robot.joint_names
    assert witness.joint_names == robot.joint_names
    # The scenario's vectors are in the robot's order: the witness (saved in
    # that order) starts at the start and ends at the capture, exactly.
    assert np.array_equal(witness.q[0], sc.start)
    assert np.array_equal(witness.q[-1], sc.capture.joints)


def test_generated_robots_have_limits_efforts_and_boxes(folders):
    for folder in folders:
        _, robot, _ = _load(folder)
        assert np.all(robot.upper - robot.lower > 0) and np.all(np.abs(robot.lower) <= 3.0)
        assert np.all(np.isfinite(robot.velocity_limit)) and np.all(robot.effort_limit > 0)
        collision = CollisionModel.from_robot(robot)
        links = {f.name for f in robot.model.frames if f.type == pin.FrameType.BODY}
        # One box per link with mass (bus and arm links); the tips have none.
        assert len(collision.links) == robot.n + 1 and set(collision.links) <= links


def test_planar_design_loads_as_planar(tmp_path):
    settings = GeneratorSettings()
    for seed, arms in ((0, 1), (1, 3)):
        family = Family(arms, True, False)
        design = draw_design(np.random.default_rng(seed), family, settings, "planar")
        path = tmp_path / f"planar{seed}.urdf"
        path.write_text(design.urdf(dict.fromkeys(design.joint_names, 10.0)))
        robot = SpaceRobot.from_urdf(path)
        assert robot.planar and np.allclose(np.abs(robot.plane_normal), [0, 0, 1])
        assert settings.planar_joints[0] <= robot.n <= settings.planar_joints[1]
        assert robot.null_space_dimension() == robot.n - 1
        assert len(design.arms) == arms


# ------------------------------------------------------------------- obstacle
def test_sphere_blocks_the_straight_path_but_not_the_witness(folders):
    sc, robot, witness = _load(folders[0])
    assert [o.shape for o in sc.obstacles] == ["sphere"]
    com = np.asarray(witness.record.com)
    model = _obstacle_only(robot, sc)
    along_witness = min(model.clearance(theta, com).distance for theta in witness.q)
    assert along_witness > sc.collision.margin
    straight = [
        model.clearance((1 - s) * sc.start + s * sc.capture.joints, com)
        for s in np.linspace(0, 1, 201)
    ]
    assert min(c.distance for c in straight) < 0
    assert {c.pair for c in straight if c.distance < 0} <= {
        (link, "sphere") for link in model.links
    } | {("sphere", link) for link in model.links}


# ------------------------------------------------------------------- scenario
def test_scenario_file_follows_the_contract(folders):
    for folder in folders:
        data = tomllib.loads((folder / SCENARIO_FILE).read_text())
        assert "planner" not in data and "timing" not in data
        assert data["robot"]["urdf"] == URDF_FILE
        assert data["collision"] == {"margin": SETTINGS.margin}
        sc, robot, _ = _load(folder)
        validate_against(sc, robot)
        assert sc.name == folder.name
        assert all(robot.model.existFrame(ee) for ee in sc.robot.end_effectors)


def test_plan_scenario_accepts_a_generated_scenario(folders):
    sc = load_scenario(folders[1] / SCENARIO_FILE)
    short = replace(sc, planner=replace(sc.planner, time_limit=0.5))
    try:
        outcome = plan_scenario(short)
    except PlanningFailed:
        return  # planning may fail within the budget; the scenario was accepted
    assert outcome.trajectory.joint_names == outcome.robot.joint_names


def test_verification_fails_on_a_wrong_witness(folders, tmp_path):
    sc, robot, witness = _load(folders[1])
    for name in FILES:
        (tmp_path / name).write_bytes((folders[1] / name).read_bytes())
    assert verify_problem(tmp_path).ok
    bent = replace(witness, qd=witness.qd + 1e-6 * (np.arange(robot.n) == 0))
    bent.save(tmp_path / WITNESS_FILE)
    failures = verify_problem(tmp_path).failures
    assert any("base rate" in f for f in failures)


def test_verification_fails_when_the_sphere_does_not_block(folders, tmp_path):
    for name in FILES:
        (tmp_path / name).write_bytes((folders[0] / name).read_bytes())
    data = tomllib.loads((tmp_path / SCENARIO_FILE).read_text())
    data["obstacles"][0]["position"] = [50.0, 0.0, 0.0]
    (tmp_path / SCENARIO_FILE).write_text(scenario_toml(data))
    assert verify_problem(tmp_path).failures == ("the obstacles do not block the straight path",)


def test_toml_writer_round_trips_exactly():
    data = {
        "name": 'a "quoted" \\ näme',
        "flag": True,
        "robot": {"urdf": "robot.urdf", "end_effectors": ["a", "b"]},
        "start": {"joints": [0.1 + 0.2, -0.0, 1e-300, 1e16, 2.5e-7, 3]},
        "capture": {"joints": {"j 1": 5e-324, "j2": -1.7976931348623157e308}},
        "obstacles": [{"shape": "sphere", "size": [0.1]}, {"shape": "box", "size": [1.0] * 3}],
        "collision": {"margin": 0.02},
    }
    text = scenario_toml(data, "two\nlines")
    assert tomllib.loads(text) == data  # floats as repr: every bit comes back
    assert text.startswith("# two\n# lines\n")
    with pytest.raises(TypeError):
        scenario_toml({"limits": {"jerk": object()}})


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "field, value",
    [
        ("arms", (0, 2)),
        ("arms", (2, 1)),
        ("spatial_joints", (3, 8)),  # a spatial robot needs more than 3 joints
        ("usage", 0.0),
        ("obstacle_fraction", 1.5),
        ("acceleration", (0.0, 1.0)),
        ("position", (1.0, 4.0)),
        ("attempts", 0),
    ],
)
def test_bad_settings_name_the_field(field, value):
    with pytest.raises(GeneratorError) as info:
        GeneratorSettings(**{field: value})
    assert info.value.setting == field and info.value.value == value
    assert field in str(info.value) and info.value.allowed


def test_bad_seed_and_count_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="seed"):
        generate_problem(-1)
    with pytest.raises(InputError, match="count"):
        write_suite(tmp_path, 0, 0)


def test_impossible_settings_fail_with_the_reasons():
    # No start within +-3 rad can move 10 rad (max-norm) inside its limits.
    settings = GeneratorSettings(displacement=(10.0, 10.0), attempts=2, witness_tries=2)
    with pytest.raises(GenerationFailed) as info:
        generate_problem(0, family=Family(1, True, False), settings=settings)
    assert info.value.attempts == 2 and sum(info.value.reasons.values()) == 2
    assert "seed 0" in str(info.value)


def test_bad_family_is_an_input_error():
    with pytest.raises(InputError, match="1 to 4 arms"):
        Family(5, True, False)
