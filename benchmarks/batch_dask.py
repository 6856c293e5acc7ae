"""The same batch on the local process pool and on a Dask cluster: identical per-job results?

Usage:
    .venv/bin/python benchmarks/batch_dask.py [--scenarios planar_table1 planar_obstacle]
        [--seeds 0-19] [--workers 2]

Runs ``reactionless batch SCENARIOS --seeds SEEDS`` twice through the command
line, as a user would: once with ``--workers N`` (the local spawn pool) and once
with ``--scheduler ADDRESS`` on a ``distributed.LocalCluster`` of N one-thread
worker processes bound to 127.0.0.1, started here. Then compares the two tables
job by job: every column but the clocks (``planning_time``, ``job_time``) must be
equal, and every saved trajectory equal bit for bit (t, q, qd, qdd, base, joint
names, and the metadata but its ``planning_time``). Writes markdown to stdout
and to benchmarks/results/batch.md (assembled into RESULTS.md by report.py).
Exit code 1 if any job differs.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, revision  # noqa: E402

#: Columns that depend on the clock, not on the job.
CLOCKS = ("planning_time", "job_time")
#: Trajectory arrays compared bit for bit.
ARRAYS = ("t", "q", "qd", "qdd", "base")


def run_cli(args: list[str]) -> float:
    """Run ``reactionless`` with these arguments; wall time [s]. Raises on a non-zero exit."""
    exe = Path(sys.executable).with_name("reactionless")
    tic = time.perf_counter()
    subprocess.run([str(exe), *args, "--quiet"], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - tic


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def differences(local, dask) -> list[str]:
    """Every way the two tables differ, one line each (empty: identical)."""
    from reactionless_pin.trajectory import Trajectory

    if list(local.columns) != list(dask.columns) or len(local) != len(dask):
        return [f"tables differ in shape: {local.shape} vs {dask.shape}"]
    out = []
    keys = [c for c in local.columns if c not in (*CLOCKS, "trajectory")]
    for (_, ra), (_, rb) in zip(local.iterrows(), dask.iterrows(), strict=True):
        job = f"{ra['scenario']} seed {ra['seed']}"
        out += [f"{job}: {k} {ra[k]!r} vs {rb[k]!r}" for k in keys if not _same(ra[k], rb[k])]
        if bool(ra["trajectory"]) != bool(rb["trajectory"]):
            out.append(f"{job}: saved on one executor only")
        elif ra["trajectory"]:
            ta, tb = Trajectory.load(ra["trajectory"]), Trajectory.load(rb["trajectory"])
            out += [
                f"{job}: trajectory {name} differs"
                for name in ARRAYS
                if getattr(ta, name).tobytes() != getattr(tb, name).tobytes()
            ]
            # The records but for the planner's clock.
            record_a = replace(ta.record, planning_time=None)
            record_b = replace(tb.record, planning_time=None)
            if ta.joint_names != tb.joint_names or record_a != record_b:
                out.append(f"{job}: trajectory metadata differs")
    return out


def render(args, local, walls: dict[str, float], diff: list[str], command: str) -> str:
    lines = [
        "## The same batch on the local pool and on a Dask cluster (`benchmarks/batch_dask.py`)",
        "",
        f"Machine: {machine_line()}",
        "",
        f"Source: {revision()}",
        "",
        f"Command: `{command}`",
        "",
        f"Both runs: `reactionless batch {' '.join(args.scenarios)} --seeds {args.seeds} "
        f"--traj-dir DIR --out T.parquet` with `--workers {args.workers}` (spawn process pool), "
        f"then with `--scheduler ADDRESS` on a `distributed.LocalCluster` of {args.workers} "
        "one-thread worker processes bound to 127.0.0.1.",
        "",
        "| scenario | jobs | succeeded | median planning time [s] (local pool) |",
        "|---|---|---|---|",
    ]
    for name, group in local.groupby("scenario", sort=False):
        ok = group[group["success"]]
        median = f"{ok['planning_time'].median():.3g}" if len(ok) else "–"
        lines.append(f"| {name} | {len(group)} | {len(ok)} | {median} |")
    lines += [
        "",
        f"Wall time of the whole batch: local pool {walls['local']:.1f} s, "
        f"Dask LocalCluster {walls['dask']:.1f} s.",
        "",
    ]
    if diff:
        lines += [f"**{len(diff)} differences** between the executors:", ""]
        lines += [f"- {d}" for d in diff]
    else:
        lines.append(
            f"Per-job results identical on both executors for all {len(local)} jobs: every "
            "column but the clocks (`planning_time`, `job_time`), and every trajectory bit "
            "for bit (t, q, qd, qdd, base, joint names, metadata but its planning time)."
        )
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["planar_table1", "planar_obstacle"])
    parser.add_argument("--seeds", default="0-19")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS / "batch.md")
    args = parser.parse_args()

    import pandas as pd
    from distributed import LocalCluster

    common = [*args.scenarios, "--seeds", args.seeds]
    walls, tables = {}, {}
    with tempfile.TemporaryDirectory(prefix="batch_dask_") as tmp:
        folder = Path(tmp)
        walls["local"] = run_cli(
            [
                "batch",
                *common,
                "--workers",
                str(args.workers),
                "--traj-dir",
                str(folder / "local"),
                "--out",
                str(folder / "local.parquet"),
            ]
        )
        with LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster:
            walls["dask"] = run_cli(
                [
                    "batch",
                    *common,
                    "--scheduler",
                    cluster.scheduler_address,
                    "--traj-dir",
                    str(folder / "dask"),
                    "--out",
                    str(folder / "dask.parquet"),
                ]
            )
        for name in walls:
            tables[name] = pd.read_parquet(folder / f"{name}.parquet")
        diff = differences(tables["local"], tables["dask"])
    command = (
        f".venv/bin/python benchmarks/batch_dask.py --scenarios {' '.join(args.scenarios)} "
        f"--seeds {args.seeds} --workers {args.workers}"
    )
    text = render(args, tables["local"], walls, diff, command)
    args.out.parent.mkdir(exist_ok=True)
    args.out.write_text(text)
    print(text)
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
