"""Plans that turn the base less (issue 26.4): the first-order attitude change under
mass-property errors as CasADi expressions, and the robust stage of the optimizer."""

from __future__ import annotations

import numpy as np
import pytest

from reactionless_pin.errors import SettingError
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.robust import ErrorSensitivity
from reactionless_pin.robustness import ModelErrors, Replay
from reactionless_pin.settings import RobustSettings
from reactionless_pin.symbolic import SymbolicRobot

#: The study's errors of the acceptance (5-10 % of masses and inertias, mm of COM).
BOUNDS = dict(bus_mass=0.05, bus_inertia=0.1, bus_com=0.01, link_mass=0.05,
              link_inertia=0.1, link_com=0.005)  # fmt: skip
ROBUST = RobustSettings(**BOUNDS)


def _reactionless_motion(robot: SpaceRobot, seconds: float = 2.0, h: float = 0.01):
    """(t, q, qd): a null-space flow (θ̇ = P(θ) w at every sample, so the nominal base
    does not turn at the samples), not a planned motion."""
    rng = np.random.default_rng(7)
    w = rng.uniform(-0.3, 0.3, robot.n)
    t = np.arange(0.0, seconds + h / 2, h)
    q = np.empty((t.size, robot.n))
    qd = np.empty_like(q)
    q[0] = rng.uniform(-0.5, 0.5, robot.n)
    for k in range(t.size):
        qd[k] = robot.project(q[k], w * np.sin(np.pi * t[k] / seconds) ** 2)
        if k + 1 < t.size:
            q[k + 1] = q[k] + h * qd[k]
    return t, q, qd


@pytest.fixture(scope="module", params=["planar_dual_arm", "spatial_dual_arm"])
def robot(request):
    return SpaceRobot.from_urdf(request.param)


def test_the_sensitivity_is_the_studys(robot):
    # The study's dφ/du comes from Pinocchio's torque regressors and is verified there
    # against finite differences of the replay; this one from the symbolic momentum of
    # the errors. Same samples, same trapezoid rule: they differ by round-off only
    # (1e-10 of the largest entry; measured 2e-13).
    t, q, qd = _reactionless_motion(robot)
    expected = Replay(robot, t, q, qd, robot.joint_names).error_sensitivity()
    actual = ErrorSensitivity(SymbolicRobot(robot), ROBUST).sensitivity(t, q, qd)
    assert np.abs(expected).max() > 1e-3  # a motion that the errors do turn
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_the_variance_weighs_each_error_by_its_bound(robot):
    t, q, qd = _reactionless_motion(robot)
    sens = ErrorSensitivity(SymbolicRobot(robot), ROBUST)
    S = sens.sensitivity(t, q, qd)
    bounds = ModelErrors(**BOUNDS).bounds(S.shape[1] // 7)
    np.testing.assert_array_equal(sens.bounds, bounds)  # the study's order of the errors
    assert sens.variance(t, q, qd) == pytest.approx(((S * bounds) ** 2).sum() / 3, rel=1e-12)
    # the weighted rate, integrated, squared and summed, is the same variance
    g = np.asarray(sens.weighted.map(t.size)(q.T, qd.T))
    dt = np.diff(t)
    z = (g[:, 1:] + g[:, :-1]) @ dt / 2
    assert float(z @ z) == pytest.approx(sens.variance(t, q, qd), rel=1e-12)


def test_the_sensitivity_does_not_depend_on_the_timing(robot):
    # φ = ∫ G(θ, θ̇) dt with G linear in θ̇ is a line integral along the path: the same
    # samples twice as slow give the same trapezoid sums, to round-off (1e-12).
    t, q, qd = _reactionless_motion(robot)
    sens = ErrorSensitivity(SymbolicRobot(robot), ROBUST)
    S, slow = sens.sensitivity(t, q, qd), sens.sensitivity(2 * t, q, qd / 2)
    np.testing.assert_allclose(slow, S, rtol=0, atol=1e-12 * np.abs(S).max())


def test_no_errors_is_no_robust_stage():
    with pytest.raises(SettingError) as info:
        RobustSettings().validate()
    assert info.value.name == "bus_mass"
    for bad in (dict(bus_mass=1.0), dict(link_com=-0.001), dict(bus_inertia=0.1, slack=-0.1)):
        with pytest.raises(SettingError):
            RobustSettings(**{"link_mass": 0.05, **bad}).validate()
    RobustSettings(link_com=0.001).validate()
