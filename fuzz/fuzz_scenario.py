#!/usr/bin/env python3
"""Fuzz the scenario loader: load_scenario on TOML files and scenario_from_dict on dicts.

Usage: ``fuzz/fuzz_scenario.py [--count N] [--seed S]`` (default 10000 inputs per
loader). Prints the counts and every distinct failure (an exception other than
the project's own errors, or an accepted scenario that breaks the loader's
promises); exit code 1 if there was any.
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
    check_scenario_dict,
    check_scenario_text,
    run_campaign,
    scenario_dicts,
    scenario_texts,
)


def main(argv: list[str] | None = None) -> int:
    """Run both campaigns; returns the exit code (1 if any failure)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000, help="inputs per loader")
    parser.add_argument("--seed", type=int, default=0, help="hypothesis seed (reproducible)")
    args = parser.parse_args(argv)
    failures = 0
    with tempfile.TemporaryDirectory() as folder:
        campaigns = (
            (
                "load_scenario (TOML files)",
                scenario_texts(),
                lambda d: check_scenario_text(d, folder),
            ),
            ("scenario_from_dict (dicts)", scenario_dicts(), check_scenario_dict),
        )
        for name, strategy, target in campaigns:
            start = time.perf_counter()
            campaign = run_campaign(name, strategy, target, args.count, args.seed)
            print(f"{campaign.format()}\n  ({time.perf_counter() - start:.1f} s)", flush=True)
            failures += campaign.failures
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
