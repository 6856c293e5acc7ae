"""Free-floating robot model: reaction matrix, null space, implied base motion.

A :class:`SpaceRobot` wraps a Pinocchio model whose root is a free flyer (the
spacecraft bus) and whose other joints are the arms' joints. It works in *joint
coordinates* θ ∈ R^n (one angle or displacement per joint, in URDF order); the
base attitude is held at the identity and the base position follows from the
fixed centre of mass (paper eq. 4), since the system starts at rest and no
external force acts.

Conventions (DESIGN.md): Pinocchio's free-flyer velocity is in the base's LOCAL
frame; the centroidal map ``Ag`` is expressed at the COM with world-aligned
axes, rows ``[linear; angular]``. With the base attitude at the identity the
local and world axes of the base coincide.
"""

from __future__ import annotations

import importlib.resources
import os
import re
import sys
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import FrameNotFound, NoNullSpace, RobotError


def builtin_robots_dir() -> Path:
    """Folder of the robots shipped with the toolkit.

    Installed from a wheel, the package holds them as ``reactionless_pin/robots/``
    (mapped from the checkout's ``robots/urdf/`` at build time, see ``setup.py``);
    run from a checkout (an editable install or ``PYTHONPATH``), the checkout's
    ``robots/urdf/`` is the folder.
    """
    packaged = importlib.resources.files(__package__) / "robots"
    if isinstance(packaged, Path) and packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "robots" / "urdf"


#: Folder of the robots shipped with the toolkit (:func:`builtin_robots_dir`).
BUILTIN_ROBOTS = builtin_robots_dir()

#: Relative size under which an out-of-plane reaction row counts as zero.
_PLANAR_ROW_TOL = 1e-10
# Singular values of R below this fraction of the largest are its null space
# (numpy's pinv default: P = N Nᵀ is then the same projector as I - R⁺R).
_RANK_RTOL = 1e-15


def resolve_urdf(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    """Find a URDF by path or by built-in robot name.

    Args:
        name_or_path: A path to a ``.urdf`` file, or the name of a built-in robot
            (a file stem in :data:`BUILTIN_ROBOTS`), e.g. ``"planar_dual_arm"``.
        relative_to: Folder that relative paths are resolved against.

    Returns:
        The absolute path of the URDF.

    Raises:
        RobotError: Neither a file nor a built-in robot of that name exists.
    """
    path = Path(name_or_path)
    if not path.is_absolute() and relative_to is not None:
        path = Path(relative_to) / path
    if path.is_file():
        return path.resolve()
    builtin = BUILTIN_ROBOTS / f"{name_or_path}.urdf"
    if builtin.is_file():
        return builtin
    raise RobotError(
        name_or_path,
        f"not found (looked at {path}); give a path to a .urdf file or a built-in robot: "
        f"{', '.join(builtin_robots())}",
    )


#: Serialises the redirection of file descriptor 2 between threads (:func:`_stderr_captured`).
_STDERR_LOCK = threading.Lock()
#: A diagnostic line of urdfdom (the C++ URDF parser under Pinocchio), e.g.
#: ``Error:   Joint [j] is of type REVOLUTE but it does not specify limits``.
_URDFDOM_LINE = re.compile(r"^\s*(?:Error|Warning):\s*(\S.*)$", re.MULTILINE)


@contextmanager
def _stderr_captured(into: list[str]) -> Iterator[None]:
    """File descriptor 2 redirected to a temporary file for the block, then restored.

    urdfdom prints its diagnostics of a URDF that does not parse on the process's
    stderr, several lines with its source locations, before Pinocchio raises; the
    command line's rule is one line per error. After the block (also when it
    raises), ``into`` holds the text written to fd 2 meanwhile. A lock keeps two
    threads from redirecting at once; output of another thread during the block
    lands in the file too, so the block should be one library call. Where fd 2
    cannot be redirected (closed, or no temporary file), nothing is and ``into``
    stays empty.
    """
    with _STDERR_LOCK, ExitStack() as stack:
        try:
            sink = stack.enter_context(tempfile.TemporaryFile())
            if sys.stderr is not None:  # None when Python started without fd 2
                sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError):  # no temporary file, fd 2 closed, sys.stderr closed
            yield
            return
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            into.append(sink.read().decode(errors="replace"))


def _parse_failure(exc: Exception, diagnostics: list[str]) -> str:
    """One line on why a URDF did not parse: urdfdom's first diagnostic, else Pinocchio's text."""
    found = _URDFDOM_LINE.search("".join(diagnostics))
    if found:
        return " ".join(found.group(1).split())
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def builtin_robots() -> list[str]:
    """Names of the robots shipped with the toolkit (loadable by :func:`resolve_urdf`)."""
    return sorted(p.stem for p in BUILTIN_ROBOTS.glob("*.urdf"))


@dataclass(frozen=True)
class _JointSlot:
    """Where one joint coordinate θ_i lives in Pinocchio's q and v."""

    name: str
    idx_q: int
    idx_v: int
    continuous: bool  # nq = 2 (cos, sin) for an unbounded revolute joint


class SpaceRobot:
    """A multi-arm robot on a free-floating base.

    Build it with :meth:`from_urdf`. All methods take joint coordinates θ [rad or
    m] in :attr:`joint_names` order.

    Attributes:
        model: Pinocchio model with a free-flyer root.
        data: Pinocchio data, reused by every call (not thread-safe: one robot
            per thread or process).
        urdf_path: Path of the URDF the model was built from.
        joint_names: Names of the n joints, in θ order.
        planar: Whether only the base rotation about :attr:`plane_normal` is
            constrained (all revolute axes parallel).
        plane_normal: Unit axis of a planar robot in the world frame, else None.
        total_mass: Mass of the whole system [kg].
    """

    def __init__(self, model: pin.Model, urdf_path: Path, planar: bool | None = None):
        self.model = model
        self.data = model.createData()
        self.urdf_path = Path(urdf_path)
        self._slots = self._joint_slots(model, self.urdf_path.name)
        self.joint_names = [s.name for s in self._slots]
        self.n = len(self._slots)
        self.total_mass = float(sum(inertia.mass for inertia in model.inertias))
        self._idx_v = np.array([s.idx_v for s in self._slots])
        self._simple_q = not any(s.continuous for s in self._slots)
        self._idx_q = np.array([s.idx_q for s in self._slots])
        self._q_template = pin.neutral(model)
        self._q_template[:7] = [0, 0, 0, 0, 0, 0, 1]
        self.lower = np.array(
            [self._limit(s, model.lowerPositionLimit, -np.inf) for s in self._slots]
        )
        self.upper = np.array(
            [self._limit(s, model.upperPositionLimit, np.inf) for s in self._slots]
        )
        self.velocity_limit = np.array(
            [float(model.velocityLimit[s.idx_v]) for s in self._slots], dtype=float
        )
        self.velocity_limit[~np.isfinite(self.velocity_limit) | (self.velocity_limit <= 0)] = np.inf
        self.effort_limit = np.array([float(model.effortLimit[s.idx_v]) for s in self._slots])
        self.plane_normal = self._detect_plane_normal()
        if planar is None:
            planar = self.plane_normal is not None and self._out_of_plane_rows_vanish()
        elif planar and self.plane_normal is None:
            raise RobotError(
                self.urdf_path.name,
                "planar=True but the revolute joint axes are not all parallel; drop the planar "
                "override",
            )
        self.planar = bool(planar)
        if not self.planar:
            self.plane_normal = None
        self.n_constraints = 1 if self.planar else 3
        self._check_null_space()

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_urdf(cls, path: str | Path, planar: bool | None = None) -> SpaceRobot:
        """Load any URDF onto a Pinocchio free-flyer root.

        Args:
            path: URDF file, or a built-in robot name (see :func:`resolve_urdf`).
            planar: Force (True) or forbid (False) the planar model; None detects
                it: all revolute axes parallel and no out-of-plane coupling.

        Returns:
            The robot.

        Raises:
            RobotError: The URDF is missing, does not parse, has no movable joint,
                or has a joint type the toolkit does not support.
            NoNullSpace: No joint velocity leaves the base attitude unchanged.
        """
        urdf = resolve_urdf(path)
        diagnostics: list[str] = []
        try:
            with _stderr_captured(diagnostics):
                model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        except Exception as exc:  # Pinocchio raises RuntimeError / ValueError
            why = _parse_failure(exc, diagnostics)
            raise RobotError(urdf, f"does not parse: {why}; fix the file or give another") from exc
        return cls(model, urdf, planar=planar)

    @staticmethod
    def _joint_slots(model: pin.Model, urdf: str) -> list[_JointSlot]:
        slots = []
        for jid in range(2, model.njoints):  # 0: universe, 1: free flyer
            joint = model.joints[jid]
            name = model.names[jid]
            if joint.nv != 1:
                raise RobotError(
                    urdf,
                    f"joint {name!r} has {joint.nv} degrees of freedom ({joint.shortname()}); "
                    f"only revolute, continuous and prismatic joints are supported",
                )
            slots.append(_JointSlot(name, joint.idx_q, joint.idx_v, continuous=joint.nq == 2))
        if not slots:
            raise RobotError(urdf, "has no movable joint: nothing can move reactionlessly")
        return slots

    @staticmethod
    def _limit(slot: _JointSlot, limits: np.ndarray, default: float) -> float:
        if slot.continuous:
            return default
        value = float(limits[slot.idx_q])
        return value if np.isfinite(value) and abs(value) < 1e300 else default

    def _detect_plane_normal(self) -> np.ndarray | None:
        """Common axis of all revolute joints (world frame, neutral pose), if any."""
        q = self.configuration(np.zeros(self.n))
        pin.forwardKinematics(self.model, self.data, q)
        revolute, prismatic = [], []
        for slot in self._slots:
            jid = self.model.getJointId(slot.name)
            S = np.asarray(self.data.joints[jid].S).reshape(6, -1)[:, 0]
            rot = self.data.oMi[jid].rotation
            if np.linalg.norm(S[3:]) > 1e-12:
                revolute.append(rot @ S[3:] / np.linalg.norm(S[3:]))
            else:
                prismatic.append(rot @ S[:3] / np.linalg.norm(S[:3]))
        if not revolute:
            return None
        axis = revolute[0]
        if any(np.linalg.norm(np.cross(axis, a)) > 1e-9 for a in revolute):
            return None
        if any(abs(axis @ p) > 1e-9 for p in prismatic):
            return None
        return axis

    def _out_of_plane_rows_vanish(self) -> bool:
        rng = np.random.default_rng(0)
        normal = self.plane_normal
        basis = np.linalg.svd(normal[None, :])[2][1:]  # two in-plane axes
        for _ in range(3):
            theta = self._random_inside_limits(rng)
            R = self._reaction_rows(theta)
            scale = max(np.abs(R).max(), 1e-300)
            if np.abs(basis @ R).max() > _PLANAR_ROW_TOL * scale:
                return False
        return True

    def _random_inside_limits(self, rng: np.random.Generator) -> np.ndarray:
        lo = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, np.pi)
        return rng.uniform(lo, hi)

    def _check_null_space(self) -> None:
        theta = self._random_inside_limits(np.random.default_rng(1))
        rank = np.linalg.matrix_rank(self.reaction_matrix(theta))
        if self.n - rank <= 0:
            raise NoNullSpace(self.n, rank, self.joint_names)

    # ----------------------------------------------------------- configuration
    def configuration(
        self, theta: np.ndarray, base_position: np.ndarray | None = None
    ) -> np.ndarray:
        """Pinocchio configuration ``[x y z qx qy qz qw, joints]`` for joint coordinates.

        Args:
            theta: Joint coordinates (n,) [rad or m].
            base_position: Base position (3,) [m, world]; the origin if None. The
                base attitude is the identity.

        Returns:
            q of size ``model.nq``.
        """
        q = self._q_template.copy()
        if base_position is not None:
            q[:3] = base_position
        if self._simple_q:
            q[self._idx_q] = theta
        else:
            for slot, value in zip(self._slots, theta, strict=True):
                if slot.continuous:
                    q[slot.idx_q : slot.idx_q + 2] = np.cos(value), np.sin(value)
                else:
                    q[slot.idx_q] = value
        return q

    def joint_coordinates(self, q: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`configuration`: joint coordinates θ from a Pinocchio q."""
        theta = np.empty(self.n)
        for i, slot in enumerate(self._slots):
            if slot.continuous:
                theta[i] = np.arctan2(q[slot.idx_q + 1], q[slot.idx_q])
            else:
                theta[i] = q[slot.idx_q]
        return theta

    def velocity(self, theta_dot: np.ndarray, base_linear: np.ndarray) -> np.ndarray:
        """Pinocchio velocity ``[v_base (local), ω_base = 0, θ̇]`` of size ``model.nv``."""
        v = np.zeros(self.model.nv)
        v[:3] = base_linear
        v[self._idx_v] = theta_dot
        return v

    def check_joint_limits(self, theta: np.ndarray, what: str) -> None:
        """Raise :class:`~reactionless_pin.errors.LimitViolation` if θ leaves the limits."""
        from .errors import LimitViolation

        bad = np.flatnonzero((theta < self.lower - 1e-12) | (theta > self.upper + 1e-12))
        if bad.size:
            i = int(bad[0])
            raise LimitViolation(
                what,
                "position",
                self.joint_names[i],
                theta[i],
                self.lower[i],
                self.upper[i],
                "move it inside",
            )

    # ---------------------------------------------------------------- momentum
    def _centroidal_blocks(self, theta: np.ndarray):
        Ag = pin.computeCentroidalMap(self.model, self.data, self.configuration(theta))
        A_lv = Ag[:3, :3]
        A_lt = Ag[:3, self._idx_v]
        A_av = Ag[3:, :3]
        A_at = Ag[3:, self._idx_v]
        return A_lv, A_lt, A_av, A_at

    def _reaction_rows(self, theta: np.ndarray) -> np.ndarray:
        A_lv, A_lt, A_av, A_at = self._centroidal_blocks(theta)
        return A_at - A_av @ np.linalg.solve(A_lv, A_lt)

    def reaction_matrix(self, theta: np.ndarray) -> np.ndarray:
        """Modified coupling inertia R(θ) of paper eq. (2) [kg m²].

        With the base angular velocity zero and the linear momentum zero, the
        base linear velocity is ``v0 = -A_lv⁻¹ A_lθ θ̇`` and the angular momentum
        about the COM is ``R θ̇`` with ``R = A_aθ - A_av A_lv⁻¹ A_lθ`` (the Schur
        complement of the linear block of the centroidal map). Reactionless ⇔
        ``R θ̇ = 0``.

        Args:
            theta: Joint coordinates (n,).

        Returns:
            R of shape (3, n), or (1, n) for a planar robot (the row about the
            plane normal).
        """
        R = self._reaction_rows(theta)
        if self.planar:
            return (self.plane_normal @ R)[None, :]
        return R

    def null_space_basis(self, theta: np.ndarray) -> np.ndarray:
        """Orthonormal basis N (n, n - rank R) of the reactionless velocities at θ.

        From the SVD of the reaction matrix (eq. 3), keeping singular values
        above ``1e-15 σ_max`` as numpy's pseudo-inverse does. ``R N`` vanishes to
        round-off of R (``~eps |R|``) even where R nearly loses rank, unlike
        ``I - R⁺R``, whose error grows with cond(R).
        """
        R = self.reaction_matrix(theta)
        _, s, vt = np.linalg.svd(R)
        rank = int(np.sum(s > _RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
        return vt[rank:].T.copy()

    def null_space_projector(self, theta: np.ndarray) -> np.ndarray:
        """Orthogonal projector ``P = N Nᵀ = I - R⁺R`` onto reactionless velocities (n, n).

        P depends smoothly on θ away from rank changes of R (no basis whose sign
        or order can flip).
        """
        N = self.null_space_basis(theta)
        return N @ N.T

    def project(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """Nearest reactionless velocity ``P(θ) θ̇`` (least-norm correction)."""
        R = self.reaction_matrix(theta)
        gram = R @ R.T
        # Where R loses rank (e.g. a spatial robot whose arms line up) R Rᵀ is
        # singular: fall back to the pseudo-inverse, the same projector.
        if np.linalg.cond(gram) < 1e12:
            return theta_dot - R.T @ np.linalg.solve(gram, R @ theta_dot)
        N = self.null_space_basis(theta)
        return N @ (N.T @ theta_dot)

    def reaction_matrices(self, theta: np.ndarray) -> np.ndarray:
        """:meth:`reaction_matrix` at every knot θ (K, n): R (K, m, n) [kg m²]."""
        theta = np.asarray(theta, dtype=float)
        m = 1 if self.planar else 3
        R = np.empty((len(theta), m, self.n))
        for k, th in enumerate(theta):
            R[k] = self.reaction_matrix(th)
        return R

    def project_motion(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """:meth:`project` at every knot: the nearest reactionless velocities (K, n) [rad/s]
        at knots θ (K, n) [rad], θ̇ (K, n) [rad/s], with the same arithmetic as
        :meth:`project` knot by knot, batched."""
        theta_dot = np.asarray(theta_dot, dtype=float)
        R = self.reaction_matrices(theta)
        Rt = R.transpose(0, 2, 1)
        gram = R @ Rt
        singular = np.linalg.cond(gram) >= 1e12
        gram[singular] = np.eye(gram.shape[1])  # solved knot by knot below
        out = theta_dot - (Rt @ np.linalg.solve(gram, R @ theta_dot[..., None]))[..., 0]
        for k in np.flatnonzero(singular):
            out[k] = self.project(theta[k], theta_dot[k])
        return out

    def reactionless_residual(self, theta: np.ndarray, w: np.ndarray) -> float:
        """How far a motion's knot velocities are from reactionless, relative to their size.

        ``max_k |R(θ_k) w_k|_∞ / (‖R(θ_k)‖₂ max_k ‖w_k‖₂)`` (paper eq. 2), Pinocchio's R;
        a motion at rest throughout gives 0.

        Args:
            theta: Knot positions (K, n) [rad].
            w: Knot velocities (K, n) [rad/s].

        Returns:
            The residual (dimensionless).
        """
        w = np.asarray(w, dtype=float)
        wmax = max(float(np.max(np.linalg.norm(w, axis=1))), 1e-300)
        R = self.reaction_matrices(theta)
        reaction = np.abs(R @ w[..., None])[..., 0].max(axis=1)
        return float(np.max(reaction / (np.linalg.norm(R, 2, axis=(1, 2)) * wmax), initial=0.0))

    def null_space_dimension(self, theta: np.ndarray | None = None) -> int:
        """Dimension of the reactionless null space at θ (neutral if None)."""
        theta = np.zeros(self.n) if theta is None else theta
        return self.n - int(np.linalg.matrix_rank(self.reaction_matrix(theta)))

    def base_linear_velocity(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """Base linear velocity [m/s, world] implied by θ̇ with zero linear momentum."""
        A_lv, A_lt, _, _ = self._centroidal_blocks(theta)
        return -np.linalg.solve(A_lv, A_lt @ theta_dot)

    # ---------------------------------------------------------------- kinematics
    def com_offset(self, theta: np.ndarray) -> np.ndarray:
        """System COM relative to the base origin [m, world axes]."""
        return pin.centerOfMass(self.model, self.data, self.configuration(theta)).copy()

    def base_position(self, theta: np.ndarray, com: np.ndarray) -> np.ndarray:
        """Base position [m, world] that puts the system COM at ``com`` (eq. 4)."""
        return np.asarray(com, dtype=float) - self.com_offset(theta)

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name``.

        Raises:
            FrameNotFound: With the list of frames of the model.
        """
        if self.model.existFrame(name, pin.BODY):
            # A link and a fixed joint may share a name: the link is meant.
            return self.model.getFrameId(name, pin.BODY)
        if not self.model.existFrame(name):
            raise FrameNotFound(name, [f.name for f in self.model.frames][1:])
        return self.model.getFrameId(name)

    def frame_positions(
        self, theta: np.ndarray, frames: Sequence[str], com: np.ndarray | None = None
    ) -> np.ndarray:
        """World positions (k, 3) [m] of frames with the system COM at ``com``.

        With ``com`` None the base is at the origin instead.
        """
        ids = [self.frame_id(f) for f in frames]
        base = None if com is None else self.base_position(theta, com)
        q = self.configuration(theta, base)
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array([self.data.oMf[i].translation for i in ids])

    def frame_rotations(self, theta: np.ndarray, frames: Sequence[str]) -> np.ndarray:
        """World orientations (k, 3, 3) of frames (the base attitude is the identity)."""
        ids = [self.frame_id(f) for f in frames]
        pin.framesForwardKinematics(self.model, self.data, self.configuration(theta))
        return np.array([self.data.oMf[i].rotation for i in ids])

    def _frame_jacobians(self, theta: np.ndarray, frames: Sequence[str]) -> list[np.ndarray]:
        q = self.configuration(theta)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return [
            pin.getFrameJacobian(self.model, self.data, self.frame_id(f), pin.LOCAL_WORLD_ALIGNED)
            for f in frames
        ]

    def _base_map(self, theta: np.ndarray) -> np.ndarray:
        """(3, n) map θ̇ → base linear velocity with zero linear momentum."""
        A_lv, A_lt, _, _ = self._centroidal_blocks(theta)
        return -np.linalg.solve(A_lv, A_lt)

    def reactionless_jacobian(self, theta: np.ndarray, frame: str) -> np.ndarray:
        """Linear velocity Jacobian (3, n) [m/s per joint unit] of a frame, world axes.

        The base translates with the velocity implied by zero linear momentum and
        does not rotate (ω0 = 0): ``J = J_θ + J_v0 (-A_lv⁻¹ A_lθ)``. For
        reactionless θ̇ this is the paper's generalized Jacobian (eq. 3).
        """
        return self.reactionless_jacobians(theta, [frame])[0]

    def reactionless_jacobians(self, theta: np.ndarray, frames: Sequence[str]) -> list[np.ndarray]:
        """:meth:`reactionless_jacobian` for several frames at once."""
        base_map = self._base_map(theta)
        out = []
        for J in self._frame_jacobians(theta, frames):
            out.append(J[:3, self._idx_v] + J[:3, :3] @ base_map)
        return out

    def angular_jacobians(self, theta: np.ndarray, frames: Sequence[str]) -> list[np.ndarray]:
        """Angular velocity Jacobians (3, n) of frames, world axes, base not rotating."""
        return [J[3:, self._idx_v] for J in self._frame_jacobians(theta, frames)]

    def point_jacobian(
        self, theta: np.ndarray, com: np.ndarray, frame: int, point: np.ndarray
    ) -> np.ndarray:
        """Jacobian (3, n) of the world velocity of a point fixed to a frame [m/s per joint unit].

        The base translates with the velocity of zero linear momentum (the COM stays at
        ``com``) and does not rotate, as along a reactionless motion (eq. 2-3).

        Args:
            theta: Joint coordinates (n,).
            com: System COM [m, world].
            frame: Pinocchio frame index the point moves with.
            point: The point's world position (3,) [m] at this state.
        """
        q = self.configuration(theta, self.base_position(theta, com))
        J = pin.computeFrameJacobian(self.model, self.data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        r = np.asarray(point, dtype=float) - self.data.oMf[frame].translation
        J_point = J[:3] - pin.skew(r) @ J[3:]
        return J_point[:, self._idx_v] + J_point[:, :3] @ self._base_map(theta)

    def com_jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Jacobian (3, n) of the COM offset from the base origin, base fixed."""
        return pin.jacobianCenterOfMass(self.model, self.data, self.configuration(theta))[
            :, self._idx_v
        ].copy()

    def task_rows(self) -> np.ndarray:
        """Axes (d, 3) of end-effector velocity a robot can produce: the plane for planar."""
        if self.planar:
            return np.linalg.svd(self.plane_normal[None, :])[2][1:]
        return np.eye(3)

    def __repr__(self) -> str:
        kind = "planar" if self.planar else "spatial"
        return f"SpaceRobot({self.urdf_path.name!r}, n={self.n}, {kind})"
