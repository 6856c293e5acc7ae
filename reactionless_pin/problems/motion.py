"""A random smooth joint velocity and its reactionless flow ``dθ/dτ = P(θ) u(τ) s(τ)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot import SpaceRobot
from .settings import GeneratorSettings

#: Step [unit τ] of the central difference along the flow that gives θ̈: its
#: truncation error (~ε² |θ⃛|) and round-off (~1e-16/ε) are both ~1e-10 rad/s².
_FLOW_EPS = 1e-5


def smoothstep(x: float) -> float:
    """Quintic smoothstep on [0, 1], clamped: value, slope and curvature 0 at 0, 1 at 1."""
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


@dataclass(frozen=True)
class Motion:
    """A random smooth joint velocity ``u(τ) s(τ)`` [rad per unit τ], before projection.

    ``u(τ) = d (b(τ) + Σ_m a_m sin(2π m ν τ + φ_m))`` per joint, with ``d`` the
    target displacement and a drift ``b(τ)`` that turns smoothly from ``b0`` to
    ``b1`` (orthogonal to ``b0``, as long) over ``[turn, turn + turn_length]``:
    the path bends away from the straight segment, which leaves room for an
    obstacle on it. ``s`` is the smoothstep over ``[0, ramp]``.

    Attributes:
        drift: ``b0`` and ``b1`` (2, n).
        amplitude: ``a_m`` per joint and mode (n, modes).
        phase: ``φ_m`` per joint and mode (n, modes) [rad].
        frequency: ``ν`` [cycles per unit τ].
        ramp: Length of the smoothstep ``s`` [unit τ].
        turn: Start and length of the drift's turn [unit τ].
        target: ``d``, the max-norm displacement to reach [rad].
    """

    drift: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    frequency: float
    ramp: float
    turn: tuple[float, float]
    target: float

    def __call__(self, tau: float) -> np.ndarray:
        """The velocity ``u(τ) s(τ)`` (n,) [rad per unit τ] at ``τ`` [unit τ]."""
        modes = np.arange(1, self.amplitude.shape[1] + 1)
        wave = np.sin(2 * np.pi * self.frequency * modes * tau + self.phase)
        w = smoothstep((tau - self.turn[0]) / self.turn[1])
        drift = (1.0 - w) * self.drift[0] + w * self.drift[1]
        return (
            self.target
            * (drift + (self.amplitude * wave).sum(axis=1))
            * smoothstep(tau / self.ramp)
        )


def draw_motion(rng: np.random.Generator, n: int, settings: GeneratorSettings) -> Motion:
    """A random motion of ``n`` joints: three modes, a drift that turns, a random target.

    Args:
        rng: The problem's random stream.
        n: Number of joints.
        settings: ``displacement`` gives the target's range [rad].
    """
    modes = 3
    b0, b1 = rng.normal(size=(2, n))
    b1 -= (b1 @ b0) / (b0 @ b0) * b0
    b1 *= np.linalg.norm(b0) / max(np.linalg.norm(b1), 1e-12)
    return Motion(
        drift=np.array([b0, b1]),
        amplitude=0.5 * rng.normal(size=(n, modes)) / np.arange(1, modes + 1),
        phase=rng.uniform(0.0, 2 * np.pi, size=(n, modes)),
        frequency=float(rng.uniform(0.3, 0.8)),
        ramp=float(rng.uniform(0.15, 0.4)),
        turn=(float(rng.uniform(0.2, 0.5)), float(rng.uniform(0.15, 0.4))),
        target=float(rng.uniform(*settings.displacement)),
    )


class Flow:
    """The projected field ``dθ/dτ = P(θ) u(τ) s(τ)`` (eq. 2: ``R θ̇ = 0`` at every θ).

    Args:
        robot: The robot (its projector ``P = I - R⁺R``).
        motion: The unprojected velocity ``u(τ) s(τ)``.
    """

    def __init__(self, robot: SpaceRobot, motion: Motion):
        self.robot = robot
        self.motion = motion

    def __call__(self, theta: np.ndarray, tau: float) -> np.ndarray:
        """The field at ``(θ, τ)`` (n,) [rad per unit τ]."""
        return self.robot.project(theta, self.motion(tau))

    def step(self, theta: np.ndarray, tau: float, h: float, k1: np.ndarray) -> np.ndarray:
        """One RK4 step of size h [unit τ] from (θ, τ); ``k1`` is the field at (θ, τ)."""
        k2 = self(theta + 0.5 * h * k1, tau + 0.5 * h)
        k3 = self(theta + 0.5 * h * k2, tau + 0.5 * h)
        k4 = self(theta + h * k3, tau + h)
        return theta + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def rate(self, theta: np.ndarray, tau: float, f: np.ndarray) -> np.ndarray:
        """d/dτ of the field ``f`` along the flow: central difference of step ``_FLOW_EPS``."""
        e = _FLOW_EPS
        return (self(theta + e * f, tau + e) - self(theta - e * f, tau - e)) / (2 * e)
