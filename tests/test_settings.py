"""The settings of every stage: ranges checked once, errors with fields, derived settings."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from reactionless_pin.errors import InputError, SettingError
from reactionless_pin.settings import (
    OptimizeSettings,
    PlannerSettings,
    SteerSettings,
    TimeScaleSettings,
    require,
)


def test_defaults_are_in_range():
    for settings in (PlannerSettings(), SteerSettings(), OptimizeSettings(), TimeScaleSettings()):
        settings.validate()


def test_a_setting_error_names_the_class_the_setting_its_value_and_range():
    with pytest.raises(SettingError) as info:
        require(PlannerSettings(goal_bias=2.0), "goal_bias", False, "in (0, 1]")
    error = info.value
    assert isinstance(error, InputError)  # bad input: exit code 2 from the CLI
    assert (error.settings, error.name, error.value, error.allowed) == (
        "PlannerSettings", "goal_bias", 2.0, "in (0, 1]",
    )  # fmt: skip
    assert str(error) == "goal_bias must be in (0, 1], got 2.0"
    huge = 10**5000  # an int Python refuses to print
    with pytest.raises(SettingError, match="too deep or too large to print"):
        require(PlannerSettings(seed=huge), "seed", False, "small")


@pytest.mark.parametrize(
    ("settings", "name"),
    [
        (SteerSettings(h=0.0), "h"),
        (SteerSettings(horizon=0), "horizon"),
        (SteerSettings(attempts=0), "attempts"),
        (SteerSettings(target_radius=-1e-3), "target_radius"),
        (OptimizeSettings(min_segments=1), "min_segments"),
        (OptimizeSettings(max_segments=10), "max_segments"),  # below min_segments (20)
        (OptimizeSettings(jerk_margin=1.0), "jerk_margin"),
        (OptimizeSettings(smoothness=-1.0), "smoothness"),
        (TimeScaleSettings(k=1), "k"),
        (TimeScaleSettings(k=2.5), "k"),
        (TimeScaleSettings(k=True), "k"),
        (TimeScaleSettings(s1=0.0), "s1"),
        (TimeScaleSettings(s2=float("inf")), "s2"),
        (TimeScaleSettings(max_scale=1.0), "max_scale"),
        (TimeScaleSettings(grid_per_segment=-1), "grid_per_segment"),
    ],
)
def test_each_range_is_checked(settings, name):
    with pytest.raises(SettingError) as info:
        settings.validate()
    assert info.value.name == name


def test_numpy_numbers_and_integral_floats_are_numbers():
    TimeScaleSettings(k=np.int64(4), s1=np.float64(1.5), grid_per_segment=8.0).validate()
    TimeScaleSettings(s1=None).validate()  # free start scaling


def test_the_optimizer_is_validated_under_the_planner_and_named_with_its_table():
    settings = PlannerSettings(optimizer=OptimizeSettings(rounds=0))
    with pytest.raises(SettingError) as info:
        settings.validate()
    assert info.value.name == "optimizer.rounds"  # the scenario key planner.optimizer.rounds


def test_stage_settings_are_derived_from_the_planners():
    settings = replace(PlannerSettings(), h=0.005, edge_steps=7, gain=2.0, lookahead=0.1)
    extend = settings.for_extend()
    assert (extend.h, extend.steps, extend.gain, extend.lookahead) == (0.005, 7, 2.0, 0.1)
    steer = settings.for_steer(0.02, True)
    assert (steer.h, steer.target_radius, steer.stop_at_collision) == (0.005, 0.02, True)
    assert steer.attempts == SteerSettings().attempts  # the rest: steering's defaults
