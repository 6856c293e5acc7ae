"""Collision queries on mesh robots: plan wall time, planning time and final check, before/after.

Usage:
    .venv/bin/python benchmarks/clearance.py [--runs 3] [--before-runs 3]

Scenarios: a dual UR5 composed by ``compose_dual_arm("ur5")`` (what
``reactionless compose ur5`` writes; example-robot-data meshes) into a
temporary folder, planned with the scenario :data:`DUAL_UR5` written next to
it, and the built-in ``dual_z1_capture`` (Unitree Z1 meshes and cylinders).

Variants, both in this process with the same code otherwise:

- *before*: the collision queries as they were, patched in for the run: the
  final check takes the smallest :meth:`CollisionModel.clearance` over the
  samples (a broadphase distance query per sample), and ``first_collision``
  runs :meth:`CollisionModel.is_free` at every state (every pair whose grown
  shapes touch is measured at every state).
- *after*: the code as it is (:meth:`CollisionModel.min_clearance`, and
  ``first_collision`` skipping pairs whose motion bound keeps them beyond the
  margin).

Each run is a fresh ``plan_scenario()``; "plan wall" is its wall time, "planning"
is ``PlanResult.elapsed``, "final check" the time spent in ``Trajectory.check``.
After each *after* run the old final check runs on the same trajectory: it must
report the same pair and minimum clearance (to 1e-12 m), or the script stops.
For *after*, the command line is timed too (``reactionless plan --json``:
interpreter start, imports, mesh loading and writing the .npz included). Rows
are grouped by the trajectory planned (SHA-256 of t, q, qd, qdd): a scenario
whose plan differs from run to run gets one line per trajectory and variant.
Medians over the runs. Writes benchmarks/results/clearance.md (assembled into
RESULTS.md by report.py).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, median_iqr, revision  # noqa: E402

import reactionless_pin.trajectory as trajectory_module  # noqa: E402
from reactionless_pin.collision import CollisionModel, SequenceClearance  # noqa: E402
from reactionless_pin.compose import compose_dual_arm  # noqa: E402
from reactionless_pin.pipeline import collision_model, plan_scenario  # noqa: E402

#: Dual UR5 capture: both arms from rest to nearby poses (0.2-0.4 rad away in every
#: joint), moving slowly toward the target at the capture. The two arms' poses
#: differ, so that no two mirrored pairs tie for the minimum clearance.
DUAL_UR5 = """\
name = "dual-ur5-capture"
[robot]
urdf = "dual_ur5.urdf"
end_effectors = ["arm1_ee", "arm2_ee"]
[start]
joints = [0.0, -1.0, 1.4, -0.4, 1.2, 0.0, -0.1, -0.9, 1.3, -0.3, 1.1, -0.1]
[capture]
joints = [0.4, -1.4, 1.8, -0.8, 1.0, 0.5, 0.2, -1.2, 1.6, -0.6, 1.0, 0.3]
ee_velocity = [[0.01, 0.0, 0.005], [0.01, 0.0, -0.005]]  # m/s
[limits]
acceleration = 1.0  # rad/s^2
jerk = 10.0  # rad/s^3
[collision]
margin = 0.005
[planner]
seed = 0
goal_bias = 1.0
time_limit = 120.0
"""


def _brute_min_clearance(self, thetas, com) -> SequenceClearance:
    """The final check as it was: the smallest per-sample clearance."""
    per_sample = [self.clearance(theta, com) for theta in thetas]
    k = min(range(len(per_sample)), key=lambda i: per_sample[i].distance)
    return SequenceClearance(per_sample[k].distance, per_sample[k].pair, k)


def _per_state_first_collision(self, thetas, com) -> int | None:
    """first_collision as it was: the free test at every state, nothing reused."""
    return next((k for k, theta in enumerate(thetas) if not self.is_free(theta, com)), None)


@contextmanager
def _variant(name: str, timer: dict):
    """Patch in the variant's collision queries; time Trajectory.check into timer."""
    saved = (
        CollisionModel.min_clearance,
        CollisionModel.first_collision,
        trajectory_module.Trajectory.check,
    )
    check = saved[2]

    def timed_check(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return check(self, *args, **kwargs)
        finally:
            timer["check"] = timer.get("check", 0.0) + time.perf_counter() - t0

    if name == "before":
        CollisionModel.min_clearance = _brute_min_clearance
        CollisionModel.first_collision = _per_state_first_collision
    trajectory_module.Trajectory.check = timed_check
    try:
        yield
    finally:
        CollisionModel.min_clearance, CollisionModel.first_collision = saved[:2]
        trajectory_module.Trajectory.check = check


def _digest(traj) -> str:
    h = hashlib.sha256()
    for key in ("t", "q", "qd", "qdd"):
        h.update(np.ascontiguousarray(getattr(traj, key), float).tobytes())
    return h.hexdigest()


def run_once(scenario: str, variant: str) -> dict:
    timer: dict = {}
    with _variant(variant, timer):
        t0 = time.perf_counter()
        outcome = plan_scenario(scenario)
        wall = time.perf_counter() - t0
    report = outcome.report
    row = {
        "wall": wall,
        "planning": outcome.plan.elapsed,
        "check": timer["check"],
        "samples": report.samples,
        "clearance": report.min_clearance,
        "pair": list(report.clearance_pair),
        "digest": _digest(outcome.trajectory),
    }
    if variant == "after":
        row["old_check"] = _old_check(outcome)
    return row


def _old_check(outcome) -> float:
    """Time [s] of the old final check on the same trajectory; stops unless it agrees."""
    model = collision_model(outcome.scenario, outcome.robot)
    timer: dict = {}
    with _variant("before", timer):
        old = outcome.trajectory.check(outcome.robot, collision=model)
    new = outcome.report
    # The same pair at the same poses, possibly with the two objects in the other
    # order: the distances agree to round-off.
    if old.clearance_pair != new.clearance_pair or not (
        abs(old.min_clearance - new.min_clearance) <= 1e-12
    ):
        sys.exit(
            f"{outcome.scenario.name}: old check {old.min_clearance!r} {old.clearance_pair}, "
            f"new {new.min_clearance!r} {new.clearance_pair}"
        )
    return timer["check"]


def run_cli(scenario: str, out: Path) -> dict:
    """Wall time of ``reactionless plan --json`` in a fresh interpreter."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "reactionless_pin.cli", "plan", scenario, "--out", str(out)]
        + ["--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    wall = time.perf_counter() - t0
    summary = json.loads(proc.stdout)
    with np.load(out) as saved:
        digest = _digest(type("Saved", (), {key: saved[key] for key in ("t", "q", "qd", "qdd")}))
    check = summary["check"]
    return {
        "wall": wall,
        "planning": summary["planner"]["elapsed"],
        "samples": check["samples"],
        "clearance": check["min_clearance"],
        "pair": list(check["clearance_pair"]),
        "digest": digest,
    }


def measure(scenario: str, label: str, runs: int, before_runs: int, folder: Path) -> dict:
    rows = {"after": [], "before": [], "cli": []}
    for variant, count in (("after", runs), ("before", before_runs), ("cli", runs)):
        for k in range(count):
            if variant == "cli":
                rows[variant].append(run_cli(scenario, folder / "plan.npz"))
            else:
                rows[variant].append(run_once(scenario, variant))
            print(f"{label} {variant} run {k}: {rows[variant][-1]}", file=sys.stderr)
    return {"label": label, "rows": rows}


def _med(rows: list[dict], key) -> float:
    return median_iqr([key(r) for r in rows])[0]


COLUMNS = [
    "scenario",
    "trajectory",
    "variant",
    "runs",
    "plan wall [s]",
    "planning [s]",
    "final check [s]",
    "wall − planning [s]",
    "old check, same trajectory [s]",
    "min clearance [m] (pair)",
]
VARIANTS = {"before": "before", "after": "after", "cli": "after, command line"}


def table(results: list[dict]) -> str:
    """One line per scenario, trajectory planned and variant (medians over its runs)."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for res in results:
        every = [r for variant in VARIANTS for r in res["rows"][variant]]
        digests = list(dict.fromkeys(r["digest"] for r in every))  # in order of appearance
        for digest in digests:
            for variant, name in VARIANTS.items():
                got = [r for r in res["rows"][variant] if r["digest"] == digest]
                if not got:
                    continue
                first = got[0]
                clearance = f"{first['clearance']:.6f} ({' / '.join(first['pair'])})"
                cells = [
                    res["label"],
                    f"{first['samples']} samples, `{digest[:12]}`",
                    name,
                    str(len(got)),
                    f"{_med(got, lambda r: r['wall']):.2f}",
                    f"{_med(got, lambda r: r['planning']):.2f}",
                    "–" if variant == "cli" else f"{_med(got, lambda r: r['check']):.2f}",
                    f"{_med(got, lambda r: r['wall'] - r['planning']):.2f}",
                    f"{_med(got, lambda r: r['old_check']):.2f}" if variant == "after" else "–",
                    clearance,
                ]
                lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs of the current code")
    parser.add_argument("--before-runs", type=int, default=3, help="runs of the old queries")
    args = parser.parse_args()
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        compose_dual_arm("ur5", out=folder / "dual_ur5.urdf")
        (folder / "dual_ur5_capture.toml").write_text(DUAL_UR5)
        scenarios = [
            (str(folder / "dual_ur5_capture.toml"), "dual UR5 (composed)"),
            ("dual_z1_capture", "dual_z1_capture"),
        ]
        results = [measure(s, label, args.runs, args.before_runs, folder) for s, label in scenarios]
    load_end = os.getloadavg()
    text = (
        "## Collision queries on mesh robots (`benchmarks/clearance.py`)\n\n"
        f"Machine: {machine_line()}; {revision()}. Load average (1 min) "
        f"{load_start[0]:.2f} at the start, {load_end[0]:.2f} at the end.\n\n"
        "Command: `.venv/bin/python benchmarks/clearance.py`. *before*: the final check "
        "takes the smallest `CollisionModel.clearance` over the samples and `first_collision` "
        "runs `is_free` at every state (the queries as they were, patched in); *after*: "
        "`CollisionModel.min_clearance` (best-first search over pair and sample by lower "
        "bounds) and `first_collision` reusing measured pairs. Plan wall = `plan_scenario()` "
        "in one process, command line = `reactionless plan --json` in a fresh interpreter "
        "(imports, mesh loading and the .npz included). Lines are grouped by the trajectory "
        "planned (samples, SHA-256 of t, q, qd, qdd); medians over its runs. The old final "
        "check, run again on each *after* trajectory, reported the same pair and minimum "
        "clearance (to 1e-12 m; the script stops otherwise).\n\n"
        f"{table(results)}\n"
    )
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "clearance.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
