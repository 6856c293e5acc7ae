"""The witness: a pilot integration of the flow, then its time-scaled samples from rest.

The flow (:class:`~.motion.Flow`) is integrated coarsely until it reaches its
displacement (:func:`run_pilot`), then finely over the same span and timed by
one uniform scaling ``t = c τ`` that keeps it within ``usage`` of the limits
(:func:`scaled_witness`): ``R θ̇ = 0`` is homogeneous in θ̇, so the retimed
motion stays reactionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..collision import CollisionModel
from ..limits import Limits
from ..trajectory import Trajectory
from .draw import Draw
from .errors import Rejected
from .motion import Flow

#: Sample spacing of a witness [s] (the trajectory contract's largest spacing).
SPACING = 0.01
#: Horizon [unit τ] within which the pilot integration must reach its displacement.
_PILOT_HORIZON = 4.0
#: RK4 step of the pilot integration [unit τ].
_PILOT_STEP = 0.01
#: Distance [rad] the witness keeps from the joint position limits.
_LIMIT_BUFFER = 0.02


@dataclass(frozen=True)
class Pilot:
    """A coarse integration of a flow: where it ends and what it looks like.

    Attributes:
        tau_end: Where the displacement is reached [unit τ].
        theta: Joints at every pilot step (k, n) [rad].
        fields: dθ/dτ at every pilot step (k, n) [rad per unit τ].
    """

    tau_end: float
    theta: np.ndarray
    fields: np.ndarray


def run_pilot(
    flow: Flow, start: np.ndarray, limits: Limits, checker: CollisionModel, com: np.ndarray
) -> Pilot:
    """Integrate from ``start`` until the displacement target is reached, within limits and free.

    Args:
        flow: The reactionless flow.
        start: Start joints (n,) [rad].
        limits: The joint limits.
        checker: The collision model (its margin is the one kept).
        com: System COM [m].

    Raises:
        Rejected: The motion leaves the joint limits (less ``_LIMIT_BUFFER``),
            comes closer than the checker's margin, or does not reach its target
            within ``_PILOT_HORIZON``.
    """
    lo, hi = limits.lower + _LIMIT_BUFFER, limits.upper - _LIMIT_BUFFER
    theta, f = start.copy(), flow(start, 0.0)
    thetas, fields = [theta], [f]
    for k in range(1, int(_PILOT_HORIZON / _PILOT_STEP) + 1):
        theta = flow.step(theta, (k - 1) * _PILOT_STEP, _PILOT_STEP, f)
        if np.any(theta < lo) or np.any(theta > hi):
            raise Rejected("the witness leaves the joint limits")
        if not checker.is_free(theta, com):
            raise Rejected("the witness collides")
        f = flow(theta, k * _PILOT_STEP)
        thetas.append(theta)
        fields.append(f)
        if np.abs(theta - start).max() >= flow.motion.target:
            return Pilot(k * _PILOT_STEP, np.array(thetas), np.array(fields))
    raise Rejected("the witness does not reach its displacement")


def _time_scale(
    fields: np.ndarray, rates: np.ndarray, h: float, limits: Limits, usage: float
) -> float:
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

    Returns:
        c [s per unit τ].
    """
    jerk = np.diff(rates, axis=0, prepend=0.0) / h
    v = np.max(np.abs(fields) / limits.velocity)
    a = np.max(np.abs(rates) / limits.acceleration)
    j = np.max(np.abs(jerk) / limits.jerk)
    return float(max(v / usage, math.sqrt(a / usage), (j / usage) ** (1 / 3)))


def _integrate(flow: Flow, start: np.ndarray, tau_end: float, samples: int):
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


def scaled_witness(flow: Flow, pilot: Pilot, com: np.ndarray, draw: Draw, meta: dict) -> Trajectory:
    """The pilot's motion from rest, time-scaled into the limits, sampled every ``SPACING``.

    The time scale guessed from the pilot (finite differences) is checked on
    the fine samples and raised until they use at most ``usage`` of the limits
    (the pilot can step over fast features, e.g. near a singular R).

    Args:
        flow: The flow the pilot integrated.
        pilot: Its coarse integration.
        com: System COM [m].
        draw: The candidate.
        meta: The trajectory's metadata; the start, capture, COM, limits and
            time scale are added.

    Raises:
        Rejected: A sample is not free, or the witness would last longer than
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
            raise Rejected("the witness would last longer than max_duration")
        scale = SPACING * steps / tau_end  # T = steps * SPACING exactly
        theta, f, rate = _integrate(flow, start, tau_end, steps + 1)
        needed = _time_scale(f, rate, tau_end / steps, limits, usage)
    if draw.checker.first_collision(theta, com) is not None:
        raise Rejected("the witness collides between pilot steps")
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
