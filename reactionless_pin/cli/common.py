"""What the verb modules share: flags, the trajectory argument, JSON, progress bars."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..files import json_default_or_text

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


def load_trajectory(args: argparse.Namespace):
    """The trajectory of ``args.trajectory`` and its robot (``--robot``, else the recorded one).

    Raises:
        TrajectoryFileError: The file violates the contract.
        InputError: No URDF given or recorded; the robot's joints are not the file's.
        RobotError: The URDF does not load.
    """
    from ..trajectory import Trajectory

    traj = Trajectory.load(args.trajectory)
    robot = traj.record.robot(args.robot, joints=traj.joint_names, where=args.trajectory)
    return traj, robot


def print_json(data: Any) -> None:
    """Print ``data`` as indented JSON (numpy values and paths included)."""
    print(json.dumps(data, indent=2, default=json_default_or_text))


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to draw a progress bar: stderr is a terminal, and neither --quiet nor --json."""
    return not (args.quiet or getattr(args, "json", False)) and sys.stderr.isatty()


def progress_bar(total: int | None, unit: str, *, leave: bool = False):
    """A tqdm bar on stderr; it disappears when closed unless ``leave``."""
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, file=sys.stderr, leave=leave, dynamic_ncols=True)
