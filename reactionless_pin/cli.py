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
from .files import json_default_or_text


def _progress_bar(enabled: bool, time_limit: float):
    """A tqdm bar on a terminal (nodes, best distance, elapsed / limit); None otherwise."""
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=None, unit=" nodes", file=sys.stderr, leave=False, dynamic_ncols=True)

    def update(nodes: int, best: float, elapsed: float) -> None:
        check_interrupt()
        bar.n = nodes
        bar.set_postfix_str(f"best {best:.4f} rad, {elapsed:.1f}/{time_limit:.0f} s", refresh=False)
        bar.refresh()

    return bar, update


def cmd_plan(args) -> int:
    from .pipeline import plan_scenario

    quiet = args.quiet or args.json or not sys.stderr.isatty()
    bar, update = _progress_bar(not quiet, 60.0)

    def progress(nodes: int, best: float, elapsed: float) -> None:
        check_interrupt()
        if update is not None:
            update(nodes, best, elapsed)

    try:
        outcome = plan_scenario(args.scenario, seed=args.seed, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    check_interrupt()
    outcome.trajectory.save(args.out)
    if args.json:
        print(json.dumps(outcome.summary(str(args.out)), indent=2, default=json_default_or_text))
    else:
        print(outcome.format(str(args.out)))
    return 0


def cmd_check(args) -> int:
    from .trajectory import Trajectory

    traj = Trajectory.load(args.trajectory)
    robot = traj.record.robot(args.robot, joints=traj.joint_names, where=args.trajectory)
    report = traj.check(robot, collision=traj.record.collision_model(robot))
    if args.json:
        print(json.dumps(report.to_dict(), indent=2, default=json_default_or_text))
    else:
        print(report.format())
    return 0 if report.ok else 1


def cmd_retime(args) -> int:
    from .retime import retime_trajectory
    from .trajectory import Trajectory

    traj = Trajectory.load(args.trajectory)
    robot = traj.record.robot(args.robot, joints=traj.joint_names, where=args.trajectory)
    duration = None if args.min_duration else args.duration
    result = retime_trajectory(
        robot,
        traj,
        duration,
        k=args.k,
        enforce_jerk=not args.no_jerk,
        original=args.trajectory.resolve(),
    )
    check_interrupt()
    result.trajectory.save(args.out)
    scaling = result.scaling
    summary = {
        "out": str(args.out),
        "duration": scaling.T,
        "original_duration": traj.duration,
        "k": scaling.k,
        "status": scaling.status,
        "max_violation": scaling.max_violation,
        "acceleration_ratio": scaling.acceleration_ratio,
        "jerk_ratio": scaling.jerk_ratio,
        "solve_time": scaling.solve_time,
    }
    if args.json:
        print(json.dumps(summary, indent=2, default=json_default_or_text))
    else:
        print(
            f"retimed {args.trajectory} from {traj.duration:.4f} s to {scaling.T:.9f} s "
            f"(k = {scaling.k}, {scaling.status}, max violation {scaling.max_violation:.1e}, "
            f"solved in {scaling.solve_time:.3f} s)\nwrote {args.out}"
        )
    return 0


def cmd_compose(args) -> int:
    from .compose import compose_dual_arm
    from .robot import SpaceRobot

    if len(args.arm) > 2:
        raise InputError(f"compose mounts one or two arms, got {len(args.arm)}: {args.arm}")
    arm = args.arm[0] if len(args.arm) == 1 else tuple(args.arm)
    path = compose_dual_arm(
        arm,
        out=args.out,
        base_size=tuple(args.base_size),
        base_mass=args.base_mass,
        mount=args.mount,
        name=args.name,
    )
    robot = SpaceRobot.from_urdf(path)
    print(
        f"wrote {path}: {robot.n} joints, null space dimension "
        f"{robot.null_space_dimension(np.zeros(robot.n))}, total mass {robot.total_mass:.2f} kg"
    )
    return 0


def _capture_singularity(args, robot) -> dict | None:
    """With ``--scenario``: the stacked [J; R] at its capture configuration."""
    if not args.scenario:
        return None
    from .capture import SINGULARITY_WARNING, solve_capture, stacked_singular_values
    from .scenario import load_scenario, validate_against

    sc = load_scenario(args.scenario)
    validate_against(sc, robot)
    cap = sc.capture
    frames = list(sc.robot.end_effectors)
    theta = (
        cap.joints
        if cap.joints is not None
        else solve_capture(
            robot, sc.start, frames, ee_position=cap.ee_position, ee_orientation=cap.ee_orientation
        ).theta
    )
    sv = stacked_singular_values(robot, theta, frames)
    return {
        "scenario": sc.name,
        "smallest_singular_value": float(sv[-1]),
        "near_singularity": bool(sv[-1] < SINGULARITY_WARNING),
        "threshold": SINGULARITY_WARNING,
    }


def cmd_info(args) -> int:
    from .robot import SpaceRobot

    robot = SpaceRobot.from_urdf(args.urdf)
    singular = _capture_singularity(args, robot)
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
        "capture": singular,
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
    if singular is not None:
        print(
            f"capture      smallest singular value of [J; R] (unit rows) "
            f"{singular['smallest_singular_value']:.3e} at the capture of {singular['scenario']}"
        )
        if singular["near_singularity"]:
            print(
                f"warning: the capture configuration is near a dynamic singularity (smallest "
                f"singular value {singular['smallest_singular_value']:.3e} < "
                f"{singular['threshold']:g}); move the capture state away from it",
                file=sys.stderr,
            )
    return 0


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

    p = sub.add_parser("retime", help="retime a trajectory to a capture time (paper Section IV)")
    p.add_argument("trajectory", type=Path)
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--duration", type=float, help="capture time T [s]")
    group.add_argument("--min-duration", action="store_true", help="the shortest reachable T")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("-k", type=int, default=10, help="segment boundaries (k - 1 segments), >= 2")
    p.add_argument(
        "--no-jerk",
        action="store_true",
        help="bound only acceleration and velocity (the paper's program), not the jerk",
    )
    p.add_argument("--robot", help="URDF (default: the one named in the file)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_retime)

    from .compose import MOUNTS
    from .robot_data import ARMS

    p = sub.add_parser("compose", help="mount two example-robot-data arms on a box bus (URDF)")
    p.add_argument("arm", nargs="+", choices=sorted(ARMS), metavar="ARM", help="ARM or ARM1 ARM2")
    p.add_argument("--out", "-o", type=Path, required=True)
    p.add_argument(
        "--base-size", type=float, nargs=3, metavar=("X", "Y", "Z"), default=(0.6, 0.6, 0.6)
    )
    p.add_argument("--base-mass", type=float, default=60.0, help="bus mass [kg]")
    p.add_argument(
        "--mount", choices=sorted(MOUNTS), default="y", help="axis of the mounting faces"
    )
    p.add_argument("--name")
    p.set_defaults(func=cmd_compose)

    from .batch import register as register_batch
    from .simulate import register as register_simulate
    from .viz import commands as viz_commands

    register_simulate(sub)
    viz_commands.register(sub)
    register_batch(sub)

    p = sub.add_parser("info", help="joints, masses and null-space dimension of a URDF")
    p.add_argument("urdf", help="URDF file or built-in robot name")
    p.add_argument(
        "--scenario", help="also check its capture configuration for a dynamic singularity"
    )
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_info)
    return parser


#: Set by SIGINT/SIGTERM. Some libraries swallow KeyboardInterrupt (trimesh's
#: optional imports, CasADi during an IPOPT solve), so long commands also poll it.
_interrupted = False


def _on_signal(signum, frame):
    global _interrupted
    _interrupted = True
    raise KeyboardInterrupt


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if a signal arrived, even if a library swallowed it."""
    if _interrupted:
        raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``reactionless`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    global _interrupted
    _interrupted = False
    previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _run(args)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _run(args) -> int:
    """Run a parsed command; map errors to one line and an exit code."""
    try:
        code = args.func(args)
        check_interrupt()
        return code
    except KeyboardInterrupt:
        print("reactionless: interrupted; no output written", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `reactionless check ... | head`
        sys.stderr.close()
        return 0
    except ReactionlessError as exc:
        if _interrupted:  # a solver turned the interrupt into a failure
            print("reactionless: interrupted; no output written", file=sys.stderr)
            return 130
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
