"""Minimum duration of the piecewise time scaling (paper Section IV) against toppra.

toppra computes the time-optimal parameterisation of the SAME path (a toppra path
object that evaluates :class:`~reactionless_pin.path.PathEvaluator`, path
parameter = the path's own time t, so toppra's path velocity ṡ is exactly our
scaling value dt/dτ), under the same joint acceleration and velocity limits and
the same boundary velocities: rest at the start (ṡ = 0) and the capture velocity at
the end (ṡ = 1). Beside it: :func:`~reactionless_pin.timescale.minimum_duration`
for k = 5, 10, 20, 40 and the time of a retime to a prescribed duration; medians
over several runs.

Usage::

    python benchmarks/compare_toppra.py [--npz traj.npz | --scenario planar_table1] [--runs 5]

Without ``--npz`` the path is a synthetic reactionless motion of the planar
dual-arm robot (:func:`synthetic_path`). Writes a markdown table to stdout and to
benchmarks/results/toppra.md.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from reactionless_pin.limits import Limits
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.settings import TimeScaleSettings
from reactionless_pin.timescale import (
    PathEvaluator,
    minimum_time_scaling,
    retime_samples,
    time_scale,
)

#: Start configuration of the planar dual-arm robot (the scenario example in DESIGN.md).
START = np.array([2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708])
ACCELERATION = 1.0  # rad/s²
JERK = 10.0  # rad/s³
RESULTS = Path(__file__).resolve().parent / "results" / "toppra.md"


def synthetic_path(
    robot: SpaceRobot, knots: int = 1000, h: float = 0.01, start: np.ndarray = START
) -> PathEvaluator:
    """A reactionless path in the discrete model, from rest to a nonzero end velocity.

    The commanded acceleration is a_j(t) = 0.1 sin(ω_j t) (zero at rest, ω_j from 0.6
    to 1.6 rad/s); each step keeps the discrete recurrences exactly
    (w_{i+1} = w_i + h/2 (a_i + a_{i+1}), θ_{i+1} = θ_i + h w_i + h²/3 a_i + h²/6 a_{i+1})
    and the knot velocity in the null space: w_{i+1} = P(θ_{i+1}) (w_i + h/2 (a_i + a_cmd))
    with robot.project, a_{i+1} = 2 (w_{i+1} - w_i)/h - a_i (θ_{i+1} iterated to a
    fixed point, so the projection is taken at the final θ_{i+1} to round-off).

    Args:
        robot: The robot (its reaction matrix defines the null space).
        knots: Number of knots N.
        h: Knot spacing [s].
        start: Joint configuration at rest [rad].

    Returns:
        The path (t, q, qd, qdd) with R(q_i) qd_i = 0 to round-off.
    """
    n = robot.n
    omega = np.linspace(0.6, 1.6, n)
    t = np.arange(knots) * h
    q, w, a = np.zeros((knots, n)), np.zeros((knots, n)), np.zeros((knots, n))
    q[0] = start
    for i in range(knots - 1):
        command = 0.1 * np.sin(omega * t[i + 1])
        a_next = command
        for _ in range(4):  # θ_{i+1} depends on a_{i+1} only through h²/6: converges fast
            q_next = q[i] + h * w[i] + h**2 / 3 * a[i] + h**2 / 6 * a_next
            w_next = robot.project(q_next, w[i] + h / 2 * (a[i] + command))
            a_next = 2 * (w_next - w[i]) / h - a[i]
        q[i + 1] = q[i] + h * w[i] + h**2 / 3 * a[i] + h**2 / 6 * a_next
        w[i + 1], a[i + 1] = w_next, a_next
    return PathEvaluator(t, q, w, a)


class _ToppraPath:
    """toppra geometric path that evaluates a PathEvaluator (path parameter = t)."""

    def __init__(self, path: PathEvaluator):
        self.path = path

    def __call__(self, ss, order=0):
        scalar = np.isscalar(ss)
        out = self.path.evaluate(np.atleast_1d(ss), order=max(order, 0))[order]
        return out[0] if scalar else out

    @property
    def dof(self):
        return self.path.n

    @property
    def path_interval(self):
        return np.array([self.path.t_start, self.path.t_end])

    @property
    def waypoints(self):
        return self.path.t, self.path.q


def toppra_duration(path: PathEvaluator, limits: Limits, gridpoints: int) -> float:
    """Time-optimal duration [s] from toppra (seidel solver), rest → capture speed."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    from toppra.interpolator import AbstractGeometricPath

    ta.setup_logging("WARNING")
    speed = np.linalg.norm(path.qd[1:-1], axis=1)
    if np.any(speed < 1e-3 * speed.max()):
        # The path stops (or nearly) in the middle, e.g. where the planner's
        # steering segment meets the tree: toppra cannot parameterise zero path
        # speed inside the path, so give it the same geometric path by arc length.
        return _toppra_arclength(path, limits, gridpoints)
    geometric = type("EvaluatorPath", (_ToppraPath, AbstractGeometricPath), {})(path)
    constraints = [
        constraint.JointAccelerationConstraint(
            np.column_stack([-limits.acceleration, limits.acceleration])
        )
    ]
    if np.all(np.isfinite(limits.velocity)):
        constraints.append(
            constraint.JointVelocityConstraint(np.column_stack([-limits.velocity, limits.velocity]))
        )
    grid = np.linspace(path.t_start, path.t_end, gridpoints)
    instance = algo.TOPPRA(constraints, geometric, gridpoints=grid, solver_wrapper="seidel")
    sdd, sd, _ = instance.compute_parameterization(0.0, 1.0)
    if sd is None or np.any(np.isnan(sd)):
        raise RuntimeError("toppra failed to parameterise the path")
    ds = np.diff(grid)
    return float(np.sum(2 * ds / (sd[:-1] + sd[1:])))


def _toppra_arclength(path: PathEvaluator, limits: Limits, gridpoints: int) -> float:
    """toppra on the path re-parameterised by arc length (cubic spline through dense samples)."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    t = np.linspace(path.t_start, path.t_end, 20 * path.t.size)
    q = path(t)[0]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    keep = np.concatenate([[True], np.diff(s) > 1e-9])
    spline = ta.SplineInterpolator(s[keep], q[keep])
    constraints = [
        constraint.JointAccelerationConstraint(
            np.column_stack([-limits.acceleration, limits.acceleration])
        )
    ]
    if np.all(np.isfinite(limits.velocity)):
        constraints.append(
            constraint.JointVelocityConstraint(np.column_stack([-limits.velocity, limits.velocity]))
        )
    grid = np.linspace(0.0, s[keep][-1], gridpoints)
    instance = algo.TOPPRA(constraints, spline, gridpoints=grid, solver_wrapper="seidel")
    end_speed = float(np.linalg.norm(path.qd[-1]))  # arc-length rate of the capture velocity
    sdd, sd, _ = instance.compute_parameterization(0.0, end_speed)
    if sd is None or np.any(np.isnan(sd)):
        raise RuntimeError("toppra failed to parameterise the path")
    ds = np.diff(grid)
    return float(np.sum(2 * ds / np.maximum(sd[:-1] + sd[1:], 1e-300)))


def _machine() -> str:
    cpu = "unknown"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    nproc = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    versions = ", ".join(
        f"{name} {importlib.metadata.version(name)}"
        for name in ("casadi", "toppra", "numpy", "pin")
    )
    return (
        f"machine: {platform.machine()}, nproc {nproc}, CPU {cpu}; Python "
        f"{platform.python_version()}; {versions}"
    )


def _median_time(fn, runs: int):
    times, value = [], None
    for _ in range(runs):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return value, float(np.median(times))


#: toppra's grid is doubled until its duration changes by less than this (relative).
TOPPRA_CONVERGED = 1e-3
#: Most toppra grids tried (the path's knots, then doubled).
TOPPRA_DOUBLINGS = 6


def _scenario_path(name: str) -> PathEvaluator:
    """The search-only plan (seed 0) of a built-in scenario, planned here."""
    from dataclasses import replace

    from reactionless_pin.pipeline import prepare
    from reactionless_pin.scenario import load_scenario

    scenario = load_scenario(name)
    settings = replace(scenario.planner, optimize=False, seed=0)
    traj = prepare(scenario).plan(scenario.start, settings).trajectory
    return PathEvaluator(traj.t, traj.q, traj.qd, traj.qdd)


def main(argv=None) -> str:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--npz", type=Path, help="trajectory file (keys t, q, qd, qdd)")
    parser.add_argument(
        "--scenario",
        help="plan this built-in scenario of planar_dual_arm here (search only, seed 0) "
        "and compare on its plan",
    )
    parser.add_argument("--runs", type=int, default=5, help="runs per timing (median)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="markdown output file")
    args = parser.parse_args(argv)

    robot = SpaceRobot.from_urdf("planar_dual_arm")
    if args.scenario:
        path = _scenario_path(args.scenario)
        source = f"`{args.scenario}`'s search-only plan (seed 0), planned in this run"
    elif args.npz:
        with np.load(args.npz) as data:
            path = PathEvaluator(data["t"], data["q"], data["qd"], data["qdd"])
        source = f"`{args.npz}`"
    else:
        path = synthetic_path(robot)
        source = "synthetic reactionless path of `planar_dual_arm` (`synthetic_path`)"
    limits = Limits.for_robot(robot, ACCELERATION, JERK)
    lines = [
        "# Minimum duration: piecewise scaling (paper IV) vs toppra",
        "",
        f"Path: {source}; {path.t.size} knots, own duration {path.duration:.4f} s; limits "
        f"|θ̈| ≤ {ACCELERATION} rad/s², |θ̇| ≤ {limits.velocity.max():g} rad/s; rest at the "
        "start, capture velocity at the end (s2 = 1, toppra ṡ_end = 1). Median of "
        f"{args.runs} runs.",
        "",
        _machine(),
        "",
        "| method | k | minimum duration [s] | gap to toppra | solve time [s] | IPOPT iterations "
        "| exchange rounds | s1 | max jerk / limit | largest θ̈ jump [rad/s²] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    # toppra's answer moves with its grid: double it until the duration changes by less
    # than TOPPRA_CONVERGED; the gaps below are to the last (finest) grid
    t_opt, grid = None, path.t.size
    for _ in range(TOPPRA_DOUBLINGS):
        t_grid, elapsed = _median_time(lambda g=grid: toppra_duration(path, limits, g), args.runs)
        converged = t_opt is not None and abs(t_grid / t_opt - 1) <= TOPPRA_CONVERGED
        t_opt = t_grid
        lines.append(
            f"| toppra (seidel, {grid} gridpoints) | – | {t_grid:.4f} | – | {elapsed:.3f} | – | – "
            "| – | – | – |"
        )
        if converged:
            break
        grid *= 2
    cases = [(k, False) for k in (5, 10, 20, 40)] + [(20, True)]
    for k, jerk in cases:
        res, elapsed = _median_time(
            lambda k=k, jerk=jerk: minimum_time_scaling(
                path, limits, TimeScaleSettings(k=k, enforce_jerk=jerk)
            ),
            args.runs,
        )
        name = "minimum_time_scaling" + (" (enforce_jerk)" if jerk else "")
        lines.append(
            f"| {name} | {k} | {res.T:.4f} | {100 * (res.T / t_opt - 1):+.1f} % | {elapsed:.3f} "
            f"| {res.iterations} | {res.rounds} | {res.s1:.3g} | {res.jerk_ratio:.3g} "
            f"| {res.acceleration_jump:.3g} |"
        )
    state = "converged" if converged else "NOT converged"
    lines += [
        "",
        f"Gap relative to toppra on the finest grid ({state}: within "
        f"{100 * TOPPRA_CONVERGED:g} % of the grid before). Retime to a prescribed duration "
        f"(k = 10), then resample at dt = 0.01 s ({path.t.size}-knot path):",
        "",
        "| duration [s] | time_scale [s] | retime_samples [s] | total [s] "
        "| retime_samples with robot.project [s] |",
        "|---|---|---|---|---|",
    ]
    for factor in (0.9, 1.3):
        T = factor * path.duration
        scaling, t_scale = _median_time(lambda T=T: time_scale(path, T, limits), args.runs)
        _, t_sample = _median_time(lambda s=scaling: retime_samples(path, s), args.runs)
        _, t_proj = _median_time(
            lambda s=scaling: retime_samples(path, s, project=robot.project), args.runs
        )
        lines.append(
            f"| {T:.4f} ({factor}×) | {t_scale:.3f} | {t_sample:.4f} | {t_scale + t_sample:.3f} "
            f"| {t_proj:.4f} |"
        )
    text = "\n".join(lines) + "\n"
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text, end="")
    return text


if __name__ == "__main__":
    main()
