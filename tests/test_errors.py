"""Every error carries its context as attributes and reads as one line naming the fix."""

from __future__ import annotations

import pytest

from reactionless_pin import errors
from reactionless_pin.errors import (
    InputError,
    LimitsExceeded,
    LimitViolation,
    ReactionlessError,
    RobotError,
    SolverError,
    TrajectoryFileError,
    UnsafeTrajectory,
)


def test_robot_error_names_the_urdf():
    exc = RobotError("arm.urdf", "has no movable joint")
    assert (exc.urdf, exc.why) == ("arm.urdf", "has no movable joint")
    assert str(exc) == "URDF arm.urdf: has no movable joint"
    assert isinstance(exc, InputError)


def test_limit_violation_carries_the_value_and_the_range():
    exc = LimitViolation("start", "position", "j2", 3.5, -3.1, 3.1, "move it inside")
    assert (exc.what, exc.quantity, exc.joint) == ("start", "position", "j2")
    assert (exc.value, exc.lower, exc.upper) == (3.5, -3.1, 3.1)
    assert "'j2'" in str(exc) and "[-3.1, 3.1]" in str(exc) and str(exc).endswith("move it inside")


def test_trajectory_file_error_names_file_and_key():
    exc = TrajectoryFileError("a.npz", "qd", "contains NaN or inf")
    assert (exc.path, exc.key, exc.why) == ("a.npz", "qd", "contains NaN or inf")
    assert str(exc) == "a.npz: 'qd' contains NaN or inf"
    assert str(TrajectoryFileError("a.npz", "", "does not exist")) == "a.npz does not exist"


def test_unsafe_trajectory_is_a_solver_error_with_its_clearance():
    exc = UnsafeTrajectory(0.004, ("link1", "ball"), 0.02)
    assert isinstance(exc, SolverError) and not isinstance(exc, InputError)
    assert (exc.min_clearance, exc.pair, exc.margin) == (0.004, ("link1", "ball"), 0.02)
    assert "link1 / ball" in str(exc) and "time_limit" not in str(exc)


def test_limits_exceeded_names_each_limit_and_its_ratio():
    exc = LimitsExceeded({"velocity": 1.25, "jerk (finite differences)": 1.5}, True)
    assert isinstance(exc, SolverError) and not isinstance(exc, InputError)
    assert exc.ratios == {"velocity": 1.25, "jerk (finite differences)": 1.5}
    assert exc.outside_joint_limits is True
    text = str(exc)
    assert "velocity 1.25 of its limit" in text and "jerk (finite differences) 1.5" in text
    assert "outside the joint limits" in text and "\n" not in text


@pytest.mark.parametrize(
    "cls", [c for c in vars(errors).values() if isinstance(c, type) and issubclass(c, Exception)]
)
def test_every_error_derives_from_the_base(cls):
    assert issubclass(cls, ReactionlessError)
