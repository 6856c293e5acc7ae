"""``reactionless plot TRAJ.npz --out FIG.png [--original ORIG.npz]``: the paper's figures.

For a retimed file (one that records a time scaling) the set includes the time
scaling, compared with ``--original`` or the recorded original when it is found.
Errors are :class:`~reactionless_pin.errors.InputError` subclasses: exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import add_flags, add_limits, add_trajectory, given_limits, load_trajectory


def register(subparsers) -> None:
    """Add ``plot`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("plot", help="the paper's figures of a trajectory (matplotlib)")
    add_trajectory(p)
    p.add_argument("--out", required=True, type=Path, help="figure to write (.png, .pdf, .svg)")
    p.add_argument(
        "--original",
        type=Path,
        help="trajectory before retiming (default: meta['original'] of a retimed file)",
    )
    add_limits(p)
    add_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the figure set; exit code 0."""
    from ..viz.figures import save_figures

    traj, robot = load_trajectory(args)
    original = _original(traj, args.trajectory, args.original)
    limits = _limits(args, traj, robot)
    out = save_figures(robot, traj, args.out, original=original, limits=limits)
    print(f"wrote {out}")
    return 0


def _limits(args: argparse.Namespace, traj, robot):
    """The limits to draw: recorded or given (flags win); None if neither says them all."""
    if traj.record.bounds is None and (args.acceleration is None or args.jerk is None):
        return None
    return given_limits(args, traj, robot)


def _original(traj, path: Path, given: Path | None):
    """The trajectory before retiming: ``given``, else the recorded original; None if neither.

    A relative recorded original is looked up from the current folder, then
    from the retimed file's folder. If it exists in neither, a note goes to
    stderr and the figure shows the scaling function without the comparison.

    Raises:
        TrajectoryFileError: The original file violates the contract.
    """
    from ..trajectory import Trajectory

    if given is not None:
        return Trajectory.load(given)
    named = traj.record.original
    if traj.record.time_scaling is None or not named:
        return None
    candidates = [Path(named)] if Path(named).is_absolute() else [Path(named), path.parent / named]
    for candidate in candidates:
        if candidate.is_file():
            return Trajectory.load(candidate)
    print(
        f"reactionless: note: {path} was retimed from {named}, which is not found (looked at "
        f"{', '.join(map(str, candidates))}); plotting the scaling without the original "
        f"velocities; pass --original ORIG.npz to compare",
        file=sys.stderr,
    )
    return None
