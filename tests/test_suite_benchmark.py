"""Smoke test of benchmarks/suite.py on three generated planar problems (the 50-problem
suites of benchmarks/RESULTS.md are not part of the test suite)."""

from __future__ import annotations

import csv
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from reactionless_pin.problems import GeneratorSettings, write_suite
from reactionless_pin.settings import OptimizeSettings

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
        # DESIGN.md's bound at the samples, and an exact start
        assert float(r["base_rate"]) <= 1e-12 and float(r["start_error"]) <= 1e-9
    text = fragment.read_text()
    assert "success 3/3" in text and "Machine:" in text and "Source: commit " in text
    assert "successes within the 60 s budget: 3" in text
    assert "## Planner on a generated suite, seed 12 (" in text
    assert all(f"| {f.name} | yes |" in text for f in folders)


def test_the_quality_benchmark_compares_four_ways_to_plan_table1(tmp_path):
    """benchmarks/quality.py on planar_table1: one row per ablation, each a checked plan
    with its figures (the four built-ins' table in RESULTS.md is not part of the tests)."""
    fragment = tmp_path / "quality.md"
    command = [sys.executable, str(BENCHMARKS / "quality.py"), "--scenarios", "planar_table1"]
    done = subprocess.run(
        [*command, "--out", str(fragment)], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    rows = [line.split("|")[1:-1] for line in fragment.read_text().splitlines()]
    rows = [[cell.strip() for cell in r] for r in rows if r and r[0].strip() == "planar_table1"]
    assert [r[1] for r in rows] == [
        "search + optimization",
        "search only",
        "paper (2° start)",
        "steering alone",
    ]
    for r in rows:
        assert float(r[2]) > 0 and float(r[4]) <= 1.0, r
        # the paper's setting stops within 2 degrees of the start: the verdict says so
        paper = r[1] == "paper (2° start)"
        assert r[-1].startswith("no: start error") if paper else r[-1] == "yes", r
    # the optimization shortens the search's plan
    assert float(rows[0][2]) < float(rows[1][2])


def test_set_reaches_the_optimizer_settings():
    """``--set optimizer.trust_radius=2`` sets that field of the optimizer's settings, typed
    like its default; an unknown field exits with the known ones."""
    spec = importlib.util.spec_from_file_location("suite_benchmark", BENCHMARKS / "suite.py")
    suite = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(suite)
    settings = suite.parse_settings(["optimizer.trust_radius=2", "time_limit=30"])
    assert settings["time_limit"] == 30.0 and settings["optimizer"].trust_radius == 2.0
    assert settings["optimizer"].rounds == OptimizeSettings().rounds  # the rest: defaults
    with pytest.raises(SystemExit, match="OptimizeSettings has no field 'radius'"):
        suite.parse_settings(["optimizer.radius=2"])
