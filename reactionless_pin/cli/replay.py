"""``reactionless replay TRAJ.npz [--html OUT.html] [--at T] [--open]``: meshcat in the browser.

Without ``--html``, serve the replay on 127.0.0.1, print its URL and serve until
Ctrl-C (exit 0); with ``--html``, write the self-contained page and exit.
Errors are :class:`~reactionless_pin.errors.InputError` subclasses (a contract
violation of the file, a robot whose joints are not the file's, a missing output
folder): exit code 2.
"""

from __future__ import annotations

import argparse
import logging
import time
import webbrowser
from pathlib import Path

from .common import add_flags, add_trajectory, load_trajectory


def register(subparsers) -> None:
    """Add ``replay`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("replay", help="replay a trajectory in the browser (meshcat)")
    add_trajectory(p)
    p.add_argument("--html", type=Path, help="write a self-contained page instead of serving")
    p.add_argument(
        "--at",
        type=float,
        default=None,
        metavar="T",
        help="show the robot at time T [s], animation paused (default: play from t = 0)",
    )
    p.add_argument("--open", action="store_true", help="open the live replay in a browser")
    add_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Serve the replay until Ctrl-C, or write it with ``--html``; exit code 0."""
    from ..viz.replay import export_html, serve

    traj, robot = load_trajectory(args)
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
        # Short sleeps: Ctrl-C may be delivered to a server or ZeroMQ thread, and Python
        # raises KeyboardInterrupt in the main thread only when it next runs Python code
        # (a long sleep would then hold the replay open for its whole length).
        while True:
            time.sleep(0.2)
    except KeyboardInterrupt:  # the way to stop it: a success, not an interruption
        from . import consume_interrupt

        consume_interrupt()
        print("replay stopped", flush=True)
    finally:
        live.close()
    return 0
