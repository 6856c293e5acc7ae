#!/usr/bin/env python3
"""Fuzz the trajectory loader: Trajectory.load on mutated and generated .npz files.

Usage: ``fuzz/fuzz_trajectory.py [--count N] [--seed S]`` (default 10000 inputs).
Prints the counts and every distinct failure (an exception other than the
project's own errors, or an accepted file that breaks the .npz contract); exit
code 1 if there was any.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fuzz.harness import (
    check_trajectory_bytes,
    run_campaign,
    seed_trajectory_bytes,
    trajectory_files,
)


def main(argv: list[str] | None = None) -> int:
    """Run the campaign; returns the exit code (1 if any failure)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000, help="inputs")
    parser.add_argument("--seed", type=int, default=0, help="hypothesis seed (reproducible)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        strategy = trajectory_files(seed_trajectory_bytes(Path(folder)))
        start = time.perf_counter()
        campaign = run_campaign(
            "Trajectory.load (.npz files)",
            strategy,
            lambda data: check_trajectory_bytes(data, Path(folder)),
            args.count,
            args.seed,
        )
        print(f"{campaign.format()}\n  ({time.perf_counter() - start:.1f} s)", flush=True)
    return 1 if campaign.failures else 0


if __name__ == "__main__":
    sys.exit(main())
