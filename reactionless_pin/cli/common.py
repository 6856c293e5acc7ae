"""What the verb modules share: flags, the trajectory argument, JSON, progress bars."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

_FLAG_HELP = {
    "debug": "show tracebacks on errors",
    "quiet": "no progress bar",
    "json": "print the result as JSON",
}


def add_flags(parser: argparse.ArgumentParser, *names: str) -> None:
    """Add ``--debug`` and the named shared flags (``"json"``, ``"quiet"``) to a verb's parser.

    :func:`reactionless_pin.cli.parse_args` accepts the same flags before the
    verb, for the verbs that take them.
    """
    for name in ("debug", *names):
        parser.add_argument(f"--{name}", action="store_true", help=_FLAG_HELP[name])


def add_trajectory(parser: argparse.ArgumentParser) -> None:
    """The trajectory file argument and ``--robot`` (a verb that reads a trajectory)."""
    parser.add_argument("trajectory", type=Path, help="trajectory file (.npz)")
    parser.add_argument(
        "--robot", help="URDF or built-in robot (default: the one named in the file)"
    )


def add_limits(parser: argparse.ArgumentParser) -> None:
    """``--acceleration``/``--jerk``/``--velocity``: limits of a file that records none."""
    for name, unit in (("acceleration", "rad/s^2"), ("jerk", "rad/s^3"), ("velocity", "rad/s")):
        parser.add_argument(
            f"--{name}",
            type=float,
            metavar="VALUE",
            help=f"{name} limit of every joint [{unit}], over the recorded one"
            + ("; default: the URDF's if none is recorded" if name == "velocity" else ""),
        )


def given_limits(args: argparse.Namespace, traj, robot, *, fallback=None):
    """The limits of the file, each overridden by its flag (:func:`add_limits`).

    Args:
        args: The parsed flags.
        traj: The trajectory.
        robot: Its robot.
        fallback: Limits for a file that records none (e.g. ``--scenario``'s), each
            overridden by its flag too.

    Raises:
        InputError: The acceleration or jerk limit is neither recorded nor given.
    """
    if fallback is not None and traj.record.bounds is None:
        flags = {"acceleration": args.acceleration, "jerk": args.jerk, "velocity": args.velocity}
        import numpy as np  # here, so that the command starts without numpy

        given = {k: np.full(robot.n, float(v)) for k, v in flags.items() if v is not None}
        return replace(fallback, **given)
    return traj.record.limits(
        robot, acceleration=args.acceleration, jerk=args.jerk, velocity=args.velocity
    )


def load_trajectory(args: argparse.Namespace, *, notes: bool = True):
    """The trajectory of ``args.trajectory`` and its robot (``--robot``, else the recorded one).

    A file of another program may lack qd, qdd, base or meta
    (:func:`~reactionless_pin.trajectory.open_trajectory`); what was computed and
    which metadata was ignored go to stderr as notes, unless ``notes`` is False
    (a verb that reports them itself).

    Raises:
        TrajectoryFileError: The file violates the contract.
        InputError: No URDF given or recorded; the robot's joints are not the file's.
        RobotError: The URDF does not load.
    """
    from ..trajectory import open_trajectory

    traj, robot = open_trajectory(args.trajectory, args.robot)
    for note in traj.notes if notes else ():
        print(f"reactionless: note: {args.trajectory}: {note}", file=sys.stderr)
    return traj, robot


def print_json(data: Any) -> None:
    """Print ``data`` as indented JSON (numpy values and paths included)."""
    from ..files import json_default_or_text  # numpy: loaded when something is printed

    print(json.dumps(data, indent=2, default=json_default_or_text))


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to draw a progress bar: stderr is a terminal, and neither --quiet nor --json."""
    return not (args.quiet or getattr(args, "json", False)) and sys.stderr.isatty()


def progress_bar(total: int | None, unit: str, *, leave: bool = False):
    """A tqdm bar on stderr; it disappears when closed unless ``leave``."""
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, file=sys.stderr, leave=leave, dynamic_ncols=True)
