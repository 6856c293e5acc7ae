"""The ``reactionless replay`` and ``reactionless plot`` commands.

``register(subparsers)`` adds both to the ``reactionless`` parser; each sets
``func`` to a function of the parsed arguments that returns the exit code.
Errors are raised as :class:`~reactionless_pin.errors.InputError` subclasses
(a contract violation of the file, a robot whose joints are not the file's, a
missing output folder); the command line turns them into one line and exit 2.

* ``replay TRAJ.npz [--robot URDF] [--html OUT.html] [--at T] [--open]``: without
  ``--html``, serve the replay on 127.0.0.1, print its URL and serve until Ctrl-C
  (exit 0); with ``--html``, write the self-contained page and exit.
* ``plot TRAJ.npz --out FIG.png [--robot URDF] [--original ORIG.npz]``: the
  figure set; for a retimed file (one that records a time scaling) also the
  time scaling, compared with ``--original`` or the recorded original when it
  is found.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
import webbrowser
from pathlib import Path

from ..trajectory import Trajectory
from . import robot_for


def register(subparsers) -> None:
    """Add the ``replay`` and ``plot`` subcommands to an ``add_subparsers()`` object."""
    p = subparsers.add_parser("replay", help="replay a trajectory in the browser (meshcat)")
    p.add_argument("trajectory", type=Path, help="trajectory file (.npz)")
    p.add_argument("--robot", help="URDF or built-in robot (default: the one named in the file)")
    p.add_argument("--html", type=Path, help="write a self-contained page instead of serving")
    p.add_argument(
        "--at",
        type=float,
        default=None,
        metavar="T",
        help="show the robot at time T [s], animation paused (default: play from t = 0)",
    )
    p.add_argument("--open", action="store_true", help="open the live replay in a browser")
    p.set_defaults(func=cmd_replay)

    p = subparsers.add_parser("plot", help="the paper's figures of a trajectory (matplotlib)")
    p.add_argument("trajectory", type=Path, help="trajectory file (.npz)")
    p.add_argument("--out", required=True, type=Path, help="figure to write (.png, .pdf, .svg)")
    p.add_argument("--robot", help="URDF or built-in robot (default: the one named in the file)")
    p.add_argument(
        "--original",
        type=Path,
        help="trajectory before retiming (default: meta['original'] of a retimed file)",
    )
    p.set_defaults(func=cmd_plot)


def cmd_replay(args: argparse.Namespace) -> int:
    """Serve the replay until Ctrl-C, or write it with ``--html``; exit code 0."""
    from .replay import export_html, serve

    traj = Trajectory.load(args.trajectory)
    robot = robot_for(traj, args.robot)
    if args.html is not None:
        scene = export_html(robot, traj, args.html, at_time=args.at)
        print(
            f"wrote {args.html} ({scene.frames} frames at {scene.fps:g} fps, "
            f"{traj.duration:.3f} s); open it in a browser, no server needed"
        )
        return 0
    logging.getLogger("tornado.access").setLevel(logging.ERROR)  # no favicon 404 lines
    live = serve(robot, traj, at_time=args.at)
    try:
        print(f"replay of {args.trajectory} at {live.url} (Ctrl-C to stop)", flush=True)
        if args.open:
            webbrowser.open(live.url, new=2)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("replay stopped", flush=True)
    finally:
        live.close()
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """Write the figure set; exit code 0."""
    from .figures import save_figures

    traj = Trajectory.load(args.trajectory)
    robot = robot_for(traj, args.robot)
    original = _original(traj, args.trajectory, args.original)
    out = save_figures(robot, traj, args.out, original=original)
    print(f"wrote {out}")
    return 0


def _original(traj: Trajectory, path: Path, given: Path | None) -> Trajectory | None:
    """The trajectory before retiming: ``given``, else the recorded original; None if neither.

    A relative recorded original is looked up from the current folder, then
    from the retimed file's folder. If it exists in neither, a note goes to
    stderr and the figure shows the scaling function without the comparison.

    Raises:
        TrajectoryFileError: The original file violates the contract.
    """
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
