"""``reactionless plan SCENARIO --out TRAJ.npz``: plan a scenario, check it, write the file.

Exit code 0 with the file written only when the result passes its independent
check (limits and clearance, :func:`~reactionless_pin.pipeline.verify_trajectory`);
1 with a one-line reason and no file otherwise.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import check_interrupt
from .common import add_flags, print_json, progress_bar, show_progress


def register(subparsers) -> None:
    """Add ``plan`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("plan", help="plan a scenario (TOML file or built-in name)")
    p.add_argument("scenario", help="scenario file, or a built-in name such as planar_table1")
    p.add_argument("--out", required=True, type=Path, help="trajectory file to write (.npz)")
    p.add_argument("--seed", type=int, default=None, help="override planner.seed")
    add_flags(p, "json", "quiet")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plan, check, write; exit code 0 (failures raise and map to 1 or 2)."""
    from ..pipeline import plan_scenario
    from ..scenario import load_scenario

    scenario = load_scenario(args.scenario)
    bar = progress_bar(None, " nodes") if show_progress(args) else None
    try:
        outcome = plan_scenario(
            scenario, seed=args.seed, progress=_progress(bar, scenario.planner.time_limit)
        )
    finally:
        if bar is not None:
            bar.close()
    check_interrupt()
    outcome.trajectory.save(args.out)
    if args.json:
        print_json(outcome.summary(str(args.out)))
    else:
        print(outcome.format(str(args.out)))
    return 0


def _progress(bar, time_limit: float):
    """The planner's progress callback: polls for signals, updates the bar if there is one."""

    def progress(nodes: int, best: float, elapsed: float) -> None:
        check_interrupt()
        if bar is not None:
            bar.n = nodes
            bar.set_postfix_str(
                f"best {best:.4f} rad, {elapsed:.1f}/{time_limit:.0f} s", refresh=False
            )
            bar.refresh()

    return progress
