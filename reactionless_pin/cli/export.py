"""``reactionless export TRAJ.npz --csv OUT.csv | --ros OUT.yaml``: other programs' formats.

CSV: one row per sample, the columns of :mod:`reactionless_pin.exchange` (read
back by ``reactionless import``); ROS: a ``trajectory_msgs/JointTrajectory``
message as YAML.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_flags, add_trajectory, load_trajectory


def register(subparsers) -> None:
    """Add ``export`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "export", help="write a trajectory as CSV or as a ROS JointTrajectory (YAML)"
    )
    add_trajectory(p)
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--csv", type=Path, metavar="OUT.csv", help="CSV, one row per sample")
    group.add_argument(
        "--ros", type=Path, metavar="OUT.yaml", help="trajectory_msgs/JointTrajectory as YAML"
    )
    add_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the file; exit code 0."""
    from ..exchange import export_csv, export_ros

    traj, _ = load_trajectory(args)
    out = export_csv(traj, args.csv) if args.csv else export_ros(traj, args.ros)
    print(f"wrote {out} ({traj.t.size} samples, {len(traj.joint_names)} joints)")
    return 0
