"""Drake's trajectory optimization against this planner, on the same reactionless problems.

Usage:
    .venv/bin/python benchmarks/compare_drake.py [--scenarios NAME ...] [--suite-count 10]
        [--suite-seed 0] [--budget 60] [--runs 3] [--solvers ipopt snopt] [--knots 40]

The peer is what a space-robotics engineer would write without this toolkit: a
``pydrake`` ``MultibodyPlant`` built from the scenario's URDF on a free-floating base
(zero gravity) and a hand-built ``MathematicalProgram`` (see ``FORMULATION`` below for
the text that goes into the report), solved by IPOPT and SNOPT from a straight-line
guess and from our search's path. Every Drake result is judged by our independent
verdict (:meth:`~reactionless_pin.trajectory.Trajectory.check`), not by Drake's status.
Beside it, our planner with its defaults (:func:`~reactionless_pin.pipeline.plan_scenario`).

Problems: the built-in scenarios and a generated suite (``reactionless generate``).
Scenarios with obstacles are not formulated for Drake (said so in the table).
Writes markdown to stdout and to benchmarks/results/drake.md (assembled into
benchmarks/RESULTS.md by benchmarks/report.py). Drake (``pip install drake``) is a
benchmark-only dependency (the ``bench`` extra), never needed by the toolkit.
"""

from __future__ import annotations

import argparse
import logging
import math
import multiprocessing
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, revision, versions  # noqa: E402

from reactionless_pin.errors import ReactionlessError  # noqa: E402
from reactionless_pin.knots import hermite  # noqa: E402
from reactionless_pin.path import PathEvaluator  # noqa: E402
from reactionless_pin.pipeline import Prepared, plan_scenario, prepare  # noqa: E402
from reactionless_pin.record import PlanRecord  # noqa: E402
from reactionless_pin.scenario import Scenario, builtin_scenarios, load_scenario  # noqa: E402
from reactionless_pin.trajectory import Trajectory  # noqa: E402
from reactionless_pin.verdict import Tolerances, base_rates  # noqa: E402

logging.getLogger("drake").setLevel(logging.ERROR)  # URDF friction warnings of dual_z1

#: Knot intervals N of the transcription (N + 1 knots, h = T/N).
KNOTS = 40
#: Weight of the regularisation ∫ |θ̈/a_max|² dt / T of the objective [s]: small
#: against T (seconds), it makes the optimum unique where the time alone does not.
REGULARISATION = 1e-3
#: Largest spacing of the samples the verdict sees [s] (the trajectory contract's).
SAMPLE_SPACING = 0.01
#: Bounds of the free final time [s]: T_MIN keeps h > 0; the upper bound is
#: T_MAX_FACTOR times the guess's duration.
T_MIN, T_MAX_FACTOR = 0.05, 20.0
#: Constraint tolerance asked of both solvers (IPOPT constr_viol_tol, SNOPT major
#: feasibility tolerance, the latter relative to the variables' size).
FEASIBILITY = 1e-9
#: IPOPT's overall (scaled KKT) tolerance, its default.
IPOPT_TOL = 1e-8

SOLVERS = ("ipopt", "snopt")
GUESSES = ("straight", "search")
GUESS_TEXT = {"straight": "straight line", "search": "from our search path"}

FORMULATION = """\
Drake's formulation (`build_transcription`), the same problem as ours:

- **Plant.** `MultibodyPlant` from the scenario's URDF (`Parser.AddModels`), the root link a
  free body (Drake's quaternion floating joint), gravity zero. Joint coordinates are mapped
  to Drake's by joint name (`GetJointByName(...).position_start()` / `velocity_start()`),
  never by position; the base attitude is the identity and the base at the origin (the
  momentum and the inverse dynamics in the base frame do not depend on the base pose).
- **Variables.** N + 1 = {knots1} knots k of (θ_k, θ̇_k, θ̈_k) [rad, rad/s, rad/s²] in our joint
  order, the base linear velocity u_k (3) [m/s] at every knot, with effort limits the base
  acceleration b_k (6) [rad/s², m/s²], and the final time T [s] (h = T/N, uniform).
- **Collocation.** Constant jerk between knots, integrated exactly (the model of
  notes/HELPERS.md with a variable h): θ_k+1 = θ_k + h θ̇_k + h²/3 θ̈_k + h²/6 θ̈_k+1,
  θ̇_k+1 = θ̇_k + h/2 (θ̈_k + θ̈_k+1). A cubic per interval, so the resampling for the
  verdict (cubic Hermite of (θ, θ̇), θ̈ linear) is the transcription's own motion.
- **Reactionless.** Zero spatial momentum of the free-floating system with the base angular
  velocity zero at every knot: the base rows of M(q) v = 0 with v = (ω = 0, u_k, θ̇_k),
  M v from Drake's AutoDiff inverse dynamics at zero velocity (`CalcInverseDynamics` of
  `plant.ToAutoDiffXd()`, exact gradients); for a planar robot the angular row about the
  plane normal and the three linear rows (the other two vanish identically).
- **Limits.** Bounds |θ̈_k| ≤ a_max, |θ̇_k| ≤ v_max, lower ≤ θ_k ≤ upper; jerk
  |θ̈_k+1 − θ̈_k| ≤ j_max h (linear in θ̈, T); joint torques |τ_k| ≤ τ_max from the AutoDiff
  inverse dynamics of the free-floating robot (base rows of M v̇ + C v = 0 with v̇ = (b_k,
  θ̈_k), no gravity), at the knots. The rate limits are tightened by 1e-6 relative
  (`Limits.tightened()`, as our own solvers are), so that the solvers' tolerances do not
  break the true limits.
- **Ends.** θ_0 = start, θ̇_0 = θ̈_0 = 0 (rest); θ_N = θ_c, θ̇_N = θ̇_c (the capture state of
  `prepare`, the one our planner reaches), θ̈_N free.
- **Objective.** T + {reg:g} s · mean_k |θ̈_k / a_max|².
- **Not formulated.** Obstacles (scenarios with `[[obstacles]]` are skipped) and
  self-collision: no distance constraint; the verdict checks the clearance all the same.
- **Guesses.** *Straight line*: θ linear from start to capture over T₀ = the rest-to-rest
  bang-bang bound max_j (2 √(d_j/a_j), or d_j/v_j + v_j/a_j when the velocity limit is
  reached), θ̇ = (θ_c − θ_s)/T₀, θ̈ = 0, u from the linear momentum, b = 0. *From our search
  path*: our planner's search-only plan (`[planner] optimize = false`, taken unchecked: a
  search path may break an effort limit) resampled at the N + 1 knots over its duration
  (its planning time is listed, not added to Drake's).
- **Solvers.** IPOPT (`IpoptSolver`, the wheel's build with SPRAL, limited-memory Hessian: no
  second derivatives; tol {tol:g}, constr_viol_tol {feas:g}, max_wall_time and max_cpu_time =
  budget) and SNOPT (`SnoptSolver`, 7.4 in the wheel, major feasibility tolerance {feas:g};
  it has no time limit). Every solve runs in a forked child process, killed {grace:g} s after
  the budget if it has not answered; a run whose wall time exceeds the budget is a failure.
- **Verdict.** The solution resampled every ≤ {dt} s (cubic Hermite of (θ, θ̇) per interval,
  θ̈ linear), `Trajectory.from_knots` with `PlanRecord.for_plan` (the toolkit's own
  tolerances: base rate ≤ 1e-12 rad/s at the samples, ≤ 1e-6 between, end states to 1e-9)
  and `Trajectory.check` with the scenario's limits, start, capture state and collision
  model: **solved = the verdict passes**, whatever Drake's status. *foreign*: the verdict
  with the bounds the toolkit holds another program's file to (`Tolerances.foreign()`: base
  rate ≤ 1e-6 rad/s at and between the samples). The transcription constrains the knots
  only: between them the base turns as fast as the cubic's departure from the reactionless
  manifold, and the limits hold at the knots only. With h = T/N larger than the sample
  spacing, the samples between the knots cannot meet 1e-12 rad/s; *base rate at the knots*
  in the failures is the figure the solver controls.
- **Ours.** `plan_scenario(scenario)` with the scenario's own settings; time =
  `outcome.plan.elapsed`, ok = its verdict (`outcome.report.ok`).
- **Timing.** Median wall time of the runs, one at a time from this process; Drake's time
  is the program's construction and the solve, measured in its child process (the plant is
  built once per problem, before).
"""


# ------------------------------------------------------------------------ problems
@dataclass
class Problem:
    """One scenario, prepared as our pipeline prepares it.

    Attributes:
        name: Display name.
        scenario: The loaded scenario.
        prepared: Robot, limits, capture state and collision model (:func:`prepare`).
    """

    name: str
    scenario: Scenario
    prepared: Prepared

    @property
    def start(self) -> np.ndarray:
        """Start configuration [rad], at rest."""
        return np.asarray(self.scenario.start, float)

    @property
    def not_formulated(self) -> str:
        """Why Drake's formulation does not cover this problem ("" if it does)."""
        obstacles = self.scenario.obstacles
        if obstacles:
            shapes = ", ".join(o.shape for o in obstacles)
            return f"not formulated (obstacles: {shapes})"
        return ""


def load_problem(source: str | Path, name: str | None = None) -> Problem:
    """Load and prepare a scenario (a built-in name or a scenario file).

    Raises:
        ReactionlessError: As :func:`prepare` (invalid scenario, capture unreachable,
            start or capture in collision).
    """
    scenario = load_scenario(source)
    return Problem(name or scenario.name, scenario, prepare(scenario))


def generate_suite(count: int, seed: int, folder: Path) -> list[Path]:
    """Scenario files of a generated suite (``reactionless generate`` into ``folder``).

    Raises:
        subprocess.CalledProcessError: The generator failed.
    """
    cli = Path(sys.executable).parent / "reactionless"
    args = [str(cli), "generate", "--count", str(count), "--seed", str(seed)]
    subprocess.run([*args, "--out", str(folder), "--quiet"], check=True, capture_output=True)
    return sorted(folder.glob("*/scenario.toml"))


# ---------------------------------------------------------------------- the plant
def _autodiff(values: np.ndarray, gradient: np.ndarray) -> np.ndarray:
    """AutoDiffXd vector (k,) of values (k,) and derivatives (k, m)."""
    return InitializeAutoDiff(values, gradient).ravel()


def _split(ad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(values (k,), derivatives (k, m)) of an AutoDiffXd vector (k,)."""
    return ExtractValue(ad).ravel(), ExtractGradient(ad)


class DrakeRobot:
    """The scenario's URDF as a Drake plant on a free-floating base, in our joint order.

    Joint coordinates θ (n,) are in the order of ``joint_names`` (our robot's,
    Pinocchio's); each is placed in Drake's q and v by joint name.

    Args:
        urdf: URDF path.
        joint_names: The joints of θ, in its order.
        plane_normal: Plane normal (3,) of a planar robot [world = base frame], else None.

    Raises:
        ValueError: The URDF's root is not one free body, or a joint of ``joint_names``
            does not have exactly one coordinate in Drake.
    """

    def __init__(self, urdf: Path, joint_names: list[str], plane_normal: np.ndarray | None):
        plant = MultibodyPlant(0.0)
        Parser(plant).AddModels(str(urdf))
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        plant.Finalize()
        bodies = list(plant.GetFloatingBaseBodies())
        if len(bodies) != 1:
            raise ValueError(f"{urdf}: expected one free body, Drake has {len(bodies)}")
        base = plant.get_body(bodies[0])
        self.plant, self.n = plant, len(joint_names)
        self.context = plant.CreateDefaultContext()
        self.ad = plant.ToAutoDiffXd()
        self.ad_context = self.ad.CreateDefaultContext()
        self.ad_forces = MultibodyForces_[AutoDiffXd](self.ad)
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        joints = [plant.GetJointByName(name) for name in joint_names]
        for joint in joints:
            if joint.num_positions() != 1 or joint.num_velocities() != 1:
                raise ValueError(f"{urdf}: joint {joint.name()} is not one coordinate in Drake")
        self.q_index = np.array([j.position_start() for j in joints])
        self.v_index = np.array([j.velocity_start() for j in joints])
        start_q, start_v = base.floating_positions_start(), base.floating_velocities_start_in_v()
        self.q_template = np.zeros(self.nq)
        self.q_template[start_q] = 1.0  # quaternion (w, x, y, z) = identity, base at origin
        self.base_angular = np.arange(start_v, start_v + 3)  # ω_WB, world = base frame
        self.base_linear = np.arange(start_v + 3, start_v + 6)  # v_WB [m/s]
        self.momentum_rows = self._momentum_rows(plane_normal)

    @staticmethod
    def _momentum_rows(plane_normal: np.ndarray | None) -> np.ndarray:
        """Rows (k, 6) taken of the base momentum (angular; linear): all six, or for a
        planar robot the angular row about the normal and the linear rows."""
        if plane_normal is None:
            return np.eye(6)
        rows = np.zeros((4, 6))
        rows[0, :3] = plane_normal
        rows[1:, 3:] = np.eye(3)
        return rows

    def positions(self, theta: np.ndarray) -> np.ndarray:
        """Drake's q (nq,) for joint coordinates θ (n,) [rad], base at identity."""
        q = self.q_template.copy()
        q[self.q_index] = theta
        return q

    def base_linear_velocity(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """Base velocity u (3,) [m/s] zeroing the linear momentum with ω = 0 (Drake's M)."""
        self.plant.SetPositions(self.context, self.positions(theta))
        M = self.plant.CalcMassMatrix(self.context)
        lin = self.base_linear
        return -np.linalg.solve(M[np.ix_(lin, lin)], M[np.ix_(lin, self.v_index)] @ theta_dot)

    def frame_position(self, theta: np.ndarray, frame: str) -> np.ndarray:
        """World position (3,) [m] of a body frame's origin, base at identity at the origin."""
        self.plant.SetPositions(self.context, self.positions(theta))
        pose = self.plant.GetFrameByName(frame).CalcPoseInWorld(self.context)
        return pose.translation()

    def knot_rows(
        self, theta, theta_dot, u, theta_ddot=None, b=None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Momentum (and dynamics) rows of one knot and their Jacobian.

        Rows: the selected base momentum rows of M v with v = (ω = 0, u, θ̇) [kg m²/s,
        kg m/s]; with θ̈ and b also the inverse dynamics M v̇ + C v with v̇ = (b, θ̈):
        its six base rows (zero for a free-floating base) [N m, N] and its n joint
        rows, the joint torques [N m]. M v is the inverse dynamics at zero velocity with
        v as the acceleration (no gravity, no applied force): M(q) v exactly.

        Args:
            theta, theta_dot: Joint positions [rad] and velocities [rad/s] (n,).
            u: Base linear velocity (3,) [m/s].
            theta_ddot: Joint accelerations (n,) [rad/s²], or None (momentum only).
            b: Base acceleration (6,) (angular [rad/s²]; linear [m/s²]), with theta_ddot.

        Returns:
            (rows (k,), Jacobian (k, m)) with respect to x = (θ, θ̇, u[, θ̈, b]).
        """
        n, dynamics = self.n, theta_ddot is not None
        m = 3 * n + 9 if dynamics else 2 * n + 3
        dq = np.zeros((self.nq, m))
        dq[self.q_index, np.arange(n)] = 1.0
        v, dv = np.zeros(self.nv), np.zeros((self.nv, m))
        v[self.v_index], v[self.base_linear] = theta_dot, u
        dv[self.v_index, n + np.arange(n)] = 1.0
        dv[self.base_linear, 2 * n + np.arange(3)] = 1.0
        plant, context = self.ad, self.ad_context
        plant.SetPositions(context, _autodiff(self.positions(theta), dq))
        plant.SetVelocities(context, _autodiff(np.zeros(self.nv), np.zeros((self.nv, m))))
        momentum, dmomentum = _split(
            plant.CalcInverseDynamics(context, _autodiff(v, dv), self.ad_forces)
        )
        base = np.concatenate([self.base_angular, self.base_linear])
        rows = [self.momentum_rows @ momentum[base]]
        jac = [self.momentum_rows @ dmomentum[base]]
        if dynamics:
            vd, dvd = np.zeros(self.nv), np.zeros((self.nv, m))
            vd[self.v_index], vd[base] = theta_ddot, b
            dvd[self.v_index, 2 * n + 3 + np.arange(n)] = 1.0
            dvd[base, 3 * n + 3 + np.arange(6)] = 1.0
            plant.SetVelocities(context, _autodiff(v, dv))
            tau, dtau = _split(
                plant.CalcInverseDynamics(context, _autodiff(vd, dvd), self.ad_forces)
            )
            rows += [tau[base], tau[self.v_index]]
            jac += [dtau[base], dtau[self.v_index]]
        return np.concatenate(rows), np.vstack(jac)


def with_gradient(
    function: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> Callable[[np.ndarray], np.ndarray]:
    """A MathematicalProgram constraint from a function returning (values, Jacobian).

    Drake calls a Python constraint with float or AutoDiffXd arrays; the chain rule
    is applied here with the Jacobian (k, m) the function computes.
    """

    def evaluate(x: np.ndarray) -> np.ndarray:
        if x.dtype != object:
            return function(np.asarray(x, float))[0]
        values, dx = _split(x)
        rows, jac = function(values)
        return _autodiff(rows, jac @ dx)

    return evaluate


# ------------------------------------------------------------------ transcription
@dataclass
class Knots:
    """A motion at N + 1 uniform knots: final time T [s], θ, θ̇, θ̈ (N + 1, n)."""

    T: float
    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray


def collocation_rows(x: np.ndarray, n: int, N: int) -> tuple[np.ndarray, np.ndarray]:
    """Defects of one interval of the constant-jerk model and their Jacobian.

    Args:
        x: (θ_k, θ̇_k, θ̈_k, θ_k+1, θ̇_k+1, θ̈_k+1, T) (6n + 1,).
        n: Joints.
        N: Intervals (h = T/N).

    Returns:
        (defects (2n,): θ_k+1 − θ_k − h θ̇_k − h²/3 θ̈_k − h²/6 θ̈_k+1 [rad] and
        θ̇_k+1 − θ̇_k − h/2 (θ̈_k + θ̈_k+1) [rad/s], Jacobian (2n, 6n + 1)).
    """
    q0, w0, a0, q1, w1, a1 = x[:-1].reshape(6, n)
    h = x[-1] / N
    eye = np.eye(n)
    position = q1 - q0 - h * w0 - h * h / 3 * a0 - h * h / 6 * a1
    velocity = w1 - w0 - h / 2 * (a0 + a1)
    dpos_dT = (-w0 - 2 * h / 3 * a0 - h / 3 * a1) / N
    dvel_dT = -(a0 + a1) / (2 * N)
    jac = np.block(
        [
            [-eye, -h * eye, -h * h / 3 * eye, eye, 0 * eye, -h * h / 6 * eye, dpos_dT[:, None]],
            [0 * eye, -eye, -h / 2 * eye, 0 * eye, eye, -h / 2 * eye, dvel_dT[:, None]],
        ]
    )
    return np.concatenate([position, velocity]), jac


@dataclass
class Transcription:
    """The MathematicalProgram and its decision variables (see ``FORMULATION``).

    Attributes:
        prog: The program.
        theta, w, a: Joint positions, velocities, accelerations (N + 1, n).
        u: Base linear velocity (N + 1, 3).
        b: Base acceleration (N + 1, 6), or None without effort limits.
        T: Final time.
    """

    prog: MathematicalProgram
    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray
    u: np.ndarray
    b: np.ndarray | None
    T: object

    def set_guess(self, guess: Knots, robot: DrakeRobot) -> None:
        """Initial values: the guess, u from its linear momentum, b = 0."""
        prog = self.prog
        prog.SetInitialGuess(self.T, guess.T)
        prog.SetInitialGuess(self.theta, guess.theta)
        prog.SetInitialGuess(self.w, guess.w)
        prog.SetInitialGuess(self.a, guess.a)
        u = [robot.base_linear_velocity(q, w) for q, w in zip(guess.theta, guess.w, strict=True)]
        prog.SetInitialGuess(self.u, np.array(u))
        if self.b is not None:
            prog.SetInitialGuess(self.b, np.zeros(self.b.shape))

    def solution(self, result) -> Knots:
        """The knots of a solver result (its last iterate if it did not converge)."""
        get = result.GetSolution
        return Knots(float(get(self.T)), get(self.theta), get(self.w), get(self.a))


def build_transcription(
    problem: Problem, robot: DrakeRobot, knots: int, T_max: float
) -> Transcription:
    """The MathematicalProgram of the problem (see ``FORMULATION``).

    Args:
        problem: The problem (limits, start, capture state).
        robot: Its Drake plant.
        knots: Intervals N.
        T_max: Upper bound of the final time [s].
    """
    p = problem.prepared
    lim, cap, n, N = p.limits.tightened(), p.capture, p.robot.n, knots
    prog = MathematicalProgram()
    theta = prog.NewContinuousVariables(N + 1, n, "theta")
    w = prog.NewContinuousVariables(N + 1, n, "w")
    a = prog.NewContinuousVariables(N + 1, n, "a")
    u = prog.NewContinuousVariables(N + 1, 3, "u")
    effort = bool(np.isfinite(lim.effort).any())
    b = prog.NewContinuousVariables(N + 1, 6, "b") if effort else None
    T = prog.NewContinuousVariables(1, "T")[0]
    prog.AddBoundingBoxConstraint(T_MIN, T_max, T)
    for k in range(N + 1):
        prog.AddBoundingBoxConstraint(lim.lower, lim.upper, theta[k])
        prog.AddBoundingBoxConstraint(-lim.velocity, lim.velocity, w[k])
        prog.AddBoundingBoxConstraint(-lim.acceleration, lim.acceleration, a[k])
    zero = np.zeros(n)
    prog.AddBoundingBoxConstraint(problem.start, problem.start, theta[0])
    prog.AddBoundingBoxConstraint(zero, zero, w[0])
    prog.AddBoundingBoxConstraint(zero, zero, a[0])
    prog.AddBoundingBoxConstraint(cap.theta, cap.theta, theta[N])
    prog.AddBoundingBoxConstraint(cap.theta_dot, cap.theta_dot, w[N])
    _add_collocation(prog, theta, w, a, T, lim.jerk, N)
    _add_knot_rows(prog, robot, theta, w, u, a, b, lim.effort)
    weight = REGULARISATION / (N + 1)
    prog.AddLinearCost(T)
    prog.AddQuadraticCost(
        2 * weight * np.diag(np.tile(1.0 / lim.acceleration**2, N + 1)),
        np.zeros((N + 1) * n),
        a.ravel(),
        is_convex=True,
    )
    return Transcription(prog, theta, w, a, u, b, T)


def _add_collocation(prog, theta, w, a, T, jerk: np.ndarray, N: int) -> None:
    """Collocation defects = 0 and the jerk rows |θ̈_k+1 − θ̈_k| − j_max T/N ≤ 0."""
    n = theta.shape[1]
    defects = with_gradient(lambda x: collocation_rows(x, n, N))
    eye = np.eye(n)
    jerk_rows = np.block(
        [[-eye, eye, -jerk[:, None] / N], [eye, -eye, -jerk[:, None] / N]]
    )  # on (θ̈_k, θ̈_k+1, T)
    for k in range(N):
        variables = np.concatenate([theta[k], w[k], a[k], theta[k + 1], w[k + 1], a[k + 1], [T]])
        prog.AddConstraint(defects, np.zeros(2 * n), np.zeros(2 * n), variables, f"collocation{k}")
        prog.AddLinearConstraint(
            jerk_rows, np.full(2 * n, -np.inf), np.zeros(2 * n), [*a[k], *a[k + 1], T]
        )


def _add_knot_rows(prog, robot: DrakeRobot, theta, w, u, a, b, effort: np.ndarray) -> None:
    """Zero base momentum at every knot and, with effort limits, |τ_k| ≤ τ_max with the
    base's inverse-dynamics rows zero."""
    n = robot.n
    k_rows = robot.momentum_rows.shape[0]
    if b is None:
        rows = with_gradient(lambda x: robot.knot_rows(x[:n], x[n : 2 * n], x[2 * n :]))
        lo = hi = np.zeros(k_rows)
    else:

        def rows_of(x):
            return robot.knot_rows(
                x[:n], x[n : 2 * n], x[2 * n : 2 * n + 3], x[2 * n + 3 : 3 * n + 3], x[3 * n + 3 :]
            )

        rows = with_gradient(rows_of)
        bound = np.where(np.isfinite(effort), effort, np.inf)
        lo = np.concatenate([np.zeros(k_rows + 6), -bound])
        hi = np.concatenate([np.zeros(k_rows + 6), bound])
    for k in range(len(theta)):
        variables = [*theta[k], *w[k], *u[k]]
        if b is not None:
            variables += [*a[k], *b[k]]
        prog.AddConstraint(rows, lo, hi, np.array(variables), f"momentum{k}")


# ------------------------------------------------------------------------- guesses
def bang_bang_time(problem: Problem) -> float:
    """Rest-to-rest bang-bang bound [s]: the largest over joints of the shortest time to
    move d_j = |θ_c − θ_s| under a_max (and v_max): 2 √(d/a), or d/v + v/a."""
    lim = problem.prepared.limits
    move = np.abs(problem.prepared.capture.theta - problem.start)
    v, acc = lim.velocity, lim.acceleration
    bang = np.where(move < v * v / acc, 2 * np.sqrt(move / acc), move / v + v / acc)
    return max(float(bang.max()), T_MIN)


def straight_line_guess(problem: Problem, knots: int) -> Knots:
    """θ linear from the start to the capture configuration over the bang-bang bound."""
    T = bang_bang_time(problem)
    start, end = problem.start, problem.prepared.capture.theta
    s = np.linspace(0.0, 1.0, knots + 1)[:, None]
    theta = start + s * (end - start)
    w = np.tile((end - start) / T, (knots + 1, 1))
    return Knots(T, theta, w, np.zeros_like(theta))


@dataclass
class SearchPath:
    """Our search-only plan (``optimize = false``), the second guess.

    Attributes:
        path: Its samples, or None if the search failed.
        time: Its planning time [s].
        why: Why there is none ("" if there is).
    """

    path: PathEvaluator | None
    time: float
    why: str = ""

    def guess(self, knots: int) -> Knots:
        """The path resampled at N + 1 uniform knots over its duration."""
        t = np.linspace(self.path.t_start, self.path.t_end, knots + 1)
        theta, w, a = self.path.evaluate(t)
        return Knots(self.path.duration, theta, w, a)


def search_path(problem: Problem) -> SearchPath:
    """Plan with our search only (``[planner] optimize = false``), unchecked: a guess
    need not pass the verdict (a search path may break an effort limit, for one)."""
    settings = replace(problem.scenario.planner, optimize=False)
    try:
        result = problem.prepared.plan(problem.start, settings)
    except ReactionlessError as exc:
        return SearchPath(None, math.nan, f"search failed: {exc}")
    traj = result.trajectory
    return SearchPath(PathEvaluator(traj.t, traj.q, traj.qd, traj.qdd), result.elapsed)


# -------------------------------------------------------------------------- solving
def solver_and_options(name: str, budget: float):
    """(solver, SolverOptions): IPOPT with its wall and CPU time limits at ``budget`` [s];
    SNOPT (7.4 in the wheel: no time-limit option) with iteration limits only."""
    options = SolverOptions()
    if name == "ipopt":
        solver = IpoptSolver()
        settings = {
            "tol": IPOPT_TOL,
            "constr_viol_tol": FEASIBILITY,
            "max_iter": 100000,
            "max_cpu_time": float(budget),
            "max_wall_time": float(budget),
            "print_level": 0,
        }
    else:
        solver = SnoptSolver()
        settings = {
            "Major feasibility tolerance": FEASIBILITY,
            "Major iterations limit": 100000,
            "Iterations limit": 10000000,
        }
    for key, value in settings.items():
        options.SetOption(solver.solver_id(), key, value)
    return solver, options


@dataclass
class DrakeSolve:
    """One Drake solve.

    Attributes:
        status: Drake's SolutionResult and the solver's own code (IPOPT status, SNOPT
            info), or why there is no result.
        converged: Drake's ``is_success()``.
        time: Wall time of building the program and solving [s].
        knots: The solution (the last iterate when it did not converge); None when the
            solve was stopped at the budget.
    """

    status: str
    converged: bool
    time: float
    knots: Knots | None


def solve_drake(
    problem: Problem, robot: DrakeRobot, solver_name: str, guess: Knots, budget: float
) -> DrakeSolve:
    """Build the transcription, set the guess and solve, in this process."""
    t0 = time.perf_counter()
    knots = len(guess.theta) - 1
    tr = build_transcription(problem, robot, knots, T_MAX_FACTOR * guess.T)
    tr.set_guess(guess, robot)
    solver, options = solver_and_options(solver_name, budget)
    result = solver.Solve(tr.prog, None, options)
    elapsed = time.perf_counter() - t0
    status = f"{result.get_solution_result().name} ({_solver_status(result)})"
    return DrakeSolve(status, bool(result.is_success()), elapsed, tr.solution(result))


def _solver_status(result) -> str:
    """The solver's own exit status: IPOPT's in words, SNOPT's INFO code."""
    details = result.get_solver_details()
    if hasattr(details, "ConvertStatusToString"):
        return f"IPOPT: {details.ConvertStatusToString()}"
    return f"SNOPT INFO {details.info}"


#: Seconds past the budget before a solve is stopped (IPOPT stops itself at the budget).
GRACE = 2.0


def _solve_child(send, problem, robot, solver_name, guess, budget) -> None:
    """Body of the child process of :func:`solve_guarded`: solve, send the result."""
    send.send(solve_drake(problem, robot, solver_name, guess, budget))
    send.close()


def solve_guarded(
    problem: Problem, robot: DrakeRobot, solver_name: str, guess: Knots, budget: float
) -> DrakeSolve:
    """:func:`solve_drake` in a forked child process stopped ``GRACE`` s after the budget.

    SNOPT 7.4 has no time limit and Drake's callbacks cannot stop it, so every solve
    runs in a child (fork: the plant is inherited, not rebuilt) that is killed, by its
    process id, when it has not answered by then.
    """
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    args = (send, problem, robot, solver_name, guess, budget)
    child = ctx.Process(target=_solve_child, args=args, daemon=True)
    t0 = time.perf_counter()
    child.start()
    send.close()
    try:
        if receive.poll(budget + GRACE):
            return receive.recv()
        why = f"stopped {GRACE:g} s after the budget"
        return DrakeSolve(why, False, time.perf_counter() - t0, None)
    except EOFError:  # the child died without answering
        return DrakeSolve(f"solver process died ({child.exitcode})", False, math.nan, None)
    finally:
        child.join(timeout=1.0)
        if child.is_alive():
            child.kill()
            child.join()
        receive.close()


# ------------------------------------------------------------------------- verdict
def resample(knots: Knots, spacing: float = SAMPLE_SPACING) -> tuple[np.ndarray, ...]:
    """(t [s], θ, θ̇, θ̈) every ≤ ``spacing`` [s]: the cubic Hermite of (θ, θ̇) per
    interval, θ̈ linear between the knots (the transcription's constant jerk)."""
    th, w, a = knots.theta, knots.w, knots.a
    N = len(th) - 1
    h = knots.T / N
    m = max(1, math.ceil(h / spacing - 1e-9))
    s = (np.arange(m) / m)[:, None]
    t, q, qd, qdd = [], [], [], []
    for k in range(N):
        pos, vel = hermite(th[k], w[k], th[k + 1], w[k + 1], h, s)
        t.append((k + s[:, 0]) * h)
        q.append(pos)
        qd.append(vel)
        qdd.append((1 - s) * a[k] + s * a[k + 1])
    t.append([knots.T])
    return (
        np.concatenate(t),
        np.vstack([*q, th[-1:]]),
        np.vstack([*qd, w[-1:]]),
        np.vstack([*qdd, a[-1:]]),
    )


@dataclass
class Verdict:
    """Our verdict on a Drake solution.

    Attributes:
        ok: The verdict at the toolkit's own tolerances passes.
        reason: Its failed gates ("" if ok).
        foreign_ok: The verdict at the foreign-file tolerances passes.
        knot_rate: Largest |ω_base| at Drake's knots [rad/s] (CRBA momentum equations).
    """

    ok: bool
    reason: str
    foreign_ok: bool
    knot_rate: float


def verify(problem: Problem, knots: Knots) -> Verdict:
    """Resample a Drake solution and check it with :meth:`Trajectory.check`."""
    p = problem.prepared
    robot, cap = p.robot, p.capture
    t, q, qd, qdd = resample(knots)
    record = PlanRecord.for_plan(
        start=problem.start,
        capture=cap,
        com=cap.com,
        limits=p.limits,
        knot_spacing=float(np.diff(t).max()),
    )
    traj = Trajectory.from_knots(robot, t, q, qd, qdd, cap.com, record)
    given = {
        "limits": p.limits,
        "start": problem.start,
        "capture": (cap.theta, cap.theta_dot),
        "collision": p.collision,
    }
    report = traj.check(robot, **given)
    foreign = traj.check(robot, tolerances=Tolerances.foreign(), **given)
    rate = float(np.abs(base_rates(robot, robot.joint_names, knots.theta, knots.w)).max())
    return Verdict(report.ok, report.reason(), foreign.ok, rate)


# ---------------------------------------------------------------------------- runs
@dataclass
class Cell:
    """One planner (ours, or a Drake solver from one guess) on one problem, over the runs.

    Attributes:
        ok: Runs whose result passed the verdict (Drake: within the budget too).
        runs: Runs made (0: not run, see ``note``).
        time: Median wall time [s].
        duration: Duration of the last run's result [s] (nan if none).
        note: Status and the verdict's reason of the last run, or why nothing ran.
        converged: Runs the solver reported converged (ours: runs that planned).
        foreign_ok: The last result passes the foreign-file verdict (Drake only).
        knot_rate: Largest base rate at the knots of the last result [rad/s] (Drake only).
    """

    ok: int = 0
    runs: int = 0
    time: float = math.nan
    duration: float = math.nan
    note: str = ""
    converged: int = 0
    foreign_ok: bool | None = None
    knot_rate: float | None = None

    @property
    def solved(self) -> bool:
        """Solved in every run."""
        return self.runs > 0 and self.ok == self.runs


@dataclass
class ProblemResult:
    """Every column of one problem.

    Attributes:
        n: Joints.
        cells: ``"ours"`` and ``"<solver> <guess>"`` → the cell.
        search_time: Planning time of the search-only plan used as a guess [s].
        search_failure: Why there is no such plan ("" if there is).
        error: Why the problem did not load ("" if it did; then ``cells`` is empty).
    """

    n: int = 0
    cells: dict[str, Cell] | None = None
    search_time: float = math.nan
    search_failure: str = ""
    error: str = ""


def run_ours(problem: Problem, runs: int) -> Cell:
    """Our planner with the scenario's own settings, ``runs`` times."""
    cell, times = Cell(), []
    for _ in range(runs):
        cell.runs += 1
        try:
            outcome = plan_scenario(problem.scenario)
        except ReactionlessError as exc:
            cell.note = f"{type(exc).__name__}: {exc}"
            continue
        cell.converged += 1
        cell.ok += int(outcome.report.ok)
        times.append(outcome.plan.elapsed)
        cell.duration = outcome.trajectory.duration
        cell.note = outcome.report.reason()
    cell.time = statistics.median(times) if times else math.nan
    return cell


def run_drake(
    problem: Problem, robot: DrakeRobot, solver: str, guess: Knots, budget: float, runs: int
) -> Cell:
    """One Drake solver from one guess, ``runs`` times, each result judged by the verdict."""
    cell, times = Cell(), []
    for _ in range(runs):
        res = solve_guarded(problem, robot, solver, guess, budget)
        cell.runs += 1
        times.append(res.time)
        if res.knots is None:
            cell.note, cell.duration = res.status, math.nan
            continue
        verdict = verify(problem, res.knots)
        within = res.time <= budget
        cell.converged += int(res.converged)
        cell.ok += int(verdict.ok and within)
        cell.duration = res.knots.T
        cell.foreign_ok, cell.knot_rate = verdict.foreign_ok, verdict.knot_rate
        cell.note = _drake_note(res, verdict, within)
    cell.time = statistics.median(times)
    _log(f"  {problem.name} {solver}: {cell}")
    return cell


def _drake_note(res: DrakeSolve, verdict: Verdict, within: bool) -> str:
    """Status and verdict of one Drake result in a phrase."""
    if not within:
        return f"over the budget ({res.status})"
    if verdict.ok:
        return res.status
    head = "converged but fails the verdict" if res.converged else f"{res.status}, verdict"
    return f"{head}: {verdict.reason}"


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def drake_columns(solvers: list[str]) -> list[str]:
    """Column keys ``"<solver> <guess>"``."""
    return [f"{s} {g}" for s in solvers for g in GUESSES]


def run_problem(problem: Problem, args) -> ProblemResult:
    """Ours, then every Drake solver from every guess, on one problem."""
    result = ProblemResult(problem.prepared.robot.n, {"ours": run_ours(problem, args.runs)})
    _log(f"{problem.name} ours: {result.cells['ours']}")
    if problem.not_formulated:
        result.cells |= {c: Cell(note=problem.not_formulated) for c in drake_columns(args.solvers)}
        return result
    p = problem.prepared
    robot = DrakeRobot(p.robot.urdf_path, p.robot.joint_names, p.robot.plane_normal)
    search = search_path(problem)
    result.search_time, result.search_failure = search.time, search.why
    guesses = {"straight": straight_line_guess(problem, args.knots)}
    if search.path is not None:
        guesses["search"] = search.guess(args.knots)
    for solver in args.solvers:
        for g in GUESSES:
            cell = Cell(note="no guess (our search failed)")
            if g in guesses:
                cell = run_drake(problem, robot, solver, guesses[g], args.budget, args.runs)
            result.cells[f"{solver} {g}"] = cell
    return result


def run_set(sources: list[tuple[str, str | Path]], args) -> dict[str, ProblemResult]:
    """Load and run every problem of a set; a problem that does not load keeps its error."""
    results = {}
    for name, source in sources:
        try:
            problem = load_problem(source, name)
        except ReactionlessError as exc:
            results[name] = ProblemResult(error=str(exc))
            continue
        results[name] = run_problem(problem, args)
    return results


# -------------------------------------------------------------------------- report
def _cell_text(cell: Cell) -> str:
    """``✓ 3/3, 2.31 s, T 4.20 s``: runs solved / runs, median time, duration; or why not."""
    if cell.runs == 0:
        return cell.note or "–"
    mark = "✓" if cell.solved else "✗"
    elapsed = "–" if math.isnan(cell.time) else f"{cell.time:.2f} s"
    duration = "–" if math.isnan(cell.duration) else f"{cell.duration:.2f} s"
    text = f"{mark} {cell.ok}/{cell.runs}, {elapsed}, T {duration}"
    return text + (", foreign ✓" if cell.foreign_ok and not cell.solved else "")


def _column_title(column: str) -> str:
    solver, guess = column.split()
    return f"Drake {solver.upper()} {GUESS_TEXT[guess]}"


def problem_table(results: dict[str, ProblemResult], columns: list[str]) -> list[str]:
    """The markdown table of one problem set."""
    head = ["problem", "n", "ours", *map(_column_title, columns)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, res in results.items():
        if res.error:
            cells = [f"does not load: {res.error}"] + ["–"] * (len(columns) + 1)
        else:
            cells = [_cell_text(res.cells[c]) for c in ["ours", *columns]]
        lines.append("| " + " | ".join([name, str(res.n or "–"), *cells]) + " |")
    return lines


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.3g}" if values else "–"


def summary(results: dict[str, ProblemResult], columns: list[str]) -> list[str]:
    """Success counts, the median time ratio Drake/ours and the median duration ratio
    ours/shortest Drake, on the problems both solve."""
    loaded = {k: r.cells for k, r in results.items() if not r.error}
    ours = {k: c["ours"] for k, c in loaded.items()}
    lines = [f"- Ours: solved {sum(c.solved for c in ours.values())}/{len(ours)}."]
    for col in columns:
        cells = {k: c[col] for k, c in loaded.items() if c[col].runs}
        both = [k for k, c in cells.items() if c.solved and ours[k].solved]
        converged = [k for k, c in cells.items() if c.converged and ours[k].solved]
        lines.append(
            f"- {_column_title(col)}: solved {sum(c.solved for c in cells.values())}/"
            f"{len(cells)} formulated; converged (Drake's status) in "
            f"{sum(c.converged > 0 for c in cells.values())}, foreign verdict passed in "
            f"{sum(bool(c.foreign_ok) for c in cells.values())}. Median time Drake/ours where "
            f"both solve: {_median([cells[k].time / ours[k].time for k in both])} "
            f"({len(both)}); where Drake converged, verdict aside: "
            f"{_median([cells[k].time / ours[k].time for k in converged])} ({len(converged)})."
        )
    ratios, converged_ratios = [], []
    for k, c in loaded.items():
        if not ours[k].solved:
            continue
        solved = [c[col].duration for col in columns if c[col].solved]
        conv = [c[col].duration for col in columns if c[col].converged]
        ratios += [ours[k].duration / min(solved)] if solved else []
        converged_ratios += [ours[k].duration / min(conv)] if conv else []
    lines.append(
        f"- Duration ours / shortest Drake where both solve: {_median(ratios)} ({len(ratios)} "
        f"problems); where Drake converged, verdict aside: {_median(converged_ratios)} "
        f"({len(converged_ratios)})."
    )
    return lines


def failures(results: dict[str, ProblemResult], columns: list[str]) -> list[str]:
    """One line per cell that ran and did not solve: status and the verdict's reason."""
    lines = []
    for name, res in results.items():
        if res.search_failure:
            lines.append(f"- {name}, no guess from our search: {res.search_failure}")
        for col in ["ours", *columns] if not res.error else []:
            c = res.cells[col]
            if not c.runs or c.solved:
                continue
            rate = (
                "" if c.knot_rate is None else f" [base rate at the knots {c.knot_rate:.1e} rad/s]"
            )
            title = "ours" if col == "ours" else _column_title(col)
            lines.append(f"- {name}, {title}: {c.note}{rate}")
    return lines


def render(sets: dict[str, dict[str, ProblemResult]], args, command: str) -> str:
    """The markdown fragment: setup, a table, summary and failures per set, the formulation."""
    columns = drake_columns(args.solvers)
    lines = [
        "## Against Drake's trajectory optimization (`benchmarks/compare_drake.py`)",
        "",
        f"Machine: {machine_line()}; {versions(('drake',))}",
        "",
        f"Source: {revision()}",
        "",
        f"Command: `{command}`",
        "",
        f"{args.knots} knot intervals, {args.budget:g} s budget per solve, {args.runs} run(s) "
        "per cell. Cell: ✓/✗, runs whose result passes our verdict / runs, median wall time, "
        "duration T of the last result; *foreign ✓*: fails the toolkit's own bounds but "
        "passes those it holds another program's file to.",
        "",
    ]
    for title, results in sets.items():
        lines += [f"### {title}", "", *problem_table(results, columns), "", "Summary:", ""]
        lines += [*summary(results, columns), ""]
        searched = [
            f"{k} {r.search_time:.2f} s" for k, r in results.items() if math.isfinite(r.search_time)
        ]
        if searched:
            lines += [f"Planning time of the search paths used as guesses: {', '.join(searched)}."]
            lines += [""]
        failed = failures(results, columns)
        lines += ["Not solved:", "", *failed, ""] if failed else []
    text = FORMULATION.format(
        knots1=args.knots + 1,
        reg=REGULARISATION,
        tol=IPOPT_TOL,
        feas=FEASIBILITY,
        dt=SAMPLE_SPACING,
        grace=GRACE,
    )
    return "\n".join([*lines, text])


def main(argv=None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="*", default=None, help="default: all built-in")
    parser.add_argument("--suite-count", type=int, default=10, help="generated problems (0: none)")
    parser.add_argument("--suite-seed", type=int, default=0)
    parser.add_argument("--budget", type=float, default=60.0, help="wall time per solve [s]")
    parser.add_argument("--runs", type=int, default=3, help="runs per solver and problem")
    parser.add_argument("--solvers", nargs="*", default=list(SOLVERS), choices=SOLVERS)
    parser.add_argument("--knots", type=int, default=KNOTS, help="knot intervals N")
    parser.add_argument("--out", type=Path, default=RESULTS / "drake.md")
    args = parser.parse_args(argv)
    if "snopt" in args.solvers and not SnoptSolver().available():
        _log("SNOPT is not available in this Drake build: IPOPT only")
        args.solvers.remove("snopt")
    scenarios = "" if args.scenarios is None else f" --scenarios {' '.join(args.scenarios)}"
    command = (
        f".venv/bin/python benchmarks/compare_drake.py{scenarios} --suite-count "
        f"{args.suite_count} --suite-seed {args.suite_seed} --budget {args.budget:g} --runs "
        f"{args.runs} --solvers {' '.join(args.solvers)} --knots {args.knots}"
    )
    names = builtin_scenarios() if args.scenarios is None else args.scenarios
    sets = {"Built-in scenarios": run_set([(n, n) for n in names], args)} if names else {}
    if args.suite_count > 0:
        with tempfile.TemporaryDirectory() as folder:
            files = generate_suite(args.suite_count, args.suite_seed, Path(folder))
            title = f"Generated suite (`reactionless generate --count {args.suite_count} "
            title += f"--seed {args.suite_seed}`)"
            sets[title] = run_set([(f.parent.name, f) for f in files], args)
    text = render(sets, args, command)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text, flush=True)
    return text


if __name__ == "__main__":
    main()
