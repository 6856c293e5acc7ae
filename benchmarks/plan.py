"""Planning benchmark: success, planning time, nodes and base rate per scenario over seeds.

Usage:
    .venv/bin/python benchmarks/plan.py [--seeds 20] [--scenarios planar_table1 ...]
        [--search-only]

Writes benchmarks/results/plan.md (``--search-only``: plan_search.md, the same scenarios
with ``[planner] optimize = false``, the ablation of the whole-motion optimization),
assembled into benchmarks/RESULTS.md by benchmarks/report.py. The per-run rows are kept
in benchmarks/results/plan/<scenario>.json (plan_search/ for the ablation), so that
scenarios can be rerun alone (``--scenarios``), even from separate processes, and keep
the others' rows.
Each run is a fresh plan_scenario() call in this process; the first run of a
scenario also pays one-off costs (CasADi solver build), which is why the median
is quoted.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, median_iqr  # noqa: E402

from reactionless_pin.errors import ReactionlessError  # noqa: E402
from reactionless_pin.pipeline import plan_scenario  # noqa: E402
from reactionless_pin.scenario import builtin_scenarios, load_scenario  # noqa: E402

DEFAULT_SEEDS = {"planar_table1": 5}


def run(name: str, seeds: int, search_only: bool = False) -> dict:
    scenario = load_scenario(name)
    if search_only:
        scenario = replace(scenario, planner=replace(scenario.planner, optimize=False))
    rows = []
    for seed in range(seeds):
        t0 = time.perf_counter()
        try:
            outcome = plan_scenario(scenario, seed=seed)
        except ReactionlessError as exc:
            rows.append(
                {"seed": seed, "ok": False, "time": time.perf_counter() - t0, "why": str(exc)}
            )
            continue
        report = outcome.report
        rows.append(
            {
                "seed": seed,
                "ok": report.ok,
                "time": outcome.plan.elapsed,
                "nodes": outcome.plan.nodes,
                "rate": report.max_base_rate,
                "rate_between": report.max_base_rate_between,
                "attitude": report.attitude_change,
                "start": report.start_error,
                "capture": report.capture_error,
                "duration": report.duration,
                "clearance": report.min_clearance,
            }
        )
        print(f"{name} seed {seed}: {rows[-1]}", file=sys.stderr)
    return {"name": name, "rows": rows}


COLUMNS = [
    "scenario",
    "seeds",
    "success",
    "median time [s]",
    "IQR [s]",
    "median nodes",
    "max base rate [rad/s]",
    "max attitude change [rad]",
    "max start error [rad]",
    "max capture error",
    "median duration [s]",
]


def _worst(rows: list[dict], key: str) -> str:
    return f"{max(r[key] for r in rows):.2e}" if rows else "–"


def table(results: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for res in results:
        rows = res["rows"]
        ok = [r for r in rows if r["ok"]]
        med, q1, q3 = median_iqr([r["time"] for r in ok])
        cells = [
            res["name"],
            str(len(rows)),
            f"{len(ok)}/{len(rows)}",
            f"{med:.3f}",
            f"{q1:.3f}–{q3:.3f}",
            f"{median_iqr([r['nodes'] for r in ok])[0]:.0f}",
            _worst(ok, "rate"),
            _worst(ok, "attitude"),
            _worst(ok, "start"),
            _worst(ok, "capture"),
            f"{median_iqr([r['duration'] for r in ok])[0]:.2f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=None, help="seeds per scenario")
    parser.add_argument("--scenarios", nargs="*", default=None)
    parser.add_argument(
        "--search-only", action="store_true", help="plan with [planner] optimize = false"
    )
    args = parser.parse_args()
    names = args.scenarios or builtin_scenarios()
    stem = "plan_search" if args.search_only else "plan"
    cache = RESULTS / stem
    cache.mkdir(parents=True, exist_ok=True)
    for name in names:
        result = run(name, args.seeds or DEFAULT_SEEDS.get(name, 20), args.search_only)
        result["machine"] = machine_line()
        (cache / f"{name}.json").write_text(json.dumps(result, indent=1))
    stored = {p.stem: json.loads(p.read_text()) for p in cache.glob("*.json")}
    results = [stored[name] for name in builtin_scenarios() if name in stored]
    machines = sorted({res["machine"] for res in results})
    text = (
        (
            "## Planning, search only (`benchmarks/plan.py --search-only`)\n\n"
            if args.search_only
            else "## Planning (`benchmarks/plan.py`)\n\n"
        )
        + "".join(f"Machine: {m}\n\n" for m in machines)
        + f"Command: `.venv/bin/python benchmarks/plan.py {'--search-only ' * args.search_only}"
        "[--seeds S] [--scenarios NAME ...]`; planning time "
        "is `PlanResult.elapsed` (CasADi solver builds of the first run of a scenario "
        "included), success means the independent check passed.\n\n"
        f"{table(results)}\n"
    )
    failures = [
        (res["name"], r["seed"], r["why"]) for res in results for r in res["rows"] if "why" in r
    ]
    if failures:
        text += "\nFailures:\n\n" + "\n".join(f"- {n} seed {s}: {w}" for n, s, w in failures) + "\n"
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{stem}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
