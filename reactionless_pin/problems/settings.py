"""What the generator draws from (:class:`GeneratorSettings`), validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import GeneratorError


@dataclass(frozen=True)
class GeneratorSettings:
    """What :func:`~reactionless_pin.problems.generate_problem` draws from.

    Ranges are inclusive ``(low, high)``.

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
        attempts: Candidates drawn before
            :class:`~reactionless_pin.problems.GenerationFailed`.
        witness_tries: Witnesses drawn per robot and start.

    Raises:
        GeneratorError: A setting out of range (its field, value and what is allowed).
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
    """Raise :class:`GeneratorError` unless the setting is a pair ``low <= lo <= hi <= high``."""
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
