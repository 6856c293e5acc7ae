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

The subpackage, by concern (this module re-exports the public API):

* ``settings``, ``errors``, ``families``: what is drawn from, what fails, which kinds;
* ``design``, ``urdf``, ``random_robot``: a robot design, its URDF text, a random one;
* ``motion``, ``witness``: the reactionless flow (step 2), the pilot and the
  time-scaled samples (step 3); ``draw``: what the steps of one candidate share;
* ``obstacle``: the blocking sphere (step 4); ``effort``: the URDF effort limits;
* ``verify``: the check from the files; ``folder``: file names and reproducible
  writing (the scenario by tomlkit); ``problem``: the :class:`Problem` type;
* ``generate``: one problem from a seed; ``suite``: a suite and its index.
"""

from .design import ArmDesign, LinkDesign, RobotDesign
from .errors import GenerationFailed, GeneratorError
from .families import Family, draw_family, family_plan
from .folder import INDEX_FILE, SCENARIO_FILE, URDF_FILE, WITNESS_FILE, scenario_toml
from .generate import generate_problem
from .problem import Problem, write_problem
from .random_robot import draw_design
from .settings import GeneratorSettings
from .suite import problem_seed, write_suite
from .verify import BASE_RATE_TOL, CAPTURE_TOL, Verification, verify_problem
from .witness import SPACING

__all__ = [
    "BASE_RATE_TOL",
    "CAPTURE_TOL",
    "INDEX_FILE",
    "SCENARIO_FILE",
    "SPACING",
    "URDF_FILE",
    "WITNESS_FILE",
    "ArmDesign",
    "Family",
    "GenerationFailed",
    "GeneratorError",
    "GeneratorSettings",
    "LinkDesign",
    "Problem",
    "RobotDesign",
    "Verification",
    "draw_design",
    "draw_family",
    "family_plan",
    "generate_problem",
    "problem_seed",
    "scenario_toml",
    "verify_problem",
    "write_problem",
    "write_suite",
]
