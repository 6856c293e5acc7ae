"""Plans that turn the base less (issue 26.4): the first-order attitude change under
mass-property errors as CasADi expressions, and the robust stage of the optimizer."""

from __future__ import annotations

from dataclasses import asdict

import casadi as ca
import numpy as np
import pytest

from reactionless_pin.capture import solve_capture
from reactionless_pin.collocation import MotionNLP
from reactionless_pin.errors import ScenarioError, SettingError
from reactionless_pin.knots import Boundary
from reactionless_pin.optimize import MotionSolvers, RobustStatus, direct_guess, optimize_motion
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.robust import ErrorSensitivity
from reactionless_pin.robustness import ModelErrors, Replay, study
from reactionless_pin.scenario import load_scenario, scenario_from_dict, scenario_to_dict
from reactionless_pin.settings import OptimizeSettings, RobustSettings
from reactionless_pin.symbolic import SymbolicRobot
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_EE_VELOCITY, TABLE1_START
from .samples import null_space_motion, random_motion_parameters
from .urdf_factory import dual_arm_urdf

#: The study's errors of the acceptance (5-10 % of masses and inertias, mm of COM).
BOUNDS = dict(bus_mass=0.05, bus_inertia=0.1, bus_com=0.01, link_mass=0.05,
              link_inertia=0.1, link_com=0.005)  # fmt: skip
ROBUST = RobustSettings(**BOUNDS)


@pytest.fixture(scope="module", params=["planar_dual_arm", "spatial_dual_arm"])
def robot(request):
    return SpaceRobot.from_urdf(request.param)


def test_the_sensitivity_is_the_studys(robot):
    # The study's dφ/du comes from Pinocchio's torque regressors and is verified there
    # against finite differences of the replay; this one from the symbolic momentum of
    # the errors. Same samples, same trapezoid rule: they differ by round-off only
    # (1e-10 of the largest entry; measured 2e-13).
    t, q, qd = null_space_motion(robot, seed=7)
    expected = Replay(robot, t, q, qd, robot.joint_names).error_sensitivity()
    actual = ErrorSensitivity(SymbolicRobot(robot), ROBUST).sensitivity(t, q, qd)
    assert np.abs(expected).max() > 1e-3  # a motion that the errors do turn
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_the_variance_weighs_each_error_by_its_bound(robot):
    t, q, qd = null_space_motion(robot, seed=7)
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
    t, q, qd = null_space_motion(robot, seed=7)
    sens = ErrorSensitivity(SymbolicRobot(robot), ROBUST)
    S, slow = sens.sensitivity(t, q, qd), sens.sensitivity(2 * t, q, qd / 2)
    np.testing.assert_allclose(slow, S, rtol=0, atol=1e-12 * np.abs(S).max())


def test_no_errors_is_no_robust_stage():
    assert not OptimizeSettings().robust.enabled  # the default: no robust stage
    assert "robust" not in asdict(OptimizeSettings())  # the settings a plan records
    with pytest.raises(SettingError) as info:
        OptimizeSettings().with_robust(RobustSettings()).validate()
    assert info.value.name == "robust.bus_mass"
    with pytest.raises(SettingError):
        ErrorSensitivity(SymbolicRobot(SpaceRobot.from_urdf("planar_dual_arm")), RobustSettings())
    for bad in (dict(bus_mass=1.0), dict(link_com=-0.001), dict(slack=-0.1), dict(slack=1.5)):
        with pytest.raises(SettingError):
            RobustSettings(**{"link_mass": 0.05, **bad}).validate()
    settings = OptimizeSettings(rounds=3).with_robust(RobustSettings(link_com=0.001))
    settings.validate()
    assert settings.rounds == 3 and asdict(settings)["robust"]["link_com"] == 0.001


@pytest.fixture(scope="module")
def robust_nlp():
    """The robust variant of the collocation NLP of the spatial dual arm on 6 segments,
    with torque and clearance rows, at a random point."""
    robot = SpaceRobot.from_urdf("spatial_dual_arm")
    sym = SymbolicRobot(robot)
    N, E, K = 6, 2, 1
    nlp = MotionNLP(sym, N, E, K, ErrorSensitivity(sym, ROBUST))
    rng = np.random.default_rng(4)
    n, m = robot.n, 3
    values = {**random_motion_parameters(rng, n, m, N, E, K), "robust_scale": [30.0]}
    x = np.concatenate([[0.8], rng.normal(scale=0.5, size=nlp.nx - 1)])
    return nlp, x, nlp.layout.pack(values), values, sym


def test_the_robust_rows_are_the_trapezoid_of_the_weighted_rate(robust_nlp):
    nlp, x, p, values, sym = robust_nlp
    J, n, N = nlp.layout.J, nlp.layout.n, nlp.layout.N
    tau, knots = nlp.unpack(x, values["start"], values["theta_end"], values["w_end"])
    t = tau * 2.5 * np.concatenate([[0.0], np.cumsum(values["spacing"])])
    g = np.asarray(nlp.constraints(x, p)).ravel()
    weighted = ErrorSensitivity(sym, ROBUST).weighted
    rates = np.asarray(weighted.map(N + 1)(knots[:, :n].T, knots[:, n : 2 * n].T))
    trapezoid = (rates[:, 1:] + rates[:, :-1]) @ np.diff(t) / 2
    # z - σ ∫ g dt: round-off of sums of ~30 terms (1e-12 of their size)
    np.testing.assert_allclose(g[-J:], x[-J:] - 30.0 * trapezoid, rtol=0, atol=1e-11)
    assert np.all(nlp.lbg[-J:] == 0) and np.all(nlp.ubg[-J:] == 0)
    # pack puts z at its consistent value: the rows vanish there
    start = nlp.pack(tau, knots, p)
    assert np.abs(np.asarray(nlp.constraints(start, p)).ravel()[-J:]).max() < 1e-13


def test_the_robust_jacobian_and_hessian_are_the_exact_ones(robust_nlp):
    # IPOPT's derivatives are assembled from per-knot blocks; the exact ones here come
    # from CasADi's automatic differentiation of the whole constraint vector: the same
    # derivatives in another order, equal to round-off (1e-10 of their largest entry).
    nlp, x, p, _, _ = robust_nlp
    X = ca.MX.sym("x", nlp.nx)
    exact = ca.Function("J", [X], [ca.jacobian(nlp.constraints(X, p), X)])(x)
    _, jac = nlp.jacobian(x, p)
    scale = np.abs(ca.DM(exact)).max()
    np.testing.assert_allclose(ca.DM(jac).full(), ca.DM(exact).full(), rtol=0, atol=1e-10 * scale)
    rng = np.random.default_rng(5)
    lam_f, lam_g = 0.7, rng.normal(size=nlp.lbg.size)
    lagrangian = lam_f * nlp.objective(X, p) + ca.dot(lam_g, nlp.constraints(X, p))
    exact = ca.Function("H", [X], [ca.triu(ca.hessian(lagrangian, X)[0])])(x)
    H = nlp.hessian(x, p, lam_f, lam_g)
    scale = np.abs(ca.DM(exact)).max()
    np.testing.assert_allclose(ca.DM(H).full(), ca.DM(exact).full(), rtol=0, atol=1e-10 * scale)


@pytest.fixture(scope="module")
def table1_robust(planar_robot, planar_limits):
    """table1's capture without obstacles (the URDF's effort limits), from the direct
    guess: the shortest motion, and the robust stage from it (4 rounds each at most)."""
    capture = solve_capture(planar_robot, TABLE1_START, ["arm1_ee", "arm2_ee"],
                            joints=TABLE1_CAPTURE, ee_velocity=TABLE1_EE_VELOCITY)  # fmt: skip
    ends = Boundary(np.array(TABLE1_START), capture.theta, capture.theta_dot, capture.com)
    solvers = MotionSolvers(planar_robot)
    initial = direct_guess(planar_robot, planar_limits, ends, solvers=solvers)
    options = dict(initial=initial, solvers=solvers, settings=OptimizeSettings(rounds=4))
    shortest = optimize_motion(planar_robot, planar_limits, ends, **options)
    options["settings"] = options["settings"].with_robust(ROBUST)
    robust = optimize_motion(planar_robot, planar_limits, ends, **options)
    return capture, shortest, robust


def _rms(robot, result) -> float:
    """√E|φ|² of a motion by the study's regressors (independent of the NLP's model)."""
    S = Replay(robot, result.t, result.theta, result.w, robot.joint_names).error_sensitivity()
    return float(np.sqrt(((S * ROBUST.bounds(S.shape[1] // 7)) ** 2).sum() / 3))


def test_the_robust_stage_turns_the_base_less_within_its_slack(
    planar_robot, planar_limits, table1_robust
):
    capture, shortest, robust = table1_robust
    report = robust.robust
    assert shortest.robust is None and report.status is RobustStatus.IMPROVED
    # the stage starts from the shortest motion: the same one the plain call returns
    assert report.nominal_duration == shortest.duration
    # its figures are the study's (regressors): same samples, round-off apart (1e-9)
    assert report.nominal_rms == pytest.approx(_rms(planar_robot, shortest), rel=1e-9)
    assert report.rms == pytest.approx(_rms(planar_robot, robust), rel=1e-9)
    # measured 7.09e-3 -> 5.78e-3 rad rms (-19 %); the bus COM's tilt, fixed by the ends to
    # first order, bounds the gain (notes/robustness.md): at least 10 % lower
    assert report.rms <= 0.9 * report.nominal_rms
    assert robust.duration == report.duration <= report.max_duration
    assert report.max_duration == pytest.approx(1.15 * shortest.duration, rel=1e-12)


def test_the_robust_motion_is_exact_on_the_nominal_model(
    planar_robot, planar_limits, table1_robust
):
    capture, _, robust = table1_robust
    traj = Trajectory.from_knots(planar_robot, robust.t, robust.theta, robust.w, robust.a,
                                 capture.com, {"com": capture.com.tolist()})  # fmt: skip
    report = traj.check(planar_robot, limits=planar_limits, start=TABLE1_START,
                        capture=(capture.theta, capture.theta_dot))  # fmt: skip
    assert report.max_base_rate <= 1e-12  # the verdict's bound, CRBA base block
    assert report.ok, report.reason()


def test_the_study_measures_less_drift_on_the_robust_motion(planar_robot, table1_robust):
    # the sampled (not first-order) attitude change of the study, same models for both
    _, shortest, robust = table1_robust
    errors = ModelErrors(**BOUNDS)
    p95 = [
        study(
            Replay(planar_robot, r.t, r.theta, r.w, planar_robot.joint_names), errors, 200
        ).summary()["attitude_change"]["p95"]
        for r in (shortest, robust)
    ]
    assert p95[1] < 0.95 * p95[0]


def test_the_scenario_reads_and_records_the_robust_table():
    data = scenario_to_dict(load_scenario("planar_table1"))
    assert "robust" not in data["planner"]["optimizer"]  # off: recorded as before
    data["planner"]["optimizer"]["robust"] = {"bus_inertia": 0.1, "link_mass": 0.05}
    scenario = scenario_from_dict(data)
    optimizer = scenario.planner.optimizer
    assert optimizer.robust == RobustSettings(bus_inertia=0.1, link_mass=0.05)
    assert scenario_from_dict(scenario_to_dict(scenario)).planner == scenario.planner
    for bad, key in (({"slack": 0.1}, "bus_mass"), ({"link_com": -1.0}, "link_com")):
        data["planner"]["optimizer"]["robust"] = bad
        with pytest.raises(ScenarioError, match=rf"\[planner\.optimizer\.robust\.{key}\]"):
            scenario_from_dict(data)


def test_one_reactionless_direction_leaves_no_room(tmp_path):
    # a planar arm of two joints: n - m = 1, the path from rest is the null curve itself,
    # so the robust stage says "no room" instead of searching (optimize._robust_stage)
    path = tmp_path / "two_joints.urdf"
    arm = dict(prefix="a", mount=(0.6, 0.0, 0.0), lengths=[1.0, 0.8], masses=[10.0, 8.0])
    path.write_text(dual_arm_urdf(arms=[arm]))
    two = SpaceRobot.from_urdf(str(path), planar=True)
    assert two.n == 2 and not ErrorSensitivity(SymbolicRobot(two), ROBUST).room
    six = SpaceRobot.from_urdf("planar_dual_arm")
    assert ErrorSensitivity(SymbolicRobot(six), ROBUST).room
