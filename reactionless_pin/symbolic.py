"""CasADi expressions of a :class:`~reactionless_pin.robot.SpaceRobot`'s kinematics and momentum.

Pinocchio's CasADi bindings (``pinocchio.casadi``) are not in the pip wheel, so
the expressions are built here from the model data: joint placements
(``model.jointPlacements``), joint types and axes, the kinematic tree
(``model.parents``) and the body inertias (``model.inertias``). Everything is
CasADi ``SX`` (cheap to expand and to differentiate); the :class:`casadi.Function`
objects vectorise over knots with ``.map``.

Same conventions as :class:`~reactionless_pin.robot.SpaceRobot`: joint
coordinates θ (n,), base attitude the identity, base at the origin.

Reaction matrix (paper eq. 2). With the base not rotating and translating with
the velocity v0 that keeps the linear momentum zero, the angular momentum about
the system COM c is ``Σ_i I_i ω_i + m_i (c_i - c) × (v0 + J_ci θ̇)``. The base
translation drops out, since ``Σ_i m_i (c_i - c) = 0``, so

    R(θ) θ̇ = Σ_i [I_i ω_i + m_i (c_i - c) × J_ci θ̇]   (base fixed),

which is the Schur complement ``A_aθ - A_av A_lv⁻¹ A_lθ`` of the centroidal map
(DESIGN.md). Column j of R is the angular momentum of the subtree of joint j
moving at unit rate: ``Σ_{i ⊂ j} I_i z_j + m_i (c_i - c) × (z_j × (c_i - p_j))``
for a revolute joint with world axis z_j through p_j, and
``Σ_{i ⊂ j} m_i (c_i - c) × z_j`` for a prismatic one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import pinocchio as pin

from .errors import RobotError
from .native import native
from .robot import SpaceRobot

#: Pinocchio joint types whose motion is a rotation about a fixed local axis.
_REVOLUTE = (
    "JointModelRX",
    "JointModelRY",
    "JointModelRZ",
    "JointModelRevoluteUnaligned",
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
)
#: Pinocchio joint types whose motion is a translation along a fixed local axis.
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def _rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rodrigues' formula ``I + sin q [a]× + (1 - cos q)[a]×²`` for a unit axis a."""
    K = ca.DM([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return ca.DM.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * (K @ K)


@dataclass(frozen=True)
class ReactionBlocks:
    """One knot's scaled reaction rows r = R(θ) w / ‖R‖ and their derivatives, the
    nonlinear part of the collocation and steering NLPs, as functions to map over knots;
    the derivatives compiled to native code where a build is cached
    (:func:`~reactionless_pin.native.native`: they cost 3-11x the value).

    Attributes:
        value: (θ, w) → r (m,), an SX function (CasADi differentiates it).
        jacobian: (θ, w) → ∂r/∂(θ, w) (m, 2n), of sparsity ``jacobian_sparsity``.
        hessian: (θ, w, λ) → upper triangle of ∇²_(θ, w)(λᵀ r) (2n, 2n), of sparsity
            ``hessian_sparsity``.
    """

    value: ca.Function
    jacobian: ca.Function
    hessian: ca.Function
    jacobian_sparsity: ca.Sparsity
    hessian_sparsity: ca.Sparsity


class SymbolicRobot:
    """CasADi (SX) functions of the joint coordinates of a :class:`SpaceRobot`.

    Attributes:
        robot: The numeric robot the expressions were built from.
        n: Number of joints.
        theta: The SX symbol (n, 1) every expression depends on.
        reaction: Function θ (n,) → R(θ) (m, n) [kg m²], exactly
            :meth:`SpaceRobot.reaction_matrix` (m = 1 for a planar robot, else 3).
        com: Function θ → COM offset from the base origin (3,) [m], as
            :meth:`SpaceRobot.com_offset`.
        reaction_scale: Typical size ‖R‖₂ [kg m²] over a few configurations inside
            the limits, for scaling constraints.
        rotations: World rotation (3, 3) of every joint frame, functions of ``theta``
            (index = Pinocchio joint id; 1 = the base, at the identity).
        positions: World position (3,) [m] of every joint frame, base at the origin.
        axes: Unit axis of each joint (n) in its own frame.
        revolute: Whether each joint (n) is revolute (else prismatic).
        reaction_blocks: The per-knot R w functions of the NLPs (:class:`ReactionBlocks`,
            built on first use).

    Raises:
        RobotError: A joint type other than revolute, continuous or prismatic.
    """

    def __init__(self, robot: SpaceRobot):
        self.robot = robot
        self.n = robot.n
        model = robot.model
        self.theta = ca.SX.sym("theta", self.n)
        self.axes, self.revolute = self._joint_axes(robot)
        rot, pos = self._placements(model)
        self.rotations, self.positions = rot, pos
        # body COMs and world inertias (index = Pinocchio joint id; 0 = universe, 1 = base)
        masses = [float(model.inertias[i].mass) for i in range(model.njoints)]
        coms = [pos[i] + rot[i] @ ca.DM(model.inertias[i].lever) for i in range(model.njoints)]
        inertias = [
            rot[i] @ ca.DM(model.inertias[i].inertia) @ rot[i].T for i in range(model.njoints)
        ]
        total = sum(masses)
        c = sum(m * ci for m, ci in zip(masses, coms, strict=True)) / total
        columns = []
        for k, jid in enumerate(range(2, model.njoints)):
            z = rot[jid] @ ca.DM(self.axes[k])
            col = ca.SX.zeros(3)
            for i in self._subtree(model, jid):
                if self.revolute[k]:
                    lin = ca.cross(z, coms[i] - pos[jid])
                    col += inertias[i] @ z + masses[i] * ca.cross(coms[i] - c, lin)
                else:
                    col += masses[i] * ca.cross(coms[i] - c, z)
            columns.append(col)
        rows = ca.horzcat(*columns)
        if robot.planar:
            rows = ca.DM(robot.plane_normal).T @ rows
        self.reaction = ca.Function("reaction", [self.theta], [rows], ["theta"], ["R"])
        dR = ca.jacobian(ca.vec(rows), self.theta)  # row j*m + r: gradient of R[r, j]
        self._reaction_jacobian = ca.Function("reaction_jacobian", [self.theta], [dR])
        self.com = ca.Function("com", [self.theta], [c], ["theta"], ["com"])
        rng = np.random.default_rng(0)
        lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
        hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
        self.reaction_scale = float(
            np.mean(
                [np.linalg.norm(robot.reaction_matrix(rng.uniform(lo, hi)), 2) for _ in range(5)]
            )
        )

    @cached_property
    def reaction_blocks(self) -> ReactionBlocks:
        """The per-knot R w functions (:class:`ReactionBlocks`), built once."""
        n, m = self.n, (1 if self.robot.planar else 3)
        th, w, lam = ca.SX.sym("theta", n), ca.SX.sym("w", n), ca.SX.sym("lam", m)
        z = ca.vertcat(th, w)
        rw = self.reaction(th) @ w / self.reaction_scale
        jac = ca.jacobian(rw, z)
        hess = ca.triu(ca.hessian(ca.dot(lam, rw), z)[0])
        return ReactionBlocks(
            ca.Function("rw", [th, w], [rw]),  # differentiated by the refiners: SX
            native(ca.Function("knot_jacobian", [th, w], [jac])),
            native(ca.Function("knot_hessian", [th, w, lam], [hess])),
            jac.sparsity(),
            hess.sparsity(),
        )

    @staticmethod
    def _joint_axes(robot: SpaceRobot) -> tuple[list[np.ndarray], list[bool]]:
        """Unit axis of each joint in its own frame, and whether it is revolute."""
        model = robot.model
        data = model.createData()
        pin.forwardKinematics(model, data, robot.configuration(np.zeros(robot.n)))
        axes, revolute = [], []
        for jid in range(2, model.njoints):
            kind = model.joints[jid].shortname()
            if kind not in _REVOLUTE + _PRISMATIC:
                raise RobotError(
                    robot.urdf_path.name,
                    f"joint {model.names[jid]!r} has type {kind}; the symbolic model supports "
                    f"revolute, continuous and prismatic joints only",
                )
            S = np.asarray(data.joints[jid].S).reshape(6, -1)[:, 0]  # [linear; angular], local
            is_rev = kind in _REVOLUTE
            axis = S[3:] if is_rev else S[:3]
            axes.append(axis / np.linalg.norm(axis))
            revolute.append(is_rev)
        return axes, revolute

    def _placements(self, model: pin.Model) -> tuple[list, list]:
        """World rotation and position of every joint frame (base at the origin)."""
        rot: list = [ca.DM.eye(3)] * model.njoints
        pos: list = [ca.DM.zeros(3)] * model.njoints
        M1 = model.jointPlacements[1]  # free flyer at identity motion
        rot[1], pos[1] = ca.DM(M1.rotation), ca.DM(M1.translation)
        for k, jid in enumerate(range(2, model.njoints)):
            parent = model.parents[jid]
            M = model.jointPlacements[jid]
            R0 = rot[parent] @ ca.DM(M.rotation)
            p0 = pos[parent] + rot[parent] @ ca.DM(M.translation)
            q = self.theta[k]
            if self.revolute[k]:
                rot[jid], pos[jid] = R0 @ _rotation(self.axes[k], q), p0
            else:
                rot[jid], pos[jid] = R0, p0 + R0 @ (q * ca.DM(self.axes[k]))
        return rot, pos

    @staticmethod
    def _subtree(model: pin.Model, jid: int) -> list[int]:
        """Joint ids of ``jid`` and all its descendants."""
        out = [jid]
        for i in range(jid + 1, model.njoints):
            if model.parents[i] in out:
                out.append(i)
        return out

    def curvature(self, theta: np.ndarray) -> np.ndarray:
        """Exterior derivative of the reaction rows at θ, (m, n, n) [kg m² / rad].

        ``Ω_r[i, j] = ∂R_rj/∂θ_i - ∂R_ri/∂θ_j``. For reactionless velocities u, v
        (R u = R v = 0), ``-u·Ω_r v`` is row r of ``R [u, v]``, the Lie bracket
        that a small loop of unit area in the plane (u, v) produces: the
        direction the constraint forbids but a closed reactionless motion can
        still reach (paper Section III: nonholonomy).
        """
        m = 1 if self.robot.planar else 3
        dR = np.asarray(self._reaction_jacobian(theta)).reshape(self.n, m, self.n)  # [j, r, i]
        G = np.transpose(dR, (1, 2, 0))  # G[r, i, j] = dR_rj / dθ_i
        return G - np.transpose(G, (0, 2, 1))

    def frame_positions(self, frames: Sequence[str]) -> ca.Function:
        """Function θ → world positions (3, k) [m] of frames, base at the origin.

        Matches :meth:`SpaceRobot.frame_positions` with ``com=None`` (transposed).

        Raises:
            FrameNotFound: A name is not a frame of the model.
        """
        model = self.robot.model
        cols = []
        for name in frames:
            frame = model.frames[self.robot.frame_id(name)]
            j = frame.parentJoint
            cols.append(self.positions[j] + self.rotations[j] @ ca.DM(frame.placement.translation))
        return ca.Function(
            "frame_positions", [self.theta], [ca.horzcat(*cols)], ["theta"], ["positions"]
        )
