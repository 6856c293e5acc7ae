"""Settings of every planning stage, in one module below all of them.

Each stage takes its settings as a frozen dataclass: :class:`PlannerSettings` for
:func:`~reactionless_pin.planner.plan` (the scenario's ``[planner]`` table: every
field is a key of it), :class:`ExtendSettings` for the extend step,
:class:`SteerSettings` for steering, :class:`OptimizeSettings` for the
whole-motion optimization (``[planner.optimizer]``, held by the planner's
``optimizer`` field; its robust stage :class:`RobustSettings`, whose error bounds are
the robustness study's :class:`ModelErrors`) and :class:`TimeScaleSettings` for the
time scaling. A
stage's settings are derived from the planner's by a method of
:class:`PlannerSettings` (``for_extend``, ``for_steer``), never copied field by
field at the call site. Ranges are checked once, by each class's ``validate``
(the scenario reader reports its errors under the key).

Adding a planner setting: a field with its default and docstring line here, its
range in ``validate``; the scenario reads, records and documents it from the field
(``notes/layout.md``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import ClassVar

from .errors import SettingError

#: Joint controllers of the simulation (:func:`~reactionless_pin.simulate.simulate`).
SIMULATION_CONTROLLERS = ("computed-torque", "pd")
#: Integrators of the simulation (name → order).
SIMULATION_INTEGRATORS = {"rk4": 4}
#: Default integration step of the simulation [s].
SIMULATION_STEP = 1e-3


def require(settings, name: str, ok: bool, allowed: str) -> None:
    """Raise :class:`SettingError` for ``settings.name`` unless ``ok`` (``allowed``: the
    range, as the message and the scenario reader state it)."""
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
class SteerSettings:
    """Settings of :func:`~reactionless_pin.steer.steer`.

    Attributes:
        h: Knot spacing [s] of the result.
        horizon: Number of h-segments N (rounded up to a multiple of the coarse
            factor); None chooses it from :data:`~reactionless_pin.steer.HORIZONS`
            and tries ``attempts`` rungs (notes/steering.md).
        tol: Largest accepted ``residual`` [rad] and ``model_residual``.
        target_radius: Accept rest anywhere within this max-norm distance [rad]
            of the target (the paper's tolerance); 0 reaches it exactly.
        reverse_time: Whether the state's velocity is a reverse-time velocity
            (the planner's tree: w = dθ/ds, s = -t).
        coarse: Solve on a grid of spacing ≈ :data:`~reactionless_pin.steer.COARSE_SPACING`
            first, then refine on the h grid; False runs IPOPT on the h grid directly.
        attempts: Horizons tried when ``horizon`` is None.
        stop_at_collision: Raise :class:`~reactionless_pin.steer.SteeringCollided` at
            the first horizon whose motion collides instead of trying the longer ones,
            for a caller that repairs the motion with clearance constraints (the
            planner): a longer horizon of the same guess sweeps the same loop and
            mostly collides too (notes/steering.md).
    """

    h: float = 0.01
    horizon: int | None = None
    tol: float = 1e-9
    target_radius: float = 0.0
    reverse_time: bool = True
    coarse: bool = True
    attempts: int = 3
    stop_at_collision: bool = False

    def validate(self) -> None:
        """Check every setting's range.

        Raises:
            SettingError: A setting is out of its range.
        """
        require(self, "h", self.h > 0.0, "positive [s]")
        require(self, "horizon", self.horizon is None or self.horizon >= 1, "None or ≥ 1")
        require(self, "tol", self.tol > 0.0, "positive")
        require(self, "target_radius", self.target_radius >= 0.0, "non-negative [rad]")
        require(self, "attempts", self.attempts >= 1, "a positive integer")


@dataclass(frozen=True)
class ModelErrors:
    """Bounds of the mass-property errors, each drawn uniformly within ±bound: the
    robustness study's (:mod:`reactionless_pin.robustness`) and the robust stage's
    (:class:`RobustSettings`).

    Attributes:
        bus_mass: Relative error of the bus's (root link's) mass, in [0, 1).
        bus_inertia: Relative error of each principal second moment of the bus, in [0, 1).
        bus_com: Error of each coordinate of the bus's centre of mass [m], ≥ 0.
        link_mass: Relative error of every other link's mass, in [0, 1).
        link_inertia: Relative error of every other link's principal moments, in [0, 1).
        link_com: Error of each coordinate of every other link's centre of mass [m], ≥ 0.
    """

    bus_mass: float = 0.0
    bus_inertia: float = 0.0
    bus_com: float = 0.0
    link_mass: float = 0.0
    link_inertia: float = 0.0
    link_com: float = 0.0

    def validate(self) -> None:
        """Check every bound's range.

        Raises:
            SettingError: A bound out of its range (names it and the range).
        """
        for name in ("bus_mass", "bus_inertia", "link_mass", "link_inertia"):
            value = getattr(self, name)
            allowed = "a relative error in [0, 100%) (at 100% no physical model is left)"
            require(self, name, _number(value) and 0.0 <= value < 1.0, allowed)
        for name in ("bus_com", "link_com"):
            value = getattr(self, name)
            ok = _number(value) and math.isfinite(value) and value >= 0.0
            require(self, name, ok, "a distance ≥ 0 [m]")

    def bounds(self, bodies: int):
        """The bound of every error u (7·bodies,) as a numpy array, body 0 the bus: mass,
        COM x, y, z, principal moments 1-3 (the robustness study's ``PARAMETERS``)."""
        import numpy as np  # not at import: the command's parser loads this module

        bus = [self.bus_mass, *[self.bus_com] * 3, *[self.bus_inertia] * 3]
        link = [self.link_mass, *[self.link_com] * 3, *[self.link_inertia] * 3]
        return np.array(bus + link * (bodies - 1), dtype=float)


@dataclass(frozen=True)
class RobustSettings(ModelErrors):
    """Settings of the robust stage of the whole-motion optimization (issue 26.4, the
    scenario's ``[planner.optimizer.robust]`` table): among the motions that stay
    reactionless on the nominal model and within every limit, the one that turns the
    base least, to first order, under these mass-property errors
    (:mod:`reactionless_pin.robust`), at most ``1 + slack`` times as long as the
    shortest. The error bounds are those of :class:`ModelErrors` (the robustness
    study's); all zero (the default) is no robust stage.

    Attributes:
        slack: Longest robust motion as a share over the shortest's duration, in [0, 1].
    """

    slack: float = 0.15

    def validate(self) -> None:
        """Check every setting's range.

        Raises:
            SettingError: A setting is out of its range.
        """
        super().validate()
        require(self, "slack", _number(self.slack) and 0.0 <= self.slack <= 1.0, "in [0, 1]")

    @property
    def enabled(self) -> bool:
        """Whether an error bound is positive (else there is no robust stage)."""
        return any(bound > 0.0 for bound in self.bounds(2))


@dataclass(frozen=True)
class OptimizeSettings:
    """Settings of :func:`~reactionless_pin.optimize.optimize_motion` (the scenario's
    ``[planner.optimizer]`` table: every field is a key of it).

    Attributes:
        spacing: Target coarse knot spacing [s] (N = T/spacing, within
            ``[min_segments, max_segments]``).
        min_segments: Fewest collocation segments.
        max_segments: Most collocation segments.
        margin: Relative tightening of the rate and torque limits on the coarse grid:
            room for the refinement's correction.
        smoothness: Weight of the time-averaged squared jerk (relative to the jerk
            limit) in the objective, relative to the duration.
        rounds: Most linearise-and-solve rounds.
        trust_radius: Largest change of a knot position per round [rad] after the first.
        clearance_band: Pairs closer than the margin plus this [m] at the reference get
            linearised clearance rows; every miss with rows doubles it.
        clearance_safety: Extra clearance [m] the linearised rows ask for, against the
            error of the linearisation; every miss with rows adds its deficit.
        rows_per_segment: Clearance rows per coarse segment.
        settle: The rounds stop at a verified motion whose duration changed by less than
            this fraction from the round before (or that stayed inside its trust
            region, :data:`~reactionless_pin.optimize.INSIDE_TRUST`).
        jerk_margin: Relative tightening of the jerk limit on the coarse grid: the
            refinement's correction of the jerk does not shrink with the coarse spacing.
        robust: The robust stage's errors and slack (``[planner.optimizer.robust]``):
            none here (a class attribute, all bounds zero), a field of
            :class:`RobustOptimizeSettings` (:meth:`with_robust`). Not a field, so that
            the settings of a plan without one record (``asdict``) as they always did.
    """

    spacing: float = 0.08
    min_segments: int = 20
    max_segments: int = 40
    margin: float = 0.03
    smoothness: float = 1e-3
    rounds: int = 12
    trust_radius: float = 0.5
    clearance_band: float = 0.05
    clearance_safety: float = 0.002
    rows_per_segment: int = 4
    settle: float = 0.01
    jerk_margin: float = 0.1
    robust: ClassVar[RobustSettings] = RobustSettings()

    def validate(self) -> None:
        """Check every setting's range.

        Raises:
            SettingError: A setting is out of its range.
        """
        require(self, "spacing", 0.0 < self.spacing <= 1.0, "in (0, 1] s")
        require(self, "min_segments", self.min_segments >= 2, "an integer ≥ 2")
        require(self, "max_segments", self.max_segments >= self.min_segments, "≥ min_segments")
        require(self, "margin", 0.0 <= self.margin < 0.5, "in [0, 0.5)")
        require(self, "jerk_margin", 0.0 <= self.jerk_margin < 1.0, "in [0, 1)")
        require(self, "rounds", self.rounds >= 1, "a positive integer")
        require(self, "trust_radius", self.trust_radius > 0.0, "positive [rad]")
        require(self, "rows_per_segment", self.rows_per_segment >= 1, "a positive integer")
        for name in ("smoothness", "clearance_band", "clearance_safety", "settle"):
            require(self, name, getattr(self, name) >= 0.0, "non-negative")

    def with_robust(self, robust: RobustSettings) -> RobustOptimizeSettings:
        """These settings with a robust stage of ``robust``'s errors and slack."""
        return RobustOptimizeSettings(
            **{f.name: getattr(self, f.name) for f in fields(self)}, robust=robust
        )


@dataclass(frozen=True)
class RobustOptimizeSettings(OptimizeSettings):
    """:class:`OptimizeSettings` with a robust stage (``robust``, at least one error
    bound > 0): the optimizer's settings of a scenario with ``[planner.optimizer.robust]``."""

    robust: RobustSettings = field(default_factory=RobustSettings)

    def validate(self) -> None:
        """Check every setting's range, the robust stage's as ``robust.<name>``.

        Raises:
            SettingError: A setting is out of its range, or no error bound is positive.
        """
        super().validate()
        try:
            self.robust.validate()
            allowed = "> 0 for one error at least (no errors, no robust stage)"
            require(self.robust, "bus_mass", self.robust.enabled, allowed)
        except SettingError as exc:
            raise SettingError(
                type(self).__name__, f"robust.{exc.name}", exc.value, exc.allowed
            ) from None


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
        optimizer: Settings of the whole-motion optimization, of the shortening and
            of the repair of a colliding connection alike (the ``[planner.optimizer]``
            table).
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
    optimizer: OptimizeSettings = field(default_factory=OptimizeSettings)

    def validate(self) -> None:
        """Check every setting's range (the one place it is checked).

        Raises:
            SettingError: A setting is out of its range (names it and the range).
        """
        require(self, "seed", self.seed >= 0, "a non-negative integer")
        require(self, "goal_bias", 0.0 < self.goal_bias <= 1.0, "in (0, 1]")
        for name in ("goal_tolerance", "time_limit", "gain", "steer_time_limit"):
            require(self, name, getattr(self, name) > 0.0, "positive")
        require(self, "optimize_time_limit", self.optimize_time_limit > 0.0, "positive")
        require(self, "max_nodes", self.max_nodes >= 1, "a positive integer")
        require(self, "h", 0.0 < self.h <= 0.01, "in (0, 0.01] s")
        require(self, "edge_steps", self.edge_steps >= 1, "a positive integer")
        require(self, "lookahead", self.lookahead >= 0.0, "non-negative [s]")
        require(self, "connect_radius", self.connect_radius > 0.0, "positive [rad]")
        require(self, "connect_every", self.connect_every >= 1, "a positive integer")
        require(self, "sample_margin", self.sample_margin >= 0.0, "non-negative [rad]")
        try:
            self.optimizer.validate()
        except SettingError as exc:
            raise SettingError(
                type(self).__name__, f"optimizer.{exc.name}", exc.value, exc.allowed
            ) from None

    def for_extend(self) -> ExtendSettings:
        """The extend step's settings: this knot spacing, edge length and control law."""
        return ExtendSettings(
            h=self.h, steps=self.edge_steps, gain=self.gain, lookahead=self.lookahead
        )

    def for_steer(self, target_radius: float, stop_at_collision: bool) -> SteerSettings:
        """The steering's settings: this knot spacing, the given target radius [rad] and
        whether to stop at the first colliding horizon (for a repairing caller)."""
        return SteerSettings(
            h=self.h, target_radius=target_radius, stop_at_collision=stop_at_collision
        )


@dataclass(frozen=True)
class TimeScaleSettings:
    """Settings of the time scaling (:func:`~reactionless_pin.timescale.time_scale`,
    :func:`~reactionless_pin.timescale.minimum_time_scaling`; paper Section IV, eq. 13-19).

    Attributes:
        k: Number of segment boundaries (k-1 segments), ≥ 2; ignored if ``boundaries``.
        boundaries: Segment boundaries t_1..t_k [s] (first = path start, last = path
            end); None chooses them (:func:`~reactionless_pin.timescale.select_boundaries`).
        s1: dt/dτ at the start; None leaves it free (only allowed for a path that
            starts at rest, where it only shapes the departure).
        s2: dt/dτ at the end; 1 keeps the end (capture) velocity.
        grid_per_segment: Uniform grid points per segment besides the knots.
        enforce_jerk: Also bound the scaled jerk inside the segments (False: the
            paper's acceleration-only program).
        max_scale: Upper bound of dt/dτ (the positivity margin 1/max_scale on dτ/dt).
    """

    k: int = 10
    boundaries: Sequence[float] | None = None
    s1: float | None = None
    s2: float = 1.0
    grid_per_segment: int = 16
    enforce_jerk: bool = False
    max_scale: float = 100.0

    def validate(self) -> None:
        """Check every setting's range (the boundaries against the path are the
        scaling's to check).

        Raises:
            SettingError: A setting is out of its range.
        """
        require(self, "k", _integer(self.k) and self.k >= 2, "an integer ≥ 2")
        for name in ("s1", "s2"):
            value = getattr(self, name)
            positive = _number(value) and math.isfinite(value) and value > 0.0
            require(self, name, positive or (name == "s1" and value is None), "a positive dt/dτ")
        finite = _number(self.max_scale) and math.isfinite(self.max_scale)
        require(self, "max_scale", finite and self.max_scale > 1.0, "finite and > 1")
        require(
            self,
            "grid_per_segment",
            _integer(self.grid_per_segment) and self.grid_per_segment >= 0,
            "an integer ≥ 0",
        )


def _number(value: object) -> bool:
    """Whether ``value`` is a real number, numpy's included (a bool is not)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)  # np.bool_ is not Real


def _integer(value: object) -> bool:
    """Whether ``value`` is an integral number (4 and 4.0 are; a bool is not)."""
    return _number(value) and math.isfinite(value) and int(value) == value
