"""Issue 25's servicer: a 6-joint spatial robot to captures 0.4 rad from its start.

The robot is the built-in ``spatial_dual_arm`` (two 3-joint arms on a bus, a
3-dimensional reactionless null space). From the start of ``spatial_capture``, each
problem's capture state lies ``--distance`` rad away (max-norm) in a random direction
of joint space, with a random reactionless capture velocity (``--speed`` rad/s at most);
states that leave the joint limits or collide are drawn again. Each problem is planned
with the default settings, as a user would: ``reactionless plan`` in a fresh process,
the default time budget. The table says which plan, in how long, and for how long a
motion; every plan passes the command's own check (exit 0) or it counts as failed.

Usage:
    .venv/bin/python benchmarks/servicer.py [--count 10] [--seed 0] [--distance 0.4]
        [--speed 0.05]

Writes benchmarks/results/servicer.md (assembled into RESULTS.md by report.py).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, revision  # noqa: E402

from reactionless_pin.collision import CollisionModel  # noqa: E402
from reactionless_pin.robot import SpaceRobot  # noqa: E402

ROBOT = "spatial_dual_arm"
END_EFFECTORS = ["arm1_ee", "arm2_ee"]
#: spatial_capture's start [rad].
START = np.array([2.3562, -0.2618, -2.8798, 0.7854, -0.2618, -0.2618])


def captures(count: int, seed: int, distance: float, speed: float):
    """(joints, joint velocity) of ``count`` capture states (module docstring)."""
    robot = SpaceRobot.from_urdf(ROBOT)
    collision = CollisionModel.from_robot(robot)
    rng = np.random.default_rng(seed)
    com = robot.com_offset(START)
    out = []
    while len(out) < count:
        direction = rng.normal(size=robot.n)
        theta = START + distance * direction / np.abs(direction).max()
        if np.any(theta < robot.lower) or np.any(theta > robot.upper):
            continue
        if not collision.is_free(theta, com):  # com: the system's, fixed (eq. 4)
            continue
        basis = robot.null_space_basis(theta)
        velocity = basis @ rng.normal(size=basis.shape[1])
        out.append((theta, speed * velocity / np.abs(velocity).max()))
    return out


def scenario(name: str, theta: np.ndarray, velocity: np.ndarray) -> str:
    """A scenario TOML with the defaults but the robot, the two states and the limits."""

    def vector(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    return "\n".join(
        [
            f'name = "{name}"',
            "[robot]",
            f'urdf = "{ROBOT}"',
            f"end_effectors = {json.dumps(END_EFFECTORS)}",
            "[start]",
            f"joints = {vector(START)}",
            "[capture]",
            f"joints = {vector(theta)}",
            f"joint_velocity = {vector(velocity)}",
            "[limits]",
            "acceleration = 1.0",
            "jerk = 10.0",
            "",
        ]
    )


def plan(path: Path) -> dict:
    """``reactionless plan`` of one scenario in a fresh process: exit code, wall time, the
    plan's duration, and what the optimization did (``--json``)."""
    out = path.with_suffix(".npz")
    argv = [sys.executable, "-m", "reactionless_pin.cli", "plan", str(path), "--out", str(out),
            "--json", "--quiet"]  # fmt: skip
    started = time.perf_counter()
    proc = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - started
    row = {"exit": proc.returncode, "wall": wall, "duration": None, "search": None,
           "optimization": "", "reason": ""}  # fmt: skip
    if proc.returncode != 0:
        row["reason"] = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return row
    row["duration"] = float(np.load(out)["t"][-1])
    optimization = json.loads(proc.stdout)["planner"].get("optimization") or {}
    row["search"] = optimization.get("search_duration")
    row["optimization"] = optimization.get("status", "")
    if "rounds" in optimization:
        row["optimization"] += f", {optimization['rounds']} rounds"
    row["reason"] = optimization.get("reason", "")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--distance", type=float, default=0.4, help="[rad], max-norm")
    parser.add_argument("--speed", type=float, default=0.05, help="[rad/s], max-norm")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="servicer-") as work:
        for k, (theta, velocity) in enumerate(captures(args.count, args.seed, args.distance,
                                                        args.speed)):  # fmt: skip
            path = Path(work) / f"servicer-{k:02d}.toml"
            path.write_text(scenario(path.stem, theta, velocity))
            row = {"problem": path.stem, **plan(path)}
            rows.append(row)
            print(f"{row['problem']}  exit {row['exit']}  {row['wall']:.2f} s  "
                  f"T {row['duration']}  {row['optimization']}  {row['reason']}",
                  flush=True)  # fmt: skip
    write(rows, args)


def write(rows: list[dict], args: argparse.Namespace) -> None:
    ok = [r for r in rows if r["exit"] == 0]
    optimized = [r for r in ok if r["optimization"].startswith("optimized")]
    walls = sorted(r["wall"] for r in ok)
    lines = [
        "## Issue 25's servicer: a 6-joint spatial robot, captures 0.4 rad away "
        "(`benchmarks/servicer.py`)",
        "",
        f"Machine: {machine_line()}",
        "",
        f"Source: {revision()}",
        "",
        f"Command: `.venv/bin/python benchmarks/servicer.py --count {args.count} --seed "
        f"{args.seed} --distance {args.distance} --speed {args.speed}`",
        "",
        f"`{ROBOT}` from spatial_capture's start to {args.count} capture states "
        f"{args.distance} rad away (max-norm, random directions, random reactionless capture "
        f"velocities up to {args.speed} rad/s), `reactionless plan` with the default settings "
        "in a fresh process each (the default time budget).",
        "",
        "| problem | exit | command [s] | duration [s] | search plan [s] | optimization | "
        "why not |",
        "|---|---:|---:|---:|---:|---|---|",
    ]
    for r in rows:
        duration = "–" if r["duration"] is None else f"{r['duration']:.2f}"
        search = "–" if r["search"] is None else f"{r['search']:.2f}"
        lines.append(f"| {r['problem']} | {r['exit']} | {r['wall']:.2f} | {duration} | {search} "
                     f"| {r['optimization']} | {r['reason'][:120]} |")  # fmt: skip
    lines += [
        "",
        f"Planned {len(ok)}/{len(rows)} ({len(optimized)} optimized); command time of the "
        f"plans: median {statistics.median(walls):.2f} s, max {max(walls):.2f} s."
        if ok
        else f"Planned 0/{len(rows)}.",
        "",
    ]
    target = RESULTS / "servicer.md"
    target.write_text("\n".join(lines))
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
