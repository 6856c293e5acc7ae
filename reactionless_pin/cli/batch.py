"""``reactionless batch SCENARIO... --seeds S --out TABLE``: many planning jobs, one table.

Exit code 0 when the batch ran, whatever its jobs did (a failed job is a row
with its reason); 2 for bad input (seeds, sweep, scenario, output, scheduler).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import add_flags, progress_bar, show_progress


def register(subparsers) -> None:
    """Add ``batch`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "batch",
        help="plan many jobs (scenarios x seeds x sweep) on a process pool or a Dask cluster",
        description=(
            "Plan every scenario with every seed (and every combination of a parameter sweep) "
            "on a local process pool, or on a Dask distributed cluster with --scheduler. One "
            "row per job goes to the table (parquet, or CSV for a .csv --out), sorted by "
            "scenario, sweep index and seed; a failed job is recorded with its reason and "
            "never stops the others. Exit code 0 when the batch ran, 2 for bad input."
        ),
    )
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="files or built-in names")
    p.add_argument("--seeds", required=True, help="seeds: 7, 0-19, 0,3,5 or mixes (0-4,10)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="local worker processes (default: the cores available)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask cluster of this scheduler (tcp://host:8786)",
    )
    p.add_argument(
        "--sweep",
        type=Path,
        metavar="TOML",
        help='parameter sweep: [sweep] "planner.goal_bias" = [0.3, 1.0] (cartesian product)',
    )
    p.add_argument("--out", required=True, type=Path, help="results table (.parquet or .csv)")
    p.add_argument(
        "--traj-dir",
        type=Path,
        metavar="DIR",
        help="save every trajectory here (created; shared with the cluster's workers)",
    )
    add_flags(p, "quiet")
    p.set_defaults(func=run)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def run(args: argparse.Namespace) -> int:
    """Run the batch and write its table; exit code 0 when the batch ran.

    Raises:
        InputError: Bad seeds, sweep, scenario, output path or scheduler (exit code 2).
    """
    from ..batch import (
        check_out,
        load_sweep,
        make_jobs,
        parse_seeds,
        run_batch,
        summary,
        write_table,
    )

    seeds = parse_seeds(args.seeds)
    out = check_out(args.out)
    sweep = load_sweep(args.sweep) if args.sweep else None
    jobs = make_jobs(args.scenarios, seeds, sweep=sweep, traj_dir=args.traj_dir)
    bar = progress_bar(len(jobs), "job", leave=True) if show_progress(args) else None
    try:
        df = run_batch(
            jobs,
            workers=args.workers,
            scheduler=args.scheduler,
            on_result=None if bar is None else _FailureCount(bar),
        )
    finally:
        if bar is not None:
            bar.close()
    write_table(df, out)
    print(summary(df))
    print(f"wrote {out}")
    return 0


class _FailureCount:
    """``on_result`` of :func:`~reactionless_pin.batch.run_batch`: the bar with the failures."""

    def __init__(self, bar):
        self.bar = bar
        self.failed = 0

    def __call__(self, record: dict[str, Any]) -> None:
        self.failed += not record["success"]
        self.bar.set_postfix_str(f"{self.failed} failed", refresh=False)
        self.bar.update(1)
