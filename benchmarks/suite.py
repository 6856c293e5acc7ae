"""Planner benchmark on a problem suite: success, planning time and plan quality.

Usage:
    .venv/bin/python benchmarks/suite.py SUITE_OR_SCENARIO... [--set optimize=false ...]
        [--workers 2] [--only 004 012] [--out runs.csv]

Each problem is planned with :class:`~reactionless_pin.planner.PlannerSettings`
(its defaults, overridden by ``--set``; a scenario's own ``[planner]`` section is
ignored, so that every problem sees the same settings) on the pipeline's path:
scenario, robot, capture, collision model, :func:`~reactionless_pin.planner.plan`,
then the independent check of the trajectory. A run succeeds when the plan
passes the library's verdict at the toolkit's own bounds
(:func:`~reactionless_pin.pipeline.verify_trajectory`: every gate of
:meth:`~reactionless_pin.trajectory.Trajectory.check`, among them the base rate ≤ 1e-12
rad/s at the samples and ≤ 1e-6 between them, the start error ≤ 1e-9 rad, the limits
with effort, the clearance at the samples and between them). Per plan it records the quality of the
motion: duration, duration over the suite's witness duration (``witness.npz`` of
a generated problem), joint path length, peak |τ|/τ_max, ∫|τ|² dt, and interior
stops (samples more than 0.3 s from either end where every joint is slower than
1e-3 rad/s). Prints one line per problem and a summary; ``--out`` writes the rows
as CSV. One process per problem (a pool of ``--workers``), so that problems do
not share solver caches.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import statistics
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import machine_line, revision  # noqa: E402


def scenarios(paths: list[str], only: list[str]) -> list[Path]:
    """Scenario files: the given files, and every ``*/scenario.toml`` of the given folders."""
    found = []
    for p in map(Path, paths):
        found += sorted(p.glob("*/scenario.toml")) if p.is_dir() else [p]
    return [f for f in found if not only or any(f.parent.name.startswith(o) for o in only)]


def parse_settings(pairs: list[str]) -> dict:
    """``key=value`` pairs as PlannerSettings keyword arguments, typed like the defaults;
    ``optimizer.key=value`` sets a field of the optimizer's settings."""
    from reactionless_pin.settings import PlannerSettings

    defaults = PlannerSettings()
    out, optimizer = {}, {}
    for pair in pairs:
        key, _, text = pair.partition("=")
        table, _, name = key.rpartition(".")
        target = defaults.optimizer if table == "optimizer" else defaults
        known = {f.name for f in dataclasses.fields(target)}
        if table not in ("", "optimizer") or name not in known:
            owner = type(target).__name__
            sys.exit(f"--set {pair}: {owner} has no field {name!r}; known: {sorted(known)}")
        kind = type(getattr(target, name))
        value = text.lower() in ("1", "true", "yes") if kind is bool else kind(text)
        (optimizer if table else out)[name] = value
    if optimizer:
        out["optimizer"] = dataclasses.replace(defaults.optimizer, **optimizer)
    return out


def run_one(path: Path, overrides: dict) -> dict:
    """Plan one scenario with the given settings; a flat row of results."""
    from reactionless_pin.errors import ReactionlessError
    from reactionless_pin.pipeline import prepare
    from reactionless_pin.planner import plan
    from reactionless_pin.scenario import load_scenario
    from reactionless_pin.settings import PlannerSettings
    from reactionless_pin.verdict import Tolerances

    row = {"problem": path.parent.name, "ok": False, "time": None, "reason": ""}
    t0 = time.perf_counter()
    try:
        sc = load_scenario(path)
        prepared = prepare(sc)
        robot, limits = prepared.robot, prepared.limits
        capture, collision = prepared.capture, prepared.collision
        result = plan(
            robot,
            sc.start,
            capture,
            limits,
            settings=PlannerSettings(**overrides),
            collision=collision,
        )
    except ReactionlessError as exc:
        row.update(reason=" ".join(str(exc).split())[:160], time=getattr(exc, "elapsed", None))
        row.update(nodes=getattr(exc, "nodes", None), best=getattr(exc, "best_distance", None))
        return row
    report = result.trajectory.check(
        robot, limits=limits, collision=collision, tolerances=Tolerances.own()
    )
    row.update(quality(robot, result.trajectory, capture.com, limits, path.parent))
    summary = result.summary()
    row.update(
        base_rate=report.max_base_rate,
        base_rate_between=report.max_base_rate_between,
        start_error=report.start_error,
        ok=report.ok,
        reason="" if report.ok else "check failed: " + report.reason()[:160],
        time=result.elapsed,
        nodes=result.nodes,
        best=result.best_distance,
        steer_attempts=summary.get("steer_attempts"),
        steer_time=summary.get("steer_time"),
        repairs=summary.get("repairs"),
        discarded=summary.get("discarded"),
        **{f"qp_{k}": v for k, v in (summary.get("qp") or {}).items()},
        **{f"opt_{k}": v for k, v in (summary.get("optimization") or {}).items()},
    )
    row["job_time"] = time.perf_counter() - t0
    return row


#: An interior stop: every joint slower than this [rad/s], farther than STOP_MARGIN [s]
#: from both ends (issue 14's definition).
STOP_SPEED, STOP_MARGIN = 1e-3, 0.3


def quality(robot, traj, com, limits, folder: Path | None) -> dict:
    """Duration [s], duration / witness duration (the witness in ``folder``; None for a
    problem without one), joint path length [rad], peak |τ|/τ_max, ∫|τ|² dt [N² m² s] and
    the number of interior-stop samples."""
    import numpy as np

    from reactionless_pin.freefloating import FreeFloatingModel, affine_torques

    tau = affine_torques(FreeFloatingModel(robot), com, traj.q, traj.qd, traj.qdd)
    tau2 = np.sum(tau**2, axis=1)
    stopped = np.all(np.abs(traj.qd) < STOP_SPEED, axis=1)
    interior = (traj.t > STOP_MARGIN) & (traj.t < traj.t[-1] - STOP_MARGIN)
    witness = None if folder is None else folder / "witness.npz"
    has_witness = witness is not None and witness.exists()
    witness_duration = float(np.load(witness)["t"][-1]) if has_witness else None
    return {
        "duration": float(traj.duration),
        "witness_ratio": None if witness_duration is None else traj.duration / witness_duration,
        "path_length": float(np.sum(np.linalg.norm(np.diff(traj.q, axis=0), axis=1))),
        "peak_effort": float(np.max(np.abs(tau) / limits.effort)),
        "torque_squared": float(np.sum(0.5 * (tau2[1:] + tau2[:-1]) * np.diff(traj.t))),
        "interior_stops": int(np.sum(stopped & interior)),
    }


def _line(row: dict) -> str:
    t = "-" if row["time"] is None else f"{row['time']:7.2f} s"
    status = "ok  " if row["ok"] else "FAIL"
    ratio = row.get("witness_ratio")
    quality = "" if ratio is None else f"T/witness {ratio:.2f} "
    return (
        f"{row['problem']:28s} {status} {t} nodes {row.get('nodes')} {quality} "
        f"{row['reason'][:110]}"
    )


def report(rows: list[dict], budget: float) -> str:
    """Success, planning-time distribution (successes), how many successes planned
    within the ``budget`` [s] (the planner's time limit bounds the search; the
    optimization after it has its own limit) and failure reasons."""
    ok = [r for r in rows if r["ok"]]
    times = sorted(r["time"] for r in ok)
    lines = [f"success {len(ok)}/{len(rows)}"]
    lines.append(f"successes within the {budget:g} s budget: {sum(t <= budget for t in times)}")
    if times:
        q = statistics.quantiles(times, n=4) if len(times) > 1 else [times[0]] * 3
        lines.append(
            f"planning time of successes [s]: median {statistics.median(times):.2f}, "
            f"quartiles {q[0]:.2f}-{q[2]:.2f}, max {times[-1]:.2f}"
        )
    for key, label in (
        ("witness_ratio", "duration / witness"),
        ("peak_effort", "peak |τ|/τ_max"),
        ("base_rate", "base rate at the samples [rad/s]"),
        ("base_rate_between", "base rate between the samples [rad/s]"),
        ("start_error", "start error [rad]"),
    ):
        values = sorted(r[key] for r in ok if r.get(key) is not None)
        if values:
            lines.append(
                f"{label} of successes: median {statistics.median(values):.3g}, "
                f"max {values[-1]:.3g}"
            )
    stops = sum(1 for r in ok if r.get("interior_stops"))
    lines.append(f"plans with an interior stop: {stops}/{len(ok)}")
    reasons = Counter(r["reason"].split(":")[0].split(";")[0] for r in rows if not r["ok"])
    lines += [f"  {n} x {why}" for why, n in reasons.most_common()]
    return "\n".join(lines)


def _budget(overrides: dict) -> float:
    """The planning time budget [s] of the run's settings."""
    from reactionless_pin.settings import PlannerSettings

    return PlannerSettings(**overrides).time_limit


def write_fragment(path: Path, rows: list[dict], args, overrides: dict) -> None:
    """A RESULTS.md section: machine, command, summary and one row per problem."""

    def cell(value, fmt):
        return "–" if value is None else format(value, fmt)

    suites = _suites(args.paths)
    lines = [
        f"## Planner on a generated suite{_seeds(suites)} (`benchmarks/suite.py`, "
        f"{overrides or 'defaults'})",
        "",
        f"Machine: {machine_line()}",
        "",
        f"Source: {revision()}",
        "",
        *_provenance(suites),
        f"Command: `.venv/bin/python benchmarks/suite.py {' '.join(args.paths)}"
        + (f" --set {' '.join(args.set)}" if args.set else "")
        + (f" --only {' '.join(args.only)}" if args.only else "")
        + f" --workers {args.workers}`",
        "",
        "```",
        report(rows, _budget(overrides)),
        "```",
        "",
        "| problem | ok | planning [s] | duration [s] | duration / witness | peak τ/τ_max "
        "| interior stops | optimization |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['problem']} | {'yes' if r['ok'] else 'no'} | {cell(r['time'], '.2f')} "
            f"| {cell(r.get('duration'), '.2f')} | {cell(r.get('witness_ratio'), '.3f')} "
            f"| {cell(r.get('peak_effort'), '.3f')} | {r.get('interior_stops', '–')} "
            f"| {r.get('opt_status', '–')}"
            + (" (repaired connection)" if r.get("opt_connection") == "repaired" else "")
            + " |"
        )
    path.write_text("\n".join(lines) + "\n")


def _suites(paths: list[str]) -> list[tuple[Path, dict]]:
    """The suite folders among ``paths`` with their index (``suite.json``)."""
    indexes = [(p, p / "suite.json") for p in map(Path, paths)]
    return [(p, json.loads(index.read_text())) for p, index in indexes if index.exists()]


def _seeds(suites: list[tuple[Path, dict]]) -> str:
    """ ", seed S" (", seeds S, T") of the suites, or ""."""
    seeds = [str(suite["seed"]) for _, suite in suites]
    return f", seed{'s' if len(seeds) > 1 else ''} {', '.join(seeds)}" if seeds else ""


def _provenance(suites: list[tuple[Path, dict]]) -> list[str]:
    """How each suite folder was generated, as fragment lines."""
    lines = []
    for p, suite in suites:
        lines += [
            f"Suite: `reactionless generate --count {suite['count']} --seed {suite['seed']} "
            f"--out {p}`",
            "",
        ]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="+", help="suite folders or scenario files")
    ap.add_argument("--set", nargs="*", default=[], help="PlannerSettings overrides key=value")
    ap.add_argument("--only", nargs="*", default=[], help="problem name prefixes, e.g. 004 012")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", help="CSV of the rows")
    ap.add_argument(
        "--markdown", help="write a RESULTS.md fragment here (e.g. benchmarks/results/suite.md)"
    )
    args = ap.parse_args(argv)
    overrides = parse_settings(args.set)
    files = scenarios(args.paths, args.only)
    print(f"{len(files)} problems, settings {overrides or 'defaults'}", flush=True)
    if args.markdown:
        revision()  # the tree the runs use, read (and cached) before they start
    rows = []
    # one fresh process per problem: no solver cache or warm import is shared
    with ProcessPoolExecutor(max_workers=args.workers, max_tasks_per_child=1) as pool:
        for row in pool.map(run_one, files, [overrides] * len(files)):
            rows.append(row)
            print(_line(row), flush=True)
    print(report(rows, _budget(overrides)))
    if args.markdown:
        write_fragment(Path(args.markdown), rows, args, overrides)
    if args.out:
        keys = sorted({k for r in rows for k in r}, key=lambda k: (k not in rows[0], k))
        with open(args.out, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=keys)
            writer.writeheader()
            writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
