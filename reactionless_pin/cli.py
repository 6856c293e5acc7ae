"""The ``reactionless`` command.

Exit codes: 0 success, 1 planning/solver failure, 2 bad input. Errors are one
line; ``--debug`` shows the traceback. Output files are written atomically, so
a failed command leaves none behind.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import traceback
from pathlib import Path

import numpy as np

from . import __version__
from .errors import InputError, ReactionlessError, SolverError


def _progress_bar(enabled: bool, time_limit: float):
    """A tqdm bar on a terminal (nodes, best distance, elapsed / limit); None otherwise."""
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=None, unit=" nodes", file=sys.stderr, leave=False, dynamic_ncols=True)

    def update(nodes: int, best: float, elapsed: float) -> None:
        bar.n = nodes
        bar.set_postfix_str(f"best {best:.4f} rad, {elapsed:.1f}/{time_limit:.0f} s", refresh=False)
        bar.refresh()

    return bar, update


def cmd_plan(args) -> int:
    from .pipeline import plan_scenario

    quiet = args.quiet or args.json or not sys.stderr.isatty()
    bar, update = _progress_bar(not quiet, 60.0)
    try:
        outcome = plan_scenario(args.scenario, seed=args.seed, progress=update)
    finally:
        if bar is not None:
            bar.close()
    outcome.trajectory.save(args.out)
    if args.json:
        print(json.dumps(outcome.summary(str(args.out)), indent=2, default=_json_default))
    else:
        print(outcome.format(str(args.out)))
    return 0


def cmd_check(args) -> int:
    from .robot import SpaceRobot
    from .trajectory import Trajectory

    traj = Trajectory.load(args.trajectory)
    urdf = args.robot or traj.meta.get("urdf")
    if not urdf:
        raise InputError(f"{args.trajectory} names no URDF in its metadata; pass --robot URDF")
    robot = SpaceRobot.from_urdf(urdf, planar=traj.meta.get("planar"))
    report = traj.check(robot)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2, default=_json_default))
    else:
        print(report.format())
    return 0 if report.limits_ok else 1


def cmd_info(args) -> int:
    from .robot import SpaceRobot

    robot = SpaceRobot.from_urdf(args.urdf)
    masses = {
        robot.model.names[i]: robot.model.inertias[i].mass for i in range(1, robot.model.njoints)
    }
    theta = np.zeros(robot.n)
    info = {
        "urdf": str(robot.urdf_path),
        "planar": robot.planar,
        "plane_normal": None if robot.plane_normal is None else robot.plane_normal.tolist(),
        "joints": [
            {
                "name": name,
                "lower": float(robot.lower[i]),
                "upper": float(robot.upper[i]),
                "velocity": float(robot.velocity_limit[i]),
                "effort": float(robot.effort_limit[i]),
            }
            for i, name in enumerate(robot.joint_names)
        ],
        "body_masses": masses,
        "total_mass": robot.total_mass,
        "reaction_constraints": robot.n_constraints,
        "null_space_dimension": robot.null_space_dimension(theta),
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"robot        {robot.urdf_path}")
    kind = f"planar (normal {info['plane_normal']})" if robot.planar else "spatial"
    print(f"kind         {kind}")
    print(f"total mass   {robot.total_mass:.3f} kg")
    print(f"joints       {robot.n} (in order):")
    for j in info["joints"]:
        print(
            f"  {j['name']:<20} [{j['lower']:+.4f}, {j['upper']:+.4f}] rad, "
            f"{j['velocity']:.3g} rad/s, {j['effort']:.3g} N m"
        )
    print("body masses:")
    for name, mass in masses.items():
        print(f"  {name:<20} {mass:.3f} kg")
    print(
        f"null space   dimension {info['null_space_dimension']} "
        f"({robot.n} joints - {robot.n_constraints} base-rotation constraints)"
    )
    return 0


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reactionless",
        description="Reactionless motion planning for free-floating space robots.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("plan", help="plan a scenario (TOML file or built-in name)")
    p.add_argument("scenario", help="scenario file, or a built-in name such as planar_table1")
    p.add_argument("--out", required=True, type=Path, help="trajectory file to write (.npz)")
    p.add_argument("--seed", type=int, default=None, help="override planner.seed")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("check", help="check a trajectory: base rate, limits, start/capture")
    p.add_argument("trajectory", type=Path)
    p.add_argument("--robot", help="URDF (default: the one named in the file)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("info", help="joints, masses and null-space dimension of a URDF")
    p.add_argument("urdf", help="URDF file or built-in robot name")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_info)
    return parser


def _on_signal(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``reactionless`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, _on_signal)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("reactionless: interrupted; no output written", file=sys.stderr)
        return 130
    except ReactionlessError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"reactionless: error: {_one_line(exc)}", file=sys.stderr)
        return 1 if isinstance(exc, SolverError) else 2
    except Exception as exc:  # a bug: still one line unless --debug
        if args.debug:
            traceback.print_exc()
        print(
            f"reactionless: internal error: {type(exc).__name__}: {_one_line(exc)} "
            f"(rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
