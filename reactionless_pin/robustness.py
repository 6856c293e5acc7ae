"""When the model is wrong: how far a reactionless plan turns the base under mass errors.

A plan is reactionless for the model it was planned on. This module replays its joint
motion on models whose inertial parameters are off and measures how far the base turns.

*Errors* (:class:`~reactionless_pin.settings.ModelErrors`) are bounds: every sampled
model draws each error uniformly within ±its bound, independently: the bus's and each
link's mass (relative), centre of mass (absolute, per axis [m]) and rotational inertia
(relative, on each principal second moment Σ_i of the body about its centre of mass,
Σ = ½ tr(I)𝟙 - I: any Σ ≻ 0 is a physically valid inertia, so every sampled inertia is
one).

*Replay* (kinematic): the joints follow the plan's samples; the base moves as the
sampled model's zero momentum dictates, v_b = -M_bb⁻¹ M_bθ θ̇ (the CRBA blocks in the
base frame, which do not depend on the base pose), and the base rotation is integrated
from its angular velocity ω (:func:`~reactionless_pin.verdict.integrated_attitudes`).
The mass matrix is linear in the inertial parameters π (Pinocchio's dynamic parameters,
10 per body: m, m c and the inertia about the body's origin): M(q) a = Y(q, 0, a) π
with the joint torque regressor Y (zero gravity). The regressors of the samples are
computed once; each sampled model then costs matrix products, so hundreds of models
take seconds in one process; :func:`study` can spread the models' batches over a local
process pool or a Dask cluster, with the same result to the bit.

*Tracked replay* (:class:`TrackedReplay`): instead of following the plan exactly, the
joints follow it through the joint controllers of :func:`~reactionless_pin.simulate.simulate`
on the sampled model's full dynamics, the controllers computing with the nominal model (the
one the plan was made on): the joints then stray from the plan as the model errors make
them, and the base turns for both reasons. Each model is a simulation, ~10² times a
kinematic replay's cost.

*Sensitivity*: on the nominal model ω ≡ 0, so to first order the attitude change at
capture is the rotation vector φ = ∫ω dt, and dω/dπ = -[M_bb⁻¹ Y_b(q, 0, v)]_ang with v
the nominal velocity [v_b; θ̇] (differentiating M_bb v_b + M_bθ θ̇ = 0). Chained with
dπ/du of every error u (:func:`parameter_jacobian`), the linear model φ ≈ S u ranks
the errors by their share of the variance of φ (uniform u: variance b²/3 for a bound b).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .errors import InputError
from .freefloating import FreeFloatingModel
from .robot import SpaceRobot
from .settings import SIMULATION_CONTROLLERS, ModelErrors
from .simulate import Gains, SimulationReport, simulate
from .verdict import base_rates, integrated_attitudes, rotation_angles
from .workers import map_ordered

if TYPE_CHECKING:
    from .trajectory import Trajectory

#: Per body: mass (relative), centre of mass x, y, z [m], principal moments 1-3 (relative).
PARAMETERS = ("mass", "com x", "com y", "com z", "inertia 1", "inertia 2", "inertia 3")
#: Sampled models per einsum batch (memory: batch × samples × 36 floats).
_BATCH = 64


@dataclass(frozen=True)
class Body:
    """One body of the model and its nominal inertia.

    Attributes:
        joint: Index of its joint in the Pinocchio model (1: the free flyer, the bus).
        name: The link's name.
        mass: Mass [kg].
        com: Centre of mass in the body frame (3,) [m].
        axes: Principal axes of Σ (3, 3), columns.
        moments: Principal second moments Σ_i (3,) [kg m²].
    """

    joint: int
    name: str
    mass: float
    com: np.ndarray
    axes: np.ndarray
    moments: np.ndarray

    @classmethod
    def of(cls, model: pin.Model, joint: int) -> Body:
        inertia = model.inertias[joint]
        I_c = np.asarray(inertia.inertia)
        sigma = 0.5 * np.trace(I_c) * np.eye(3) - I_c
        moments, axes = np.linalg.eigh(sigma)
        return cls(joint, _link_name(model, joint), float(inertia.mass),
                   np.array(inertia.lever), axes, moments)  # fmt: skip

    def parameters(self, u: np.ndarray) -> np.ndarray:
        """Dynamic parameters (10,) of the body with errors u (7,) (:data:`PARAMETERS`)."""
        mass = self.mass * (1.0 + u[0])
        sigma = self.axes @ np.diag(self.moments * (1.0 + u[4:7])) @ self.axes.T
        inertia = np.trace(sigma) * np.eye(3) - sigma
        return pin.Inertia(mass, self.com + u[1:4], inertia).toDynamicParameters()

    def parameter_jacobian(self) -> np.ndarray:
        """d(dynamic parameters)/du (10, 7) at u = 0 (inertia about the body origin
        I_o = I_c + m (|c|²𝟙 - c cᵀ))."""
        m, c, eye = self.mass, self.com, np.eye(3)
        columns = [np.concatenate([[1.0], c, _sym6((c @ c) * eye - np.outer(c, c))]) * m]
        for k in range(3):
            e = eye[k]
            d_io = m * (2.0 * c[k] * eye - np.outer(e, c) - np.outer(c, e))
            columns.append(np.concatenate([[0.0], m * e, _sym6(d_io)]))
        for i in range(3):
            v = self.axes[:, i]
            d_ic = self.moments[i] * (eye - np.outer(v, v))
            columns.append(np.concatenate([[0.0], np.zeros(3), _sym6(d_ic)]))
        return np.stack(columns, axis=1)


def _sym6(matrix: np.ndarray) -> np.ndarray:
    """A symmetric 3×3 in Pinocchio's order of dynamic parameters: xx, xy, yy, xz, yz, zz."""
    return matrix[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]


def _link_name(model: pin.Model, joint: int) -> str:
    """The name of the first body frame a joint moves (the URDF link)."""
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == joint:
            return frame.name
    return model.names[joint]


class Replay:
    """The regressors of a plan's samples: the base's motion on any model, and its
    sensitivity (module docstring).

    Args:
        robot: The nominal robot (its joints are the plan's, by name).
        t: Sample times (K,) [s].
        q: Joint positions (K, n) [rad], in ``joint_names`` order.
        qd: Joint velocities (K, n) [rad/s].
        joint_names: Column order of q and qd (any order: matched by name).

    Raises:
        InputError: The robot's joints are not the plan's (:func:`in_robot_order`).
    """

    #: Models per batch of :func:`study` (memory: batch × samples × 36 floats).
    models_per_batch = _BATCH
    #: What moves the joints (:attr:`Study.replay`).
    kind = "kinematic"

    def __init__(self, robot: SpaceRobot, t, q, qd, joint_names):
        q, qd = in_robot_order(robot, joint_names, q, qd)
        model, data = robot.model, robot.model.createData()
        self.t = np.asarray(t, float)
        self.bodies = [Body.of(model, j) for j in range(1, model.njoints)]
        idx = [model.joints[model.getJointId(n)].idx_v for n in robot.joint_names]
        self.basis, self.joints = _regressors(robot, model, data, q, qd, idx)
        self.nominal = np.concatenate([b.parameters(np.zeros(7)) for b in self.bodies])

    def rates(self, parameters: np.ndarray) -> np.ndarray:
        """Base angular velocity (S, K, 3) [rad/s, base frame] for dynamic parameters
        (S, P) of S models."""
        M = np.einsum("kirp,sp->skri", self.basis, parameters)
        b = np.einsum("krp,sp->skr", self.joints, parameters)
        return -np.linalg.solve(M, b[..., None])[..., 3:6, 0]

    def sensitivity(self) -> np.ndarray:
        """dφ/dπ (3, P): the attitude change at capture per dynamic parameter [rad/unit]."""
        M = np.einsum("kirp,p->kri", self.basis, self.nominal)
        b = np.einsum("krp,p->kr", self.joints, self.nominal)
        v_b = -np.linalg.solve(M, b[..., None])[..., 0]  # (K, 6)
        Y = np.einsum("ki,kirp->krp", v_b, self.basis) + self.joints
        d_omega = -np.linalg.solve(M, Y)[:, 3:6, :]  # (K, 3, P)
        dt = np.diff(self.t)[:, None, None]
        return (0.5 * (d_omega[1:] + d_omega[:-1]) * dt).sum(axis=0)

    def error_sensitivity(self) -> np.ndarray:
        """dφ/du (3, 7·bodies): the attitude change at capture per error u."""
        J = np.zeros((self.nominal.size, 7 * len(self.bodies)))
        for i, body in enumerate(self.bodies):
            J[10 * i : 10 * i + 10, 7 * i : 7 * i + 7] = body.parameter_jacobian()
        return self.sensitivity() @ J

    def parameters(self, u: np.ndarray) -> np.ndarray:
        """Dynamic parameters (S, P) of the models with errors u (S, 7·bodies)."""
        return np.stack(
            [np.concatenate([b.parameters(row[7 * i : 7 * i + 7])
                             for i, b in enumerate(self.bodies)]) for row in u]
        )  # fmt: skip

    def motions(self, u: np.ndarray) -> Iterator[_Motion]:
        """The base's motion on every model with errors u (B, 7·bodies)."""
        for w in self.rates(self.parameters(u)):
            yield _Motion(rotation_angles(integrated_attitudes(self.t, w)),
                          float(np.linalg.norm(w, axis=1).max()))  # fmt: skip


@dataclass(frozen=True)
class Tracking:
    """A replay through the joint controllers (:class:`TrackedReplay`).

    Attributes:
        controller: ``"computed-torque"`` or ``"pd"``
            (:func:`~reactionless_pin.simulate.simulate`).
        dt: Longest integration step [s]; None: one step per sample interval of the
            plan (~10 ms; against 1 ms steps the attitude at capture differs by 1e-10 to
            1e-8 rad on the built-ins, far below what the errors turn the base:
            notes/robustness.md).
        gains: Feedback gains; None: the controller's defaults
            (:data:`~reactionless_pin.simulate.DEFAULT_GAINS`).
        feedforward: ``pd`` only: add the plan's inverse-dynamics torque (of the
            nominal model).
    """

    controller: str = "computed-torque"
    dt: float | None = None
    gains: Gains | None = None
    feedforward: bool = False

    def validate(self) -> None:
        """Raises: InputError: An unknown controller, a step that is not > 0, or
        feedforward with another controller than ``pd``."""
        if self.controller not in SIMULATION_CONTROLLERS:
            raise InputError(f"unknown controller {self.controller!r}; choose one of "
                             f"{list(SIMULATION_CONTROLLERS)}")  # fmt: skip
        if self.dt is not None and not (np.isfinite(self.dt) and self.dt > 0):
            raise InputError(f"the integration step dt must be finite and > 0, got {self.dt}")
        if self.feedforward and self.controller != "pd":
            raise InputError("feedforward applies to the pd controller only "
                             "(computed-torque has it)")  # fmt: skip

    def step(self, traj: Trajectory) -> float:
        """The longest integration step for a plan [s] (:attr:`dt`)."""
        return float(np.diff(traj.t).max()) if self.dt is None else self.dt


class TrackedReplay:
    """The plan flown by the joint controllers on each sampled model (module docstring).

    The sampled model is the plant; the controllers compute with the nominal one. The
    errors, their sampling and the first-order sensitivity (of the kinematic replay:
    the tracking errors add to it) are those of :class:`Replay`.

    Args:
        robot: The nominal robot.
        traj: The plan.
        tracking: Controller and step.

    Raises:
        InputError: The robot's joints are not the plan's, or a bad tracking setting.
    """

    models_per_batch = 1  # a simulation each: the progress bar moves per model

    def __init__(self, robot: SpaceRobot, traj: Trajectory, tracking: Tracking):
        tracking.validate()
        traj.match_robot(robot)
        self.kinematic = Replay(robot, traj.t, traj.q, traj.qd, traj.joint_names)
        self.bodies, self.t = self.kinematic.bodies, self.kinematic.t
        self.robot, self.traj, self.tracking = robot, traj, tracking
        self.kind = tracking.controller
        self.nominal = FreeFloatingModel(robot)

    def error_sensitivity(self) -> np.ndarray:
        """dφ/du (3, 7·bodies) of the kinematic replay (:meth:`Replay.error_sensitivity`)."""
        return self.kinematic.error_sensitivity()

    def fly(self, plant: FreeFloatingModel) -> _Motion:
        """The plan flown on one plant: its attitude at the plan's samples, peak rate over
        every step, and the largest tracking error [rad]."""
        report = fly(self.robot, self.traj, self.tracking, plant)
        at = np.searchsorted(report.t, self.traj.t)  # the steps start on the samples exactly
        rotations = [pin.XYZQUATToSE3(q[:7]).rotation for q in report.q[at]]
        turned = np.array([r @ rotations[0].T for r in rotations])  # from the start
        return _Motion(rotation_angles(turned), report.max_base_rate, report.tracking_error)

    def motions(self, u: np.ndarray) -> Iterator[_Motion]:
        """The plan flown on every model with errors u (B, 7·bodies)."""
        for parameters in self.kinematic.parameters(u):
            yield self.fly(self.nominal.with_inertias(parameters))


def fly(robot: SpaceRobot, traj: Trajectory, tracking: Tracking,
        plant: FreeFloatingModel) -> SimulationReport:  # fmt: skip
    """The plan flown by controllers computing with ``robot`` on ``plant``'s dynamics
    (:func:`~reactionless_pin.simulate.simulate`).

    Raises:
        InputError: A bad tracking setting, or a plant whose joints are not the robot's.
        SimulationDiverged: The gains are too stiff for the step on this plant.
    """
    tracking.validate()
    return simulate(robot, traj, controller=tracking.controller, dt=tracking.step(traj),
                    gains=tracking.gains, feedforward=tracking.feedforward,
                    plant=plant)  # fmt: skip


@dataclass(frozen=True)
class _Motion:
    """One model's replay: attitude angle at the plan's samples (K,) [rad], peak |ω|
    [rad/s], largest tracking error [rad] (None: kinematic, the joints follow exactly)."""

    angles: np.ndarray
    peak_rate: float
    tracking_error: float | None = None


def _regressors(robot, model, data, q, qd, idx):
    """Base rows of the torque regressor at every sample: (K, 6, 6, P) for the six base
    directions a = e_i (so M_bb[:, i] = basis[k, i] π) and (K, 6, P) for a = [0; θ̇]."""
    K, nv = len(q), model.nv
    basis = np.empty((K, 6, 6, 10 * (model.njoints - 1)))
    joints = np.empty((K, 6, basis.shape[-1]))
    zero = np.zeros(nv)
    for k in range(K):
        config = robot.configuration(q[k])
        for i in range(6):
            a = zero.copy()
            a[i] = 1.0
            basis[k, i] = pin.computeJointTorqueRegressor(model, data, config, zero, a)[:6]
        a = zero.copy()
        a[idx] = qd[k]
        joints[k] = pin.computeJointTorqueRegressor(model, data, config, zero, a)[:6]
    return basis, joints


@dataclass(frozen=True)
class Study:
    """The base's drift over sampled models, and which error causes it.

    Attributes:
        errors: The error bounds.
        seed: Seed of the samples.
        attitude: Attitude change at capture of every sample (S,) [rad].
        peak_rate: Largest |ω| of every sample over the plan (S,) [rad/s].
        worst: Attitude angle of the worst sample against time (K,) [rad].
        t: Sample times of the plan (K,) [s].
        sensitivity: dφ/du (3, 7·bodies) [rad per unit error].
        names: Name of every error u ("bus mass", "arm1_link2 com x", ...).
        shares: Share of the variance of φ under the linear model, per error (7·bodies,).
        linear_attitude: |S u| of every sample (S,) [rad] (the linear prediction, of the
            kinematic replay).
        replay: What moved the joints: ``"kinematic"`` (the plan exactly) or the
            controller of a tracked replay.
        tracking_error: Largest |θ - θ_plan| of every sample (S,) [rad]; None when
            kinematic.
    """

    errors: ModelErrors
    seed: int
    attitude: np.ndarray
    peak_rate: np.ndarray
    worst: np.ndarray
    t: np.ndarray
    sensitivity: np.ndarray
    names: list[str]
    shares: np.ndarray
    linear_attitude: np.ndarray
    replay: str = "kinematic"
    tracking_error: np.ndarray | None = None

    def summary(self) -> dict:
        """Median, 95th percentile and maximum of the attitude change and the peak rate
        (and of the tracking error, tracked), the linear prediction's 95th percentile and
        the errors that matter most."""
        order = np.argsort(-self.shares, kind="stable")
        tracked = {} if self.tracking_error is None else {
            "tracking_error": _stats(self.tracking_error)}  # fmt: skip
        return {
            "samples": int(self.attitude.size),
            "seed": self.seed,
            "replay": self.replay,
            "attitude_change": _stats(self.attitude),
            "peak_rate": _stats(self.peak_rate),
            **tracked,
            "linear_attitude_p95": float(np.percentile(self.linear_attitude, 95)),
            "ranking": [
                {"error": self.names[j], "share": float(self.shares[j]),
                 "sensitivity": float(np.linalg.norm(self.sensitivity[:, j]))}
                for j in order[:5] if self.shares[j] > 0
            ],
        }  # fmt: skip


def _stats(values: np.ndarray) -> dict:
    return {
        "median": float(np.median(values)),
        "p95": float(np.percentile(values, 95)),
        "max": float(np.max(values)),
    }


def study(
    replay: Replay | TrackedReplay,
    errors: ModelErrors,
    samples: int = 500,
    seed: int = 0,
    *,
    workers: int = 1,
    scheduler: Any = None,
    progress: Callable[[int], None] | None = None,
) -> Study:
    """Replay the plan on ``samples`` models drawn within ``errors`` (module docstring).

    The models are drawn up front from ``seed`` and replayed in batches (of
    ``replay.models_per_batch``) here, on a local pool of ``workers`` processes, or on a Dask
    cluster (``scheduler``: an address or a ``distributed.Client``); the batches are the
    same and their results assembled in order, so the study is bit-identical wherever it
    ran.

    Args:
        replay: The plan's regressors (kinematic) or its tracked replay.
        errors: The error bounds.
        samples: Models to draw.
        seed: Seed of the draw.
        workers: Local processes (1: this one).
        scheduler: A Dask scheduler, instead of local processes.
        progress: Called with the number of models replayed after every batch.

    Raises:
        InputError: An error bound out of its range, samples < 1 or workers < 1.
        SchedulerUnreachable: No scheduler answers at the address.
    """
    errors.validate()
    if samples < 1:
        raise InputError(f"samples must be ≥ 1, got {samples}")
    bounds = errors.bounds(len(replay.bodies))
    u = np.random.default_rng(seed).uniform(-1.0, 1.0, (samples, bounds.size)) * bounds
    size = replay.models_per_batch
    batches = [u[start : start + size] for start in range(0, samples, size)]
    done: list[_Batch] = []
    for batch in map_ordered(_replay_batch, replay, batches, workers=workers,
                             scheduler=scheduler):  # fmt: skip
        done.append(batch)
        if progress is not None:
            progress(sum(b.attitude.size for b in done))
    worst = done[0].worst
    for batch in done[1:]:
        if batch.worst[-1] >= worst[-1]:
            worst = batch.worst
    S = replay.error_sensitivity()
    variance = (S**2).sum(axis=0) * bounds**2 / 3.0
    shares = variance / variance.sum() if variance.sum() > 0 else variance
    tracking = None if done[0].tracking_error is None else np.concatenate(
        [b.tracking_error for b in done])  # fmt: skip
    return Study(errors, seed, np.concatenate([b.attitude for b in done]),
                 np.concatenate([b.peak_rate for b in done]), worst, replay.t, S,
                 _names(replay.bodies), shares, np.linalg.norm(u @ S.T, axis=1), replay.kind,
                 tracking)  # fmt: skip


@dataclass(frozen=True)
class _Batch:
    """One batch's replays: attitude change at capture, peak rate and tracking error per
    model (B,) (tracking: None when kinematic), and the attitude against time (K,) of its
    last model with the largest change."""

    attitude: np.ndarray
    peak_rate: np.ndarray
    tracking_error: np.ndarray | None
    worst: np.ndarray


def _replay_batch(replay: Replay | TrackedReplay, u: np.ndarray) -> _Batch:
    """The models with errors u (B, 7·bodies) replayed."""
    attitude, peak, tracking, worst = np.empty(len(u)), np.empty(len(u)), [], None
    for j, motion in enumerate(replay.motions(u)):
        attitude[j], peak[j] = motion.angles[-1], motion.peak_rate
        tracking.append(motion.tracking_error)
        if worst is None or motion.angles[-1] >= worst[-1]:
            worst = motion.angles
    return _Batch(attitude, peak, None if tracking[0] is None else np.array(tracking), worst)


def _names(bodies: list[Body]) -> list[str]:
    """Name of every error: the body ("bus" for the root) and the parameter; a principal
    moment named by the body axis its direction is closest to (Ixx, Iyy, Izz)."""
    out = []
    for i, body in enumerate(bodies):
        who = "bus" if i == 0 else body.name
        axes = ["I" + "xyz"[int(np.argmax(np.abs(body.axes[:, k])))] * 2 for k in range(3)]
        out += [f"{who} {p}" for p in PARAMETERS[:4]] + [f"{who} {a}" for a in axes]
    return out


def replay_on(robot: SpaceRobot, t, q, qd, joint_names) -> tuple[np.ndarray, np.ndarray]:
    """The plan replayed on one model, by the CRBA (independent of the regressors):
    (attitude angle against time (K,) [rad], |ω| (K,) [rad/s]).

    Raises:
        InputError: The robot's joints are not the plan's (:func:`in_robot_order`).
    """
    q, qd = in_robot_order(robot, joint_names, q, qd)
    omega = base_rates(robot, robot.joint_names, q, qd)
    return rotation_angles(integrated_attitudes(np.asarray(t, float), omega)), np.linalg.norm(
        omega, axis=1
    )


def in_robot_order(robot: SpaceRobot, joint_names, *columns: np.ndarray) -> list[np.ndarray]:
    """Arrays (K, n) whose columns follow ``joint_names``, reordered to the robot's joint
    order (Pinocchio's, which another URDF of the same joints may order otherwise).

    Raises:
        InputError: The robot lacks a joint of the plan, or has one the plan lacks.
    """
    names = list(joint_names)
    missing = sorted(set(names) - set(robot.joint_names))
    extra = sorted(set(robot.joint_names) - set(names))
    if missing or extra:
        raise InputError(
            f"the robot has no joint {', '.join(missing) or '-'} of the plan and joints "
            f"{', '.join(extra) or '-'} the plan lacks: give a URDF with the plan's joints"
        )
    order = [names.index(n) for n in robot.joint_names]
    return [np.asarray(c, float)[:, order] for c in columns]
