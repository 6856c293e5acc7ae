"""Obstacles: the spec, the shape table, the validation and the world rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reactionless_pin.errors import ScenarioError
from reactionless_pin.obstacles import (
    SHAPES,
    ObstacleSpec,
    check_obstacle,
    obstacle_from_dict,
    obstacle_rotation,
)
from reactionless_pin.scenario import load_scenario


class Failed(Exception):
    """What the test's ``fail`` raises: the field and the reason."""


def fail(key: str, why: str):
    raise Failed(key, why)


def test_the_shape_table():
    assert {shape: count for shape, (count, _) in SHAPES.items()} == {
        "box": 3,
        "sphere": 1,
        "cylinder": 2,
    }


def test_check_obstacle_normalises_and_names():
    quat = np.array([0.3826834, 0.0, 0.0, 0.9238795])  # 45° about x, 7 digits
    spec = check_obstacle(ObstacleSpec("cylinder", [0.2, 1], (1, 2, 3), quat), 4, fail)
    assert spec.name == "obstacle4" and spec.size.dtype == np.float64
    np.testing.assert_array_equal(spec.position, [1.0, 2.0, 3.0])
    assert abs(np.linalg.norm(spec.orientation) - 1.0) <= 1e-15
    named = check_obstacle(ObstacleSpec("sphere", 0.5, np.zeros(3), name="ball"), 0, fail)
    assert named.name == "ball" and named.size.tolist() == [0.5]  # a bare radius


@pytest.mark.parametrize(
    "spec, key",
    [
        (ObstacleSpec("cone", np.array([0.1, 0.2]), np.zeros(3)), "shape"),
        (ObstacleSpec(["box"], np.ones(3), np.zeros(3)), "shape"),
        (ObstacleSpec("box", np.array([0.4, 0.4]), np.zeros(3)), "size"),
        (ObstacleSpec("box", np.array([0.4, 0.0, 0.4]), np.zeros(3)), "size"),
        (ObstacleSpec("sphere", np.array([-0.1]), np.zeros(3)), "size"),
        (ObstacleSpec("cylinder", np.array([0.1, math.inf]), np.zeros(3)), "size"),
        (ObstacleSpec("sphere", ["a"], np.zeros(3)), "size"),
        (ObstacleSpec("sphere", np.array([0.1]), np.array([0.0, 1.0])), "position"),
        (ObstacleSpec("sphere", np.array([0.1]), np.array([0.0, math.nan, 1.0])), "position"),
        (ObstacleSpec("sphere", np.array([0.1]), np.zeros(3), np.array([0, 0, 0, 2.0])),
         "orientation"),
        (ObstacleSpec("sphere", np.array([0.1]), np.zeros(3), np.zeros(3)), "orientation"),
    ],
)  # fmt: skip
def test_check_obstacle_names_the_bad_field(spec, key):
    with pytest.raises(Failed) as info:
        check_obstacle(spec, 0, fail)
    assert info.value.args[0] == key and "\n" not in info.value.args[1]


def test_obstacle_from_dict():
    entry = {"shape": "box", "size": [1, 2, 3], "position": [0, 0, 1], "name": "crate"}
    spec = obstacle_from_dict(entry, 2, fail)
    assert spec.name == "crate" and spec.orientation.tolist() == [0.0, 0.0, 0.0, 1.0]
    for bad, key in (
        ("box", ""),
        ({"shape": "box", "size": [1, 2, 3]}, "position"),
        ({**entry, "name": 3}, "name"),
        ({**entry, "size": [1, 2]}, "size"),
    ):
        with pytest.raises(Failed) as info:
            obstacle_from_dict(bad, 0, fail)
        assert info.value.args[0] == key


def test_obstacle_rotation():
    half = math.sqrt(0.5)
    about_z = ObstacleSpec("box", np.ones(3), np.zeros(3), np.array([0.0, 0.0, half, half]))
    np.testing.assert_allclose(
        obstacle_rotation(about_z), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], rtol=0, atol=1e-15
    )
    # A quaternion within the tolerance of unit is normalised: a proper rotation.
    rot = obstacle_rotation(
        ObstacleSpec("box", np.ones(3), np.zeros(3), np.array([0, 0, 0, 1.0 + 5e-7]))
    )
    np.testing.assert_allclose(rot, np.eye(3), rtol=0, atol=1e-15)


def test_scenario_files_use_the_table(tmp_path):
    head, found, _ = load_scenario("planar_obstacle").path.read_text().partition("[[obstacles]]")
    assert found  # the built-in scenario's robot is a built-in name: the copy loads anywhere
    bad = tmp_path / "bad.toml"
    bad.write_text(head + '[[obstacles]]\nshape = "box"\nsize = [1, 2]\nposition = [0, 0, 0]\n')
    with pytest.raises(ScenarioError, match=r"a box needs size = \[x, y, z\] full extents") as info:
        load_scenario(bad)
    assert info.value.key == "obstacles[0].size"
