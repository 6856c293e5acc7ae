"""The verdict: every gate fails on a trajectory that breaks it alone, and own plans pass.

Each breach starts from the toolkit's own plan of planar_table1 (which passes every
gate at the toolkit's bounds) and changes one thing, sized so that the one gate it
aims at fails and every other gate still holds: the test asserts the exact set of
failed gates. The three files of issue 23 (a base that turns, velocities that
contradict the positions, a missed capture) go through `reactionless check`.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.cli import main
from reactionless_pin.collision import CollisionModel
from reactionless_pin.errors import InputError
from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.trajectory import Trajectory, base_poses
from reactionless_pin.verdict import (
    LIMIT_RTOL,
    Gate,
    Tolerances,
    acceleration_residual,
    base_rates,
    interpolant,
    velocity_residual,
)


@pytest.fixture(scope="module")
def own(tmp_path_factory):
    """The toolkit's plan of planar_table1, its robot, limits and file."""
    outcome = plan_scenario("planar_table1")
    path = outcome.trajectory.save(tmp_path_factory.mktemp("own") / "own.npz")
    return outcome.trajectory, outcome.robot, outcome.report, path


def failed(report) -> set[str]:
    return {g.key for g in report.failed}


def with_samples(traj: Trajectory, robot, **arrays) -> Trajectory:
    """``traj`` with other samples; the base recomputed from the COM unless given."""
    changed = replace(traj, **arrays)
    if "base" not in arrays:
        changed.base = base_poses(robot, changed.q, traj.com(robot))
    return changed


def turned(traj: Trajectory, robot, amplitude: float = 3e-3) -> Trajectory:
    """Issue 23's first file: 3e-3 rad sin²(πt/T) added to joint 2, with the matching qd
    and qdd: a smooth motion that is not reactionless."""
    T, t = traj.duration, traj.t
    q, qd, qdd = traj.q.copy(), traj.qd.copy(), traj.qdd.copy()
    w = np.pi / T
    q[:, 1] += amplitude * np.sin(w * t) ** 2
    qd[:, 1] += amplitude * w * np.sin(2 * w * t)
    qdd[:, 1] += amplitude * 2 * w**2 * np.cos(2 * w * t)
    return with_samples(traj, robot, q=q, qd=qd, qdd=qdd)


def test_own_plan_passes_every_gate(own):
    traj, robot, report, _ = own
    assert report.ok, report.format()
    assert report.tolerances == Tolerances.own()
    assert report.to_dict()["tolerances"] == Tolerances.own().to_dict() == traj.record.tolerances
    # DESIGN's bounds, with the margins the plan keeps (a regression by orders of magnitude
    # fails here, not only at the bound)
    assert report.max_base_rate <= 1e-12 and report.max_base_rate_between <= 1e-6
    assert report.start_error <= 1e-9 and report.capture_error <= 1e-9
    assert report.gate("clearance").passed  # the recorded scenario's model


def test_gate_keys_are_unique_and_every_gate_is_stated(own):
    _, _, report, _ = own
    keys = [g.key for g in report.gates]
    assert len(keys) == len(set(keys)) == 17
    for g in report.gates:
        assert g.passed is not None, g  # own plan, scenario known: nothing unchecked
        assert g.bound is not None and np.isfinite(g.value)


def test_base_rate_at_the_samples_alone(own):
    traj, robot, _, _ = own
    k = traj.t.size // 2
    qd = traj.qd.copy()
    # a joint velocity across the null space, sized to turn the base at ~1e-9 rad/s there
    direction = np.zeros(robot.n)
    direction[0] = 1.0
    direction -= robot.project(traj.q[k], direction)
    rate = np.abs(base_rates(robot, traj.joint_names, traj.q[k : k + 1], direction[None])).max()
    qd[k] += 1e-9 / rate * direction
    report = with_samples(traj, robot, qd=qd).check(robot)
    assert failed(report) == {"base_rate"}, report.format()
    assert report.gate("base_rate").value == pytest.approx(1e-9, rel=1e-3)


def test_base_rate_between_the_samples_alone(own):
    traj, robot, _, _ = own
    q, qd, k = traj.q.copy(), traj.qd.copy(), traj.t.size // 2
    q[k] += 2e-7  # a position off the velocities' path: the interpolant turns around it
    qd[k] = robot.project(q[k], qd[k])  # reactionless at the sample itself
    report = with_samples(traj, robot, q=q, qd=qd).check(robot)
    assert failed(report) == {"base_rate_between"}, report.format()


def test_attitude_alone(own):
    """Rates allowed by the tolerances, but the base turns 3e-4 rad over the motion; the
    saved base follows the integrated attitude, so only the attitude gate fails."""
    traj, robot, _, _ = own
    bent = turned(traj, robot)
    omega = bent.base_angular_velocity(robot)
    base = bent.base.copy()
    rot = np.eye(3)
    com = traj.com(robot)
    for j in range(traj.t.size):
        if j:
            rot = rot @ pin.exp3(0.5 * (omega[j] + omega[j - 1]) * (traj.t[j] - traj.t[j - 1]))
        base[j, 3:] = pin.Quaternion(rot).coeffs()
        base[j, :3] = com - rot @ robot.com_offset(bent.q[j])
    lenient = Tolerances.own().with_bounds(base_rate=1e-3, base_rate_between=1e-3)
    report = replace(bent, base=base).check(robot, tolerances=lenient)
    assert failed(report) == {"attitude"}, report.format()
    assert report.attitude_change == pytest.approx(3.27e-4, rel=0.02)  # issue 23's figure


def test_velocities_against_positions_alone(own):
    traj, robot, _, _ = own
    qd = traj.qd.copy()
    qd[1:-1] *= 1.01  # still reactionless (a scaled null-space velocity), not q's derivative
    report = with_samples(traj, robot, qd=qd).check(robot)
    assert failed(report) == {"qd_consistency"}, report.format()
    residual = velocity_residual(traj.t, traj.q, qd, traj.qdd).max()
    assert report.gate("qd_consistency").value == residual > 1e-3


def test_accelerations_against_velocities_alone(own):
    traj, robot, _, _ = own
    limits = traj.record.limits(robot)
    # a smooth offset, zero at rest: hardly any finite-difference jerk, the trapezoid rule
    # off by up to 0.15 rad/s^2 against j h = 0.09; the acceleration and torque limits
    # raised so that only this gate speaks
    qdd = traj.qdd + 0.15 * np.sin(np.pi * traj.t / traj.duration)[:, None] ** 2
    roomy = replace(limits, acceleration=2 * limits.acceleration, effort=10 * limits.effort)
    report = with_samples(traj, robot, qdd=qdd).check(robot, limits=roomy)
    assert failed(report) == {"qdd_consistency"}, report.format()
    h = np.diff(traj.t)[:, None]
    ratio = (acceleration_residual(traj.t, traj.qd, qdd) / (limits.jerk * h)).max()
    assert report.gate("qdd_consistency").value == pytest.approx(ratio) and ratio > 1.0


def test_base_position_alone(own):
    traj, robot, _, _ = own
    base = traj.base.copy()
    base[:, :3] += 1e-6  # m: not where the fixed COM puts it
    report = replace(traj, base=base).check(robot)
    assert failed(report) == {"base_position"}, report.format()


def test_base_attitude_alone(own):
    traj, robot, _, _ = own
    base, com = traj.base.copy(), traj.com(robot)
    rot = pin.exp3(np.array([0.0, 0.0, 1e-4]))  # the saved base turns; the motion does not
    later = np.arange(traj.t.size) > traj.t.size // 2
    for j in np.flatnonzero(later):
        base[j, 3:] = pin.Quaternion(rot).coeffs()
        base[j, :3] = com - rot @ robot.com_offset(traj.q[j])
    report = replace(traj, base=base).check(robot)
    assert failed(report) == {"base_attitude"}, report.format()


@pytest.mark.parametrize("limit", ["velocity", "acceleration", "jerk"])
def test_each_rate_limit_alone(own, limit):
    traj, robot, report, _ = own
    limits = traj.record.limits(robot)
    peak = report.gate(limit).value
    tighter = replace(limits, **{limit: getattr(limits, limit) * peak / 1.01})
    broken = traj.check(robot, limits=tighter)
    assert failed(broken) == {limit}, broken.format()
    assert broken.gate(limit).value == pytest.approx(1.01)


def test_limits_on_finite_differences_count_leaving_rest(own):
    """The acceleration leaving rest: qd[0] / dt[0] (the saved qdd[0] may be zero)."""
    traj, robot, _, _ = own
    qd = traj.qd.copy()
    qd[0] = robot.project(traj.q[0], np.full(robot.n, 1.0))
    qd[0] *= 0.5 / np.abs(qd[0]).max()  # 0.5 rad/s at t = 0: 50 rad/s^2 over the first step
    lenient = Tolerances.own().with_bounds(state=1.0, velocity_consistency=1.0)
    report = with_samples(traj, robot, qd=qd).check(robot, tolerances=lenient)
    assert "acceleration" in failed(report)
    assert report.gate("acceleration").value > 10  # against the 1 rad/s^2 limit


def test_joint_limits_alone(own):
    traj, robot, _, _ = own
    limits = traj.record.limits(robot)
    upper = limits.upper.copy()
    upper[2] = traj.q[:, 2].max() - 1e-6
    report = traj.check(robot, limits=replace(limits, upper=upper))
    assert failed(report) == {"joint_limits"}, report.format()


def test_effort_alone(own):
    traj, robot, report, _ = own
    limits = traj.record.limits(robot)
    weaker = replace(limits, effort=limits.effort * report.max_effort_ratio / 1.05)
    broken = traj.check(robot, limits=weaker)
    assert failed(broken) == {"effort"}, broken.format()


def test_start_at_rest_alone(own):
    traj, robot, _, _ = own
    qd = traj.qd.copy()
    qd[0] = 1e-7 * robot.project(traj.q[0], np.eye(robot.n)[0])  # reactionless, not at rest
    report = with_samples(traj, robot, qd=qd).check(robot)
    assert failed(report) == {"start_rest"}, report.format()


@pytest.mark.parametrize("gate", ["start_error", "capture_position", "capture_velocity"])
def test_end_states_alone(own, gate):
    traj, robot, _, _ = own
    start = np.asarray(traj.record.start) + (1e-8 if gate == "start_error" else 0.0)
    theta = np.asarray(traj.record.capture.theta) + (1e-8 if gate == "capture_position" else 0)
    theta_dot = np.asarray(traj.record.capture.theta_dot)
    theta_dot = theta_dot + (1e-8 if gate == "capture_velocity" else 0.0)
    report = traj.check(robot, start=start, capture=(theta, theta_dot))
    assert failed(report) == {gate}, report.format()


def test_clearance_alone_and_between_the_samples(own):
    traj, robot, report, _ = own
    closer = CollisionModel.from_robot(robot, margin=report.min_clearance + 0.01)
    broken = traj.check(robot, collision=closer)
    assert failed(broken) == {"clearance"}, broken.format()
    assert broken.gate("clearance").at_least and "at t = " in broken.gate("clearance").where


def test_without_a_collision_model_the_clearance_is_not_checked_aloud(own):
    traj, robot, _, _ = own
    report = replace(traj, record=replace(traj.record, scenario_table=None)).check(robot)
    gate = report.gate("clearance")
    assert gate.passed is None and gate.value is None
    assert gate.note == "not checked (no scenario; give --scenario)"
    assert report.to_dict()["min_clearance"] is None and report.ok


def test_a_foreign_file_gets_the_foreign_defaults(own):
    traj, _, _, _ = own
    foreign = replace(traj, record=replace(traj.record, tolerances=None, knot_spacing=None))
    assert foreign.tolerances() == Tolerances.foreign()
    assert replace(foreign, record=replace(foreign.record, knot_spacing=0.01)).tolerances() == (
        Tolerances.own()
    )


def test_tolerances_are_validated():
    with pytest.raises(InputError, match="base_rate = -1"):
        Tolerances(base_rate=-1)
    with pytest.raises(InputError, match="unknown tolerances"):
        Tolerances.from_dict({"base_rat": 1e-6})
    assert Tolerances.from_dict(Tolerances.own().to_dict()) == Tolerances.own()


def test_gate_relations():
    assert Gate.ratio("v", "velocity", 1.0 + LIMIT_RTOL / 2).passed
    assert not Gate.ratio("v", "velocity", 1.0 + 2 * LIMIT_RTOL).passed
    assert Gate.unchecked("c", "clearance", "m", "why").line().endswith("not checked (why)")


# ------------------------------------------------------------ through the command line
def _save(traj: Trajectory, path) -> str:
    traj.save(path)
    return str(path)


def test_issue_23_files_fail_check_naming_the_gate(own, tmp_path, capsys):
    traj, robot, _, path = own
    assert main(["check", str(path)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "verdict           ok"
    # 1. a base that turns (~4e-4 rad/s, 3.3e-4 rad)
    bent = _save(turned(traj, robot), tmp_path / "turned.npz")
    assert main(["check", bent]) == 1
    out = capsys.readouterr().out
    assert "FAILED: base rate at samples" in out and "attitude change" in out.splitlines()[-1]
    # ... judged against a bound of its own, like the paper's ~1e-4 rad/s motions
    assert main(["check", bent, "--base-rate", "1e-3", "--attitude", "1e-3"]) == 0
    capsys.readouterr()
    # 2. velocities that contradict the positions, 3. the capture missed
    still = _save(replace(traj, qd=0 * traj.qd, qdd=0 * traj.qdd), tmp_path / "still.npz")
    assert main(["check", still, "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    failing = {g["key"] for g in report["gates"] if g["passed"] is False}
    assert {"qd_consistency", "base_rate_between", "capture_velocity"} <= failing
    assert report["ok"] is False


def test_check_with_a_scenario_checks_the_clearance_of_a_bare_file(own, tmp_path, capsys):
    traj, robot, _, _ = own
    bare = replace(traj.record, scenario_table=None)
    path = _save(replace(traj, record=bare), tmp_path / "bare.npz")
    assert main(["check", path]) == 0
    assert "clearance                    not checked (no scenario; give --scenario)" in (
        capsys.readouterr().out
    )
    assert main(["check", path, "--scenario", "planar_table1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["min_clearance"] > 0 and report["collision_free"] is True
    assert main(["check", path, "--scenario", "spatial_capture"]) == 2
    assert "give the scenario of this trajectory" in capsys.readouterr().err


def test_the_interpolant_is_scipys_cubic_hermite_spline():
    """The numpy Hermite the verdict evaluates between samples (scipy.interpolate costs a
    third of a second to import) against scipy's, on uneven samples, at the samples, between
    them and past the ends, positions and velocities."""
    from scipy.interpolate import CubicHermiteSpline

    rng = np.random.default_rng(11)
    t = np.cumsum(rng.uniform(0.005, 0.02, 12))
    q, qd = rng.normal(size=(12, 3)), rng.normal(size=(12, 3))
    times = np.concatenate([t, rng.uniform(t[0] - 0.01, t[-1] + 0.01, 50)])
    ours, scipys = interpolant(t, q, qd), CubicHermiteSpline(t, q, qd, axis=0)
    for nu in (0, 1):
        scale = np.abs(scipys(times, nu)).max()
        np.testing.assert_allclose(ours(times, nu), scipys(times, nu), rtol=0, atol=1e-12 * scale)
