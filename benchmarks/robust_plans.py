"""Plans that turn the base less (issue 26.4): nominal against robust plans, measured by the
robustness study.

Usage:
    .venv/bin/python benchmarks/robust_plans.py [--suite DIR] [--samples 500] [--seed 0]
        [--slack 0.15] [--time-limit 60] [--only NAME ...]

For each problem (the built-ins planar_table1, spatial_capture, dual_z1_capture and
every problem of ``--suite``, e.g. ``reactionless generate --count 12 --seed 0 --out
/tmp/robust-suite``):

1. the planner's plan (``plan_scenario``, the scenario's own settings), optimized again
   by the whole-motion optimization from it: the nominal plan, the shortest motion;
2. the same call with a robust stage (``settings.with_robust(RobustSettings(errors,
   slack))``, the scenario's ``[planner.optimizer.robust]``): the same nominal
   stage, then the robust stage from its motion (duration at most (1 + slack) times
   the nominal's), so the two differ by the robust stage alone;
3. both measured independently by ``reactionless robustness FILE --json`` with the same
   errors, samples and seed (the study's replay on sampled models, not the optimizer's
   first-order model), and the robust plan checked by ``reactionless check FILE --json``.

The acceptance (issue 26): 95th-percentile attitude change at capture at least 2x lower
on at least half of the problems, at most 15 % longer, every robust plan passing the
check (base rate at the samples <= 1e-12 rad/s). Writes benchmarks/results/robust.md
with the machine and commit. One process, one problem at a time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, revision  # noqa: E402

from reactionless_pin.connect import PlanningProblem, motion_trajectory  # noqa: E402
from reactionless_pin.errors import ReactionlessError  # noqa: E402
from reactionless_pin.optimize import MotionSolvers, optimize_motion  # noqa: E402
from reactionless_pin.pipeline import plan_scenario, prepare  # noqa: E402
from reactionless_pin.robust import ErrorSensitivity  # noqa: E402
from reactionless_pin.scenario import load_scenario  # noqa: E402
from reactionless_pin.settings import RobustSettings  # noqa: E402

CLI = str(Path(sys.executable).with_name("reactionless"))
BUILTINS = ("planar_table1", "spatial_capture", "dual_z1_capture")
#: The study's errors of the acceptance: 5-10 % of masses and inertias, mm of COM.
ERRORS = {"bus_mass": 0.05, "bus_inertia": 0.1, "bus_com": 0.01, "link_mass": 0.05,
          "link_inertia": 0.1, "link_com": 0.005}  # fmt: skip


def _study(path: Path, samples: int, seed: int) -> dict:
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in ERRORS.items()]
    command = [CLI, "robustness", str(path), *flags, f"--samples={samples}", f"--seed={seed}"]
    out = subprocess.run([*command, "--json"], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def _check(path: Path) -> dict:
    out = subprocess.run([CLI, "check", str(path), "--json"], capture_output=True, text=True)
    return {"exit": out.returncode, **json.loads(out.stdout)}


def _bus_com_share(sensitivity: ErrorSensitivity, motion) -> float:
    """Share of E|φ|² of a motion from the bus's COM errors: to first order they turn the
    base by I_C⁻¹ m_bus δc × (the base's displacement), fixed by the two ends but for
    the change of I_C along the path, so no path removes this part."""
    S = sensitivity.sensitivity(motion.t, motion.theta, motion.w) * sensitivity.bounds
    return float((S[:, 1:4] ** 2).sum() / (S**2).sum())


def run_one(name: str, scenario_path, args, folder: Path) -> dict:
    """Nominal and robust plan of one problem, measured (module docstring)."""
    row: dict = {"problem": name}
    sc = load_scenario(scenario_path)
    try:
        nominal = plan_scenario(sc)
    except ReactionlessError as exc:
        return {**row, "error": f"nominal plan: {type(exc).__name__}"}
    robot, trajectory = nominal.robot, nominal.trajectory
    prepared = prepare(sc)
    problem = PlanningProblem(
        robot, np.asarray(sc.start, float), prepared.capture, prepared.limits, prepared.collision
    )
    solvers = MotionSolvers(robot)
    options = dict(initial=trajectory.motion(), effort=prepared.limits.effort,
                   collision=prepared.collision, settings=sc.planner.optimizer,
                   solvers=solvers, feasible=True)  # fmt: skip
    ends = problem.boundary()
    robust_settings = RobustSettings(**ERRORS, slack=args.slack)
    robust = sc.planner.optimizer.with_robust(robust_settings)
    try:
        shortest = optimize_motion(robot, prepared.limits, ends, **options)
        tic = time.perf_counter()
        options["settings"] = robust
        motion = optimize_motion(robot, prepared.limits, ends, **options,
                                 deadline=tic + args.time_limit)  # fmt: skip
    except ReactionlessError as exc:
        return {**row, "error": f"optimization: {type(exc).__name__}"}
    row["stage_time"] = time.perf_counter() - tic
    row.update(motion.robust.to_dict())
    trajectory = motion_trajectory(problem, shortest, trajectory.record)
    robust = motion_trajectory(problem, motion, trajectory.record)
    paths = folder / f"{name}-nominal.npz", folder / f"{name}-robust.npz"
    trajectory.save(paths[0])
    robust.save(paths[1])
    row["nominal_T"], row["robust_T"] = float(trajectory.t[-1]), float(robust.t[-1])
    shares = [_bus_com_share(solvers.sensitivity(robust_settings), m) for m in (shortest, motion)]
    row["nominal_bus_com_share"], row["robust_bus_com_share"] = shares
    row["nominal_p95"] = _study(paths[0], args.samples, args.seed)["attitude_change"]["p95"]
    row["robust_p95"] = _study(paths[1], args.samples, args.seed)["attitude_change"]["p95"]
    check = _check(paths[1])
    row["check"] = check["exit"] == 0
    row["base_rate"] = check["max_base_rate"]
    return row


def _suite_origin(suite: Path | None) -> str:
    """' (the suite of `reactionless generate --count C --seed S`)' from its index, or ''."""
    if suite is None or not (suite / "suite.json").exists():
        return ""
    index = json.loads((suite / "suite.json").read_text())
    return (
        f" (the suite of `reactionless generate --count {index['count']} --seed {index['seed']}`)"
    )


def _table(rows: list[dict]) -> list[str]:
    out = [
        "| problem | status | T nominal [s] | T robust [s] | longer | p95 nominal [rad] "
        "| p95 robust [rad] | p95 lower | rms (1st order) | bus COM share | check "
        "| robust call [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "error" in r:
            out.append(f"| {r['problem']} | {r['error']} |" + " – |" * 10)
            continue
        longer = r["robust_T"] / r["nominal_T"] - 1.0
        gain = r["nominal_p95"] / r["robust_p95"]
        rms = f"{r['nominal_rms']:.2e} → {r['rms']:.2e}"
        check = f"{'pass' if r['check'] else 'FAIL'} ({r['base_rate']:.1e} rad/s)"
        out.append(
            f"| {r['problem']} | {r['status']} | {r['nominal_T']:.3f} | {r['robust_T']:.3f} "
            f"| {100 * longer:+.1f} % | {r['nominal_p95']:.3e} | {r['robust_p95']:.3e} "
            f"| {gain:.2f}x | {rms} | {100 * r['nominal_bus_com_share']:.0f} % → "
            f"{100 * r['robust_bus_com_share']:.0f} % | {check} | {r['stage_time']:.1f} |"
        )
    return out


def write(rows: list[dict], args) -> Path:
    measured = [r for r in rows if "error" not in r]
    twice = [r for r in measured if r["nominal_p95"] >= 2.0 * r["robust_p95"]]
    within = [r for r in measured if r["robust_T"] <= 1.15 * r["nominal_T"] * (1 + 1e-9)]
    passed = [r for r in measured if r["check"]]
    gains = [r["nominal_p95"] / r["robust_p95"] for r in measured]
    lines = [
        "## Robust plans (issue 26.4)\n",
        f"Machine: {machine_line()}; {revision()}.\n",
        f"`benchmarks/robust_plans.py --slack {args.slack} --samples {args.samples} "
        f"--seed {args.seed}{' --suite ' + args.suite.name if args.suite else ''}`"
        f"{_suite_origin(args.suite)}: the "
        "nominal plan (the whole-motion optimization from `plan_scenario`'s plan) against "
        "the same call with a robust stage (`[planner.optimizer.robust]`: among "
        "reactionless motions within every limit, least expected first-order attitude "
        f"change, duration at most {1 + args.slack:g}x the shortest; 'bus COM share': "
        "the part of the variance no path removes to first order), both measured by "
        "`reactionless robustness` "
        f"(errors {', '.join(f'{k} {v:g}' for k, v in ERRORS.items())}; {args.samples} "
        f"models, seed {args.seed}); `check` of the robust plan.\n",
        *_table(rows),
        "",
        f"Acceptance: p95 at least 2x lower on {len(twice)} of {len(measured)} (target: "
        f"half); at most 15 % longer on {len(within)} of {len(measured)}; check passes on "
        f"{len(passed)} of {len(measured)}. Median p95 ratio nominal/robust "
        f"{np.median(gains) if gains else float('nan'):.2f}x.\n",
    ]
    path = RESULTS / "robust.md"
    path.write_text("\n".join(lines))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", type=Path, help="a generated suite's folder")
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--slack", type=float, default=0.15)
    parser.add_argument("--time-limit", type=float, default=60.0, help="robust stage [s]")
    parser.add_argument("--only", nargs="*", help="these problems only")
    parser.add_argument("--json", type=Path, help="also write the rows here")
    parser.add_argument("--keep", type=Path, help="keep the plans (.npz) in this folder")
    args = parser.parse_args()
    problems = [(name, name) for name in BUILTINS]
    if args.suite:
        problems += [(p.name, p / "scenario.toml") for p in sorted(args.suite.iterdir())
                     if (p / "scenario.toml").exists()]  # fmt: skip
    if args.only:
        problems = [p for p in problems if p[0] in args.only]
    rows = []
    with tempfile.TemporaryDirectory() as temporary:
        folder = args.keep or Path(temporary)
        folder.mkdir(parents=True, exist_ok=True)
        for name, scenario in problems:
            rows.append(run_one(name, scenario, args, folder))
            print(json.dumps(rows[-1]), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    print(f"wrote {write(rows, args)}")


if __name__ == "__main__":
    main()
