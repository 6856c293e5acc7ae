"""Plan quality of the built-in scenarios, with ablations side by side (issue 14.4).

Usage:
    .venv/bin/python benchmarks/quality.py [--scenarios planar_table1 ...] [--out FILE]

For every built-in scenario (its own settings, seed 0) four ways to plan:

* ``search + optimization``: the default pipeline;
* ``search only``: ``[planner] optimize = false``;
* ``paper (2° start)``: the paper's setting, the tree stops within 2° of the start
  (``exact_start = false``, ``goal_tolerance`` 2°), no optimization;
* ``steering alone``: one steering solve from the capture state straight to the start
  at rest, no tree (the planner's own connection step from the tree's root).

Per plan: duration [s], joint path length Σ|Δθ| [rad], peak |τ|/τ_max, ∫|τ|² dt
[N² m² s] (the torques of the free-floating robot, `benchmarks/suite.py`'s `quality`),
planning time [s], and whether the plan passes the independent check (limits,
effort, clearance). Everything is computed from the repository's scenarios in this
run. Writes benchmarks/results/quality.md (assembled into RESULTS.md by report.py).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line  # noqa: E402
from suite import quality  # noqa: E402

from reactionless_pin.connect import Connector, PlanningProblem, SolverCache  # noqa: E402
from reactionless_pin.errors import ReactionlessError  # noqa: E402
from reactionless_pin.pipeline import prepare  # noqa: E402
from reactionless_pin.scenario import builtin_scenarios, load_scenario  # noqa: E402
from reactionless_pin.search import Budget, Search  # noqa: E402
from reactionless_pin.verdict import Tolerances  # noqa: E402

ABLATIONS = ("search + optimization", "search only", "paper (2° start)", "steering alone")


def settings_for(ablation: str, planner):
    """The scenario's planner settings changed for one ablation."""
    if ablation == "search only":
        return replace(planner, optimize=False)
    if ablation == "paper (2° start)":
        return replace(planner, exact_start=False, goal_tolerance=np.deg2rad(2.0), optimize=False)
    return planner


def steering_alone(prepared, scenario):
    """The planner's exact connection from the tree's root (the capture state) to the
    start, before any extension: the trajectory, or None if steering failed."""
    settings = replace(scenario.planner, optimize=False)
    start = np.asarray(scenario.start, float)
    problem = PlanningProblem(
        prepared.robot, start, prepared.capture, prepared.limits, prepared.collision
    )
    budget = Budget(settings)
    connector = Connector(problem, settings, SolverCache(prepared.robot), budget.deadline)
    search = Search(problem, settings, connector, budget)
    connection = connector.connect(search.tree, 0, radius=0.0)
    return None if connection is None else search.trajectory(connection)


def run(name: str, ablation: str) -> dict:
    scenario = load_scenario(name)
    prepared = prepare(scenario)
    robot, limits, collision = prepared.robot, prepared.limits, prepared.collision
    t0 = time.perf_counter()
    try:
        if ablation == "steering alone":
            trajectory = steering_alone(prepared, scenario)
        else:
            settings = settings_for(ablation, scenario.planner)
            trajectory = prepared.plan(scenario.start, settings).trajectory
    except ReactionlessError as exc:
        return {"ablation": ablation, "time": time.perf_counter() - t0, "error": str(exc)[:80]}
    elapsed = time.perf_counter() - t0
    if trajectory is None:
        return {"ablation": ablation, "time": elapsed, "error": "steering failed or collided"}
    # the library's verdict at the toolkit's own bounds, as plan and the suites apply it
    report = trajectory.check(
        robot, limits=limits, collision=collision, tolerances=Tolerances.own()
    )
    row = quality(robot, trajectory, prepared.capture.com, limits, None)  # no witness
    return row | {"ablation": ablation, "time": elapsed, "ok": report.ok, "why": report.reason()}


def table(rows_by_scenario: dict[str, list[dict]]) -> str:
    lines = [
        "| scenario | plan | duration [s] | path length [rad] | peak τ/τ_max | ∫τ² dt [N² m² s] "
        "| planning [s] | passes the check |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, rows in rows_by_scenario.items():
        for r in rows:
            if "error" in r:
                lines.append(
                    f"| {name} | {r['ablation']} | – | – | – | – | {r['time']:.2f} | "
                    f"no plan: {r['error']} |"
                )
                continue
            lines.append(
                f"| {name} | {r['ablation']} | {r['duration']:.2f} | {r['path_length']:.2f} | "
                f"{r['peak_effort']:.3f} | {r['torque_squared']:.4g} | {r['time']:.2f} | "
                f"{'yes' if r['ok'] else 'no: ' + r['why']} |"
            )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="*", default=None)
    parser.add_argument("--out", type=Path, default=RESULTS / "quality.md", help="fragment")
    args = parser.parse_args()
    names = args.scenarios or sorted(builtin_scenarios())
    rows = {}
    for name in names:
        rows[name] = []
        for ablation in ABLATIONS:
            rows[name].append(run(name, ablation))
            print(name, rows[name][-1], flush=True)
    text = "\n\n".join(
        [
            "## Plan quality with ablations (`benchmarks/quality.py`)",
            f"Machine: {machine_line()}",
            "Command: `.venv/bin/python benchmarks/quality.py`; seed 0, each scenario's own "
            "settings; torques of the free-floating robot at the samples; planning time "
            "includes one-off solver builds.",
            table(rows),
        ]
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
