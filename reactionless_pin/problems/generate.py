"""One problem from a seed: candidates drawn, written and verified until one passes."""

from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

from .. import __version__
from ..collision import CollisionModel
from ..errors import InputError, ReactionlessError
from ..limits import Limits
from ..obstacles import ObstacleSpec
from ..robot import SpaceRobot
from ..trajectory import Trajectory
from .design import RobotDesign
from .draw import Draw
from .effort import effort_limits
from .errors import GenerationFailed, Rejected
from .families import Family, draw_family
from .folder import URDF_FILE, scenario_comment, scenario_toml, write_files
from .motion import Flow, draw_motion
from .obstacle import place_sphere, sphere_screen
from .problem import Problem
from .random_robot import draw_design
from .settings import GeneratorSettings
from .verify import verify_problem
from .witness import run_pilot, scaled_witness


def generate_problem(
    seed: int,
    *,
    family: Family | None = None,
    settings: GeneratorSettings | None = None,
    name: str | None = None,
) -> Problem:
    """Generate one problem, feasible by construction and verified from its files.

    Candidates are drawn from ``numpy.random.default_rng(seed)`` until one passes
    :func:`~.verify.verify_problem`; a discarded candidate only advances the
    stream, so the result depends on the seed, family and settings alone.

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
    seed = check_seed(seed, "problem")
    settings = settings or GeneratorSettings()
    family = family or draw_family(np.random.default_rng([seed, 1]), settings)
    name = name or f"problem-{seed}-{family.tag}"
    rng = np.random.default_rng(seed)
    reasons: Counter = Counter()
    with tempfile.TemporaryDirectory(prefix="reactionless-problem-") as tmp:
        for attempt in range(1, settings.attempts + 1):
            try:
                return _attempt(rng, seed, family, settings, name, Path(tmp) / str(attempt))
            except Rejected as exc:
                reasons[exc.reason] += 1
    raise GenerationFailed(seed, family, settings.attempts, reasons)


def check_seed(seed, what: str) -> int:
    """The seed as an int.

    Args:
        seed: The seed given.
        what: Whose seed it is, for the message (``"problem"``, ``"suite"``).

    Raises:
        InputError: It is not a non-negative integer.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"the {what} seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _attempt(rng, seed, family, settings, name, folder: Path) -> Problem:
    """Draw one candidate, write it into ``folder`` and verify it from the files.

    Raises:
        Rejected: The candidate fails a step or its verification.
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
    draw = Draw(rng, settings, family, design, robot, limits, checker)
    start = _draw_start(rng, robot, checker)
    meta = {"generator": {"name": name, "seed": seed, "family": family.tag, "version": __version__}}
    witness, sphere = _draw_witness(draw, start, meta)
    urdf = design.urdf(effort_limits(robot, witness, settings))
    scenario = _scenario_data(name, design, witness, limits, sphere, settings)
    comment = scenario_comment(name, seed, family, robot.joint_names)
    write_files(folder, urdf, scenario_toml(scenario, comment), witness)
    try:
        verification = verify_problem(folder)
    except ReactionlessError as exc:
        raise Rejected(f"{type(exc).__name__}: {exc}") from exc
    if not verification.ok:
        raise Rejected(verification.failures[0])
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
        Rejected: It does not load, or its planar detection disagrees with the design.
    """
    path.write_text(design.urdf(dict.fromkeys(design.joint_names, 1.0)))
    try:
        robot = SpaceRobot.from_urdf(path)
    except ReactionlessError as exc:
        raise Rejected(f"{type(exc).__name__}: {exc}") from exc
    if robot.planar != design.planar:
        raise Rejected("the robot's planar detection disagrees with its design")
    return robot


def _draw_start(rng, robot: SpaceRobot, checker: CollisionModel, tries: int = 100) -> np.ndarray:
    """A free start in the inner half of the joint limits, rounded to 1e-4 rad.

    Raises:
        Rejected: None of ``tries`` draws is free.
    """
    for _ in range(tries):
        theta = np.round(rng.uniform(0.5 * robot.lower, 0.5 * robot.upper), 4)
        if checker.is_free(theta, robot.com_offset(theta)):
            return theta
    raise Rejected("no collision-free start")


def _draw_witness(draw: Draw, start: np.ndarray, meta: dict):
    """Up to ``witness_tries`` motions from the start; the first that works, and its sphere.

    Returns:
        (witness, sphere or None).

    Raises:
        Rejected: Every try failed (the last reason).
    """
    com = draw.robot.com_offset(start)
    reason = ""
    for _ in range(draw.settings.witness_tries):
        flow = Flow(draw.robot, draw_motion(draw.rng, draw.robot.n, draw.settings))
        try:
            pilot = run_pilot(flow, start, draw.limits, draw.checker, com)
            screened = sphere_screen(draw, pilot, com) if draw.family.obstacle else None
            witness = scaled_witness(flow, pilot, com, draw, meta)
            sphere = None if screened is None else place_sphere(draw, witness, com, screened)
        except Rejected as exc:
            reason = exc.reason
            continue
        return witness, sphere
    raise Rejected(reason)


def _scenario_data(
    name: str,
    design: RobotDesign,
    witness: Trajectory,
    limits: Limits,
    sphere: ObstacleSpec | None,
    settings: GeneratorSettings,
) -> dict:
    """The scenario in the TOML layout: the witness's ends, the limits, the sphere if any."""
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
