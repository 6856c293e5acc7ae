"""Settings of every planning stage, in one module below all of them.

Each stage takes its settings as a frozen dataclass: :class:`PlannerSettings` for
:func:`~reactionless_pin.planner.plan` (the scenario's ``[planner]`` table: every
field is a key of it) and :class:`ExtendSettings` for the extend step. A stage's
settings are derived from the planner's by a method of :class:`PlannerSettings`
(``for_extend``), never copied field by field at the call site. Ranges are checked
once, by ``validate`` (the scenario reader reports its errors under the key).

Adding a planner setting: a field with its default and docstring line here, its
range in ``validate``; the scenario reads, records and documents it from the field
(``notes/layout.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import SettingError


def _check(settings, name: str, ok: bool, allowed: str) -> None:
    """Raise :class:`SettingError` for ``settings.name`` unless ``ok``."""
    if not ok:
        raise SettingError(type(settings).__name__, name, getattr(settings, name), allowed)


@dataclass(frozen=True)
class ExtendSettings:
    """Settings of :class:`Extender`.

    Attributes:
        h: Knot spacing [s].
        steps: Knots per edge (edge duration ``steps·h``).
        gain: λ of eq. (8) [1/s].
        lookahead: Horizon of the tracking cost [s] (0: eq. 7 verbatim).
        speed_fraction: Fraction of the velocity limit that θ̇_req may ask for.
    """

    h: float = 0.01
    steps: int = 10
    gain: float = 1.0
    lookahead: float = 0.25
    speed_fraction: float = 0.9


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of :func:`plan`.

    Attributes:
        seed: Seed of the random sampler (same seed → same trajectory, bit for bit).
        goal_bias: Fraction of extensions that target the start while the descent
            improves, in (0, 1]; 1 is the paper's setting (no exploration).
        goal_tolerance: Distance [rad, max-norm] at which a node counts as
            arrived when ``exact_start`` is False.
        time_limit: Planning time budget [s], wall clock. It bounds the whole
            search, steering included: IPOPT stops at its next iteration once it
            is spent (a plan found before it does not depend on it).
        max_nodes: Node budget.
        exact_start: Steer to the start exactly (default) instead of stopping
            within ``goal_tolerance``.
        h: Knot spacing [s] (≤ 0.01 so that the knots are the file's samples).
        edge_steps: Knots per edge.
        gain: λ of eq. (8) [1/s].
        lookahead: Horizon of the extend tracking cost [s].
        connect_radius: Largest connection score [rad] (module docstring) from
            which steering to the start is attempted.
        connect_every: Fewest extensions between two steering attempts, unless
            a goal-directed descent stalls in between.
        steer_time_limit: Wall time [s] after which the first steering attempt
            is abandoned (all are bounded by the budget); each attempt that
            reaches its cap doubles it for the next ones. Like the budget, a
            cap that is reached makes the plan depend on the machine's speed.
        sample_margin: Random targets are drawn uniformly from the box spanned by
            the start and capture configurations, grown by this much [rad] on
            every side and clipped to the joint limits.
        optimize: Shorten the search's plan by whole-motion optimization
            (:func:`~reactionless_pin.optimize.optimize_motion`: shortest duration
            within every limit, effort and clearance included); False keeps the raw
            search result (the paper's output).
        optimize_time_limit: Wall time [s] after which the optimization stops and the
            best verified motion so far (or the search's plan) is kept. Reaching it
            makes the plan depend on the machine's speed, like the budget.
    """

    seed: int = 0
    goal_bias: float = 0.5
    goal_tolerance: float = 0.01
    time_limit: float = 60.0
    max_nodes: int = 200_000
    exact_start: bool = True
    h: float = 0.01
    edge_steps: int = 10
    gain: float = 1.0
    lookahead: float = 0.25
    connect_radius: float = 10.0
    connect_every: int = 200
    steer_time_limit: float = 10.0
    sample_margin: float = 0.5
    optimize: bool = True
    optimize_time_limit: float = 60.0

    def validate(self) -> None:
        """Check every setting's range (the one place it is checked).

        Raises:
            SettingError: A setting is out of its range (names it and the range).
        """
        _check(self, "seed", self.seed >= 0, "a non-negative integer")
        _check(self, "goal_bias", 0.0 < self.goal_bias <= 1.0, "in (0, 1]")
        for name in ("goal_tolerance", "time_limit", "gain", "steer_time_limit"):
            _check(self, name, getattr(self, name) > 0.0, "positive")
        _check(self, "optimize_time_limit", self.optimize_time_limit > 0.0, "positive")
        _check(self, "max_nodes", self.max_nodes >= 1, "a positive integer")
        _check(self, "h", 0.0 < self.h <= 0.01, "in (0, 0.01] s")
        _check(self, "edge_steps", self.edge_steps >= 1, "a positive integer")
        _check(self, "lookahead", self.lookahead >= 0.0, "non-negative [s]")
        _check(self, "connect_radius", self.connect_radius > 0.0, "positive [rad]")
        _check(self, "connect_every", self.connect_every >= 1, "a positive integer")
        _check(self, "sample_margin", self.sample_margin >= 0.0, "non-negative [rad]")

    def for_extend(self) -> ExtendSettings:
        """The extend step's settings: this knot spacing, edge length and control law."""
        return ExtendSettings(
            h=self.h, steps=self.edge_steps, gain=self.gain, lookahead=self.lookahead
        )
