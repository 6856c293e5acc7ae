"""``reactionless compose ARM [ARM2] --out ROBOT.urdf``: example-robot-data arms on a box bus."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .common import add_flags


def register(subparsers) -> None:
    """Add ``compose`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    from ..robot_data import ARMS, MOUNTS

    p = subparsers.add_parser(
        "compose", help="mount two example-robot-data arms on a box bus (URDF)"
    )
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
    add_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the URDF and print its joints, null space and mass; exit code 0.

    Raises:
        InputError: More than two arms, or a bad size, mass or output folder.
    """
    from ..compose import compose_dual_arm
    from ..robot import SpaceRobot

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
        f"{robot.null_space_dimension()}, total mass {robot.total_mass:.2f} kg"
    )
    return 0
