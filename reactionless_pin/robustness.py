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

*Sensitivity*: on the nominal model ω ≡ 0, so to first order the attitude change at
capture is the rotation vector φ = ∫ω dt, and dω/dπ = -[M_bb⁻¹ Y_b(q, 0, v)]_ang with v
the nominal velocity [v_b; θ̇] (differentiating M_bb v_b + M_bθ θ̇ = 0). Chained with
dπ/du of every error u (:func:`parameter_jacobian`), the linear model φ ≈ S u ranks
the errors by their share of the variance of φ (uniform u: variance b²/3 for a bound b).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import InputError
from .robot import SpaceRobot
from .settings import ModelErrors
from .verdict import base_rates, integrated_attitudes, rotation_angles
from .workers import map_ordered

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
        linear_attitude: |S u| of every sample (S,) [rad] (the linear prediction).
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

    def summary(self) -> dict:
        """Median, 95th percentile and maximum of the attitude change and the peak rate,
        the linear prediction's 95th percentile and the errors that matter most."""
        order = np.argsort(-self.shares, kind="stable")
        return {
            "samples": int(self.attitude.size),
            "seed": self.seed,
            "attitude_change": _stats(self.attitude),
            "peak_rate": _stats(self.peak_rate),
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
    replay: Replay,
    errors: ModelErrors,
    samples: int = 500,
    seed: int = 0,
    *,
    workers: int = 1,
    scheduler: Any = None,
    progress: Callable[[int], None] | None = None,
) -> Study:
    """Replay the plan on ``samples`` models drawn within ``errors`` (module docstring).

    The models are drawn up front from ``seed`` and replayed in batches of
    :data:`_BATCH`, here, on a local pool of ``workers`` processes, or on a Dask
    cluster (``scheduler``: an address or a ``distributed.Client``); the batches are the
    same and their results assembled in order, so the study is bit-identical wherever it
    ran.

    Args:
        replay: The plan's regressors.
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
    batches = [u[start : start + _BATCH] for start in range(0, samples, _BATCH)]
    attitude, peak, worst = np.empty(samples), np.empty(samples), None
    done = 0
    for batch in map_ordered(_replay_batch, replay, batches, workers=workers,
                             scheduler=scheduler):  # fmt: skip
        size = batch.attitude.size
        attitude[done : done + size], peak[done : done + size] = batch.attitude, batch.peak_rate
        if worst is None or batch.worst[-1] >= worst[-1]:
            worst = batch.worst
        done += size
        if progress is not None:
            progress(done)
    S = replay.error_sensitivity()
    variance = (S**2).sum(axis=0) * bounds**2 / 3.0
    shares = variance / variance.sum() if variance.sum() > 0 else variance
    return Study(errors, seed, attitude, peak, worst, replay.t, S, _names(replay.bodies), shares,
                 np.linalg.norm(u @ S.T, axis=1))  # fmt: skip


@dataclass(frozen=True)
class _Batch:
    """One batch's replays: attitude change at capture and peak rate per model (B,), and
    the attitude against time (K,) of its last model with the largest change."""

    attitude: np.ndarray
    peak_rate: np.ndarray
    worst: np.ndarray


def _replay_batch(replay: Replay, u: np.ndarray) -> _Batch:
    """The models with errors u (B, 7·bodies) replayed."""
    attitude, peak, worst = np.empty(len(u)), np.empty(len(u)), None
    for j, w in enumerate(replay.rates(replay.parameters(u))):
        angles = rotation_angles(integrated_attitudes(replay.t, w))
        attitude[j], peak[j] = angles[-1], np.linalg.norm(w, axis=1).max()
        if worst is None or angles[-1] >= worst[-1]:
            worst = angles
    return _Batch(attitude, peak, worst)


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
