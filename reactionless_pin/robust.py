"""How far a reactionless motion turns the base under mass-property errors, to first order,
as CasADi expressions of the motion (issue 26.4: plans that turn the base less).

The errors u are those of :mod:`reactionless_pin.robustness` (the study that measures
them independently by replay): per body (Pinocchio joint 1, the bus, then every link)
its mass (relative), centre of mass (absolute, body frame [m]) and principal second
moments Σ_i about the centre of mass (relative; Σ = ½ tr(I)𝟙 - I), each drawn
uniformly within ±its bound (:class:`~reactionless_pin.settings.RobustSettings`).

*First order.* On the nominal model the momentum of the motion is zero and the base
does not turn. Momentum is linear in the inertial parameters, so on a perturbed model
the base twist changes by δv_b = -M_bb⁻¹ δh, with δh the momentum of the inertia
*errors* moving with the nominal velocities. Its angular part, with M_bb the spatial
inertia of the whole system about the base, is

    δω = -I_C(θ)⁻¹ δL_C(θ, θ̇) u = G(θ, θ̇) u,

I_C the composite rotational inertia about the system's centre of mass C and δL_C
the angular momentum about C of the errors (the linear momentum drops out about C).
Every nominal velocity is linear in θ̇ (the base does not rotate and translates so that
C stays fixed, v_0 = -∂c/∂θ θ̇), so G is linear in θ̇ and the attitude change at capture

    φ = ∫ G(θ, θ̇) dt u = S u

is a line integral along the path, independent of its timing. Under uniform errors its
variance (the expected squared attitude change) is E|φ|² = Σ_j |S_j|² b_j²/3 for
bounds b_j. The same S is :meth:`~reactionless_pin.robustness.Replay.error_sensitivity`
(torque regressors, verified there against finite differences of the replay); the
tests compare the two.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .settings import RobustSettings, require
from .symbolic import SymbolicRobot


class ErrorSensitivity:
    """G(θ, θ̇) = dω/du of a robot under the errors of ``settings`` (module docstring).

    Args:
        sym: The robot's symbolic model.
        settings: The error bounds (at least one positive).

    Attributes:
        bounds: Bound of every error u (7·bodies,), body 0 the bus (mass, COM x y z,
            principal moments 1-3, the order of :data:`reactionless_pin.robustness.PARAMETERS`).
        active: Indices of the errors with a positive bound.
        rate: Function (θ, θ̇) → G (3, 7·bodies) [rad/s per unit error].
        weighted: Function (θ, θ̇) → vec(G_j b_j/√3 for the active j) (3·active,):
            its time integral squared and summed is E|φ|² [rad²].
        room: Whether the null space leaves paths to choose from (n - m ≥ 2: with one
            reactionless direction the path from rest is fixed).

    Raises:
        SettingError: A bound out of its range, or none positive.
    """

    def __init__(self, sym: SymbolicRobot, settings: RobustSettings):
        settings.validate()
        require(settings, "bus_mass", settings.enabled, "> 0 for one error at least")
        robot, model = sym.robot, sym.robot.model
        m = 1 if robot.planar else 3
        self.room = robot.n - m >= 2
        self.bounds = np.asarray(settings.bounds(model.njoints - 1), float)
        self.active = np.flatnonzero(self.bounds > 0.0)
        w = ca.SX.sym("w", robot.n)
        G = _attitude_rate(sym, w)
        self.rate = ca.Function("attitude_rate", [sym.theta, w], [G], ["theta", "w"], ["G"])
        scaled = G[:, self.active.tolist()] @ ca.diag(self.bounds[self.active] / math.sqrt(3.0))
        self.weighted = ca.Function(
            "weighted_rate", [sym.theta, w], [ca.densify(ca.vec(scaled))], ["theta", "w"], ["g"]
        )

    def sensitivity(self, t, theta, w) -> np.ndarray:
        """S = dφ/du (3, 7·bodies) of a motion's samples [rad per unit error]: the
        trapezoid rule over G at the samples (as the study integrates dω/dπ).

        Args:
            t: Sample times (K,) [s].
            theta: Joint positions (K, n) [rad], the robot's joint order.
            w: Joint velocities (K, n) [rad/s].
        """
        t = np.asarray(t, float)
        G = np.asarray(self.rate.map(t.size)(np.asarray(theta, float).T, np.asarray(w, float).T))
        G = G.reshape(3, t.size, -1)  # (3, K, 7·bodies): the samples side by side
        return np.einsum("k,rkj->rj", _trapezoid(t), G)

    def variance(self, t, theta, w) -> float:
        """E|φ|² [rad²] of a motion's samples under the uniform errors: Σ_j |S_j|² b_j²/3."""
        S = self.sensitivity(t, theta, w)
        return float(((S * self.bounds) ** 2).sum() / 3.0)


def _trapezoid(t: np.ndarray) -> np.ndarray:
    """Weights (K,) of the trapezoid rule on the samples t [s]."""
    dt = np.diff(t)
    weights = np.zeros(t.size)
    weights[:-1] += dt / 2
    weights[1:] += dt / 2
    return weights


def _attitude_rate(sym: SymbolicRobot, w: ca.SX) -> ca.SX:
    """G(θ, θ̇) (3, 7·bodies): -I_C⁻¹ dL_C/du at u = 0 (module docstring)."""
    model, theta = sym.robot.model, sym.theta
    rot, pos = sym.rotations, sym.positions
    C = sym.com(theta)
    v0 = -ca.jacobian(C, theta) @ w  # the base translates so that C stays fixed
    omega = [ca.SX.zeros(3)] * model.njoints  # the base does not rotate
    for k, jid in enumerate(range(2, model.njoints)):
        spin = rot[jid] @ ca.DM(sym.axes[k]) * w[k] if sym.revolute[k] else ca.SX.zeros(3)
        omega[jid] = omega[model.parents[jid]] + spin
    columns, I_C = [], ca.SX.zeros(3, 3)
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        mass, lever = float(inertia.mass), np.asarray(inertia.lever)
        I_c = np.asarray(inertia.inertia)
        moments, axes = np.linalg.eigh(0.5 * np.trace(I_c) * np.eye(3) - I_c)
        u = ca.SX.sym("u", 7)
        sigma = ca.DM(axes) @ ca.diag(ca.DM(moments) * (1 + u[4:7])) @ ca.DM(axes).T
        I_u = ca.trace(sigma) * ca.DM.eye(3) - sigma  # about the COM, body frame
        r = rot[jid] @ (ca.DM(lever) + u[1:4])  # from the joint origin to the COM
        velocity = v0 + ca.jacobian(pos[jid], theta) @ w + ca.cross(omega[jid], r)
        arm = pos[jid] + r - C
        L = rot[jid] @ I_u @ rot[jid].T @ omega[jid] + mass * (1 + u[0]) * ca.cross(arm, velocity)
        columns.append(ca.substitute(ca.jacobian(L, u), u, ca.DM.zeros(7)))
        arm0 = pos[jid] + rot[jid] @ ca.DM(lever) - C
        I_C += rot[jid] @ ca.DM(I_c) @ rot[jid].T + mass * (
            ca.dot(arm0, arm0) * ca.DM.eye(3) - arm0 @ arm0.T
        )
    return -ca.solve(I_C, ca.horzcat(*columns))
