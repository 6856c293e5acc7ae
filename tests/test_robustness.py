"""The robustness study: replay on perturbed models, its sensitivities, the CLI verb."""

from __future__ import annotations

import json
import re

import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.cli import main
from reactionless_pin.errors import InputError
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.robustness import (
    Body,
    ModelErrors,
    Replay,
    TrackedReplay,
    Tracking,
    fly,
    replay_on,
    study,
)
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_START
from .samples import null_space_motion
from .test_dynamics import reactionless_trajectory

#: Errors of the study's acceptance: 5-10 % of masses and inertias, millimetres of COM.
ERRORS = ModelErrors(bus_mass=0.05, bus_inertia=0.1, bus_com=0.01, link_mass=0.05,
                     link_inertia=0.1, link_com=0.005)  # fmt: skip


@pytest.fixture(scope="module", params=["planar_dual_arm", "spatial_dual_arm"])
def motion(request):
    robot = SpaceRobot.from_urdf(request.param)
    t, q, qd = null_space_motion(robot, seed=4)
    return robot, t, q, qd, Replay(robot, t, q, qd, robot.joint_names)


def _attitude_vector(replay: Replay, u: np.ndarray) -> np.ndarray:
    """Rotation vector of the base at the last sample on the model with errors u."""
    omega = replay.rates(replay.parameters(u[None]))[0]
    rot = np.eye(3)
    for j in range(len(replay.t) - 1):
        rot = rot @ pin.exp3(0.5 * (omega[j] + omega[j + 1]) * (replay.t[j + 1] - replay.t[j]))
    return pin.log3(rot)


def test_the_nominal_model_does_not_turn_the_base(motion):
    robot, t, q, qd, replay = motion
    omega = replay.rates(replay.nominal[None])[0]
    assert np.abs(omega).max() <= 1e-12  # the motion is projected onto the null space
    np.testing.assert_allclose(replay.parameters(np.zeros((1, 7 * len(replay.bodies))))[0],
                               replay.nominal, rtol=0, atol=1e-12)  # fmt: skip


def test_the_regressor_replay_is_the_crba_replay_of_the_perturbed_urdf(motion, tmp_path):
    """A heavier bus written into the URDF, replayed by the CRBA (a second method), against
    the regressor replay with the same mass error: the same base rate to round-off."""
    robot, t, q, qd, replay = motion
    text = robot.urdf_path.read_text()
    bus = replay.bodies[0]
    pattern = re.compile(r'(<link name="' + re.escape(bus.name) + r'">.*?<mass value=")([^"]+)"',
                         re.S)  # fmt: skip
    heavier = pattern.sub(lambda m: f'{m.group(1)}{float(m.group(2)) * 1.07!r}"', text, count=1)
    assert heavier != text, "the bus mass was not found in the URDF"
    path = tmp_path / "heavier.urdf"
    path.write_text(heavier)
    true = SpaceRobot.from_urdf(path, planar=robot.planar)
    assert true.model.inertias[1].mass == pytest.approx(1.07 * bus.mass, rel=1e-12)
    angle, rate = replay_on(true, t, q, qd, robot.joint_names)
    u = np.zeros(7 * len(replay.bodies))
    u[0] = 0.07
    omega = replay.rates(replay.parameters(u[None]))[0]
    np.testing.assert_allclose(np.linalg.norm(omega, axis=1), rate, rtol=1e-9, atol=1e-15)
    assert rate.max() > 1e-6  # the heavier bus does turn it: there was something to compare


def test_the_sensitivities_are_the_finite_differences_of_the_replay(motion):
    """dφ/du against central differences of the replayed attitude, error by error: to
    1e-6 relative (the differences' own error is O(h²) of a smooth map)."""
    robot, t, q, qd, replay = motion
    S = replay.error_sensitivity()
    scale = np.abs(S).max()
    for j in range(S.shape[1]):
        h = 1e-5 if j % 7 in (0, 4, 5, 6) else 1e-6  # relative [1] or a COM offset [m]
        e = np.zeros(S.shape[1])
        e[j] = h
        fd = (_attitude_vector(replay, e) - _attitude_vector(replay, -e)) / (2 * h)
        np.testing.assert_allclose(S[:, j], fd, rtol=0, atol=1e-6 * scale)


def test_the_linear_prediction_is_within_20_percent_of_the_sampled_drift(motion):
    robot, t, q, qd, replay = motion
    result = study(replay, ERRORS, samples=200, seed=1)
    sampled = np.percentile(result.attitude, 95)
    predicted = np.percentile(result.linear_attitude, 95)
    assert sampled > 0 and abs(predicted - sampled) <= 0.2 * sampled
    assert abs(result.shares.sum() - 1.0) <= 1e-12 and np.all(result.shares >= 0)


def test_a_study_is_reproducible_by_seed_and_its_inertias_are_physical(motion):
    robot, t, q, qd, replay = motion
    one = study(replay, ERRORS, samples=40, seed=3)
    two = study(replay, ERRORS, samples=40, seed=3)
    other = study(replay, ERRORS, samples=40, seed=4)
    assert one.attitude.tobytes() == two.attitude.tobytes()
    assert one.attitude.tobytes() != other.attitude.tobytes()
    u = np.random.default_rng(0).uniform(-1, 1, (50, 7 * len(replay.bodies)))
    u *= ERRORS.bounds(len(replay.bodies)) * 9.9  # up to 99 %: still physical
    u[:, 1:4] = u[:, 8:11] = 0.0  # COM offsets are metres, not fractions
    for row in replay.parameters(np.clip(u, -0.99, 0.99)):
        for i in range(len(replay.bodies)):
            inertia = pin.Inertia.FromDynamicParameters(row[10 * i : 10 * i + 10])
            moments = np.linalg.eigvalsh(np.asarray(inertia.inertia))
            assert inertia.mass > 0 and moments.min() > 0
            assert 2 * moments.max() <= moments.sum() * (1 + 1e-12)  # triangle inequality


def test_a_study_is_the_same_to_the_bit_on_a_pool_and_on_dask(motion, dask_address):
    """The batches are the same wherever they run and are assembled in order: 150 models
    (three batches, the last partial) here, on two local processes and on a Dask cluster."""
    *_, replay = motion
    done = []
    here = study(replay, ERRORS, samples=150, seed=7, progress=done.append)
    pool = study(replay, ERRORS, samples=150, seed=7, workers=2)
    dask = study(replay, ERRORS, samples=150, seed=7, scheduler=dask_address)
    assert done == [64, 128, 150]
    for other in (pool, dask):
        for name in ("attitude", "peak_rate", "worst", "linear_attitude"):
            assert getattr(other, name).tobytes() == getattr(here, name).tobytes(), name
    assert here.worst[-1] == here.attitude.max()


def test_a_study_refuses_no_workers(motion):
    *_, replay = motion
    with pytest.raises(InputError, match="--workers must be >= 1"):
        study(replay, ERRORS, samples=10, workers=0)


@pytest.mark.parametrize(
    "errors",
    [
        ModelErrors(bus_mass=1.0),
        ModelErrors(link_inertia=-0.05),
        ModelErrors(bus_com=-1e-3),
        ModelErrors(link_mass=float("nan")),
    ],  # fmt: skip
)
def test_bad_error_bounds_are_refused(errors):
    with pytest.raises(InputError, match="must be"):
        errors.validate()


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    path = tmp_path_factory.mktemp("robustness") / "plan.npz"
    assert main(["plan", "planar_table1", "--out", str(path), "--quiet"]) == 0
    return path


def test_the_command_reports_the_study_as_json(planned, capsys, tmp_path):
    files = ["--out", str(tmp_path / "study.npz"), "--plot", str(tmp_path / "study.png")]
    errors = ["--bus-mass", "5%", "--bus-inertia", "10%", "--bus-com", "0.01", "--link-mass", "5%"]
    args = ["robustness", str(planned), *errors, "--samples", "30", "--json", *files]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["samples"] == 30 and report["attitude_change"]["p95"] > 0
    assert report["ranking"] and report["ranking"][0]["share"] > 0
    saved = np.load(tmp_path / "study.npz")
    assert saved["attitude"].shape == (30,) and (tmp_path / "study.png").stat().st_size > 0


def test_the_true_robot_is_replayed_alone(planned, capsys):
    traj = Trajectory.load(planned)
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    expected, _ = replay_on(robot, traj.t, traj.q, traj.qd, traj.joint_names)
    assert main(["robustness", str(planned), "--true-robot", str(robot.urdf_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["attitude_change"] == pytest.approx(expected[-1], abs=1e-15)
    assert report["attitude_change"] <= 1e-10  # its own model: the plan is reactionless


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--bus-mass", "100%"], "bus_mass must be"),
        (["--link-com", "-0.01"], "link_com must"),
        (["--true-robot", "dual_z1"], "no joint"),
        (["--bus-mass", "5%", "--workers", "0"], "--workers must be >= 1"),
    ],  # fmt: skip
)
def test_bad_input_exits_2_with_one_line(planned, capsys, tmp_path, flags, message):
    assert main(["robustness", str(planned), *flags, "--out", str(tmp_path / "s.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not (tmp_path / "s.npz").exists()


def test_the_plans_columns_are_matched_to_the_robot_by_name(motion):
    """The same motion with its columns (and names) permuted replays the same: the joints
    are matched by name, never by position."""
    robot, t, q, qd, replay = motion
    perm = np.random.default_rng(8).permutation(robot.n)
    names = [robot.joint_names[i] for i in perm]
    shuffled = Replay(robot, t, q[:, perm], qd[:, perm], names)
    u = np.random.default_rng(9).uniform(-0.05, 0.05, (3, 7 * len(replay.bodies)))
    expected = replay.rates(replay.parameters(u))
    np.testing.assert_array_equal(shuffled.rates(shuffled.parameters(u)), expected)
    angle, _ = replay_on(robot, t, q[:, perm], qd[:, perm], names)
    np.testing.assert_array_equal(angle, replay_on(robot, t, q, qd, robot.joint_names)[0])
    with pytest.raises(InputError, match="has no joint x of the plan"):
        Replay(robot, t, q, qd, [*robot.joint_names[:-1], "x"])


@pytest.fixture(scope="module")
def tracked(planar_robot):
    """1 s of reactionless knots of the Table 1 robot, and its tracked replay."""
    plan = reactionless_trajectory(planar_robot, TABLE1_CAPTURE, TABLE1_START, 100)
    return planar_robot, plan, TrackedReplay(planar_robot, plan, Tracking())


def test_a_tracked_replay_of_the_nominal_model_does_not_turn_the_base(tracked):
    """No error: computed torque on the model it computes with tracks the plan to the
    integrator's truncation error, O(h⁴) = 1e-8 rad for the default step of one 10 ms
    sample interval, and the base turns no more than between the reactionless knots
    (the interpolated reference leaves ~1e-8 rad/s there, test_simulate)."""
    robot, plan, replay = tracked
    motion = next(replay.motions(np.zeros((1, 7 * len(replay.bodies)))))
    assert motion.tracking_error <= 1e-7 and motion.angles[-1] <= 1e-8
    assert motion.angles.shape == plan.t.shape


def test_the_tracked_base_turns_as_the_plants_zero_momentum_dictates(tracked):
    """On a plant with other masses, the controllers (computing with the nominal model)
    let the joints stray. Whatever path they take, the momentum stays zero, so the base
    rate along the simulated joint path, by the regressor replay of the same sampled model
    (a second method: linear algebra on the CRBA's regressors, not ABA and RK4), is the
    simulated one. Tolerance: the simulation's 1 ms RK4 steps are exact to ~1e-12, the
    replay's rate is algebraic; 1e-9 relative covers both."""
    robot, plan, replay = tracked
    u = np.random.default_rng(5).uniform(-1, 1, (1, 7 * len(replay.bodies)))
    u *= ERRORS.bounds(len(replay.bodies))
    plant = replay.nominal.with_inertias(replay.kinematic.parameters(u)[0])
    report = fly(robot, plan, Tracking(dt=1e-3), plant)
    assert report.tracking_error > 1e-5  # the wrong model does make the joints stray
    theta = np.array([robot.joint_coordinates(q) for q in report.q])
    theta_dot = report.v[:, plant.idx_v]
    along = Replay(robot, report.t, theta, theta_dot, robot.joint_names)
    omega = along.rates(along.parameters(u))[0]
    simulated = report.v[:, 3:6]  # the base's angular velocity, base frame (LOCAL)
    np.testing.assert_allclose(omega, simulated, rtol=0, atol=1e-9 * np.abs(simulated).max())
    assert np.abs(simulated).max() > 1e-4  # the base did turn: there was something to compare


def test_one_step_per_sample_flies_like_millisecond_steps(tracked):
    """The tracked study's default step (one per plan sample, here 10 ms) against 1 ms
    steps on the same perturbed plant: the attitude at capture to 1e-6 relative (RK4's
    error is O(h⁴): (10 ms)⁴ of ~10² rad/s⁴ derivatives, far below the drift)."""
    robot, plan, replay = tracked
    u = np.random.default_rng(6).uniform(-1, 1, (1, 7 * len(replay.bodies)))
    plant = replay.nominal.with_inertias(
        replay.kinematic.parameters(u * ERRORS.bounds(len(replay.bodies)))[0]
    )
    coarse = replay.fly(plant).angles[-1]
    fine = fly(robot, plan, Tracking(dt=1e-3), plant).attitude_change
    assert fine > 1e-4 and abs(coarse - fine) <= 1e-6 * fine


def test_a_tracked_study_is_the_same_to_the_bit_on_a_pool(tracked):
    robot, plan, replay = tracked
    done = []
    here = study(replay, ERRORS, samples=4, seed=2, progress=done.append)
    pool = study(replay, ERRORS, samples=4, seed=2, workers=2)
    assert done == [1, 2, 3, 4]  # a simulation per batch: the bar moves per model
    for name in ("attitude", "peak_rate", "worst", "tracking_error", "linear_attitude"):
        assert getattr(pool, name).tobytes() == getattr(here, name).tobytes(), name
    summary = here.summary()
    assert summary["replay"] == "computed-torque"
    assert summary["tracking_error"]["max"] == here.tracking_error.max() > 0


@pytest.mark.parametrize(
    ("tracking", "message"),
    [
        (Tracking("lqr"), "unknown controller"),
        (Tracking(dt=0.0), "dt must be finite and > 0"),
        (Tracking("computed-torque", feedforward=True), "feedforward applies to the pd"),
    ],
)
def test_bad_tracking_settings_are_refused(tracked, tracking, message):
    robot, plan, _ = tracked
    with pytest.raises(InputError, match=message):
        TrackedReplay(robot, plan, tracking)


def test_the_command_flies_the_study_through_the_controllers(planned, capsys):
    args = ["robustness", str(planned), "--bus-inertia", "10%", "--link-mass", "5%",
            "--samples", "3", "--replay", "pd", "--feedforward", "--json"]  # fmt: skip
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["replay"] == "pd" and report["samples"] == 3
    assert report["tracking_error"]["max"] > 0 and report["attitude_change"]["max"] > 0


def test_the_true_robot_is_flown_through_the_controllers(planned, capsys, tmp_path):
    """A heavier bus in the URDF, flown by computed torque that believes the nominal one:
    the same flight as the tracked replay's plant with that mass error."""
    traj = Trajectory.load(planned)
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    text = robot.urdf_path.read_text()
    bus = Body.of(robot.model, 1)
    pattern = re.compile(r'(<link name="' + re.escape(bus.name) + r'">.*?<mass value=")([^"]+)"',
                         re.S)  # fmt: skip
    path = tmp_path / "heavier.urdf"
    path.write_text(pattern.sub(lambda m: f'{m.group(1)}{float(m.group(2)) * 1.05!r}"', text, 1))
    args = ["robustness", str(planned), "--true-robot", str(path), "--replay", "computed-torque"]
    assert main([*args, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    replay = TrackedReplay(robot, traj, Tracking())
    u = np.zeros((1, 7 * len(replay.bodies)))
    u[0, 0] = 0.05
    expected = next(replay.motions(u))
    assert report["attitude_change"] == pytest.approx(expected.angles[-1], rel=1e-9)
    assert report["tracking_error"] == pytest.approx(expected.tracking_error, rel=1e-9)
    assert report["attitude_change"] > 1e-5


def test_tracked_flags_without_a_tracked_replay_exit_2(planned, capsys):
    assert main(["robustness", str(planned), "--dt", "0.001"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--replay computed-torque" in err and "\n" not in err
    assert main(["robustness", str(planned), "--kd", "5"]) == 2
