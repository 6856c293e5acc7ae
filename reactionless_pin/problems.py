"""Generated planning problems: random space robots, each with a witness of feasibility.

A *problem* is a random robot (a box bus with one, two or three serial arms of
revolute joints, planar or spatial), a scenario in the DESIGN.md contract that
names it by a relative path, and a *witness*: a trajectory (DESIGN.md ``.npz``
contract) that proves the problem feasible. The witness is built, not searched
for:

1. A random collision-free start θ0 inside the joint limits.
2. A random smooth joint velocity ``u(τ)`` (a few low Fourier modes per joint)
   times a ramp ``s(τ)`` (quintic smoothstep: ``s(0) = s'(0) = s''(0) = 0``),
   projected onto the reactionless null space at every instant,
   ``dθ/dτ = P(θ) u(τ) s(τ)`` with ``P = I - R⁺R`` (paper eq. 2: ``R θ̇ = 0``),
   integrated by RK4 until the joints have moved a random distance (max-norm).
3. One uniform time scaling ``t = c τ`` so that the witness uses at most
   ``usage`` of the velocity, acceleration and jerk limits (``R θ̇ = 0`` is
   homogeneous in θ̇, so any retiming stays reactionless); samples every 0.01 s.
   The capture state is the last sample: ``θ(T)`` and the (moving,
   reactionless) ``θ̇(T)``.
4. Obstacle variants add a sphere centred inside one link of the robot at a
   configuration on the straight joint-space segment from start to capture, and
   small enough to stay clear of the robot (by more than the margin) at every
   witness sample: the straight path is blocked, the witness is not.

The system starts at rest with its COM at the start value (eq. 4): the base
translates, never rotates. Every candidate is written to a folder and verified
from the files (:func:`verify_problem`): the base twist is recomputed from the
CRBA base block (:meth:`~reactionless_pin.trajectory.Trajectory.check`), limits
by finite differences, clearance with python-fcl, torques against the URDF
effort limits. A candidate that fails is discarded and redrawn from the same
seeded stream, so a seed always gives the same problem, byte for byte.

Joint vectors (scenario and witness) follow the robot's joint order
(:attr:`SpaceRobot.joint_names`), which differs from the file's order: arm
prefixes are listed in the URDF in an order that does not sort.
"""

from __future__ import annotations

import itertools
import json
import math
import tempfile
import zipfile
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import __version__
from .collision import CollisionModel
from .dynamics import joint_torques
from .errors import InputError, ReactionlessError, SolverError
from .files import atomic_write
from .limits import Limits
from .obstacles import ObstacleSpec
from .pipeline import prepare
from .robot import SpaceRobot
from .scenario import collision_model, load_scenario
from .trajectory import CheckReport, Trajectory

#: Sample spacing of a witness [s] (the trajectory contract's largest spacing).
SPACING = 0.01
#: Largest base angular rate [rad/s] a witness may show at its samples (DESIGN.md).
BASE_RATE_TOL = 1e-12
#: Largest capture error [rad, rad/s] between the witness's last sample and the
#: scenario (both written with full precision: 0 in practice).
CAPTURE_TOL = 1e-12
#: File names inside a problem folder.
URDF_FILE, SCENARIO_FILE, WITNESS_FILE, INDEX_FILE = (
    "robot.urdf",
    "scenario.toml",
    "witness.npz",
    "suite.json",
)

#: Name pools. Arm prefixes are never a prefix of one another, so joint names
#: sort like their arm prefixes.
# fmt: off
_ARM_PREFIXES = (
    "port", "starboard", "fore", "aft", "dorsal", "ventral", "kilo", "zulu", "mike",
    "oscar", "tango", "echo", "left", "right", "upper", "lower", "grappler", "servicer",
    "Manip", "Boom", "ra", "xb",
)
# fmt: on
_BUS_NAMES = ("bus", "hub", "body", "chassis", "spacecraft", "platform")
_JOINT_WORDS = ("j", "joint", "q", "axis", "rev", "hinge")
_LINK_WORDS = ("link", "seg", "l", "limb", "part")
_TIP_WORDS = ("tool", "ee", "gripper", "tip", "hand", "effector")

#: Outward normals of the bus faces arms are mounted on (planar: the four side faces).
_FACES = ((1, 1.0), (1, -1.0), (0, 1.0), (0, -1.0), (2, 1.0), (2, -1.0))  # (axis, sign)
#: Horizon [unit τ] within which the pilot integration must reach its displacement.
_PILOT_HORIZON = 4.0
#: RK4 step of the pilot integration [unit τ].
_PILOT_STEP = 0.01
#: Step [unit τ] of the central difference along the flow that gives θ̈: its
#: truncation error (~ε² |θ⃛|) and round-off (~1e-16/ε) are both ~1e-10 rad/s².
_FLOW_EPS = 1e-5
#: Distance [rad] the witness keeps from the joint position limits.
_LIMIT_BUFFER = 0.02
#: Gap [in link widths] between a link's collision box and each of its joints.
_BOX_GAP = 0.75


class GeneratorError(InputError):
    """Generator settings out of range.

    Attributes:
        setting: Name of the :class:`GeneratorSettings` field.
        value: The value given.
        allowed: What is allowed.
    """

    def __init__(self, setting: str, value, allowed: str):
        self.setting = setting
        self.value = value
        self.allowed = allowed
        super().__init__(f"generator setting {setting} = {value!r} is invalid; allowed: {allowed}")


class GenerationFailed(SolverError):
    """No candidate passed verification within the attempt budget.

    Attributes:
        seed: The problem seed.
        family: The family asked for.
        attempts: Candidates drawn.
        reasons: Why they were discarded, with counts.
    """

    def __init__(self, seed: int, family: Family, attempts: int, reasons: Counter):
        self.seed = seed
        self.family = family
        self.attempts = attempts
        self.reasons = dict(reasons)
        why = "; ".join(f"{n}x {r}" for r, n in reasons.most_common(3))
        super().__init__(
            f"no feasible {family.tag} problem for seed {seed} after {attempts} attempts ({why}); "
            f"raise GeneratorSettings.attempts or widen the joint ranges"
        )


@dataclass(frozen=True)
class Family:
    """The kind of robot and task: number of arms, planar or spatial, obstacle or not."""

    arms: int
    planar: bool
    obstacle: bool

    def __post_init__(self):
        if isinstance(self.arms, bool) or not isinstance(self.arms, int) or not 1 <= self.arms <= 4:
            raise InputError(
                f"a family has 1 to 4 arms (each on its own side of the bus), got {self.arms!r}"
            )

    @property
    def tag(self) -> str:
        """Short name, e.g. ``"spatial-2arm-sphere"``."""
        kind = "planar" if self.planar else "spatial"
        return f"{kind}-{self.arms}arm{'-sphere' if self.obstacle else ''}"


@dataclass(frozen=True)
class GeneratorSettings:
    """What :func:`generate_problem` draws from. Ranges are inclusive ``(low, high)``.

    Attributes:
        arms: Number of arms (1 to 4: each on its own side face of the bus).
        planar_joints: Total joints of a planar robot (more than its 1 constraint).
        spatial_joints: Total joints of a spatial robot (more than its 3 constraints).
        joints_per_arm: Joints of one arm.
        spatial_fraction: Share of spatial robots (a suite interleaves them evenly).
        obstacle_fraction: Share of problems with a sphere on the straight path.
        margin: Collision margin of the scenario [m].
        clearance: Extra clearance [m] the witness keeps beyond the margin while it
            is drawn (the written problem is verified at the margin itself).
        usage: Largest share of the velocity, acceleration and jerk limits the
            witness uses.
        acceleration: Joint acceleration limit of a problem [rad/s²].
        jerk: Joint jerk limit of a problem [rad/s³].
        velocity: URDF velocity limit of a joint [rad/s].
        position: Half-range of a joint's URDF position limits [rad].
        displacement: Max-norm distance from start to capture [rad].
        sphere_radius: Radius of the obstacle sphere [m].
        effort_factor: URDF effort limit over the witness's peak torque.
        effort_floor: Least effort limit of a joint, as a share of the robot's
            largest peak torque (a joint the witness hardly loads is not made
            arbitrarily weak).
        max_duration: Longest witness [s]; a motion that needs longer is redrawn.
        attempts: Candidates drawn before :class:`GenerationFailed`.
        witness_tries: Witnesses drawn per robot and start.
    """

    arms: tuple[int, int] = (1, 3)
    planar_joints: tuple[int, int] = (3, 9)
    spatial_joints: tuple[int, int] = (6, 14)
    joints_per_arm: tuple[int, int] = (2, 7)
    spatial_fraction: float = 0.5
    obstacle_fraction: float = 0.3
    margin: float = 0.02
    clearance: float = 0.01
    usage: float = 0.6
    acceleration: tuple[float, float] = (0.5, 2.0)
    jerk: tuple[float, float] = (5.0, 20.0)
    velocity: tuple[float, float] = (0.8, 2.0)
    position: tuple[float, float] = (2.0, 3.0)
    displacement: tuple[float, float] = (0.5, 2.0)
    sphere_radius: tuple[float, float] = (0.05, 0.2)
    effort_factor: float = 2.0
    effort_floor: float = 0.2
    max_duration: float = 20.0
    attempts: int = 40
    witness_tries: int = 6

    def __post_init__(self):
        _check_range(self, "arms", 1, 4, integer=True)
        _check_range(self, "planar_joints", 2, 40, integer=True)
        _check_range(self, "spatial_joints", 4, 40, integer=True)
        _check_range(self, "joints_per_arm", 1, 20, integer=True)
        for name in ("acceleration", "jerk", "velocity", "displacement", "sphere_radius"):
            _check_range(self, name, 0.0, math.inf, open_low=True)
        _check_range(self, "position", 0.0, math.pi, open_low=True)
        for name in ("spatial_fraction", "obstacle_fraction", "effort_floor"):
            _check_number(self, name, lambda x: 0 <= x <= 1, "a number in [0, 1]")
        _check_number(self, "usage", lambda x: 0 < x <= 1, "a number in (0, 1]")
        _check_number(self, "margin", lambda x: x >= 0, "a number >= 0 [m]")
        _check_number(self, "clearance", lambda x: x >= 0, "a number >= 0 [m]")
        _check_number(self, "effort_factor", lambda x: x >= 1, "a number >= 1")
        _check_number(self, "max_duration", lambda x: x > 0, "a number > 0 [s]")
        for name in ("attempts", "witness_tries"):
            _check_number(self, name, lambda x: x >= 1, "an integer >= 1", integer=True)


def _check_number(settings, name: str, ok, allowed: str, integer: bool = False) -> None:
    """Raise :class:`GeneratorError` unless the setting is a (finite) number and ``ok(value)``."""
    value = getattr(settings, name)
    kind = int if integer else int | float
    if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value):
        raise GeneratorError(name, value, allowed)
    if not ok(value):
        raise GeneratorError(name, value, allowed)


def _check_range(settings, name, low, high, integer=False, open_low=False) -> None:
    value = getattr(settings, name)
    kind = "integers" if integer else "numbers"
    lo_text = f"> {low}" if open_low else f">= {low}"
    allowed = f"a pair (low, high) of {kind}, low <= high, {lo_text} and <= {high}"
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise GeneratorError(name, value, allowed) from None
    kind = int if integer else int | float
    numbers = all(isinstance(v, kind) and not isinstance(v, bool) for v in (lo, hi))
    above = lo > low if open_low else lo >= low
    if not (numbers and above and lo <= hi <= high):
        raise GeneratorError(name, value, allowed)


# --------------------------------------------------------------------- families
def draw_family(rng: np.random.Generator, settings: GeneratorSettings) -> Family:
    """A random family: arms uniform in range, spatial and obstacle by their fractions."""
    arms = int(rng.integers(settings.arms[0], settings.arms[1] + 1))
    planar = bool(rng.random() >= settings.spatial_fraction)
    return Family(arms, planar, bool(rng.random() < settings.obstacle_fraction))


def family_plan(count: int, settings: GeneratorSettings | None = None) -> list[Family]:
    """The families of a suite, composed deterministically (no randomness).

    Problem i has ``arms[0] + i mod (number of arm counts)`` arms. The spatial
    robots are spread evenly over the rounds of arm counts (all arm counts of a
    round share planar or spatial, so every combination occurs), the obstacles
    over the problems; the share of each is rounded, and the first round is
    spatial when ``spatial_fraction >= 0.5``. With the defaults a 50-problem
    suite has 17/17/16 one-, two- and three-arm robots, 26 spatial ones and 15
    with an obstacle.

    Args:
        count: Number of problems (>= 1).
        settings: Arms range and fractions; the defaults if None.

    Raises:
        InputError: ``count`` < 1.
    """
    settings = settings or GeneratorSettings()
    if count < 1:
        raise InputError(f"a suite needs count >= 1 problems, got {count}")
    arm_counts = list(range(settings.arms[0], settings.arms[1] + 1))
    spatial = Fraction(settings.spatial_fraction).limit_denominator(1000)
    obstacle = Fraction(settings.obstacle_fraction).limit_denominator(1000)

    def spread(k: int, share: Fraction) -> bool:
        """Whether item k is picked: round(K share) of the first K items are, for every K."""
        half = Fraction(1, 2)
        return math.floor((k + 1) * share + half) > math.floor(k * share + half)

    return [
        Family(
            arms=arm_counts[i % len(arm_counts)],
            planar=not spread(i // len(arm_counts), spatial),
            obstacle=spread(i, obstacle),
        )
        for i in range(count)
    ]


def problem_seed(seed: int, index: int) -> int:
    """Seed of problem ``index`` of the suite with seed ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


# ------------------------------------------------------------------------ robot
@dataclass(frozen=True)
class LinkDesign:
    """One revolute joint and the link it moves (a box along the link's x axis).

    Attributes:
        joint: Joint name.
        link: Link name.
        axis: Joint axis in the link frame, ``"x"``, ``"y"`` or ``"z"``.
        length: Distance to the next joint [m].
        width: Cross-section of the box [m].
        mass: Link mass [kg].
        lower: Lower position limit [rad].
        upper: Upper position limit [rad].
        velocity: Velocity limit [rad/s].
    """

    joint: str
    link: str
    axis: str
    length: float
    width: float
    mass: float
    lower: float
    upper: float
    velocity: float

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Collision box: centre in the link frame and full extents [m].

        The box stops ``_BOX_GAP`` widths short of both joints, so adjacent links
        never touch.
        """
        gap = _BOX_GAP * self.width
        size = np.array([self.length - 2 * gap, self.width, self.width])
        return np.array([self.length / 2, 0.0, 0.0]), size


@dataclass(frozen=True)
class ArmDesign:
    """A serial arm: mount pose on the bus, links in order, tip frame name."""

    prefix: str
    mount_xyz: tuple[float, float, float]
    mount_rpy: tuple[float, float, float]
    links: tuple[LinkDesign, ...]
    tip: str


@dataclass(frozen=True)
class RobotDesign:
    """A random robot: bus box and arms, in URDF file order."""

    name: str
    bus: str
    bus_size: tuple[float, float, float]
    bus_mass: float
    arms: tuple[ArmDesign, ...]
    planar: bool

    def urdf(self, effort: Mapping[str, float]) -> str:
        """URDF text; ``effort`` gives each joint's effort limit [N m].

        Every number is written with full precision (``repr``).
        """
        parts = [
            f'<?xml version="1.0"?>\n<robot name="{self.name}">',
            _urdf_link(self.bus, self.bus_mass, np.zeros(3), np.array(self.bus_size)),
        ]
        for arm in self.arms:
            parent = self.bus
            for k, link in enumerate(arm.links):
                if k == 0:
                    origin = f'<origin xyz="{_v(arm.mount_xyz)}" rpy="{_v(arm.mount_rpy)}"/>'
                else:
                    origin = f'<origin xyz="{_f(arm.links[k - 1].length)} 0 0"/>'
                axis = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[link.axis]
                parts.append(
                    f'<joint name="{link.joint}" type="revolute"><parent link="{parent}"/>'
                    f'<child link="{link.link}"/>{origin}<axis xyz="{axis}"/>'
                    f'<limit lower="{_f(link.lower)}" upper="{_f(link.upper)}" '
                    f'velocity="{_f(link.velocity)}" effort="{_f(effort[link.joint])}"/></joint>'
                )
                centre, size = link.box
                parts.append(_urdf_link(link.link, link.mass, centre, size, link.length))
                parent = link.link
            parts.append(
                f'<joint name="{arm.tip}_mount" type="fixed"><parent link="{parent}"/>'
                f'<child link="{arm.tip}"/><origin xyz="{_f(arm.links[-1].length)} 0 0"/>'
                f'</joint>\n<link name="{arm.tip}"/>'
            )
        parts.append("</robot>\n")
        return "\n".join(parts)

    @property
    def joint_names(self) -> list[str]:
        """Joint names in the file's order (not the robot's)."""
        return [link.joint for arm in self.arms for link in arm.links]

    def boxes(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Every collision box: (link name, centre in the link frame, full extents) [m]."""
        out = [(self.bus, np.zeros(3), np.array(self.bus_size))]
        for arm in self.arms:
            out += [(link.link, *link.box) for link in arm.links]
        return out


def _f(x: float) -> str:
    return repr(float(x))


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def _urdf_link(name, mass, centre, size, length=None) -> str:
    """A link with a uniform box inertia and a box collision element.

    The inertia is that of the box ``length x w x w`` centred at ``length/2``
    (the whole link) when ``length`` is given, else of the collision box itself.
    """
    inertia_size = size if length is None else np.array([length, size[1], size[2]])
    com = centre if length is None else np.array([length / 2, 0.0, 0.0])
    x, y, z = inertia_size
    moments = mass * np.array([y * y + z * z, x * x + z * z, x * x + y * y]) / 12
    return (
        f'<link name="{name}"><inertial><origin xyz="{_v(com)}"/><mass value="{_f(mass)}"/>'
        f'<inertia ixx="{_f(moments[0])}" ixy="0" ixz="0" iyy="{_f(moments[1])}" iyz="0" '
        f'izz="{_f(moments[2])}"/></inertial><collision><origin xyz="{_v(centre)}"/>'
        f'<geometry><box size="{_v(size)}"/></geometry></collision></link>'
    )


def draw_design(
    rng: np.random.Generator, family: Family, settings: GeneratorSettings, name: str
) -> RobotDesign:
    """A random robot of a family: bus, joint counts, mounts, axes, links and names.

    Arms sit on distinct bus faces (planar: the four side faces, mounts in the
    plane z = 0 so that no out-of-plane momentum arises). The arm prefixes are
    listed in an order that does not sort when there are several arms, so the
    robot's joint order (Pinocchio sorts sibling subtrees by name) differs from
    the file's.
    """
    bus_size = tuple(float(round(v, 3)) for v in rng.uniform(0.8, 1.6, 3))
    counts = _joint_counts(rng, family, settings)
    prefixes = [str(p) for p in rng.choice(_ARM_PREFIXES, family.arms, replace=False)]
    if family.arms > 1 and prefixes == sorted(prefixes):
        prefixes.reverse()
    faces = rng.choice(4 if family.planar else 6, family.arms, replace=False)
    arms = tuple(
        _draw_arm(rng, prefix, _FACES[face], count, bus_size, family.planar, settings)
        for prefix, face, count in zip(prefixes, faces, counts, strict=True)
    )
    bus_mass = float(round(rng.uniform(150.0, 500.0), 1))
    return RobotDesign(name, str(rng.choice(_BUS_NAMES)), bus_size, bus_mass, arms, family.planar)


def _joint_counts(rng: np.random.Generator, family: Family, settings: GeneratorSettings):
    """Joints per arm: a total in the family's range, split with each arm in range."""
    lo_arm, hi_arm = settings.joints_per_arm
    lo, hi = settings.planar_joints if family.planar else settings.spatial_joints
    lo, hi = max(lo, family.arms * lo_arm), min(hi, family.arms * hi_arm)
    if lo > hi:
        raise GeneratorError(
            "joints_per_arm",
            settings.joints_per_arm,
            f"a range that lets {family.arms} arm(s) have "
            f"{'planar' if family.planar else 'spatial'}_joints in total",
        )
    counts = [lo_arm] * family.arms
    for _ in range(int(rng.integers(lo, hi + 1)) - sum(counts)):
        open_arms = [i for i, c in enumerate(counts) if c < hi_arm]
        counts[int(rng.choice(open_arms))] += 1
    return counts


def _draw_arm(rng, prefix, face, count, bus_size, planar, settings) -> ArmDesign:
    axis_index, sign = face
    half = np.array(bus_size) / 2
    xyz = rng.uniform(-0.7, 0.7, 3) * half
    xyz[axis_index] = sign * half[axis_index]
    normal = np.zeros(3)
    normal[axis_index] = sign
    deviation = rng.uniform(-0.6, 0.6)
    if planar:
        xyz[2] = 0.0
        rotation = pin.rpy.rpyToMatrix(0.0, 0.0, math.atan2(normal[1], normal[0]) + deviation)
    else:
        roll = rng.uniform(-math.pi, math.pi)
        rotation = _frame_along(normal) @ pin.rpy.rpyToMatrix(roll, 0.0, deviation)
    joint_word, link_word = rng.choice(_JOINT_WORDS), rng.choice(_LINK_WORDS)
    first = int(rng.integers(0, 2))
    links = tuple(
        LinkDesign(
            joint=f"{prefix}_{joint_word}{first + k}",
            link=f"{prefix}_{link_word}{first + k}",
            axis=axis,
            length=float(round(rng.uniform(0.3, 0.9), 3)),
            width=float(round(rng.uniform(0.07, 0.12), 3)),
            mass=float(round(rng.uniform(2.0, 15.0), 2)),
            lower=-float(round(rng.uniform(*settings.position), 3)),
            upper=float(round(rng.uniform(*settings.position), 3)),
            velocity=float(round(rng.uniform(*settings.velocity), 2)),
        )
        for k, axis in enumerate(_draw_axes(rng, count, planar))
    )
    rpy = tuple(float(v) for v in pin.rpy.matrixToRpy(rotation))
    tip = f"{prefix}_{rng.choice(_TIP_WORDS)}"
    return ArmDesign(prefix, tuple(float(v) for v in xyz), rpy, links, tip)


def _frame_along(normal: np.ndarray) -> np.ndarray:
    """A rotation whose x axis is ``normal`` (a unit coordinate axis)."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.5 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, normal)
    y /= np.linalg.norm(y)
    return np.column_stack([normal, y, np.cross(normal, y)])


def _draw_axes(rng: np.random.Generator, count: int, planar: bool) -> list[str]:
    """Joint axes in the link frames: all z (planar), else a random x/y/z sequence.

    A spatial arm uses at least two different axes and never two rolls (x) in
    a row: two rolls about the same line would be one joint twice.
    """
    if planar:
        return ["z"] * count
    while True:
        axes = []
        for _ in range(count):
            choices = ["y", "z"] if axes and axes[-1] == "x" else ["x", "y", "z"]
            axes.append(str(rng.choice(choices)))
        if len(set(axes)) >= min(2, count):
            return axes


# ---------------------------------------------------------------------- witness
class _Rejected(Exception):
    """A candidate is discarded (internal: never leaves this module)."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class _Draw:
    """What the steps of one candidate share."""

    rng: np.random.Generator
    settings: GeneratorSettings
    family: Family
    design: RobotDesign
    robot: SpaceRobot
    limits: Limits
    checker: CollisionModel  # margin + clearance, no obstacle


def _smoothstep(x: float) -> float:
    """Quintic smoothstep on [0, 1], clamped: value, slope and curvature 0 at 0, 1 at 1."""
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


@dataclass(frozen=True)
class _Motion:
    """A random smooth joint velocity ``u(τ) s(τ)`` [rad per unit τ], before projection.

    ``u(τ) = d (b(τ) + Σ_m a_m sin(2π m ν τ + φ_m))`` per joint, with ``d`` the
    target displacement and a drift ``b(τ)`` that turns smoothly from ``b0`` to
    ``b1`` (orthogonal to ``b0``, as long) over ``[turn, turn + turn_length]``:
    the path bends away from the straight segment, which leaves room for an
    obstacle on it. ``s`` is the smoothstep over ``[0, ramp]``.
    """

    drift: np.ndarray  # (2, n): b0, b1
    amplitude: np.ndarray  # (n, modes)
    phase: np.ndarray  # (n, modes)
    frequency: float  # ν [cycles per unit τ]
    ramp: float  # [unit τ]
    turn: tuple[float, float]  # start and length [unit τ]
    target: float  # d: max-norm displacement [rad]

    def __call__(self, tau: float) -> np.ndarray:
        modes = np.arange(1, self.amplitude.shape[1] + 1)
        wave = np.sin(2 * np.pi * self.frequency * modes * tau + self.phase)
        w = _smoothstep((tau - self.turn[0]) / self.turn[1])
        drift = (1.0 - w) * self.drift[0] + w * self.drift[1]
        return (
            self.target
            * (drift + (self.amplitude * wave).sum(axis=1))
            * _smoothstep(tau / self.ramp)
        )


def _draw_motion(rng: np.random.Generator, n: int, settings: GeneratorSettings) -> _Motion:
    modes = 3
    b0, b1 = rng.normal(size=(2, n))
    b1 -= (b1 @ b0) / (b0 @ b0) * b0
    b1 *= np.linalg.norm(b0) / max(np.linalg.norm(b1), 1e-12)
    return _Motion(
        drift=np.array([b0, b1]),
        amplitude=0.5 * rng.normal(size=(n, modes)) / np.arange(1, modes + 1),
        phase=rng.uniform(0.0, 2 * np.pi, size=(n, modes)),
        frequency=float(rng.uniform(0.3, 0.8)),
        ramp=float(rng.uniform(0.15, 0.4)),
        turn=(float(rng.uniform(0.2, 0.5)), float(rng.uniform(0.15, 0.4))),
        target=float(rng.uniform(*settings.displacement)),
    )


class _Flow:
    """The projected field ``dθ/dτ = P(θ) u(τ) s(τ)`` (eq. 2: ``R θ̇ = 0`` at every θ)."""

    def __init__(self, robot: SpaceRobot, motion: _Motion):
        self.robot = robot
        self.motion = motion

    def __call__(self, theta: np.ndarray, tau: float) -> np.ndarray:
        return self.robot.project(theta, self.motion(tau))

    def step(self, theta: np.ndarray, tau: float, h: float, k1: np.ndarray) -> np.ndarray:
        """One RK4 step of size h from (θ, τ); ``k1`` is the field at (θ, τ)."""
        k2 = self(theta + 0.5 * h * k1, tau + 0.5 * h)
        k3 = self(theta + 0.5 * h * k2, tau + 0.5 * h)
        k4 = self(theta + h * k3, tau + h)
        return theta + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def rate(self, theta: np.ndarray, tau: float, f: np.ndarray) -> np.ndarray:
        """d/dτ of the field along the flow: central difference of step ``_FLOW_EPS``."""
        e = _FLOW_EPS
        return (self(theta + e * f, tau + e) - self(theta - e * f, tau - e)) / (2 * e)


@dataclass(frozen=True)
class _Pilot:
    """A coarse integration of a flow: where it ends and what it looks like."""

    tau_end: float  # [unit τ]
    theta: np.ndarray  # (k, n) at every pilot step
    fields: np.ndarray  # (k, n) dθ/dτ at every pilot step


def _pilot(flow: _Flow, start, limits: Limits, checker: CollisionModel, com) -> _Pilot:
    """Integrate until the displacement target is reached, within limits and free.

    Raises:
        _Rejected: The motion leaves the joint limits (less ``_LIMIT_BUFFER``),
            comes closer than the checker's margin, or does not reach its target
            within ``_PILOT_HORIZON``.
    """
    lo, hi = limits.lower + _LIMIT_BUFFER, limits.upper - _LIMIT_BUFFER
    theta, f = start.copy(), flow(start, 0.0)
    thetas, fields = [theta], [f]
    for k in range(1, int(_PILOT_HORIZON / _PILOT_STEP) + 1):
        theta = flow.step(theta, (k - 1) * _PILOT_STEP, _PILOT_STEP, f)
        if np.any(theta < lo) or np.any(theta > hi):
            raise _Rejected("the witness leaves the joint limits")
        if not checker.is_free(theta, com):
            raise _Rejected("the witness collides")
        f = flow(theta, k * _PILOT_STEP)
        thetas.append(theta)
        fields.append(f)
        if np.abs(theta - start).max() >= flow.motion.target:
            return _Pilot(k * _PILOT_STEP, np.array(thetas), np.array(fields))
    raise _Rejected("the witness does not reach its displacement")


def _time_scale(fields: np.ndarray, rates: np.ndarray, h: float, limits, usage: float) -> float:
    """Least c such that ``t = c τ`` uses at most ``usage`` of every limit.

    Velocity scales as 1/c, acceleration 1/c², jerk 1/c³. The jerk is the
    finite difference of the rates (the robot is at rest before τ = 0), as
    :meth:`Trajectory.check` measures it.

    Args:
        fields: dθ/dτ at samples spaced h apart (k, n).
        rates: d²θ/dτ² at the same samples (k, n).
        h: Sample spacing [unit τ].
        limits: The limits.
        usage: Share of the limits to use.
    """
    jerk = np.diff(rates, axis=0, prepend=0.0) / h
    v = np.max(np.abs(fields) / limits.velocity)
    a = np.max(np.abs(rates) / limits.acceleration)
    j = np.max(np.abs(jerk) / limits.jerk)
    return float(max(v / usage, math.sqrt(a / usage), (j / usage) ** (1 / 3)))


def _integrate(flow: _Flow, start: np.ndarray, tau_end: float, samples: int):
    """RK4 over ``[0, τ_end]`` in ``samples - 1`` steps: θ, field and its rate at the steps.

    The rate at τ = 0 is exactly zero (``s(0) = s'(0) = 0``).
    """
    h = tau_end / (samples - 1)
    theta = np.empty((samples, start.size))
    f, rate = np.empty_like(theta), np.zeros_like(theta)
    theta[0], f[0] = start, flow(start, 0.0)
    for k in range(1, samples):
        theta[k] = flow.step(theta[k - 1], (k - 1) * h, h, f[k - 1])
        f[k] = flow(theta[k], k * h)
        rate[k] = flow.rate(theta[k], k * h, f[k])
    return theta, f, rate


def _witness(flow: _Flow, pilot: _Pilot, com, draw: _Draw, meta: dict) -> Trajectory:
    """The pilot's motion from rest, time-scaled into the limits, sampled every ``SPACING``.

    The time scale guessed from the pilot (finite differences) is checked on
    the fine samples and raised until they use at most ``usage`` of the limits
    (the pilot can step over fast features, e.g. near a singular R).

    Raises:
        _Rejected: A sample is not free, or the witness would last longer than
            ``max_duration``.
    """
    limits, start, tau_end = draw.limits, pilot.theta[0], pilot.tau_end
    usage, h = draw.settings.usage, _PILOT_STEP
    rates = np.diff(pilot.fields, axis=0, prepend=0.0) / h
    needed = _time_scale(pilot.fields, rates, h, limits, usage)
    scale = 0.0
    while needed > scale:
        steps = math.ceil(1.01 * needed * tau_end / SPACING)
        if steps * SPACING > draw.settings.max_duration:
            raise _Rejected("the witness would last longer than max_duration")
        scale = SPACING * steps / tau_end  # T = steps * SPACING exactly
        theta, f, rate = _integrate(flow, start, tau_end, steps + 1)
        needed = _time_scale(f, rate, tau_end / steps, limits, usage)
    if draw.checker.first_collision(theta, com) is not None:
        raise _Rejected("the witness collides between pilot steps")
    t = SPACING * np.arange(steps + 1)
    meta = {
        **meta,
        "start": start.tolist(),
        "capture": {"theta": theta[-1].tolist(), "theta_dot": (f[-1] / scale).tolist()},
        "com": com.tolist(),
        "limits": {
            "acceleration": limits.acceleration.tolist(),
            "jerk": limits.jerk.tolist(),
            "velocity": limits.velocity.tolist(),
        },
        "time_scale": scale,
    }
    return Trajectory.from_knots(flow.robot, t, theta, f / scale, rate / scale**2, com, meta)


# --------------------------------------------------------------------- obstacle
def _box_poses(robot: SpaceRobot, boxes, thetas: np.ndarray, com: np.ndarray):
    """World centres (N, B, 3) and rotations (N, B, 3, 3) of the collision boxes."""
    frames = [robot.model.getFrameId(name, pin.BODY) for name, _, _ in boxes]
    centres = np.empty((len(thetas), len(boxes), 3))
    rotations = np.empty((len(thetas), len(boxes), 3, 3))
    for j, theta in enumerate(thetas):
        q = robot.configuration(theta, robot.base_position(theta, com))
        pin.framesForwardKinematics(robot.model, robot.data, q)
        for b, (frame, (_, offset, _)) in enumerate(zip(frames, boxes, strict=True)):
            pose = robot.data.oMf[frame]
            rotations[j, b] = pose.rotation
            centres[j, b] = pose.translation + pose.rotation @ offset
    return centres, rotations


def _room(points, centres, rotations, sizes, chunk: int = 64) -> np.ndarray:
    """Distance [m] from each point (P, 3) to the nearest box at any sample.

    Point-box distances (0 inside) in the boxes' frames, ``Rᵀ (p - c)``, for
    boxes with centres (N, B, 3), rotations (N, B, 3, 3) and full extents (B, 3).
    """
    n, b = centres.shape[:2]
    rows = np.swapaxes(rotations, -1, -2).reshape(-1, 3)  # the rows of every Rᵀ
    local_centres = np.einsum("nbji,nbj->nbi", rotations, centres)[..., None]
    half = (sizes / 2)[None, :, :, None]
    out = np.empty(len(points))
    for i in range(0, len(points), chunk):
        local = (rows @ points[i : i + chunk].T).reshape(n, b, 3, -1) - local_centres
        gap = np.maximum(np.abs(local) - half, 0.0)
        out[i : i + chunk] = np.sqrt((gap * gap).sum(axis=2).min(axis=(0, 1)))
    return out


#: Where sphere centres are tried inside a link's box, in half-extents (x along the link).
_INSIDE = np.array([[x, y, 0.0] for x in (-0.8, -0.4, 0.0, 0.4, 0.8) for y in (-0.8, 0.0, 0.8)])


def _chord_room(draw: _Draw, thetas: np.ndarray, com, only: np.ndarray | None = None):
    """Candidate sphere centres on the straight path and their room along a motion.

    Candidates: a grid of points inside every link's box (``_INSIDE``) at
    ``θ(s) = (1-s) θ0 + s θT`` for s = 0.2, 0.3, ..., 0.8, with θ0, θT the first
    and last rows of ``thetas``. The room of a candidate is its distance from
    every box at every row of ``thetas`` (point-box distances, independent of
    fcl), less ``margin + clearance``.

    Args:
        draw: The candidate problem.
        thetas: A motion (N, n) [rad].
        com: System COM [m].
        only: Boolean mask of the candidates to measure; the others get -inf.

    Returns:
        (points (P, 3) [m, world], room (P,) [m]).
    """
    boxes = draw.design.boxes()
    sizes = np.array([size for _, _, size in boxes])
    start, capture = thetas[0], thetas[-1]
    path = [(1 - s) * start + s * capture for s in np.linspace(0.2, 0.8, 7)]
    path_centres, path_rotations = _box_poses(draw.robot, boxes, path, com)
    inside = _INSIDE[None, :, :] * sizes[1:, None, :] / 2  # (links, K, 3); box 0 is the bus
    offsets = np.einsum("plij,lkj->plki", path_rotations[:, 1:], inside)
    points = (path_centres[:, 1:, None, :] + offsets).reshape(-1, 3)
    only = np.ones(len(points), bool) if only is None else only
    room = np.full(len(points), -np.inf)
    centres, rotations = _box_poses(draw.robot, boxes, thetas, com)
    spare = draw.settings.margin + draw.settings.clearance
    room[only] = _room(points[only], centres, rotations, sizes) - spare
    return points, room


def _sphere_screen(draw: _Draw, pilot: _Pilot, com) -> np.ndarray:
    """Candidates (mask) with room for a sphere along the pilot's coarse motion.

    Raises:
        _Rejected: None has room.
    """
    _, room = _chord_room(draw, pilot.theta, com)
    fits = room >= draw.settings.sphere_radius[0]
    if not fits.any():
        raise _Rejected("no room for a sphere on the straight path")
    return fits


def _place_sphere(draw: _Draw, witness: Trajectory, com, screened: np.ndarray) -> ObstacleSpec:
    """A sphere centred inside a link at a configuration of the straight path.

    Among the screened candidates of :func:`_chord_room`, one with room for
    ``sphere_radius[0]`` along every witness sample is picked at random; its
    radius fills the room up to ``sphere_radius[1]``. The robot at θ(s)
    contains the centre: the straight path is blocked.

    Raises:
        _Rejected: No candidate has room.
    """
    points, room = _chord_room(draw, witness.q, com, only=screened)
    fits = np.flatnonzero(room >= draw.settings.sphere_radius[0])
    if fits.size == 0:
        raise _Rejected("no room for a sphere along the witness")
    k = int(draw.rng.choice(fits))
    radius = min(float(room[k]), draw.settings.sphere_radius[1])
    return ObstacleSpec("sphere", np.array([radius]), points[k], name="sphere")


def _effort_limits(robot: SpaceRobot, witness: Trajectory, settings) -> dict[str, float]:
    """URDF effort limits [N m]: ``effort_factor`` times the witness's peak torque.

    The peak of a joint is taken at least ``effort_floor`` times the robot's
    largest peak, and the limit is rounded up to two significant digits.
    """
    peak = joint_torques(robot, witness, warn=False).peak
    floor = settings.effort_floor * float(peak.max())
    return {
        name: _round_up(settings.effort_factor * max(float(p), floor, 1e-3))
        for name, p in zip(robot.joint_names, peak, strict=True)
    }


def _round_up(x: float) -> float:
    """x rounded up to two significant digits (x > 0)."""
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    k = math.ceil(x / unit)
    value = float(f"{k * unit:.3g}")
    return value if value >= x else float(f"{(k + 1) * unit:.3g}")  # x / unit rounded down


# ------------------------------------------------------------------ verification
@dataclass(frozen=True)
class Verification:
    """Independent check of a problem folder (:func:`verify_problem`).

    Attributes:
        report: :meth:`Trajectory.check` of the witness against the scenario's
            limits, start, capture and collision model.
        torque_ratio: Largest witness torque over the URDF effort limit, any joint.
        blocked_at: First s on a grid of the straight path ``(1-s) θ0 + s θT``
            where the robot penetrates an obstacle; None if it never does (or
            there is no obstacle).
        failures: What is wrong; empty when the witness proves the problem feasible.
    """

    report: CheckReport
    torque_ratio: float
    blocked_at: float | None
    failures: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """Whether the witness proves the problem feasible (and any obstacle blocks)."""
        return not self.failures


def verify_problem(folder: str | Path) -> Verification:
    """Verify a problem folder from its files: the scenario is valid, the witness feasible.

    Loads ``scenario.toml`` (and the URDF it names) as the planner would
    (:func:`~reactionless_pin.pipeline.prepare`), and
    ``witness.npz``; requires: base rate ≤ ``BASE_RATE_TOL`` at every sample
    (base twist from the CRBA base block, not from the reaction matrix), every
    limit respected (finite differences, at rest before t = 0), clearance ≥ the
    margin at every sample (python-fcl, obstacles included), the first sample
    exactly the start, the last the capture state (≤ ``CAPTURE_TOL``), torques
    within the URDF effort limits, and every obstacle problem's straight path
    blocked by an obstacle.

    Args:
        folder: A folder written by :func:`write_problem`.

    Returns:
        The verification; ``ok`` tells whether it passed.

    Raises:
        ScenarioError: The scenario is invalid.
        CaptureUnreachable: The capture velocity rotates the base.
        LimitViolation: The start or capture state lies outside the joint limits.
        CollisionError: The start or capture state is in collision.
        TrajectoryFileError: The witness file violates the contract.
    """
    folder = Path(folder)
    sc = load_scenario(folder / SCENARIO_FILE)
    p = prepare(sc)
    witness = Trajectory.load(folder / WITNESS_FILE)
    report = witness.check(
        p.robot,
        limits=p.limits,
        start=sc.start,
        capture=(p.capture.theta, p.capture.theta_dot),
        collision=p.collision,
    )
    torque = joint_torques(p.robot, witness, warn=False)
    blocked = _blocked_at(sc, p.robot, p.collision, p.capture.com) if sc.obstacles else None
    checks = {
        f"base rate {report.max_base_rate:.3g} rad/s > {BASE_RATE_TOL:g}": (
            report.max_base_rate <= BASE_RATE_TOL
        ),
        "the witness violates a limit": report.limits_ok,
        f"the witness comes within {report.min_clearance:.4g} m of collision": bool(
            report.collision_free
        ),
        f"the witness starts {report.start_error:.3g} rad off the start": report.start_error == 0,
        f"the witness ends {report.capture_error:.3g} off the capture state": (
            report.capture_error <= CAPTURE_TOL
        ),
        f"witness torques exceed the URDF effort: {torque.exceeded}": not torque.exceeded,
        "the obstacles do not block the straight path": not sc.obstacles or blocked is not None,
    }
    failures = tuple(why for why, ok in checks.items() if not ok)
    return Verification(report, float(torque.ratio.max()), blocked, failures)


def _blocked_at(sc, robot: SpaceRobot, collision: CollisionModel, com) -> float | None:
    """First s in 0, 0.01, ..., 1 where the straight path penetrates an obstacle."""
    links = sorted(set(collision.links))
    only_obstacles = replace(
        sc.collision, margin=0.0, ignore_pairs=tuple(itertools.combinations(links, 2))
    )
    model = collision_model(replace(sc, collision=only_obstacles), robot)
    start, capture = sc.start, sc.capture.joints
    for s in np.linspace(0.0, 1.0, 101):
        if model.clearance((1 - s) * start + s * capture, com).distance < 0:
            return float(s)
    return None


# ---------------------------------------------------------------------- problem
@dataclass(frozen=True)
class Problem:
    """A generated problem: robot, scenario and the witness that proves it feasible.

    Attributes:
        name: Folder and scenario name.
        seed: The seed it was generated from.
        family: Arms, planar or spatial, obstacle or not.
        urdf: URDF text.
        scenario: The scenario in the TOML layout (``robot.urdf = "robot.urdf"``,
            no ``[planner]`` section).
        witness: Reactionless trajectory from the start at rest to the capture
            state, in the robot's joint order.
        joints_per_arm: Joints of each arm, in file order.
        null_space_dimension: Dimension of the reactionless null space at the start.
        verification: The independent check of the written files.
        attempts: Candidates drawn until one passed.
    """

    name: str
    seed: int
    family: Family
    urdf: str
    scenario: dict
    witness: Trajectory
    joints_per_arm: tuple[int, ...]
    null_space_dimension: int
    verification: Verification
    attempts: int

    @property
    def arms(self) -> int:
        """Number of arms."""
        return self.family.arms

    @property
    def planar(self) -> bool:
        """Whether all joint axes are parallel (one reaction constraint)."""
        return self.family.planar

    @property
    def has_obstacle(self) -> bool:
        """Whether a sphere blocks the straight path."""
        return self.family.obstacle

    @property
    def joints(self) -> int:
        """Total number of joints."""
        return len(self.witness.joint_names)

    @property
    def witness_duration(self) -> float:
        """Duration of the witness [s]."""
        return self.witness.duration

    @property
    def displacement(self) -> float:
        """Max-norm distance from start to capture [rad]."""
        return float(np.abs(self.witness.q[-1] - self.witness.q[0]).max())

    def summary(self) -> dict:
        """One row of the suite index (JSON-serialisable)."""
        report = self.verification.report
        return {
            "name": self.name,
            "seed": self.seed,
            "family": self.family.tag,
            "arms": self.arms,
            "joints": self.joints,
            "joints_per_arm": list(self.joints_per_arm),
            "planar": self.planar,
            "null_space_dimension": self.null_space_dimension,
            "has_obstacle": self.has_obstacle,
            "witness_duration": self.witness_duration,
            "displacement": self.displacement,
            "capture_speed": float(np.abs(self.witness.qd[-1]).max()),
            "acceleration": self.scenario["limits"]["acceleration"],
            "jerk": self.scenario["limits"]["jerk"],
            "usage": max(
                report.max_velocity_ratio, report.max_acceleration_ratio, report.max_jerk_ratio_fd
            ),
            "base_rate": report.max_base_rate,
            "min_clearance": report.min_clearance,
            "torque_ratio": self.verification.torque_ratio,
            "attempts": self.attempts,
        }


def scenario_toml(data: Mapping, comment: str = "") -> str:
    """TOML text of a scenario dict: scalars, tables of scalars/arrays, arrays of tables.

    Floats are written with ``repr`` (shortest exact round trip), so
    ``tomllib.loads(scenario_toml(d)) == d`` for the layouts this module writes.

    Raises:
        TypeError: A value of a type this writer does not handle (nested tables,
            non-finite floats, ...).
    """
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    tables = {k: v for k, v in data.items() if isinstance(v, Mapping)}
    arrays = {
        k: v for k, v in data.items() if isinstance(v, list) and v and isinstance(v[0], Mapping)
    }
    lines += [f"{k} = {_toml_value(v)}" for k, v in data.items() if k not in tables | arrays]
    for key, value in data.items():
        entries = [value] if key in tables else arrays.get(key, [])
        for entry in entries:
            lines += ["", f"[{key}]" if key in tables else f"[[{key}]]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float) and math.isfinite(value):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON string escapes are TOML basic-string escapes
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as a TOML value")


def _scenario_data(name, design, witness, limits, sphere, settings) -> dict:
    data = {
        "name": name,
        "robot": {"urdf": URDF_FILE, "end_effectors": [arm.tip for arm in design.arms]},
        "start": {"joints": witness.q[0].tolist()},
        "capture": {"joints": witness.q[-1].tolist(), "joint_velocity": witness.qd[-1].tolist()},
        "limits": {
            "acceleration": float(limits.acceleration[0]),
            "jerk": float(limits.jerk[0]),
        },
    }
    if sphere is not None:
        data["obstacles"] = [
            {
                "shape": sphere.shape,
                "size": [float(v) for v in sphere.size],
                "position": [float(v) for v in sphere.position],
                "name": sphere.name,
            }
        ]
    data["collision"] = {"margin": float(settings.margin)}
    return data


def _comment(problem_name: str, seed: int, family: Family, joint_names: Sequence[str]) -> str:
    return (
        f"{problem_name}: generated by reactionless_pin.problems {__version__} "
        f"({family.tag}, seed {seed}).\n"
        f"{WITNESS_FILE} beside this file is a reactionless motion from the start at rest to "
        f"the capture state\nwithin these limits: the problem is feasible.\n"
        f"Joint order: {', '.join(joint_names)}"
    )


def write_problem(problem: Problem, folder: str | Path) -> Path:
    """Write ``robot.urdf``, ``scenario.toml`` and ``witness.npz`` into a folder.

    Every file is written atomically, and reproducibly: the same problem gives
    the same bytes.

    Args:
        problem: The problem.
        folder: Destination; created if missing.

    Returns:
        The folder.

    Raises:
        InputError: The folder cannot be created.
    """
    comment = _comment(problem.name, problem.seed, problem.family, problem.witness.joint_names)
    return _write_files(
        Path(folder), problem.urdf, scenario_toml(problem.scenario, comment), problem.witness
    )


def _write_files(folder: Path, urdf: str, toml: str, witness: Trajectory) -> Path:
    _make_folder(folder)
    atomic_write(folder / URDF_FILE, lambda handle: handle.write(urdf.encode()))
    atomic_write(folder / SCENARIO_FILE, lambda handle: handle.write(toml.encode()))
    _save_reproducibly(witness, folder / WITNESS_FILE)
    return folder


def _make_folder(folder: Path) -> None:
    """Create ``folder`` and its parents if missing.

    Raises:
        InputError: It cannot be created (a parent that is a file, read-only or a
            pseudo file system such as /proc), with the operating system's reason.
    """
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"cannot create the output folder {folder} ({exc.strerror or exc}); "
            f"pick a folder you can write to"
        ) from exc


def _save_reproducibly(trajectory: Trajectory, path: Path) -> None:
    """:meth:`Trajectory.save`, with the zip members' timestamps fixed.

    ``np.savez`` stamps each member with the current time; the same trajectory
    must give the same bytes, so the archive is rewritten with 1980-01-01.
    """
    with tempfile.TemporaryDirectory(prefix="reactionless-witness-") as tmp:
        raw = trajectory.save(Path(tmp) / WITNESS_FILE)
        with zipfile.ZipFile(raw) as archive:
            members = [(info.filename, archive.read(info)) for info in archive.infolist()]

    def write(handle) -> None:
        with zipfile.ZipFile(handle, "w", zipfile.ZIP_STORED) as archive:
            for filename, data in members:
                archive.writestr(zipfile.ZipInfo(filename, date_time=(1980, 1, 1, 0, 0, 0)), data)

    atomic_write(path, write)


# ------------------------------------------------------------------- generation
def generate_problem(
    seed: int,
    *,
    family: Family | None = None,
    settings: GeneratorSettings | None = None,
    name: str | None = None,
) -> Problem:
    """Generate one problem, feasible by construction and verified from its files.

    Candidates are drawn from ``numpy.random.default_rng(seed)`` until one passes
    :func:`verify_problem`; a discarded candidate only advances the stream, so
    the result depends on the seed, family and settings alone.

    Args:
        seed: Non-negative integer.
        family: Arms, planar/spatial and obstacle; if None, drawn from a stream
            of its own (so passing the drawn family gives the same problem).
        settings: What to draw from; the defaults if None.
        name: Problem name; ``problem-<seed>-<family tag>`` if None.

    Returns:
        The problem.

    Raises:
        InputError: seed is not a non-negative integer.
        GeneratorError: The settings leave no joint count for the family.
        GenerationFailed: No candidate passed within ``settings.attempts``.
    """
    seed = _check_seed(seed, "problem")
    settings = settings or GeneratorSettings()
    family = family or draw_family(np.random.default_rng([seed, 1]), settings)
    name = name or f"problem-{seed}-{family.tag}"
    rng = np.random.default_rng(seed)
    reasons: Counter = Counter()
    with tempfile.TemporaryDirectory(prefix="reactionless-problem-") as tmp:
        for attempt in range(1, settings.attempts + 1):
            try:
                return _attempt(rng, seed, family, settings, name, Path(tmp) / str(attempt))
            except _Rejected as exc:
                reasons[exc.reason] += 1
    raise GenerationFailed(seed, family, settings.attempts, reasons)


def _check_seed(seed, what: str) -> int:
    """The seed as an int; raises InputError unless it is a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"the {what} seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _attempt(rng, seed, family, settings, name, folder: Path) -> Problem:
    """Draw one candidate, write it into ``folder`` and verify it from the files.

    Raises:
        _Rejected: The candidate fails a step or its verification.
    """
    folder.mkdir()
    design = draw_design(rng, family, settings, name=f"generated_{seed}")
    robot = _draft_robot(design, folder / "draft.urdf")
    limits = Limits.for_robot(
        robot,
        float(round(rng.uniform(*settings.acceleration), 2)),
        float(round(rng.uniform(*settings.jerk), 1)),
    )
    checker = CollisionModel.from_robot(robot, margin=settings.margin + settings.clearance)
    draw = _Draw(rng, settings, family, design, robot, limits, checker)
    start = _draw_start(rng, robot, checker)
    meta = {"generator": {"name": name, "seed": seed, "family": family.tag, "version": __version__}}
    witness, sphere = _draw_witness(draw, start, meta)
    urdf = design.urdf(_effort_limits(robot, witness, settings))
    scenario = _scenario_data(name, design, witness, limits, sphere, settings)
    comment = _comment(name, seed, family, robot.joint_names)
    _write_files(folder, urdf, scenario_toml(scenario, comment), witness)
    try:
        verification = verify_problem(folder)
    except ReactionlessError as exc:
        raise _Rejected(f"{type(exc).__name__}: {exc}") from exc
    if not verification.ok:
        raise _Rejected(verification.failures[0])
    return Problem(
        name=name,
        seed=seed,
        family=family,
        urdf=urdf,
        scenario=scenario,
        witness=witness,
        joints_per_arm=tuple(len(arm.links) for arm in design.arms),
        null_space_dimension=robot.null_space_dimension(start),
        verification=verification,
        attempts=int(folder.name),
    )


def _draft_robot(design: RobotDesign, path: Path) -> SpaceRobot:
    """The robot of a design (effort limits are set later, from the witness).

    Raises:
        _Rejected: It does not load, or its planar detection disagrees with the design.
    """
    path.write_text(design.urdf(dict.fromkeys(design.joint_names, 1.0)))
    try:
        robot = SpaceRobot.from_urdf(path)
    except ReactionlessError as exc:
        raise _Rejected(f"{type(exc).__name__}: {exc}") from exc
    if robot.planar != design.planar:
        raise _Rejected("the robot's planar detection disagrees with its design")
    return robot


def _draw_start(rng, robot: SpaceRobot, checker: CollisionModel, tries: int = 100) -> np.ndarray:
    """A free start in the inner 80 % of the joint limits, rounded to 1e-4 rad.

    Raises:
        _Rejected: None of ``tries`` draws is free.
    """
    for _ in range(tries):
        theta = np.round(rng.uniform(0.5 * robot.lower, 0.5 * robot.upper), 4)
        if checker.is_free(theta, robot.com_offset(theta)):
            return theta
    raise _Rejected("no collision-free start")


def _draw_witness(draw: _Draw, start: np.ndarray, meta: dict):
    """Up to ``witness_tries`` motions from the start; the first that works, and its sphere.

    Returns:
        (witness, sphere or None).

    Raises:
        _Rejected: Every try failed (the last reason).
    """
    com = draw.robot.com_offset(start)
    reason = ""
    for _ in range(draw.settings.witness_tries):
        flow = _Flow(draw.robot, _draw_motion(draw.rng, draw.robot.n, draw.settings))
        try:
            pilot = _pilot(flow, start, draw.limits, draw.checker, com)
            screened = _sphere_screen(draw, pilot, com) if draw.family.obstacle else None
            witness = _witness(flow, pilot, com, draw, meta)
            sphere = None if screened is None else _place_sphere(draw, witness, com, screened)
        except _Rejected as exc:
            reason = exc.reason
            continue
        return witness, sphere
    raise _Rejected(reason)


def write_suite(
    folder: str | Path,
    count: int,
    seed: int,
    *,
    settings: GeneratorSettings | None = None,
    progress: Callable[[int, int, Problem], None] | None = None,
) -> list[Path]:
    """Generate and write a suite: one folder per problem and an index ``suite.json``.

    Problem i (``folder/<i:03d>-<family tag>/``) has the family
    ``family_plan(count, settings)[i]`` and the seed ``problem_seed(seed, i)``;
    the same arguments give the same files, byte for byte. The index holds the
    suite's seed and settings and one :meth:`Problem.summary` row per problem.

    Args:
        folder: Destination; created if missing.
        count: Number of problems (>= 1).
        seed: Suite seed (non-negative integer).
        settings: What to draw from; the defaults if None.
        progress: Called after each problem with (problems done, count, problem).

    Returns:
        The problem folders, in index order.

    Raises:
        InputError: count < 1, a bad seed, or a folder that cannot be created.
        GenerationFailed: A problem found no verified candidate.
    """
    settings = settings or GeneratorSettings()
    plan = family_plan(count, settings)
    seed = _check_seed(seed, "suite")
    folder = Path(folder)
    _make_folder(folder)
    paths, rows = [], []
    for i, family in enumerate(plan):
        name = f"{i:03d}-{family.tag}"
        problem = generate_problem(
            problem_seed(seed, i), family=family, settings=settings, name=name
        )
        paths.append(write_problem(problem, folder / name))
        rows.append(problem.summary())
        if progress is not None:
            progress(i + 1, count, problem)
    index = {
        "seed": int(seed),
        "count": count,
        "version": __version__,
        "settings": asdict(settings),
        "problems": rows,
    }
    text = json.dumps(index, indent=2) + "\n"
    atomic_write(folder / INDEX_FILE, lambda handle: handle.write(text.encode()))
    return paths
