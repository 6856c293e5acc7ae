"""``reactionless retime TRAJ.npz --duration T --out OUT.npz``: paper Section IV's time scaling.

The retimed trajectory must pass the independent check (limits and, with the
recorded scenario's collision model, clearance) before it is written: exit code
1 with a one-line reason and no file otherwise.

A duration T that no scaling is found for: exit code 2 only with a proof, when T is
below the lower bound of every scaling of the path (the convex minimum-time program
without the jerk limit, :mod:`reactionless_pin.topp`); exit code 1 when T lies
between that bound and the shortest scaling the local minimum-time solve finds (both
are printed). ``--min-duration`` writes that shortest scaling found. No file either way.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import check_interrupt
from .common import add_flags, add_trajectory, load_trajectory, print_json


def register(subparsers) -> None:
    """Add ``retime`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "retime", help="retime a trajectory to a capture time (paper Section IV)"
    )
    add_trajectory(p)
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
    add_flags(p, "json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Retime, check, write; exit code 0 (failures raise and map to 1 or 2)."""
    from ..pipeline import verify_trajectory
    from ..retime import retime_trajectory

    traj, robot = load_trajectory(args)
    result = retime_trajectory(
        robot,
        traj,
        None if args.min_duration else args.duration,
        k=args.k,
        enforce_jerk=not args.no_jerk,
        original=args.trajectory.resolve(),
    )
    check_interrupt()
    verify_trajectory(result.trajectory, robot, collision=traj.record.collision_model(robot))
    check_interrupt()
    result.trajectory.save(args.out)
    _report(args, traj, result.scaling)
    return 0


def _report(args: argparse.Namespace, traj, scaling) -> None:
    """Print what was done: a line, or the summary as JSON with ``--json``."""
    if args.json:
        print_json(
            {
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
        )
        return
    print(
        f"retimed {args.trajectory} from {traj.duration:.4f} s to {scaling.T:.9f} s "
        f"(k = {scaling.k}, {scaling.status}, max violation {scaling.max_violation:.1e}, "
        f"solved in {scaling.solve_time:.3f} s)\nwrote {args.out}"
    )
