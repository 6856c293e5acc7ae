"""Families of problems (arms, planar or spatial, obstacle or not): one drawn, or a suite's mix."""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..errors import InputError
from .settings import GeneratorSettings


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
    return [
        Family(
            arms=arm_counts[i % len(arm_counts)],
            planar=not _spread(i // len(arm_counts), spatial),
            obstacle=_spread(i, obstacle),
        )
        for i in range(count)
    ]


def _spread(k: int, share: Fraction) -> bool:
    """Whether item k is picked: round(K share) of the first K items are, for every K."""
    half = Fraction(1, 2)
    return math.floor((k + 1) * share + half) > math.floor(k * share + half)
