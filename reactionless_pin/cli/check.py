"""``reactionless check TRAJ.npz``: the independent check of a trajectory file.

Base rate recomputed from the CRBA momentum equations, limits on finite
differences of the samples, start and capture errors, clearance with the
recorded scenario's collision model. A file of another program may lack
``qd``/``qdd`` (finite differences), ``base`` (from the COM) and its limits
(``--acceleration``, ``--jerk``; ``--velocity`` defaults to the URDF's); the
report notes what was computed. Exit code 0 when it passes, 1 when not.
"""

from __future__ import annotations

import argparse

from .common import add_flags, add_limits, add_trajectory, given_limits, load_trajectory, print_json


def register(subparsers) -> None:
    """Add ``check`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("check", help="check a trajectory: base rate, limits, start/capture")
    add_trajectory(p)
    add_limits(p)
    add_flags(p, "json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report (with the notes on what the file lacked); exit 0 if it passes, 1 if not."""
    traj, robot = load_trajectory(args, notes=False)
    limits = given_limits(args, traj, robot)
    report = traj.check(robot, limits=limits, collision=traj.record.collision_model(robot))
    if args.json:
        print_json(report.to_dict())
    else:
        print(report.format())
    return 0 if report.ok else 1
