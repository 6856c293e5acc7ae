"""``reactionless check TRAJ.npz``: the independent check of a trajectory file.

Base rate recomputed from the CRBA momentum equations, limits on finite
differences of the samples, start and capture errors, clearance with the
recorded scenario's collision model. Exit code 0 when it passes, 1 when not.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_flags, print_json


def register(subparsers) -> None:
    """Add ``check`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("check", help="check a trajectory: base rate, limits, start/capture")
    p.add_argument("trajectory", type=Path)
    p.add_argument("--robot", help="URDF (default: the one named in the file)")
    add_flags(p, "json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report; exit code 0 if it passes, 1 if not."""
    from ..trajectory import Trajectory

    traj = Trajectory.load(args.trajectory)
    robot = traj.record.robot(args.robot, joints=traj.joint_names, where=args.trajectory)
    report = traj.check(robot, collision=traj.record.collision_model(robot))
    if args.json:
        print_json(report.to_dict())
    else:
        print(report.format())
    return 0 if report.ok else 1
