"""Inputs the tests of several modules build alike: a null-space motion, NLP parameters."""

from __future__ import annotations

import numpy as np

from reactionless_pin.collocation import CLEARANCE_EXTRA, torque_width
from reactionless_pin.robot import SpaceRobot


def null_space_motion(robot: SpaceRobot, seed: int, seconds: float = 2.0, h: float = 0.01):
    """(t, q, qd): the null-space flow of a random joint velocity (θ̇ = P(θ) w at every
    sample, so the base does not turn on this model at the samples), not a planned motion.
    """
    rng = np.random.default_rng(seed)
    w = rng.uniform(-0.3, 0.3, robot.n)
    t = np.arange(0.0, seconds + h / 2, h)
    q = np.empty((t.size, robot.n))
    qd = np.empty_like(q)
    q[0] = rng.uniform(-0.5, 0.5, robot.n)
    for k in range(t.size):
        qd[k] = robot.project(q[k], w * np.sin(np.pi * t[k] / seconds) ** 2)
        if k + 1 < t.size:
            q[k + 1] = q[k] + h * qd[k]
    return t, q, qd


def random_motion_parameters(rng: np.random.Generator, n: int, m: int, N: int, E: int, K: int):
    """Random values of every parameter of the motion NLP (``MotionNLP``'s layout) on N
    segments, E torque rows per knot and K clearance rows per segment; m reaction rows."""
    return {
        "start": rng.uniform(-1, 1, n),
        "theta_end": rng.uniform(-1, 1, n),
        "w_end": rng.uniform(-0.2, 0.2, n),
        "t_ref": [2.5],
        "spacing": rng.dirichlet(np.ones(N)),
        "jerk": rng.uniform(5, 10, n),
        "jerk_weight": rng.uniform(0.1, 1.0, (n, N)),
        "smoothness": [1e-3],
        "torque": rng.normal(size=(N * E, torque_width(n))),
        "clearance": rng.normal(size=(N * K, n + CLEARANCE_EXTRA)),
        "end_reaction": rng.normal(size=(m, n)),
        "end_drift": rng.normal(size=m),
    }
