"""Free-floating simulation: integrator order, momentum, tracking, controllers, CLI."""

from __future__ import annotations

import argparse
import json
import re

import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.cli.simulate import register
from reactionless_pin.dynamics import joint_torques
from reactionless_pin.errors import InputError, SimulationDiverged
from reactionless_pin.freefloating import FreeFloatingModel
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.simulate import DEFAULT_GAINS, Gains, Reference, simulate

from .conftest import TABLE1_CAPTURE, TABLE1_START
from .test_dynamics import H, reactionless_trajectory, smooth_trajectory
from .urdf_factory import SMALL_SPATIAL, dual_arm_urdf

FEEDFORWARD_ONLY = dict(controller="pd", gains=Gains(0.0, 0.0), feedforward=True)


@pytest.fixture(scope="module")
def planar_plan(planar_robot):
    """1 s of reactionless knots from the Table 1 capture state toward the start."""
    return reactionless_trajectory(planar_robot, TABLE1_CAPTURE, TABLE1_START, 100)


@pytest.fixture(scope="module")
def spatial_robot(spatial_urdf):
    return SpaceRobot.from_urdf(spatial_urdf)


@pytest.fixture(scope="module")
def spatial_plan(spatial_robot):
    """1 s of reactionless knots on the spatial robot (3 constraints, 6 joints)."""
    return reactionless_trajectory(
        spatial_robot, [0.5, 1.0, 0.5, -0.5, -1.0, -0.5], [-0.5, 0.5, -0.5, 0.5, -0.5, 0.5], 100
    )


@pytest.fixture(scope="module")
def light_base(tmp_path_factory):
    """A spatial robot whose 20 kg base turns a lot when the arms move."""
    path = tmp_path_factory.mktemp("robots") / "light_base.urdf"
    path.write_text(
        dual_arm_urdf(
            **{**SMALL_SPATIAL, "name": "light", "base_mass": 20.0, "base_size": (0.6,) * 3}
        )
    )
    return SpaceRobot.from_urdf(path)


@pytest.fixture(scope="module")
def tumbling(light_base):
    """0.5 s of large, NOT reactionless joint motion: the base turns about all axes."""
    return smooth_trajectory(
        light_base,
        [0.5, 1.0, 0.5, -0.5, -1.0, -0.5],
        np.array([3.0, -2.0, 2.5, -3.0, 2.0, 2.0]),
        0.5,
    )


def test_reference_is_the_shared_knot_model(spatial_robot):
    traj = smooth_trajectory(spatial_robot, np.zeros(6), np.linspace(0.5, 1.5, 6), 0.3)
    ref = Reference(traj)
    for k in (0, 7, 28):
        theta, theta_dot, theta_ddot = ref.at(k, traj.t[k])
        np.testing.assert_allclose(theta, traj.q[k], atol=1e-15)
        np.testing.assert_allclose(theta_dot, traj.qd[k], atol=1e-15)
        np.testing.assert_allclose(theta_ddot, traj.qdd[k], atol=1e-15)
        # Inside the interval θ̇ and θ̈ are the derivatives of θ (constant-jerk knots):
        t, d = traj.t[k] + 0.37 * H, 1e-6
        th_p, thd_p, _ = ref.at(k, t + d)
        th_m, thd_m, _ = ref.at(k, t - d)
        _, thd, thdd = ref.at(k, t)
        # Central differences of a cubic: exact up to round-off ~1e-16/δ = 1e-10.
        np.testing.assert_allclose((th_p - th_m) / (2 * d), thd, atol=1e-9)
        np.testing.assert_allclose((thd_p - thd_m) / (2 * d), thdd, atol=1e-8)


@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_computed_torque_flies_a_reactionless_plan_without_turning_the_base(
    which, planar_robot, planar_plan, spatial_robot, spatial_plan
):
    robot, plan = (
        (planar_robot, planar_plan) if which == "planar" else (spatial_robot, spatial_plan)
    )
    report = simulate(robot, plan, controller="computed-torque")
    assert report.steps == 1000  # 100 sample intervals of 10 ms, steps of 1 ms
    # Issue 8 acceptance: attitude change <= 1e-4 rad, momentum drift <= 1e-8.
    assert report.attitude_change <= 1e-4
    assert report.momentum_drift <= 1e-8
    # DESIGN bound on a plan's base rate. The knots are reactionless; between them the
    # interpolated reference is not exactly, which leaves a rate of ~1e-8 rad/s.
    assert report.max_base_rate <= 1e-6
    # Computed torque linearizes the joint dynamics exactly: what remains is the
    # integrator's truncation error, O(dt^4) ~ 1e-12 rad.
    assert report.tracking_error <= 1e-9
    assert report.momentum_scale_linear > 1.0  # links do move: the drift is relative to it


@pytest.mark.parametrize("control", ["computed-torque", "feed-forward"])
def test_rk4_converges_at_fourth_order(control, light_base, tumbling):
    """Halving the step divides the final-state error and the momentum drift by ~16.

    The base turns at up to ~0.09 rad/s about changing axes, so the Lie-group part of
    the step matters: plain RK4 on ``integrate`` gives attitude error ratios of ~4.
    """
    kwargs = {} if control == "computed-torque" else FEEDFORWARD_ONLY
    model = FreeFloatingModel(light_base).model
    reference = simulate(light_base, tumbling, dt=H / 16, **kwargs)
    assert reference.max_base_rate > 0.05
    errors, turns, drifts = [], [], []
    for dt in (H, H / 2, H / 4):
        report = simulate(light_base, tumbling, dt=dt, **kwargs)
        dq = pin.difference(model, report.q[-1], reference.q[-1])
        errors.append(np.linalg.norm(np.r_[dq, report.v[-1] - reference.v[-1]]))
        turns.append(np.linalg.norm(dq[3:6]))  # base attitude error [rad]
        drifts.append(report.momentum_drift)
    ratios = {
        name: np.array(x[:-1]) / np.array(x[1:])
        for name, x in (("state", errors), ("attitude", turns), ("drift", drifts))
    }
    # 2^4 = 16; higher-order terms and the reference's own error (1/256 of the finest
    # run's) move the ratio of a final-state error by a few percent. The drift is a
    # maximum over the run, whose location may move with the step: it converges
    # less regularly (measured 16-17.8), hence the wider band.
    for name, lo, hi in (("state", 14, 18), ("attitude", 14, 18), ("drift", 12, 20)):
        assert np.all((ratios[name] > lo) & (ratios[name] < hi)), (name, ratios[name])
    assert turns[-1] > 1e-11  # above round-off, so the ratios mean something


def test_momentum_is_the_world_spatial_momentum(light_base, tumbling):
    report = simulate(light_base, tumbling, dt=H / 2)
    ffm = FreeFloatingModel(light_base)
    for j in (0, 20, 60, 100):
        hg = pin.computeCentroidalMomentum(ffm.model, ffm.data, report.q[j], report.v[j])
        com = ffm.data.com[0]
        about_origin = np.r_[hg.linear, hg.angular + np.cross(com, hg.linear)]
        np.testing.assert_allclose(report.momentum[j], about_origin, atol=1e-12)
    # Started from rest: the conserved momentum is zero, and stays zero to the
    # integrator's error while the links carry momenta ~10 kg m/s.
    assert np.abs(report.momentum).max() < 1e-8 * report.momentum_scale_linear


def test_feedforward_torques_alone_reproduce_the_plan(planar_robot, planar_plan):
    coarse = simulate(planar_robot, planar_plan, dt=H, **FEEDFORWARD_ONLY)
    fine = simulate(planar_robot, planar_plan, dt=H / 2, **FEEDFORWARD_ONLY)
    assert coarse.tracking_error < 1e-7  # open loop, yet only the integrator's error
    ratio = coarse.tracking_error / fine.tracking_error
    assert 10 < ratio < 20, ratio  # shrinks at the integrator's order (16)
    # The torques applied at the samples are those of the inverse dynamics.
    profile = joint_torques(planar_robot, planar_plan, warn=False)
    np.testing.assert_allclose(coarse.tau, profile.tau, atol=1e-9 * np.abs(profile.tau).max())
    np.testing.assert_allclose(coarse.peak_torque, profile.peak, rtol=1e-9)


def test_pd_with_noise_tracks_worse_than_clean_computed_torque(planar_robot, planar_plan):
    ct = simulate(planar_robot, planar_plan, dt=2e-3)
    pd = simulate(planar_robot, planar_plan, controller="pd", dt=2e-3, noise_std=1e-3, seed=3)
    assert pd.tracking_error > 100 * ct.tracking_error
    assert pd.attitude_change > 100 * ct.attitude_change
    assert pd.momentum_drift <= 1e-8  # internal torques, noisy or not, conserve momentum


def test_noise_is_seeded(planar_robot, planar_plan):
    runs = [simulate(planar_robot, planar_plan, dt=5e-3, noise_std=1e-3, seed=s) for s in (1, 1, 2)]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    assert not np.array_equal(runs[0].q, runs[2].q)
    assert runs[0].tracking_error > 1e-5  # the noise does act (CT, no noise: ~1e-12)


def test_torque_delay_applies_the_torque_computed_earlier(planar_robot, planar_plan):
    dt, lag = 1e-3, 3
    report = simulate(planar_robot, planar_plan, dt=dt, torque_delay=lag * dt)
    np.testing.assert_array_equal(report.tau[:lag], 0.0)  # nothing due yet
    # Recompute the computed-torque law at the state recorded `lag` steps earlier.
    ffm = FreeFloatingModel(planar_robot)
    ref = Reference(planar_plan)
    kp, kd = DEFAULT_GAINS["computed-torque"].kp, DEFAULT_GAINS["computed-torque"].kd
    for n in (lag, 57, 421, 998):
        m = n - lag
        q, v, t = report.q[m], report.v[m], report.t[m]
        k = min(int(np.searchsorted(planar_plan.t, t, side="right")) - 1, planar_plan.t.size - 2)
        theta_ref, theta_dot_ref, theta_ddot_ref = ref.at(k, t)
        e = pin.difference(ffm.model, q, ffm.configuration(theta_ref, q[:7]))[ffm.idx_v]
        cmd = theta_ddot_ref + kd * (theta_dot_ref - v[ffm.idx_v]) + kp * e
        a = ffm.acceleration(q, v, cmd)
        tau = ffm.generalized_forces(q, v, a)[ffm.idx_v]
        np.testing.assert_allclose(report.tau[n], tau, atol=1e-9)
    assert report.tracking_error > 1e-6  # the delay costs tracking (none: ~1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(controller="lqr"), "computed-torque"),
        (dict(integrator="euler"), "rk4"),
        (dict(dt=0.0), "dt"),
        (dict(noise_std=-1.0), "noise_std"),
        (dict(torque_delay=float("nan")), "torque_delay"),
        (dict(gains=Gains([1.0, 2.0], 1.0)), "6"),
        (dict(feedforward=True), "pd"),
    ],
)
def test_bad_settings_raise_input_errors(kwargs, match, planar_robot, planar_plan):
    with pytest.raises(InputError, match=match):
        simulate(planar_robot, planar_plan, **kwargs)


def test_a_plant_of_the_same_model_flies_the_same_to_the_bit(planar_robot, planar_plan):
    """The plant defaults to the robot's own model: given as a copy, nothing changes."""
    alone = simulate(planar_robot, planar_plan, dt=5e-3)
    given = simulate(planar_robot, planar_plan, dt=5e-3, plant=FreeFloatingModel(planar_robot))
    for name in ("q", "v", "tau"):
        assert getattr(alone, name).tobytes() == getattr(given, name).tobytes(), name


def test_a_wrong_plant_lets_the_joints_stray_and_turns_the_base(planar_robot, planar_plan):
    """Computed torque with the nominal model on a plant whose bus is 10 % heavier: the
    joints stray from the plan and the base turns, while momentum is still conserved
    (the plant's own dynamics are integrated)."""
    ffm = FreeFloatingModel(planar_robot)
    parameters = np.concatenate(
        [ffm.model.inertias[j].toDynamicParameters() for j in range(1, ffm.model.njoints)]
    )
    parameters[:4] *= 1.1
    report = simulate(planar_robot, planar_plan, plant=ffm.with_inertias(parameters))
    nominal = simulate(planar_robot, planar_plan)
    assert report.tracking_error > 1e3 * nominal.tracking_error
    assert report.attitude_change > 1e3 * nominal.attitude_change
    assert report.momentum_drift <= 1e-8  # Issue 8's bound: the integration is still exact


def test_a_plant_of_another_robot_is_refused(planar_plan, planar_robot, spatial_robot):
    with pytest.raises(InputError, match="are not the robot's"):
        simulate(planar_robot, planar_plan, plant=FreeFloatingModel(spatial_robot))


def test_mismatched_robot_names_the_missing_joints(other_planar_urdf, planar_plan):
    with pytest.raises(InputError, match="joint1"):
        simulate(SpaceRobot.from_urdf(other_planar_urdf), planar_plan)


def _cli(argv):
    parser = argparse.ArgumentParser(prog="reactionless")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_reports_and_saves_torques_beside_the_trajectory(
    tmp_path, capsys, planar_robot, planar_plan
):
    traj_file = planar_plan.save(tmp_path / "plan.npz")
    profile = joint_torques(planar_robot, planar_plan, warn=False)
    code = _cli(["simulate", str(traj_file), "--dt", "0.005", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == (1 if profile.exceeded else 0)
    assert out["torques_file"] == str(tmp_path / "plan_torques.npz")
    with np.load(tmp_path / "plan_torques.npz") as data:
        np.testing.assert_array_equal(data["tau"], profile.tau)
    assert [j["name"] for j in out["simulation"]["joints"]] == planar_robot.joint_names
    assert out["simulation"]["attitude_change"] <= 1e-4
    assert out["planned_torques"]["exceeded"] == profile.exceeded

    gentle = smooth_trajectory(planar_robot, TABLE1_START, np.full(6, 0.05), 0.4)
    gentle_file = gentle.save(tmp_path / "gentle.npz")
    torques = tmp_path / "elsewhere.npz"
    code = _cli(
        [
            "simulate",
            str(gentle_file),
            "--controller",
            "pd",
            "--feedforward",
            "--noise",
            "1e-4",
            "--delay",
            "0.002",
            "--torques-out",
            str(torques),
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert torques.is_file() and not (tmp_path / "gentle_torques.npz").exists()
    for name in planar_robot.joint_names:
        assert name in text
    assert "attitude change" in text and "EXCEEDED" not in text

    violent = smooth_trajectory(planar_robot, TABLE1_START, np.full(6, 20.0), 0.4)
    violent_file = violent.save(tmp_path / "violent.npz")
    assert _cli(["simulate", str(violent_file), "--dt", "0.005"]) == 1
    assert "WARNING: effort limits exceeded" in capsys.readouterr().out


def test_cli_flies_on_a_true_robot_and_refuses_another_one(
    tmp_path, capsys, planar_robot, planar_plan, spatial_urdf
):
    """``--true-robot`` with a heavier bus: the base turns where the robot's own model
    leaves it still. Another robot's URDF exits 2 with one line and writes no torques."""
    traj_file = planar_plan.save(tmp_path / "plan.npz")
    text = planar_robot.urdf_path.read_text()
    first = re.search(r'<mass value="([^"]+)"', text)  # the root link's, the bus
    assert float(first.group(1)) == planar_robot.model.inertias[1].mass
    heavier = f"{text[: first.start(1)]}{1.1 * float(first.group(1))!r}{text[first.end(1) :]}"
    (tmp_path / "heavier.urdf").write_text(heavier)
    code = _cli(["simulate", str(traj_file), "--dt", "0.005", "--true-robot",
                 str(tmp_path / "heavier.urdf"), "--json"])  # fmt: skip
    out = json.loads(capsys.readouterr().out)["simulation"]
    own = simulate(planar_robot, planar_plan, dt=0.005)
    assert code in (0, 1) and out["attitude_change"] > 1e3 * own.attitude_change
    assert out["tracking_error"] > 1e3 * own.tracking_error

    from reactionless_pin.cli import main

    other = tmp_path / "other.npz"
    planar_plan.save(other)
    assert main(["simulate", str(other), "--true-robot", str(spatial_urdf)]) == 2
    err = capsys.readouterr().err.strip()
    assert "are not the robot's" in err and "\n" not in err
    assert not (tmp_path / "other_torques.npz").exists()


def test_a_diverging_simulation_says_so(planar_robot, planar_plan):
    """PD gains far too stiff for the step (kd/I ~ 1e5 1/s against RK4's stability
    limit of ~2.8/dt): a clear error with the time and the fix, not a LinAlgError."""
    with pytest.raises(SimulationDiverged, match="lower the gains"):
        simulate(planar_robot, planar_plan, controller="pd", gains=Gains(1e7, 1e6), dt=5e-3)
