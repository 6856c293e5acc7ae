"""``reactionless generate --count N --seed S --out DIR``: a suite of generated problems.

Each problem is a random robot, a scenario and its witness of feasibility
(:func:`reactionless_pin.problems.write_suite`), one folder each, with the index
``suite.json``. The same count and seed give the same files, byte for byte.

``DIR`` must not exist yet, or be an empty folder: problems of another suite
would otherwise sit beside an index that does not list them. The suite is
written into a temporary folder beside ``DIR`` and renamed at the end, so a
failed or interrupted run leaves nothing. Exit code 0; 2 for bad input (count <
1, a negative seed, ``DIR`` not empty, its parent missing or not writable); 1 if
a problem finds no verified candidate.
"""

from __future__ import annotations

import argparse
import json
from contextlib import ExitStack
from pathlib import Path

from . import check_interrupt
from .common import add_flags, print_json, progress_bar, show_progress


def register(subparsers) -> None:
    """Add ``generate`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "generate",
        help="write a suite of random robots and problems, each with its witness of feasibility",
        description=(
            "Generate random space robots (one to three arms, planar and spatial) with a "
            "scenario and a witness (a reactionless motion from the start at rest to the "
            "capture state, within the limits) each; every witness is verified from the "
            "written files. DIR must be new or empty."
        ),
    )
    p.add_argument("--count", type=int, required=True, metavar="N", help="number of problems")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="suite seed (>= 0)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="new or empty folder")
    add_flags(p, "json", "quiet")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the suite; exit code 0 (failures raise and map to 1 or 2)."""
    from ..files import atomic_folder
    from ..problems import INDEX_FILE, write_suite

    bar = progress_bar(args.count, " problems") if show_progress(args) else None
    try:
        with ExitStack() as stack:
            folder = stack.enter_context(atomic_folder(args.out))
            write_suite(folder, args.count, args.seed, progress=_progress(bar))
            check_interrupt()
    finally:
        if bar is not None:
            bar.close()
    index = json.loads((args.out / INDEX_FILE).read_text())
    if args.json:
        print_json({"out": str(args.out), **index})
    else:
        _print_index(args.out, index)
    return 0


def _progress(bar):
    """``write_suite``'s progress callback: polls for signals, updates the bar if there is one."""

    def progress(done: int, count: int, problem) -> None:
        check_interrupt()
        if bar is not None:
            bar.set_postfix_str(problem.name, refresh=False)
            bar.update(1)

    return progress


def _print_index(out: Path, index: dict) -> None:
    """One line per problem, then where the suite is."""
    for row in index["problems"]:
        print(
            f"{row['name']:<28} {row['joints']:>2} joints, null space "
            f"{row['null_space_dimension']}, witness {row['witness_duration']:.2f} s"
        )
    from ..problems import INDEX_FILE

    print(f"wrote {out}: {index['count']} problems (seed {index['seed']}), index {INDEX_FILE}")
