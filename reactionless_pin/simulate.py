"""Fly a planned trajectory on the full free-floating dynamics.

The plant is the whole robot on its free-flyer root, in zero gravity with no
external force, integrated with Pinocchio's articulated-body algorithm
(``pin.aba``) by a fixed-step Runge-Kutta method of order 4. The configuration
lives on a Lie group (the base pose is in SE(3)), so the step is the
Runge-Kutta-Munthe-Kaas form of classical RK4: stages are taken in the tangent
space at the step's start, ``q_i = integrate(q_n, Ω_i)``, and each stage's
velocity is mapped back through the inverse of the exponential's differential
(``dIntegrate``), which keeps the order 4 when the base rotates (plain RK4 on
``integrate`` drops to order 2 there).

Joint controllers track the planned (θ, θ̇, θ̈), interpolated with the shared
knot model: θ a cubic Hermite of (q, qd) between samples, θ̈ linear. The steps
are aligned with the samples (each sample interval is split into equal steps
no longer than ``dt``) so that the reference is smooth inside every step.

* ``computed-torque``: the joint accelerations commanded are
  ``θ̈_cmd = θ̈_ref + Kd ė + Kp e``, and the torque is the one that produces
  them *on the free-floating system*: the joint rows of RNEA with the base
  acceleration that ``θ̈_cmd`` implies in free fall
  (:meth:`FreeFloatingModel.acceleration`).
* ``pd``: ``τ = Kp e + Kd ė``, plus the plan's inverse-dynamics torque when
  ``feedforward`` is set.

Without noise and delay the controller is continuous (evaluated at every
stage). With sensor noise or a torque delay it is sampled once per step: noise
is drawn per sample, and the torque applied during a step is the one computed
``torque_delay`` seconds earlier, held over the step (zero-order hold; zero
before the first one is due).

Momentum is the check of the integrator: joint torques are internal forces,
so the total spatial momentum about a fixed world point is conserved exactly
by the true dynamics, and its drift measures the integration error alone.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .errors import InputError, SimulationDiverged
from .freefloating import FreeFloatingModel
from .knots import hermite
from .robot import SpaceRobot
from .settings import SIMULATION_CONTROLLERS, SIMULATION_INTEGRATORS, SIMULATION_STEP

if TYPE_CHECKING:
    from .trajectory import Trajectory


@dataclass(frozen=True)
class Gains:
    """Feedback gains, scalars or one per joint.

    For ``computed-torque`` they shape the error dynamics ``ë + Kd ė + Kp e = 0``:
    ``kp`` [1/s²], ``kd`` [1/s]. For ``pd`` they are physical: ``kp`` [N m/rad],
    ``kd`` [N m s/rad].
    """

    kp: float | np.ndarray
    kd: float | np.ndarray


#: Default gains: computed-torque ω_n = 10 rad/s, critically damped; PD sized for
#: links of ~10 kg m² about their joints.
DEFAULT_GAINS = {"computed-torque": Gains(100.0, 20.0), "pd": Gains(500.0, 100.0)}


class Reference:
    """The planned joint motion at any time (shared knot model).

    Between samples k and k+1: θ is the cubic Hermite of (q, qd) at both ends,
    θ̇ its derivative, θ̈ linear between qdd[k] and qdd[k+1]. For knots of the
    constant-jerk model the three agree exactly.

    Args:
        traj: The planned trajectory.
    """

    def __init__(self, traj: Trajectory):
        self.t = traj.t
        self.q, self.qd, self.qdd = traj.q, traj.qd, traj.qdd

    def at(self, k: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(θ [rad], θ̇ [rad/s], θ̈ [rad/s²]) at time t in sample interval k."""
        h = self.t[k + 1] - self.t[k]
        s = (t - self.t[k]) / h
        theta, theta_dot = hermite(self.q[k], self.qd[k], self.q[k + 1], self.qd[k + 1], h, s)
        theta_ddot = (1 - s) * self.qdd[k] + s * self.qdd[k + 1]
        return theta, theta_dot, theta_ddot


@dataclass
class SimulationReport:
    """Outcome of :func:`simulate`.

    Scalars (in :meth:`to_dict`):
        controller, integrator, order: What was run (``order`` of the integrator).
        dt: Longest integration step used [s]; steps: number of steps.
        duration: Simulated time [s].
        noise_std: Sensor noise [rad, rad/s]; torque_delay [s]; seed.
        attitude_change: |log3(R_base(T) R_base(0)ᵀ)| [rad].
        attitude_change_xyz: That rotation vector, world axes [rad].
        max_base_rate: Largest |ω_base| over the run [rad/s].
        tracking_error: max |θ - θ_ref| over the run and the joints [rad].
        tracking_error_joint: The same per joint [rad].
        peak_torque: Largest |τ| applied per joint [N m]; effort_limit from the
            URDF (``inf``: none); exceeded: joints above their limit.
        momentum_drift_linear, momentum_drift_angular: max over the run of the
            change of the total linear / angular momentum (about the world
            origin, world axes) divided by :attr:`momentum_scale_linear` /
            :attr:`momentum_scale_angular`, the largest momentum of a single
            link over the run (angular: about the system COM).
        momentum_drift: The larger of the two (relative).
        elapsed: Wall-clock time of the simulation [s].

    Arrays (per recorded step, the start of every step and the final state):
        t (K,) [s], q (K, nq), v (K, nv), tau (K, n) applied [N m],
        theta_ref (K, n) [rad], momentum (K, 6) total [p; L_O].
    """

    controller: str
    integrator: str
    order: int
    dt: float
    steps: int
    duration: float
    noise_std: float
    torque_delay: float
    seed: int
    attitude_change: float
    attitude_change_xyz: list[float]
    max_base_rate: float
    tracking_error: float
    tracking_error_joint: list[float]
    joint_names: list[str]
    peak_torque: list[float]
    effort_limit: list[float]
    exceeded: list[str]
    momentum_drift_linear: float
    momentum_drift_angular: float
    momentum_scale_linear: float
    momentum_scale_angular: float
    elapsed: float
    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    tau: np.ndarray = field(repr=False)
    theta_ref: np.ndarray = field(repr=False)
    momentum: np.ndarray = field(repr=False)

    @property
    def momentum_drift(self) -> float:
        """Larger of the linear and angular relative momentum drifts."""
        return max(self.momentum_drift_linear, self.momentum_drift_angular)

    def to_dict(self) -> dict:
        """JSON-serialisable summary (no per-step arrays); no effort limit is ``None``."""
        scalars = {
            k: getattr(self, k)
            for k in (
                "controller",
                "integrator",
                "order",
                "dt",
                "steps",
                "duration",
                "noise_std",
                "torque_delay",
                "seed",
                "attitude_change",
                "attitude_change_xyz",
                "max_base_rate",
                "tracking_error",
                "momentum_drift_linear",
                "momentum_drift_angular",
                "momentum_scale_linear",
                "momentum_scale_angular",
                "elapsed",
            )
        }
        scalars["momentum_drift"] = self.momentum_drift
        scalars["joints"] = [
            {
                "name": name,
                "tracking_error": err,
                "peak_torque": peak,
                "effort_limit": lim if math.isfinite(lim) else None,
                "ratio": peak / lim,
            }
            for name, err, peak, lim in zip(
                self.joint_names,
                self.tracking_error_joint,
                self.peak_torque,
                self.effort_limit,
                strict=True,
            )
        ]
        scalars["exceeded"] = list(self.exceeded)
        return scalars

    def format(self) -> str:
        """Human-readable multi-line report."""
        extra = ""
        if self.noise_std or self.torque_delay:
            extra = f", noise {self.noise_std:.3g}, delay {self.torque_delay:.3g} s"
        lines = [
            f"controller        {self.controller}{extra}",
            f"integrator        {self.integrator} (order {self.order}), {self.steps} steps of "
            f"<= {self.dt:.3g} s over {self.duration:.3f} s ({self.elapsed:.2f} s wall)",
            f"attitude change   {self.attitude_change:.3e} rad",
            f"base rate         {self.max_base_rate:.3e} rad/s (peak)",
            f"tracking error    {self.tracking_error:.3e} rad (max |theta - theta_ref|)",
            f"momentum drift    {self.momentum_drift:.3e} of the largest link momentum "
            f"(linear {self.momentum_drift_linear:.2e} of {self.momentum_scale_linear:.3g} kg m/s,"
            f" angular {self.momentum_drift_angular:.2e} of {self.momentum_scale_angular:.3g} "
            f"kg m^2/s)",
        ]
        return "\n".join(lines)


def _per_joint(name: str, value, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(
            f"gain {name} must be one number or {n} (one per joint), finite and >= 0; "
            f"got {np.asarray(value).tolist()}"
        )
    return arr


class _Plant:
    """Free-floating dynamics, controller, and the momentum bookkeeping.

    The controller computes with ``ffm`` (the model the plan was made on); the dynamics
    are integrated, and the momenta taken, on ``true`` (the same model unless given).
    """

    def __init__(self, ffm: FreeFloatingModel, ref: Reference, controller, kp, kd, feedforward,
                 true: FreeFloatingModel | None = None):  # fmt: skip
        self.ffm = ffm
        self.true = ffm if true is None else true
        self.model, self.data = self.true.model, self.true.data
        self.ref = ref
        self.controller = controller
        self.kp, self.kd = kp, kd
        self.feedforward = feedforward
        self.idx = ffm.idx_v
        self._tau_full = np.zeros(self.model.nv)

    def reference_configuration(self, q: np.ndarray, theta_ref: np.ndarray) -> np.ndarray:
        """q with the joints at θ_ref and the base of q."""
        return self.ffm.configuration(theta_ref, q[:7])

    def torque(self, k: int, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Controller output (n,) [N m] for the measured state (q, v) at time t."""
        theta_ref, theta_dot_ref, theta_ddot_ref = self.ref.at(k, t)
        q_ref = self.reference_configuration(q, theta_ref)
        e = pin.difference(self.model, q, q_ref)[self.idx]
        e_dot = theta_dot_ref - v[self.idx]
        if self.controller == "computed-torque":
            a = self.ffm.acceleration(q, v, theta_ddot_ref + self.kd * e_dot + self.kp * e)
            return self.ffm.generalized_forces(q, v, a)[self.idx]
        tau = self.kp * e + self.kd * e_dot
        if self.feedforward:
            tau = tau + self.ffm.inverse_dynamics(q_ref, theta_dot_ref, theta_ddot_ref)[2]
        return tau

    def forward(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ABA: generalized acceleration (nv,) with τ on the joints and no force on the base."""
        self._tau_full[self.idx] = tau
        return pin.aba(self.model, self.data, q, v, self._tau_full).copy()

    def dexp_inv(self, q: np.ndarray, omega: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """Ω̇ such that d/dt integrate(q, Ω) has velocity ξ: (∂integrate/∂Ω)⁻¹ ξ."""
        J = pin.dIntegrate(self.model, q, omega, pin.ArgumentPosition.ARG1)
        return np.linalg.solve(J, xi)

    def momenta(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Total spatial momentum [p; L about the world origin] and the largest link one.

        Returns:
            (total (6,), max |p_link| [kg m/s], max |L_link about the COM| [kg m²/s]).
        """
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v)
        links = np.array(
            [data.oMi[i].act(model.inertias[i] * data.v[i]).vector for i in range(1, model.njoints)]
        )
        total = links.sum(axis=0)
        com = pin.centerOfMass(model, data, q)
        angular_about_com = links[:, 3:] - np.cross(com, links[:, :3])
        return (
            total,
            float(np.linalg.norm(links[:, :3], axis=1).max()),
            float(np.linalg.norm(angular_about_com, axis=1).max()),
        )


def _rk4_step(plant: _Plant, q, v, h, accel):
    """One RKMK4 step of size h from (q, v).

    ``accel(node, q, v)`` gives the acceleration at the stage state (q, v), where
    ``node`` is the stage's time within the step: 0 start, 1 middle, 2 end.
    """
    A1 = accel(0, q, v)
    K1 = v
    O2 = 0.5 * h * K1
    v2 = v + 0.5 * h * A1
    q2 = pin.integrate(plant.model, q, O2)
    A2 = accel(1, q2, v2)
    K2 = plant.dexp_inv(q, O2, v2)
    O3 = 0.5 * h * K2
    v3 = v + 0.5 * h * A2
    q3 = pin.integrate(plant.model, q, O3)
    A3 = accel(1, q3, v3)
    K3 = plant.dexp_inv(q, O3, v3)
    O4 = h * K3
    v4 = v + h * A3
    q4 = pin.integrate(plant.model, q, O4)
    A4 = accel(2, q4, v4)
    K4 = plant.dexp_inv(q, O4, v4)
    q_next = pin.integrate(plant.model, q, (h / 6.0) * (K1 + 2 * K2 + 2 * K3 + K4))
    v_next = v + (h / 6.0) * (A1 + 2 * A2 + 2 * A3 + A4)
    return q_next, v_next


def simulate(
    robot: SpaceRobot,
    traj: Trajectory,
    controller: str = "computed-torque",
    dt: float = SIMULATION_STEP,
    integrator: str = "rk4",
    noise_std: float = 0.0,
    torque_delay: float = 0.0,
    seed: int = 0,
    gains: Gains | None = None,
    feedforward: bool = False,
    plant: FreeFloatingModel | None = None,
) -> SimulationReport:
    """Integrate the free-floating dynamics while joint controllers track a plan.

    The simulation starts in the plan's first state (joints at ``q[0]``,
    ``qd[0]``, base at ``base[0]``) with zero total momentum (base twist from
    :meth:`FreeFloatingModel.velocity`); nothing but the joint torques acts.

    With ``plant``, the dynamics are those of another model of the same robot (its
    masses, centres of mass or inertias off, :meth:`FreeFloatingModel.with_inertias`),
    while the controllers still compute with ``robot``'s: how the plan flies when the
    model it was planned and is controlled on is wrong.

    Args:
        robot: The robot the trajectory was planned for.
        traj: The planned trajectory.
        controller: ``"computed-torque"`` or ``"pd"`` (see the module docstring).
        dt: Longest integration step [s]; every sample interval is split into
            equal steps no longer than this.
        integrator: ``"rk4"`` (order 4, Runge-Kutta-Munthe-Kaas on the manifold).
        noise_std: Standard deviation of Gaussian noise on the measured joint
            positions [rad] and velocities [rad/s]; the base state is measured
            exactly.
        torque_delay: Delay between measuring and applying a torque [s].
        seed: Seed of the noise generator.
        gains: Feedback gains; :data:`DEFAULT_GAINS` of the controller if None.
        feedforward: ``pd`` only: add the plan's inverse-dynamics torque.
        plant: The model whose dynamics are integrated (default: ``robot``'s); its
            joints must be ``robot``'s, in the same order.

    Returns:
        The report, with the per-step history.

    Raises:
        SimulationDiverged: The state stopped being finite (gains too stiff for ``dt``).
        InputError: Unknown controller or integrator, a non-positive step,
            negative noise or delay, malformed gains, a robot whose joints
            do not match the trajectory's (naming the missing joints), or a plant
            whose joints are not the robot's.
    """
    traj.match_robot(robot)
    _check_settings(controller, dt, integrator, noise_std, torque_delay, feedforward)
    if plant is not None:
        _check_plant(robot, plant)
    gains = gains or DEFAULT_GAINS[controller]
    kp = _per_joint("kp", gains.kp, robot.n)
    kd = _per_joint("kd", gains.kd, robot.n)

    started = time.perf_counter()
    flown = _Plant(FreeFloatingModel(robot), Reference(traj), controller, kp, kd, feedforward,
                   plant)  # fmt: skip
    history = _History(flown)
    longest = _fly(flown, _Torques(flown, noise_std, torque_delay, seed), history, traj, dt)
    elapsed = time.perf_counter() - started
    return SimulationReport(
        controller=controller,
        integrator=integrator,
        order=SIMULATION_INTEGRATORS[integrator],
        dt=float(longest),
        steps=len(history.t) - 1,
        duration=float(traj.duration),
        noise_std=float(noise_std),
        torque_delay=float(torque_delay),
        seed=int(seed),
        joint_names=list(robot.joint_names),
        elapsed=elapsed,
        **history.summary(),
    )


def _check_plant(robot: SpaceRobot, plant: FreeFloatingModel) -> None:
    """Raise :class:`InputError` unless the plant has the robot's joints in its order."""
    mine, theirs = list(robot.joint_names), list(plant.robot.joint_names)
    same_layout = plant.model.nq == robot.model.nq and plant.model.nv == robot.model.nv
    if theirs != mine or not same_layout:
        raise InputError(
            f"the plant's joints {theirs} are not the robot's {mine} (in Pinocchio's order): "
            "give a model of the same robot, with other masses or inertias"
        )


def _check_settings(controller, dt, integrator, noise_std, torque_delay, feedforward) -> None:
    """Raise :class:`InputError` for an unknown controller or integrator, or a bad value."""
    if controller not in SIMULATION_CONTROLLERS:
        raise InputError(
            f"unknown controller {controller!r}; choose one of {list(SIMULATION_CONTROLLERS)}"
        )
    if integrator not in SIMULATION_INTEGRATORS:
        raise InputError(
            f"unknown integrator {integrator!r}; choose one of {list(SIMULATION_INTEGRATORS)}"
        )
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"the integration step dt must be finite and > 0, got {dt}")
    for name, value in (("noise_std", noise_std), ("torque_delay", torque_delay)):
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{name} must be finite and >= 0, got {value}")
    if feedforward and controller != "pd":
        raise InputError("feedforward applies to the pd controller only (computed-torque has it)")


class _Torques:
    """The torque the joints get: continuous, or sampled once per step with noise and delay.

    Without noise and delay the controller is evaluated at every RK4 stage. With
    either, it is evaluated once per step on a noisy measurement, and the torque
    applied during a step is the one computed ``torque_delay`` seconds earlier
    (zero before the first one is due), held over the step.
    """

    def __init__(self, plant: _Plant, noise_std: float, torque_delay: float, seed: int):
        self.plant = plant
        self.noise_std = noise_std
        self.torque_delay = torque_delay
        self.sampled = noise_std > 0 or torque_delay > 0
        self.rng = np.random.default_rng(seed)
        self.history: deque[tuple[float, np.ndarray]] = deque()
        self.zero = np.zeros(plant.idx.size)

    def at_step(self, k: int, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torque (n,) [N m] at the start of a step at time t in sample interval k."""
        return self._held(k, t, q, v) if self.sampled else self.plant.torque(k, t, q, v)

    def stages(self, k: int, t: float, h: float, tau: np.ndarray):
        """``accel(stage, q, v)`` of :func:`_rk4_step` for the step [t, t + h] starting with tau."""
        plant = self.plant
        if self.sampled:
            return lambda stage, q, v: plant.forward(q, v, tau)
        stage_t = (t, t + 0.5 * h, t + h)

        def accel(stage, q, v):
            return plant.forward(q, v, tau if stage == 0 else plant.torque(k, stage_t[stage], q, v))

        return accel

    def _measured(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state as the sensors see it: joint positions and velocities with noise."""
        if not self.noise_std:
            return q, v
        ffm = self.plant.ffm
        n = self.zero.size
        dq = np.zeros(ffm.model.nv)
        dq[ffm.idx_v] = self.rng.normal(0.0, self.noise_std, n)
        v_meas = v.copy()
        v_meas[ffm.idx_v] += self.rng.normal(0.0, self.noise_std, n)
        return pin.integrate(ffm.model, q, dq), v_meas

    def _held(self, k: int, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Compute a torque now; apply the one computed ``torque_delay`` ago (zero before)."""
        history = self.history
        history.append((t, self.plant.torque(k, t, *self._measured(q, v))))
        due = t - self.torque_delay + 1e-12
        while len(history) > 1 and history[1][0] <= due:
            history.popleft()
        return history[0][1] if history[0][0] <= due else self.zero


def _fly(plant: _Plant, torques: _Torques, history: _History, traj: Trajectory, dt: float):
    """Integrate from the plan's first state to its end, recording every step.

    Returns:
        The longest step taken [s].
    """
    ffm, t_all = plant.ffm, traj.t
    q = ffm.configuration(traj.q[0], traj.base[0])
    v = plant.true.velocity(q, traj.qd[0])  # zero momentum of the plant
    longest = 0.0
    for k in range(t_all.size - 1):
        m = max(1, math.ceil((t_all[k + 1] - t_all[k]) / dt - 1e-9))
        h = (t_all[k + 1] - t_all[k]) / m
        longest = max(longest, h)
        for i in range(m):
            t_n = t_all[k] + i * h
            tau_n = torques.at_step(k, t_n, q, v)
            history.record(k, t_n, q, v, tau_n)
            q, v = _diverging_or(plant, q, v, h, torques.stages(k, t_n, h, tau_n), t_n)
    k_last, t_end = t_all.size - 2, float(t_all[-1])
    history.record(k_last, t_end, q, v, torques.at_step(k_last, t_end, q, v))
    return longest


def _diverging_or(plant: _Plant, q, v, h, accel, t: float):
    """One RK4 step (:func:`_rk4_step`) from time t, unless it leaves the finite numbers.

    Raises:
        SimulationDiverged: The step's state is not finite, or a stage's solve failed on it.
    """
    try:
        q_next, v_next = _rk4_step(plant, q, v, h, accel)
    except np.linalg.LinAlgError:
        raise SimulationDiverged(t, plant.controller, h) from None
    if not (np.isfinite(q_next).all() and np.isfinite(v_next).all()):
        raise SimulationDiverged(t, plant.controller, h)
    return q_next, v_next


class _History:
    """The state, torque, reference and momentum at every step, and the largest link momenta."""

    def __init__(self, plant: _Plant):
        self.plant = plant
        self.t, self.q, self.v, self.tau, self.refs, self.momenta = [], [], [], [], [], []
        self.scale_lin = self.scale_ang = 0.0

    def record(self, k: int, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> None:
        """Record the state (q, v) and the applied torque at time t in sample interval k."""
        total, lin, ang = self.plant.momenta(q, v)
        self.scale_lin, self.scale_ang = max(self.scale_lin, lin), max(self.scale_ang, ang)
        self.t.append(t)
        self.q.append(q)
        self.v.append(v)
        self.tau.append(tau)
        self.refs.append(self.plant.ref.at(k, t)[0])
        self.momenta.append(total)

    def summary(self) -> dict:
        """The fields of :class:`SimulationReport` that follow from the history."""
        ffm, names = self.plant.ffm, self.plant.ffm.robot.joint_names
        q, v, tau = np.array(self.q), np.array(self.v), np.array(self.tau)
        refs, moms = np.array(self.refs), np.array(self.momenta)
        errors = np.abs(
            [
                pin.difference(ffm.model, qk, self.plant.reference_configuration(qk, rk))[ffm.idx_v]
                for qk, rk in zip(q, refs, strict=True)
            ]
        )
        turn = pin.log3(
            pin.XYZQUATToSE3(q[-1, :7]).rotation @ pin.XYZQUATToSE3(q[0, :7]).rotation.T
        )
        peak = np.abs(tau).max(axis=0)
        drift = moms - moms[0]
        return {
            "attitude_change": float(np.linalg.norm(turn)),
            "attitude_change_xyz": [float(x) for x in turn],
            "max_base_rate": float(np.linalg.norm(v[:, 3:6], axis=1).max()),
            "tracking_error": float(errors.max()),
            "tracking_error_joint": [float(x) for x in errors.max(axis=0)],
            "peak_torque": [float(x) for x in peak],
            "effort_limit": [float(x) for x in ffm.effort_limit],
            "exceeded": [
                n for n, p, lim in zip(names, peak, ffm.effort_limit, strict=True) if p > lim
            ],
            "momentum_drift_linear": _relative(drift[:, :3], self.scale_lin),
            "momentum_drift_angular": _relative(drift[:, 3:], self.scale_ang),
            "momentum_scale_linear": self.scale_lin,
            "momentum_scale_angular": self.scale_ang,
            "t": np.array(self.t),
            "q": q,
            "v": v,
            "tau": tau,
            "theta_ref": refs,
            "momentum": moms,
        }


def _relative(drift: np.ndarray, scale: float) -> float:
    """Largest norm of the drift rows over the scale (0 when the scale is 0)."""
    return float(np.linalg.norm(drift, axis=1).max() / scale) if scale > 0 else 0.0
