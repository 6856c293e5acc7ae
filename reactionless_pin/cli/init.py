"""``reactionless init URDF --out SCENARIO.toml``: a commented template scenario that plans.

The template (:func:`~reactionless_pin.template.scenario_template`) lists the
robot's joints in order with their limits, its end-effector candidates, a rest
pose and an example capture, every per-joint vector as a table by joint name.
An existing file is kept unless ``--force``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_flags


def register(subparsers) -> None:
    """Add ``init`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "init", help="write a commented template scenario for a robot (it plans as written)"
    )
    p.add_argument("urdf", help="URDF file or built-in robot name")
    p.add_argument("--out", required=True, type=Path, help="scenario file to write (.toml)")
    p.add_argument("--name", help="scenario name (default: ROBOT-template)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    add_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the template; exit code 0."""
    from ..errors import InputError
    from ..files import atomic_write
    from ..template import scenario_template

    if args.out.exists() and not args.force:
        raise InputError(f"{args.out} exists; pass --force to overwrite it or pick another --out")
    folder = args.out.parent if str(args.out.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"output folder {folder} does not exist; create it or pick another --out")
    text = scenario_template(args.urdf, out=args.out, name=args.name)
    atomic_write(args.out, lambda handle: handle.write(text.encode()))
    print(f"wrote {args.out}; plan it: reactionless plan {args.out} --out traj.npz")
    return 0
