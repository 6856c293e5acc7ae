"""Exceptions of reactionless_pin.

Every error the toolkit raises derives from :class:`ReactionlessError` and
carries the context a user needs to fix the problem: what was asked and what is
allowed. The command line maps :class:`InputError` subclasses to exit code 2 and
:class:`SolverError` subclasses to exit code 1.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence


class ReactionlessError(Exception):
    """Base class of every exception raised by reactionless_pin."""


class InputError(ReactionlessError):
    """The user's input is wrong: a file, a key, a value or a name (exit code 2)."""


class SolverError(ReactionlessError):
    """A planner or solver ran but could not deliver (exit code 1)."""


def safe_repr(value: object) -> str:
    """``repr(value)``, or a placeholder for a value too nested or too large to print
    (Python refuses to print an int of more than 4300 digits)."""
    try:
        return repr(value)
    except (RecursionError, ValueError):
        return f"<{type(value).__name__} too deep or too large to print>"


class SettingError(InputError):
    """A stage's setting is out of its range.

    Attributes:
        settings: The settings class, e.g. ``"PlannerSettings"``.
        name: The setting, e.g. ``"goal_bias"`` (the scenario's ``planner.<name>`` key).
        value: The value given.
        allowed: The range it must be in, e.g. ``"in (0, 1]"``.
    """

    def __init__(self, settings: str, name: str, value: object, allowed: str):
        self.settings, self.name, self.value, self.allowed = settings, name, value, allowed
        super().__init__(f"{name} must be {allowed}, got {safe_repr(value)}")


class ScenarioError(InputError):
    """A scenario file is malformed or inconsistent.

    Attributes:
        path: The scenario file (or ``"<dict>"`` for in-memory scenarios).
        key: Dotted key of the offending entry, e.g. ``"limits.jerk"``.
        why: What is wrong and what to change.
    """

    def __init__(self, path: str, key: str, why: str):
        self.path = str(path)
        self.key = key
        self.why = why
        where = f"{self.path}: [{key}]" if key else self.path
        super().__init__(f"{where} {why}")


class RobotError(InputError):
    """A URDF cannot be used: it is not found, does not parse, or has nothing to move.

    Attributes:
        urdf: The URDF as given (path or built-in name).
        why: What is wrong and what to change.
    """

    def __init__(self, urdf: str | object, why: str):
        self.urdf = str(urdf)
        self.why = why
        super().__init__(f"URDF {self.urdf}: {why}")


class FrameNotFound(InputError):
    """A frame name does not exist in the robot model.

    Attributes:
        name: The requested frame.
        known: The frames the model has.
    """

    def __init__(self, name: str, known: Iterable[str]):
        self.name = name
        self.known = sorted(known)
        super().__init__(
            f"frame {name!r} is not in the robot; known frames: {', '.join(self.known)}"
        )


class NoNullSpace(InputError):
    """The reaction matrix leaves no reactionless joint velocity.

    Attributes:
        n: Number of joints.
        constraints: Number of independent reaction constraints.
        joints: Joint names.
    """

    def __init__(self, n: int, constraints: int, joints: Sequence[str]):
        self.n = n
        self.constraints = constraints
        self.joints = list(joints)
        super().__init__(
            f"no reactionless null space: {n} joints ({', '.join(self.joints)}) against "
            f"{constraints} independent base-rotation constraints; add joints (a redundant "
            f"arm) or mark the robot planar if all joint axes are parallel"
        )


class CaptureUnreachable(InputError):
    """The capture state cannot be attained.

    Attributes:
        residual: Size of what remains unsatisfied (unit depends on ``which``).
        which: What could not be met, e.g. ``"velocity of arm1_ee"``.
        hint: What to change.
    """

    def __init__(self, residual: float, which: str, hint: str = ""):
        self.residual = float(residual)
        self.which = which
        self.hint = hint
        msg = f"capture state unreachable: {which} misses by {self.residual:.3g}"
        super().__init__(f"{msg}; {hint}" if hint else msg)


class LimitViolation(InputError):
    """A given state violates the robot's limits (e.g. the start outside the joint limits).

    Attributes:
        what: Which state, e.g. ``"start"`` or ``"capture"``.
        quantity: ``"position"`` [rad] or ``"velocity"`` [rad/s].
        joint: The joint's name.
        value: Its value, in the unit of ``quantity``.
        lower: Smallest allowed value.
        upper: Largest allowed value.
        hint: What to change.
    """

    def __init__(
        self,
        what: str,
        quantity: str,
        joint: str,
        value: float,
        lower: float,
        upper: float,
        hint: str,
    ):
        self.what = what
        self.quantity = quantity
        self.joint = joint
        self.value = float(value)
        self.lower = float(lower)
        self.upper = float(upper)
        self.hint = hint
        super().__init__(
            f"{what} {quantity} of joint {joint!r} is {self.value:.6g}, outside its limits "
            f"[{self.lower:.6g}, {self.upper:.6g}]; {hint}"
        )


class CollisionError(InputError):
    """A given state (start or capture) is in collision.

    Attributes:
        what: Which state, e.g. ``"start"``.
        pair: The two colliding geometries.
        depth: Penetration depth [m] (negative distance).
    """

    def __init__(self, what: str, pair: tuple[str, str], depth: float):
        self.what = what
        self.pair = pair
        self.depth = float(depth)
        super().__init__(
            f"{what} configuration is in collision: {pair[0]} and {pair[1]} "
            f"penetrate by {self.depth:.4g} m (or are closer than the margin); "
            f"move the state or the obstacle"
        )


class TrajectoryFileError(InputError):
    """A trajectory file violates the ``.npz`` contract of DESIGN.md.

    Attributes:
        path: The file (or ``"<memory>"`` for a trajectory not read from disk).
        key: The offending entry, e.g. ``"qd"`` or ``"meta.limits"``; ``""`` for the whole file.
        why: What is wrong and what to change.
    """

    def __init__(self, path: str | object, key: str, why: str):
        self.path = str(path)
        self.key = key
        self.why = why
        where = f"{self.path}: '{key}'" if key else self.path
        super().__init__(f"{where} {why}")


class OutputNotEmpty(InputError):
    """An output folder already holds something, which a new result would mix with.

    Attributes:
        path: The output path.
        what: What is there, e.g. ``"a folder with files"``.
    """

    def __init__(self, path: str | object, what: str):
        self.path = str(path)
        self.what = what
        super().__init__(f"{self.path} is {what}; give a new or empty folder, or remove it first")


class PlanningFailed(SolverError):
    """The planner stopped before connecting the capture state to the start.

    Attributes:
        best_distance: Smallest joint-space distance to the start reached [rad].
        nodes: Number of tree nodes.
        elapsed: Planning time [s].
        reason: Why it stopped.
        advice: What to change, for this reason.
    """

    def __init__(
        self, best_distance: float, nodes: int, elapsed: float, reason: str, advice: str = ""
    ):
        self.best_distance = float(best_distance)
        self.nodes = int(nodes)
        self.elapsed = float(elapsed)
        self.reason = reason
        self.advice = advice or "raise planner.time_limit, lower goal_bias, or move obstacles"
        super().__init__(
            f"planning failed ({reason}): best distance to the start {self.best_distance:.4g} rad "
            f"after {self.nodes} nodes in {self.elapsed:.2f} s; {self.advice}"
        )


class UnsafeTrajectory(SolverError):
    """A computed trajectory comes closer to a collision than the margin allows.

    Attributes:
        min_clearance: Smallest signed distance over the samples [m].
        pair: The two geometries attaining it.
        margin: The clearance required [m].
    """

    def __init__(self, min_clearance: float, pair: tuple[str, str], margin: float):
        self.min_clearance = float(min_clearance)
        self.pair = tuple(pair)
        self.margin = float(margin)
        super().__init__(
            f"the result comes within {self.min_clearance:.4g} m of collision "
            f"({' / '.join(self.pair)}), below the margin {self.margin:g} m; nothing was written "
            f"(retimed samples lie between the planned knots: retime to another duration, or "
            f"move the obstacle)"
        )


class LimitsExceeded(SolverError):
    """A computed trajectory fails the independent check of its limits.

    Attributes:
        ratios: Each limit exceeded, by name (e.g. ``"jerk (finite differences)"``),
            with the largest ratio |value| / limit over the samples [-].
        outside_joint_limits: Whether a sample lies outside the joint position limits.
    """

    def __init__(self, ratios: Mapping[str, float], outside_joint_limits: bool):
        self.ratios = {name: float(ratio) for name, ratio in ratios.items()}
        self.outside_joint_limits = bool(outside_joint_limits)
        parts = [f"{name} {ratio:.6g} of its limit" for name, ratio in self.ratios.items()]
        if self.outside_joint_limits:
            parts.append("positions outside the joint limits")
        super().__init__(
            f"the result fails its own check: {', '.join(parts) or 'limits violated'}; nothing "
            f"was written (retime it to a longer duration, or plan with another seed)"
        )


class SteeringFailed(SolverError):
    """The steering optimization did not reach its target.

    Attributes:
        residual: Final distance to the target [rad].
        status: Solver status string.
        deadline: Whether the wall-clock deadline stopped it (then ``status`` says
            when), rather than a solve or a check failing.
    """

    def __init__(self, residual: float, status: str, deadline: bool = False):
        self.residual = float(residual)
        self.status = status
        self.deadline = bool(deadline)
        super().__init__(f"steering failed ({status}): residual {self.residual:.3g} rad")


class InfeasibleDuration(InputError):
    """A requested duration is proved shorter than any scaling of the path can reach.

    The proof is the convex minimum-time program of the path without the jerk limit
    (:mod:`reactionless_pin.topp`): it contains every scaling, so its minimum bounds
    theirs from below. A duration above that bound that the local solve still misses is
    :class:`DurationNotFound` (exit code 1), not this.

    Attributes:
        requested: The requested duration [s].
        bound: The proved lower bound of every scaling's duration [s].
        detail: The limits that set the bound (may be empty).
    """

    def __init__(self, requested: float, bound: float, detail: str = ""):
        self.requested = float(requested)
        self.bound = float(bound)
        self.detail = detail
        extra = f"; {detail}" if detail else ""
        super().__init__(
            f"no scaling of this path reaches {self.requested:.6g} s; the limits allow no less "
            f"than {self.bound:.6g} s (proved without the jerk limit{extra}); ask for a longer "
            f"duration"
        )


class DurationNotFound(SolverError):
    """No scaling of the requested duration was found, and none is proved impossible.

    The time scaling is a nonconvex program: its minimum-time solve is a local
    minimum. A duration between the proved lower bound (the convex program without
    the jerk limit) and the shortest scaling found is "not found" (exit code 1), not
    bad input.

    Attributes:
        requested: The requested duration [s].
        bound: The proved lower bound of every scaling's duration [s].
        shortest: The shortest duration a scaling was found for [s].
    """

    def __init__(self, requested: float, bound: float, shortest: float, detail: str = ""):
        self.requested = float(requested)
        self.bound = float(bound)
        self.shortest = float(shortest)
        extra = f" ({detail})" if detail else ""
        super().__init__(
            f"no scaling of duration {self.requested:.6g} s found{extra}: the shortest found is "
            f"{self.shortest:.6g} s, the limits allow no less than {self.bound:.6g} s (proved "
            f"without the jerk limit); ask for at least {self.shortest:.6g} s, or use more "
            f"segments (-k)"
        )


class CaptureNotFound(SolverError):
    """No capture configuration was found, and none is proved not to exist.

    The capture configuration is found by a local solve; its failure is "not found"
    (exit code 1). :class:`CaptureUnreachable` (exit code 2) is kept for a request a
    bound proves impossible (beyond the arms' reach, a velocity the joint velocity
    limits cannot produce).

    Attributes:
        residual: What remains unsatisfied at the best configuration found.
        which: What could not be met, e.g. ``"position of arm1_ee"``.
        hint: What to change.
    """

    def __init__(self, residual: float, which: str, hint: str = ""):
        self.residual = float(residual)
        self.which = which
        self.hint = hint
        msg = f"no capture configuration found: {which} misses by {self.residual:.3g}"
        super().__init__(f"{msg}; {hint}" if hint else msg)


class CheckFailed(SolverError):
    """A computed trajectory fails a gate of its own check (other than a limit or the
    clearance, which raise :class:`LimitsExceeded` and :class:`UnsafeTrajectory`).

    Attributes:
        failed: Each failed gate by key, e.g. ``"base_rate_between"``, with its figure and
            bound: ``{key: (value, bound)}``.
        reason: The failed gates in one line, as the check report states them.
    """

    def __init__(self, failed: Mapping[str, tuple[float, float]], reason: str):
        self.failed = {key: (float(v), float(b)) for key, (v, b) in failed.items()}
        self.reason = reason
        super().__init__(
            f"the result fails its own check: {reason}; nothing was written (plan with another "
            f"seed, or report it: the toolkit's own plans are meant to pass)"
        )


class TimeScalingFailed(SolverError):
    """IPOPT did not find a scaling, or its scaling violates the limits on the check grid
    (or :mod:`reactionless_pin.topp`'s profile violates its constraints: ``status``
    "reachability").

    Attributes:
        status: IPOPT return status.
        violation: Largest relative limit excess on the dense check grid.
        detail: What was being solved and what to change.
    """

    def __init__(self, status: str, violation: float, detail: str = ""):
        self.status = status
        self.violation = float(violation)
        self.detail = detail
        msg = f"time scaling failed ({status}): largest relative limit excess {violation:.3g}"
        super().__init__(f"{msg}; {detail}" if detail else msg)


class SimulationDiverged(SolverError):
    """The free-floating simulation's state left the finite numbers: the controller is too
    stiff for the integration step on this robot (explicit RK4 is stable only while the
    step times the fastest closed-loop rate stays below ~2.8).

    Attributes:
        t: Time at which the state stopped being finite [s].
        controller: The controller flown.
        dt: The integration step [s].
    """

    def __init__(self, t: float, controller: str, dt: float):
        self.t, self.controller, self.dt = float(t), controller, float(dt)
        super().__init__(
            f"the simulation diverged at t = {t:.4g} s ({controller} controller, steps of "
            f"{dt:.3g} s): the gains are too stiff for the step on this robot's links; "
            "lower the gains (--kp, --kd; Gains) or the step (--dt)"
        )
