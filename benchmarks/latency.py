"""Latency as a user meets it: whole commands in fresh processes, and the stages of a plan.

Usage:
    .venv/bin/python benchmarks/latency.py [--runs 5] [--suite-count 10] [--suite-seed 0]
        [--parts commands stages suite]

Three tables, written to benchmarks/results/latency.md (assembled into RESULTS.md by
benchmarks/report.py) with the machine they ran on:

* **commands**: each command as a user types it, a fresh process per run (the
  interpreter start, the imports and the solver builds included): ``--version``,
  ``--help``, ``info``, ``check`` and ``export`` of the demo's plan, ``plan`` of the
  built-ins and of a dual UR5 (``compose ur5`` + ``init``'s scenario); min and median
  of ``--runs`` runs.
* **stages**: one process per scenario plans it twice (cold: the first plan of the
  process, paying the solver builds; warm: the second), timing each stage: import
  (``import reactionless_pin.pipeline`` in a fresh process), model build, capture,
  search (steering excluded), steering, optimization, check, write.
* **suite**: ``reactionless plan`` of every problem of a generated suite (``generate
  --count --seed``), one fresh process each: success, median, 90th percentile and
  maximum of the command's wall time.

Nothing else should run on the machine meanwhile: the figures are wall times.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, revision  # noqa: E402

CLI = str(Path(sys.executable).with_name("reactionless"))
BUILTINS = ("planar_table1", "spatial_capture", "dual_z1_capture")
#: The stage script: run in a fresh process per scenario, prints one JSON line per plan.
STAGES = r"""
import json, sys, time
t0 = time.perf_counter()
import reactionless_pin.pipeline as pipeline
from reactionless_pin.scenario import collision_model, limits_for, load_scenario, validate_against
from reactionless_pin.robot import SpaceRobot
imported = time.perf_counter() - t0
sc = load_scenario(sys.argv[1])
out = sys.argv[2]
for run in ("cold", "warm"):
    t = time.perf_counter()
    robot = SpaceRobot.from_urdf(sc.robot.urdf, planar=sc.robot.planar)
    validate_against(sc, robot)
    limits = limits_for(sc, robot)
    collision = collision_model(sc, robot)
    model = time.perf_counter() - t
    t = time.perf_counter()
    capture = pipeline.capture_state(sc, robot)
    capture_time = time.perf_counter() - t
    prepared = pipeline.Prepared(robot, limits, capture, collision)
    t = time.perf_counter()
    result = prepared.plan(sc.start, sc.planner)
    planning = time.perf_counter() - t
    optimization = result.optimization.time if result.optimization is not None else 0.0
    t = time.perf_counter()
    traj = result.trajectory
    report = pipeline.verify_trajectory(traj, robot, limits=limits, collision=collision)
    check = time.perf_counter() - t
    t = time.perf_counter()
    result.trajectory.save(out)
    write = time.perf_counter() - t
    print(json.dumps({
        "run": run, "import": imported, "model": model, "capture": capture_time,
        "search": planning - result.steer_time - optimization, "steering": result.steer_time,
        "optimization": optimization, "planning": planning, "check": check, "write": write,
        "ok": report.ok,
    }))
"""


def timed(argv: list[str], cwd: Path) -> tuple[float, int, str]:
    """Wall time [s], exit code and the last output line of one fresh process."""
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    return elapsed, proc.returncode, lines[-1] if lines else ""


def cli(*args: str) -> list[str]:
    return [CLI, *args]


def setup(work: Path) -> dict[str, Path]:
    """The demo's plan and a dual UR5 scenario in ``work``."""
    demo = work / "planar_table1.npz"
    for argv in (
        cli("plan", "planar_table1", "--out", str(demo), "--quiet"),
        cli("compose", "ur5", "--out", str(work / "dual_ur5.urdf")),
        cli("init", str(work / "dual_ur5.urdf"), "--out", str(work / "dual_ur5.toml")),
    ):
        subprocess.run(argv, cwd=work, check=True, capture_output=True)
    return {"demo": demo, "dual_ur5": work / "dual_ur5.toml"}


def commands(work: Path, files: dict[str, Path], runs: int) -> list[dict]:
    """Min and median [s] of every command over ``runs`` fresh processes."""
    demo = str(files["demo"])
    cases = {
        "reactionless --version": cli("--version"),
        "reactionless --help": cli("--help"),
        "reactionless info planar_dual_arm": cli("info", "planar_dual_arm"),
        "reactionless check (demo plan)": cli("check", demo),
        "reactionless export --csv (demo plan)": cli("export", demo, "--csv", "out.csv"),
    }
    for name in (*BUILTINS, "dual_ur5"):
        target = str(files["dual_ur5"]) if name == "dual_ur5" else name
        cases[f"reactionless plan {name}"] = cli("plan", target, "--out", "p.npz", "--quiet")
    rows = []
    for label, argv in cases.items():
        times, codes = [], set()
        for _ in range(runs):
            elapsed, code, _ = timed(argv, work)
            times.append(elapsed)
            codes.add(code)
        rows.append(
            {
                "command": label,
                "min": min(times),
                "median": statistics.median(times),
                "exit": sorted(codes),
            }  # fmt: skip
        )
        print(f"{label:45s} min {min(times):7.3f} s  median {statistics.median(times):7.3f} s")
    return rows


def stages(work: Path, files: dict[str, Path]) -> list[dict]:
    """Per-stage wall times [s] of a cold and a warm plan of each scenario."""
    rows = []
    for name in (*BUILTINS, "dual_ur5"):
        target = str(files["dual_ur5"]) if name == "dual_ur5" else name
        proc = subprocess.run(
            [sys.executable, "-c", STAGES, target, str(work / "s.npz")],
            cwd=work, capture_output=True, text=True, check=True,
        )  # fmt: skip
        for line in proc.stdout.strip().splitlines():
            rows.append({"scenario": name, **json.loads(line)})
            print(rows[-1])
    return rows


def suite(work: Path, count: int, seed: int) -> dict:
    """``plan`` of every problem of a generated suite, one fresh process each."""
    folder = work / f"suite{seed}"
    argv = cli("generate", "--count", str(count), "--seed", str(seed), "--out", str(folder))
    subprocess.run([*argv, "--quiet"], check=True, capture_output=True)
    times, ok = [], 0
    for scenario in sorted(folder.glob("*/scenario.toml")):
        elapsed, code, _ = timed(cli("plan", str(scenario), "--out", "g.npz", "--quiet"), work)
        times.append(elapsed)
        ok += code == 0
        print(f"{scenario.parent.name:40s} {elapsed:7.2f} s exit {code}")
    ordered = sorted(times)
    p90 = ordered[min(len(ordered) - 1, int(round(0.9 * (len(ordered) - 1))))]
    return {"count": len(times), "seed": seed, "ok": ok, "median": statistics.median(times),
            "p90": p90, "max": max(times)}  # fmt: skip


def write(rows: dict, runs: int) -> Path:
    """The fragment benchmarks/results/latency.md."""
    out = [
        "## Latency from a cold start (`benchmarks/latency.py`)\n",
        f"Machine: {machine_line()}; {revision()}.\n",
    ]
    if "commands" in rows:
        out += [
            f"Whole commands, a fresh process per run, {runs} runs each [s]:\n",
            "| command | min | median | exit |",
            "|---|---:|---:|---|",
        ]
        out += [
            f"| `{r['command']}` | {r['min']:.3f} | {r['median']:.3f} | "
            f"{', '.join(map(str, r['exit']))} |"
            for r in rows["commands"]
        ]
        out.append("")
    if "stages" in rows:
        keys = ("import", "model", "capture", "search", "steering", "optimization", "check",
                "write")  # fmt: skip
        out += [
            "Stages of a plan [s] (one process per scenario; cold: its first plan, paying "
            "the solver builds; warm: the second; import: `import reactionless_pin.pipeline`, "
            "once per process):\n",
            "| scenario | run | " + " | ".join(keys) + " | verdict |",
            "|---|---|" + "---:|" * len(keys) + "---|",
        ]
        out += [
            f"| {r['scenario']} | {r['run']} | "
            + " | ".join(f"{r[k]:.3f}" for k in keys)
            + f" | {'ok' if r['ok'] else 'FAILED'} |"
            for r in rows["stages"]
        ]
        out.append("")
    for s in rows.get("suite", []):
        out += [
            f"Generated suite (`generate --count {s['count']} --seed {s['seed']}`), "
            "`reactionless plan` of each problem in a fresh process: "
            f"{s['ok']}/{s['count']} planned; command wall time median {s['median']:.2f} s, "
            f"90th percentile {s['p90']:.2f} s, max {s['max']:.2f} s.\n",
        ]
    path = RESULTS / "latency.md"
    path.write_text("\n".join(out))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--suite-count", type=int, default=10)
    parser.add_argument("--suite-seed", type=int, nargs="+", default=[0])
    parser.add_argument(
        "--parts", nargs="+", choices=("commands", "stages", "suite"),
        default=["commands", "stages", "suite"],
    )  # fmt: skip
    args = parser.parse_args()
    rows: dict = {}
    with tempfile.TemporaryDirectory(prefix="latency") as tmp:
        work = Path(tmp)
        files = setup(work)
        if "commands" in args.parts:
            rows["commands"] = commands(work, files, args.runs)
        if "stages" in args.parts:
            rows["stages"] = stages(work, files)
        if "suite" in args.parts:
            rows["suite"] = [suite(work, args.suite_count, s) for s in args.suite_seed]
    print(f"wrote {write(rows, args.runs)}")


if __name__ == "__main__":
    main()
