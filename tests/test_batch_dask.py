"""benchmarks/batch_dask.py: the job-by-job comparison of two batch tables."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

import batch_dask  # noqa: E402

from reactionless_pin.record import PlanRecord  # noqa: E402
from reactionless_pin.trajectory import Trajectory  # noqa: E402


def _trajectory(path: Path, q0: float, planning_time: float) -> str:
    t = np.array([0.0, 0.01, 0.02])
    q = np.full((3, 2), q0)
    base = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (3, 1))
    record = PlanRecord(seed=1, planning_time=planning_time)
    Trajectory(t, q, 0 * q, 0 * q, base, ["j1", "j2"], record).save(path)
    return str(path)


def _table(tmp_path: Path, name: str, q0=0.5, nodes=12, planning_time=1.0) -> pd.DataFrame:
    folder = tmp_path / name
    folder.mkdir()
    return pd.DataFrame(
        {
            "scenario": ["a", "a"],
            "seed": [0, 1],
            "success": [True, False],
            "planning_time": [planning_time, 2.0],
            "job_time": [planning_time + 1, 3.0],
            "nodes": pd.array([nodes, 40], dtype="Int64"),
            "min_clearance": [np.nan, np.nan],
            "trajectory": [_trajectory(folder / "t.npz", q0, planning_time), ""],
        }
    )


def test_identical_but_for_the_clocks(tmp_path):
    local = _table(tmp_path, "local", planning_time=1.0)
    dask = _table(tmp_path, "dask", planning_time=7.0)  # other clocks, same jobs
    assert batch_dask.differences(local, dask) == []


def test_a_column_and_a_trajectory_that_differ_are_named(tmp_path):
    local = _table(tmp_path, "local")
    dask = _table(tmp_path, "dask", q0=0.5 + 1e-15, nodes=13)
    diff = batch_dask.differences(local, dask)
    assert diff == ["a seed 0: nodes 12 vs 13", "a seed 0: trajectory q differs"]


def test_tables_of_other_shapes(tmp_path):
    local = _table(tmp_path, "local")
    assert batch_dask.differences(local, local.iloc[:1]) == [
        "tables differ in shape: (2, 8) vs (1, 8)"
    ]
