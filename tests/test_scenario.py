"""Tests of reactionless_pin.scenario: loading, validation, robot checks, serialisation."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil

import numpy as np
import pytest

from reactionless_pin.errors import (
    CaptureUnreachable,
    CollisionError,
    LimitViolation,
    ScenarioError,
)
from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.robot import BUILTIN_ROBOTS, SpaceRobot, builtin_robots
from reactionless_pin.scenario import (
    BUILTIN_SCENARIOS,
    builtin_scenarios,
    joint_order_hint,
    joint_order_hints,
    limits_for,
    load_scenario,
    read_scenario_toml,
    scenario_from_dict,
    scenario_to_dict,
    validate_against,
)
from reactionless_pin.settings import OptimizeSettings, PlannerSettings

TABLE1_START = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]
TABLE1_FINAL = [0.7854, -0.7854, 0.5236, -0.7854, 1.0472, 0.5236]

# A valid scenario using every table; each bad-input case edits one line of it.
BASE = """\
name = "base"

[robot]
urdf = "planar_dual_arm"
end_effectors = ["arm1_ee", "arm2_ee"]

[start]
joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]

[capture]
joints = [0.7854, -0.7854, 0.5236, -0.7854, 1.0472, 0.5236]
ee_velocity = [[0.01, -0.02, 0.0], [0.0, 0.015, 0.0]]

[limits]
acceleration = 1.0
jerk = 10.0

[[obstacles]]
shape = "box"
size = [0.4, 0.4, 0.4]
position = [2.0, 1.0, 0.0]

[collision]
margin = 0.0

[planner]
seed = 0
goal_bias = 1.0

[timing]
duration = 4.0
"""

CAPTURE_JOINTS = "joints = [0.7854, -0.7854, 0.5236, -0.7854, 1.0472, 0.5236]"
EE_VEL = "ee_velocity = [[0.01, -0.02, 0.0], [0.0, 0.015, 0.0]]"
EE_POS = "ee_position = [[1.0, 0.5, 0.0], [1.0, -0.5, 0.0]]"
BOX = 'shape = "box"\nsize = [0.4, 0.4, 0.4]'
POSITION = "position = [2.0, 1.0, 0.0]"
ROBOT_TABLE = '[robot]\nurdf = "planar_dual_arm"\nend_effectors = ["arm1_ee", "arm2_ee"]\n'


def write(tmp_path, text, name="scenario.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def edited(old: str, new: str) -> str:
    assert old in BASE, old  # the edit must apply, or the case tests nothing
    return BASE.replace(old, new, 1)


def assert_error(tmp_path, text, key):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    message = str(info.value)
    assert info.value.key == key, message
    assert f"[{key}]" in message
    assert "\n" not in message
    return message


@pytest.fixture(scope="module")
def robot():
    return SpaceRobot.from_urdf("planar_dual_arm")


@pytest.fixture(scope="module")
def table1():
    return load_scenario("planar_table1")


# ---------------------------------------------------------------- the built-in
def test_builtin_loads_by_name_and_by_path(table1):
    assert "planar_table1" in builtin_scenarios()
    by_path = load_scenario(BUILTIN_SCENARIOS / "planar_table1.toml")
    assert scenario_to_dict(by_path) == scenario_to_dict(table1)
    assert table1.name == "planar-table1"
    assert table1.robot.urdf == (BUILTIN_ROBOTS / "planar_dual_arm.urdf").resolve()
    assert table1.robot.end_effectors == ("arm1_ee", "arm2_ee")
    np.testing.assert_array_equal(table1.start, TABLE1_START)
    np.testing.assert_array_equal(table1.capture.joints, TABLE1_FINAL)
    np.testing.assert_array_equal(table1.capture.ee_velocity, [[0.01, -0.02, 0], [0, 0.015, 0]])
    assert table1.capture.ee_position is None and table1.capture.joint_velocity is None
    assert float(table1.limits.acceleration) == 1.0 and float(table1.limits.jerk) == 10.0
    assert table1.limits.velocity is None
    assert table1.planner == PlannerSettings(
        seed=0, goal_bias=1.0, goal_tolerance=0.01, time_limit=60
    )


def test_builtin_is_consistent_with_its_robot(table1, robot):
    validate_against(table1, robot)
    limits = limits_for(table1, robot)
    np.testing.assert_array_equal(limits.acceleration, np.full(6, 1.0))
    np.testing.assert_array_equal(limits.jerk, np.full(6, 10.0))
    np.testing.assert_array_equal(limits.velocity, robot.velocity_limit)  # from the URDF
    np.testing.assert_array_equal(limits.lower, robot.lower)


@pytest.mark.parametrize("name", builtin_scenarios())
def test_builtins_name_their_robot_by_builtin_name(name):
    # A path relative to the scenario would not exist in an installed wheel, where the
    # robots are package data of their own (robot.builtin_robots_dir).
    urdf = read_scenario_toml(BUILTIN_SCENARIOS / f"{name}.toml")["robot"]["urdf"]
    assert urdf in builtin_robots(), urdf
    assert load_scenario(name).robot.urdf == BUILTIN_ROBOTS / f"{urdf}.urdf"


def test_unknown_name_lists_the_builtins(tmp_path):
    with pytest.raises(ScenarioError, match="planar_table1"):
        load_scenario("no_such_scenario")
    with pytest.raises(ScenarioError, match="neither a file"):
        load_scenario(tmp_path / "missing.toml")


# ---------------------------------------------------------------- defaults
def test_defaults_and_accepted_forms(tmp_path):
    text = BASE.replace('name = "base"\n', "").replace("[planner]\nseed = 0\ngoal_bias = 1.0\n", "")
    text = text.replace(
        CAPTURE_JOINTS, EE_POS + "\nee_orientation = [[0, 0, 0, 1.0000005], [0, 0, 1, 0]]"
    )
    text = text.replace(BOX, 'shape = "sphere"\nsize = 0.3') + (
        '\n[[obstacles]]\nshape = "cylinder"\nsize = [0.1, 2.0]\nposition = [0, 3, 0]\n'
        'name = "pole"\norientation = [0, 0, 0.6, 0.8]\n'
    )
    s = load_scenario(write(tmp_path, text, "my_case.toml"))
    assert s.name == "my_case"  # the file stem
    assert s.planner == PlannerSettings()
    # within 1e-6 of unit norm: normalised, to round-off
    np.testing.assert_allclose(np.linalg.norm(s.capture.ee_orientation, axis=1), 1.0, atol=1e-15)
    assert [o.name for o in s.obstacles] == ["obstacle0", "pole"]
    np.testing.assert_array_equal(s.obstacles[0].size, [0.3])
    np.testing.assert_array_equal(s.obstacles[0].orientation, [0, 0, 0, 1])
    assert s.timing.duration == 4.0 and s.collision.margin == 0.0


def test_relative_urdf_resolves_against_the_scenario_folder(tmp_path):
    (tmp_path / "models").mkdir()
    shutil.copy(BUILTIN_ROBOTS / "planar_dual_arm.urdf", tmp_path / "models" / "r.urdf")
    (tmp_path / "cases").mkdir()
    path = write(tmp_path / "cases", edited('"planar_dual_arm"', '"../models/r.urdf"'))
    assert load_scenario(path).robot.urdf == (tmp_path / "models" / "r.urdf").resolve()
    assert_error(tmp_path, edited('"planar_dual_arm"', '"models/nope.urdf"'), "robot.urdf")


def test_to_dict_is_json_and_round_trips(table1):
    data = json.loads(json.dumps(scenario_to_dict(table1)))
    again = scenario_from_dict(data)
    assert scenario_to_dict(again) == scenario_to_dict(table1)


# ---------------------------------------------------------------- bad input
def test_malformed_toml_names_line_and_column(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, edited("jerk = 10.0", "jerk = ")))
    assert "line 16" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "header, key",
    [
        ('name = "base"', "bogus"),
        ("[robot]", "robot.bogus"),
        ("[start]", "start.bogus"),
        ("[capture]", "capture.bogus"),
        ("[limits]", "limits.bogus"),
        ("[[obstacles]]", "obstacles[0].bogus"),
        ("[collision]", "collision.bogus"),
        ("[planner]", "planner.bogus"),
        ("[timing]", "timing.bogus"),
    ],
)
def test_unknown_keys_at_every_level(tmp_path, header, key):
    message = assert_error(tmp_path, edited(header, f"{header}\nbogus = 1"), key)
    assert "allowed keys" in message


def test_typo_suggests_the_key(tmp_path):
    message = assert_error(tmp_path, edited("goal_bias", "goal_bais"), "planner.goal_bais")
    assert "did you mean 'goal_bias'" in message and "time_limit" in message


@pytest.mark.parametrize(
    "old, new, key",
    [
        # missing required keys
        ('urdf = "planar_dual_arm"\n', "", "robot.urdf"),
        ('end_effectors = ["arm1_ee", "arm2_ee"]\n', "", "robot.end_effectors"),
        ("joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]\n", "", "start.joints"),
        ("acceleration = 1.0\n", "", "limits.acceleration"),
        ("jerk = 10.0\n", "", "limits.jerk"),
        (CAPTURE_JOINTS + "\n", "", "capture"),
        ("[limits]\nacceleration = 1.0\njerk = 10.0\n", "", "limits"),
        # wrong types
        ("jerk = 10.0", 'jerk = "10"', "limits.jerk"),
        ('urdf = "planar_dual_arm"', "urdf = 3", "robot.urdf"),
        (
            'end_effectors = ["arm1_ee", "arm2_ee"]',
            'end_effectors = "arm1_ee"',
            "robot.end_effectors",
        ),
        ('["arm1_ee", "arm2_ee"]', '["arm1_ee", "arm1_ee"]', "robot.end_effectors"),
        ("[robot]", "[robot]\nplanar = 1", "robot.planar"),
        ("joints = [2.3562, -1.5708", 'joints = [2.3562, "x"', "start.joints[1]"),
        ("joints = [2.3562, -1.5708", "joints = [2.3562, true", "start.joints[1]"),
        ('name = "base"', "name = 7", "name"),
        (ROBOT_TABLE, 'robot = "planar_dual_arm"\n', "robot"),
        # NaN / inf
        ("acceleration = 1.0", "acceleration = nan", "limits.acceleration"),
        ("joints = [2.3562", "joints = [inf", "start.joints[0]"),
        ("position = [2.0", "position = [-inf", "obstacles[0].position[0]"),
        ("duration = 4.0", "duration = inf", "timing.duration"),
        ("[0.01, -0.02, 0.0]", "[0.01, nan, 0.0]", "capture.ee_velocity[0][1]"),
        # shapes of end-effector vectors (k = 2)
        (EE_VEL, "ee_velocity = [[0.01, -0.02, 0.0]]", "capture.ee_velocity"),
        (EE_VEL, "ee_velocity = [[0.01, -0.02], [0.0, 0.015]]", "capture.ee_velocity[0]"),
        (EE_VEL, "ee_velocity = [0.01, -0.02, 0.0]", "capture.ee_velocity"),
        (CAPTURE_JOINTS, "ee_position = [[1, 0, 0], [1, 0]]", "capture.ee_position[1]"),
        (CAPTURE_JOINTS, EE_POS + "\nee_orientation = [[0, 0, 0, 1]]", "capture.ee_orientation"),
        (
            CAPTURE_JOINTS,
            EE_POS + "\nee_orientation = [[0, 0, 0, 1], [0, 0, 0, 1.001]]",
            "capture.ee_orientation[1]",
        ),
        (
            CAPTURE_JOINTS,
            CAPTURE_JOINTS + "\nee_orientation = [[0, 0, 0, 1], [0, 0, 0, 1]]",
            "capture.ee_orientation",
        ),
        # exclusive alternatives
        (CAPTURE_JOINTS, CAPTURE_JOINTS + "\n" + EE_POS, "capture"),
        (EE_VEL, EE_VEL + "\njoint_velocity = [0, 0, 0, 0, 0, 0]", "capture"),
        # limits
        ("acceleration = 1.0", "acceleration = 0", "limits.acceleration"),
        ("jerk = 10.0", "jerk = -1.0", "limits.jerk"),
        ("acceleration = 1.0", "acceleration = [1, 1, 0, 1, 1, 1]", "limits.acceleration"),
        ("jerk = 10.0", "jerk = 10.0\nvelocity = 0.0", "limits.velocity"),
        ("jerk = 10.0", "jerk = []", "limits.jerk"),
        # planner
        ("goal_bias = 1.0", "goal_bias = 0.0", "planner.goal_bias"),
        ("goal_bias = 1.0", "goal_bias = 1.5", "planner.goal_bias"),
        ("goal_bias = 1.0", "goal_tolerance = 0.0", "planner.goal_tolerance"),
        ("goal_bias = 1.0", "time_limit = -5", "planner.time_limit"),
        ("goal_bias = 1.0", 'exact_start = "yes"', "planner.exact_start"),
        ("seed = 0", "seed = -1", "planner.seed"),
        ("seed = 0", "seed = 1.5", "planner.seed"),
        ("seed = 0", "seed = true", "planner.seed"),
        ("goal_bias = 1.0", "edge_steps = 0", "planner.edge_steps"),
        ("goal_bias = 1.0", "max_nodes = 1.5", "planner.max_nodes"),
        ("goal_bias = 1.0", "h = 0.02", "planner.h"),
        ("goal_bias = 1.0", "lookahead = -0.1", "planner.lookahead"),
        ("goal_bias = 1.0", "optimize_time_limit = 0", "planner.optimize_time_limit"),
        ("goal_bias = 1.0", "optimizer = 3", "planner.optimizer"),
        ("goal_bias = 1.0", "optimizer = { rounds = 0 }", "planner.optimizer.rounds"),
        ("goal_bias = 1.0", "optimizer = { round = 2 }", "planner.optimizer.round"),
        ("goal_bias = 1.0", "optimizer = { spacing = true }", "planner.optimizer.spacing"),
        ("goal_bias = 1.0", "optimizer = { max_segments = 10 }", "planner.optimizer.max_segments"),
        # obstacles
        ('shape = "box"', 'shape = "cone"', "obstacles[0].shape"),
        ("size = [0.4, 0.4, 0.4]", "size = [0.4, 0.4]", "obstacles[0].size"),
        ("size = [0.4, 0.4, 0.4]", "size = 0.4", "obstacles[0].size"),
        (BOX, 'shape = "sphere"\nsize = [0.1, 0.2]', "obstacles[0].size"),
        (BOX, 'shape = "sphere"\nsize = -0.1', "obstacles[0].size[0]"),
        (BOX, 'shape = "cylinder"\nsize = [0.1, 0.2, 0.3]', "obstacles[0].size"),
        (BOX, 'shape = "cylinder"\nsize = [0.1, 0.0]', "obstacles[0].size[1]"),
        ("position = [2.0, 1.0, 0.0]", "position = [2.0, 1.0]", "obstacles[0].position"),
        ("position = [2.0, 1.0, 0.0]\n", "", "obstacles[0].position"),
        (POSITION, POSITION + "\norientation = [0, 0, 0, 2]", "obstacles[0].orientation"),
        ("[[obstacles]]", "[obstacles]", "obstacles"),
        (
            "position = [2.0, 1.0, 0.0]",
            'position = [2.0, 1.0, 0.0]\nname = ""',
            "obstacles[0].name",
        ),
        # collision
        ("margin = 0.0", "margin = -0.01", "collision.margin"),
        ("margin = 0.0", 'ignore_pairs = "base"', "collision.ignore_pairs"),
        ("margin = 0.0", 'ignore_pairs = [["base"]]', "collision.ignore_pairs[0]"),
        ("margin = 0.0", 'ignore_pairs = [["base", 1]]', "collision.ignore_pairs[0]"),
        # timing
        ("duration = 4.0", "duration = 0.0", "timing.duration"),
    ],
)
def test_bad_input_names_the_key(tmp_path, old, new, key):
    assert_error(tmp_path, edited(old, new), key)


def test_duplicate_obstacle_names(tmp_path):
    extra = (
        '\n[[obstacles]]\nshape = "sphere"\nsize = 1.0\nposition = [0, 0, 5]\nname = "obstacle0"\n'
    )
    assert_error(tmp_path, BASE + extra, "obstacles")


# ---------------------------------------------------------------- against the robot
def _with(scenario, **changes):
    """The scenario with fields of its sub-specs replaced, e.g. ``capture__joints=...``."""
    for dotted, value in changes.items():
        outer, _, inner = dotted.partition("__")
        if inner:
            value = dataclasses.replace(getattr(scenario, outer), **{inner: value})
        scenario = dataclasses.replace(scenario, **{outer: value})
    return scenario


@pytest.mark.parametrize(
    "change, key",
    [
        ({"start": np.zeros(5)}, "start.joints"),
        ({"capture__joints": np.zeros(7)}, "capture.joints"),
        ({"capture__joint_velocity": np.zeros(5)}, "capture.joint_velocity"),
        ({"limits__acceleration": np.ones(5)}, "limits.acceleration"),
        ({"limits__velocity": np.ones(7)}, "limits.velocity"),
    ],
)
def test_wrong_lengths_name_both_sizes(table1, robot, change, key):
    with pytest.raises(ScenarioError) as info:
        validate_against(_with(table1, **change), robot)
    message = str(info.value)
    assert info.value.key == key and "6 joints" in message and "joint1, joint2" in message


def test_limits_for_checks_lengths_and_accepts_lists(table1, robot):
    with pytest.raises(ScenarioError) as info:
        limits_for(_with(table1, limits__jerk=np.ones(4)), robot)
    assert info.value.key == "limits.jerk"
    per_joint = np.arange(1.0, 7.0)
    limits = limits_for(
        _with(table1, limits__acceleration=per_joint, limits__velocity=per_joint), robot
    )
    np.testing.assert_array_equal(limits.acceleration, per_joint)
    np.testing.assert_array_equal(limits.velocity, per_joint)


def test_unknown_end_effector_lists_frames(table1, robot):
    with pytest.raises(ScenarioError) as info:
        validate_against(_with(table1, robot__end_effectors=("arm1_ee", "arm3_ee")), robot)
    assert info.value.key == "robot.end_effectors"
    assert "'arm3_ee'" in str(info.value) and "arm2_ee" in str(info.value)


@pytest.mark.parametrize(
    "field, key", [("start", "start.joints"), ("capture__joints", "capture.joints")]
)
def test_joints_outside_limits(table1, robot, field, key):
    theta = np.array(TABLE1_START)
    theta[2] = 4.0  # the URDF limits are +-pi
    with pytest.raises(ScenarioError) as info:
        validate_against(_with(table1, **{field: theta}), robot)
    message = str(info.value)
    assert info.value.key == key and "'joint3'" in message and "3.14159" in message


def test_ignore_pairs_must_be_links(table1, robot):
    ok = _with(table1, collision__ignore_pairs=(("base", "arm1_link1"), ("arm2_link3", "arm2_ee")))
    validate_against(ok, robot)
    for pair in (("base", "arm1_linkx"), ("base", "joint1")):  # a joint is not a link
        with pytest.raises(ScenarioError) as info:
            validate_against(_with(table1, collision__ignore_pairs=(pair,)), robot)
        assert info.value.key == "collision.ignore_pairs[0]" and "arm1_link1" in str(info.value)


# ---------------------------------------------------------------- vectors by joint name
def _table(names, values, order) -> str:
    """A TOML inline table ``{ name = value, ... }`` listing the joints in ``order``."""
    return "{ " + ", ".join(f"{names[i]} = {values[i]!r}" for i in order) + " }"


SHUFFLE = [4, 1, 5, 0, 3, 2]
NAMES = [f"joint{i}" for i in range(1, 7)]
PER_JOINT = {"acceleration": [1.0, 1.5, 2.0, 1.0, 1.5, 2.0], "velocity": [0.9, 0.8, 0.7] * 2}


def test_tables_by_joint_name_equal_the_lists_in_any_order(tmp_path):
    velocity = [0.01, -0.02, 0.03, 0.0, 0.01, 0.0]  # any numbers: only the reading is tested
    listed = (
        BASE.replace(EE_VEL, f"joint_velocity = {velocity}")
        .replace("acceleration = 1.0", f"acceleration = {PER_JOINT['acceleration']}")
        .replace("jerk = 10.0", f"jerk = 10.0\nvelocity = {PER_JOINT['velocity']}")
    )
    named = listed
    for key, values in [
        ("joints = [2.3562", TABLE1_START),
        (CAPTURE_JOINTS[:16], TABLE1_FINAL),
        ("joint_velocity = ", velocity),
        ("acceleration = ", PER_JOINT["acceleration"]),
        ("velocity = [0.9", PER_JOINT["velocity"]),
    ]:
        line = next(ln for ln in named.splitlines() if ln.startswith(key))
        named = named.replace(line, f"{line.split(' = ')[0]} = {_table(NAMES, values, SHUFFLE)}")
    assert named.count("{ joint5 = ") == 5
    by_list = load_scenario(write(tmp_path, listed, "list.toml"))
    by_name = load_scenario(write(tmp_path, named, "named.toml"))
    assert by_list.by_name == frozenset()
    assert by_name.by_name == {
        "start.joints",
        "capture.joints",
        "capture.joint_velocity",
        "limits.acceleration",
        "limits.velocity",
    }
    for get in (
        lambda s: s.start,
        lambda s: s.capture.joints,
        lambda s: s.capture.joint_velocity,
        lambda s: s.limits.acceleration,
        lambda s: s.limits.velocity,
    ):
        assert get(by_name).tobytes() == get(by_list).tobytes()
    # The record stores lists in the robot's joint order, whichever form the file used.
    assert scenario_to_dict(by_name) == {**scenario_to_dict(by_list), "name": "base"}


@pytest.mark.parametrize(
    "table, named",
    [
        ("{ joint1 = 0.1, joint2 = 0.1 }", "missing joints joint3, joint4, joint5, joint6"),
        (
            "{ " + ", ".join(f"joint{i} = 0.1" for i in range(1, 7)) + ", arm_joint7 = 0.0 }",
            "unknown joints 'arm_joint7'",
        ),
        (
            "{ " + ", ".join(f"{n} = 0.1" for n in ["jiont1", *NAMES[1:]]) + " }",
            "unknown joints 'jiont1'; missing joints joint1",
        ),
        ("{}", "missing joints joint1, joint2, joint3, joint4, joint5, joint6"),
    ],
)
def test_a_table_names_every_joint_exactly_once(tmp_path, table, named):
    message = assert_error(tmp_path, edited(CAPTURE_JOINTS, f"joints = {table}"), "capture.joints")
    assert named in message
    assert "the robot's joints: joint1, joint2, joint3, joint4, joint5, joint6" in message


@pytest.mark.parametrize(
    "old, new, key",
    [
        (
            CAPTURE_JOINTS,
            "joints = " + _table(NAMES, [0.1] * 5 + ["x"], SHUFFLE),
            "capture.joints.joint6",
        ),
        (
            "acceleration = 1.0",
            "acceleration = " + _table(NAMES, [1.0] * 5 + [0.0], SHUFFLE),
            "limits.acceleration.joint6",
        ),
        (
            "jerk = 10.0",
            "jerk = " + _table(NAMES, [10.0] * 5 + [True], SHUFFLE),
            "limits.jerk.joint6",
        ),
    ],
)
def test_table_values_are_checked_by_name(tmp_path, old, new, key):
    assert_error(tmp_path, edited(old, new.replace("'x'", '"x"').replace("True", "true")), key)


def test_a_table_of_a_robot_that_does_not_load_names_the_key(tmp_path):
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='a'/></robot>")
    text = edited('urdf = "planar_dual_arm"', 'urdf = "broken.urdf"')
    message = assert_error(
        tmp_path,
        text.replace(
            "joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]",
            "joints = { joint1 = 0.0 }",
        ),
        "start.joints",
    )
    assert "does not load" in message and "no movable joint" in message


def test_joints_outside_limits_hint_at_the_order_only_for_lists(tmp_path, robot):
    start = list(TABLE1_START)
    start[2] = 4.0  # beyond joint3's +-pi
    listed = edited(
        "joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]", f"joints = {start}"
    )
    named = edited(
        "joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]",
        f"joints = {_table(NAMES, start, SHUFFLE)}",
    )
    messages = []
    for text in (listed, named):
        with pytest.raises(ScenarioError) as info:
            validate_against(load_scenario(write(tmp_path, text)), robot)
        assert info.value.key == "start.joints" and "'joint3'" in str(info.value)
        messages.append(str(info.value))
    order = "lists follow the robot's joint order (joint1, joint2, joint3, joint4, joint5, joint6)"
    assert order in messages[0] and "{ joint1 = ..., joint2 = ... }" in messages[0]
    assert "joint order" not in messages[1]


def _raise(error):
    raise error


@pytest.mark.parametrize(
    "error, lists",
    [
        (lambda: CollisionError("start", ("base", "arm1_link1"), 0.1), ["start.joints"]),
        (lambda: CollisionError("capture", ("base", "arm1_link1"), 0.1), ["capture.joints"]),
        (
            lambda: LimitViolation("capture", "velocity", "joint2", 3.0, -1, 1, "slower"),
            ["capture.joints", "capture.joint_velocity"],
        ),
        (
            lambda: CaptureUnreachable(0.1, "capture.joint_velocity rotates the base"),
            ["capture.joints", "capture.joint_velocity"],
        ),
    ],
)
def test_joint_order_hints_name_the_lists_an_error_depends_on(table1, robot, error, lists):
    with_velocity = _with(table1, capture__joint_velocity=np.zeros(6), capture__ee_velocity=None)
    for scenario, by_name in [
        (with_velocity, frozenset()),
        (with_velocity, frozenset({"capture.joint_velocity"})),
        (with_velocity, frozenset(lists)),
    ]:
        scenario = dataclasses.replace(scenario, by_name=by_name)
        raised = error()
        with pytest.raises(type(raised)) as info, joint_order_hints(scenario, robot):
            _raise(raised)
        assert info.value is raised  # the same exception, its fields kept
        message = str(info.value)
        named = [key for key in lists if key not in by_name]
        if named:
            verb = "is a list" if len(named) == 1 else "are lists"
            assert (
                f"; {' and '.join(named)} {verb}, and lists follow the robot's joint order (joint1,"
                in message
            )
        else:
            assert "joint order" not in message


def test_scalar_limits_and_absent_vectors_have_no_order(table1, robot):
    assert joint_order_hint(table1, robot, ["limits.acceleration", "capture.joint_velocity"]) == ""
    assert joint_order_hint(table1, robot, ["unknown.key"]) == ""
    assert "limits.acceleration is a list" in joint_order_hint(
        _with(table1, limits__acceleration=np.ones(6)), robot, ["limits.acceleration"]
    )


def test_shuffled_tables_plan_the_same_trajectory_bit_for_bit(tmp_path):
    """planar_table1 (lists and scalars) against the same scenario as shuffled tables."""
    text = (BUILTIN_SCENARIOS / "planar_table1.toml").read_text()
    lines = []
    for line in text.splitlines():
        if line.startswith("joints = [2.3562"):
            line = f"joints = {_table(NAMES, TABLE1_START, SHUFFLE)}"
        elif line.startswith("joints = [0.7854"):
            line = f"joints = {_table(NAMES, TABLE1_FINAL, SHUFFLE[::-1])}"
        elif line.startswith("acceleration = 1.0"):
            line = f"acceleration = {_table(NAMES, [1.0] * 6, SHUFFLE)}"
        lines.append(line)
    named = load_scenario(write(tmp_path, "\n".join(lines) + "\n"))
    assert named.by_name == {"start.joints", "capture.joints", "limits.acceleration"}
    digests = []
    for scenario in (load_scenario("planar_table1"), named):
        traj = plan_scenario(scenario).trajectory
        digest = hashlib.sha256()
        for array in (traj.t, traj.q, traj.qd, traj.qdd):
            digest.update(np.ascontiguousarray(array).tobytes())
        digests.append(digest.hexdigest())
    assert digests[0] == digests[1]


def test_a_start_in_collision_hints_at_the_order_of_its_list(tmp_path):
    # The arms' values swapped (the order of a file listing arm 2 first): arm 1 folds
    # into the bus.
    swapped = [TABLE1_START[i] for i in (3, 4, 5, 0, 1, 2)]
    start_line = "joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]"
    messages = []
    for joints in (f"{swapped}", _table(NAMES, swapped, SHUFFLE)):
        text = edited(start_line, f"joints = {joints}").replace("[timing]\nduration = 4.0\n", "")
        with pytest.raises(CollisionError) as info:
            plan_scenario(write(tmp_path, text))
        assert info.value.what == "start"
        messages.append(str(info.value))
    assert "; start.joints is a list, and lists follow the robot's joint order" in messages[0]
    assert "joint order" not in messages[1]


def test_every_planner_setting_is_a_key(tmp_path):
    # Every field of PlannerSettings is read from [planner] with its type and range,
    # and is recorded back by scenario_to_dict (so a plan record reproduces it).
    text = edited("goal_bias = 1.0", "goal_bias = 1.0\nedge_steps = 7\nlookahead = 0\nh = 0.005")
    sc = load_scenario(write(tmp_path, text))
    assert (sc.planner.edge_steps, sc.planner.lookahead, sc.planner.h) == (7, 0.0, 0.005)
    assert sc.planner.for_extend().steps == 7
    assert scenario_from_dict(scenario_to_dict(sc)).planner == sc.planner


def test_the_optimizer_settings_are_the_planner_optimizer_table(tmp_path):
    text = edited("goal_bias = 1.0", "goal_bias = 1.0\noptimizer = { rounds = 3, spacing = 0.1 }")
    sc = load_scenario(write(tmp_path, text))
    assert (sc.planner.optimizer.rounds, sc.planner.optimizer.spacing) == (3, 0.1)
    assert sc.planner.optimizer.min_segments == OptimizeSettings().min_segments
    record = scenario_to_dict(sc)["planner"]["optimizer"]
    assert record["rounds"] == 3 and set(record) == {
        f.name for f in dataclasses.fields(OptimizeSettings)
    }
    assert scenario_from_dict(scenario_to_dict(sc)).planner == sc.planner
