"""``reactionless check TRAJ.npz``: the independent check of a trajectory file.

Base rate recomputed from the CRBA momentum equations, limits on finite
differences of the samples, start and capture errors, clearance with the
recorded scenario's collision model. Exit code 0 when it passes, 1 when not.
"""

from __future__ import annotations

import argparse

from .common import add_flags, add_trajectory, load_trajectory, print_json


def register(subparsers) -> None:
    """Add ``check`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("check", help="check a trajectory: base rate, limits, start/capture")
    add_trajectory(p)
    add_flags(p, "json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report; exit code 0 if it passes, 1 if not."""
    traj, robot = load_trajectory(args)
    report = traj.check(robot, collision=traj.record.collision_model(robot))
    if args.json:
        print_json(report.to_dict())
    else:
        print(report.format())
    return 0 if report.ok else 1
