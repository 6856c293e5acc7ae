"""Smoke test of benchmarks/suite.py on three generated planar problems (the 50-problem
suites of benchmarks/RESULTS.md are not part of the test suite)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

from reactionless_pin.problems import GeneratorSettings, write_suite

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def test_the_suite_benchmark_plans_three_generated_problems(tmp_path):
    # planar robots with one, two and three arms (one with a sphere): a few seconds each
    folders = write_suite(tmp_path / "suite", 3, 12, settings=GeneratorSettings(spatial_fraction=0))
    runs, fragment = tmp_path / "runs.csv", tmp_path / "suite.md"
    command = [sys.executable, str(BENCHMARKS / "suite.py"), str(tmp_path / "suite")]
    command += ["--workers", "1", "--out", str(runs), "--markdown", str(fragment)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(runs, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["problem"] for r in rows] == [f.name for f in folders]
    failed = {r["problem"]: r["reason"] for r in rows if r["ok"] != "True"}
    assert not failed, failed
    for r in rows:  # quality figures of a checked plan, not placeholders
        assert float(r["duration"]) > 0 and float(r["witness_ratio"]) > 0
        assert 0 < float(r["peak_effort"]) <= 1.0
        assert int(r["interior_stops"]) >= 0
    text = fragment.read_text()
    assert "success 3/3" in text and "Machine:" in text
    assert all(f"| {f.name} | yes |" in text for f in folders)
