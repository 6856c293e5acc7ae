"""``reactionless import IN.csv --robot URDF --out TRAJ.npz``: a CSV trajectory in.

The CSV layout is that of ``reactionless export --csv``
(:mod:`reactionless_pin.exchange`): columns named by joint, in any order;
``qd``/``qdd`` and the base are optional (computed, and noted on stderr). The
written file records the robot only: check it with ``--acceleration``/``--jerk``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import add_flags


def register(subparsers) -> None:
    """Add ``import`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("import", help="read a CSV trajectory into a trajectory file")
    p.add_argument("csv", type=Path, help="CSV file (the layout of `reactionless export --csv`)")
    p.add_argument("--robot", required=True, help="URDF or built-in robot the CSV is for")
    p.add_argument("--out", required=True, type=Path, help="trajectory file to write (.npz)")
    add_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read, validate, write; exit code 0."""
    from ..exchange import import_csv
    from ..robot import SpaceRobot

    traj = import_csv(args.csv, SpaceRobot.from_urdf(args.robot))
    for note in traj.notes:
        print(f"reactionless: note: {args.csv}: {note}", file=sys.stderr)
    traj.save(args.out)
    print(f"wrote {args.out} ({traj.t.size} samples over {traj.duration:.3f} s)")
    return 0
