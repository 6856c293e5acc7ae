"""Batch studies: planning jobs (scenario × seed × sweep) on a process pool or a Dask cluster.

A *job* is one call of :func:`reactionless_pin.pipeline.plan_scenario` with one
scenario, one seed and one combination of a parameter sweep. :func:`make_jobs`
builds them (and rejects bad input before anything runs), :func:`iter_results`
runs them locally on a :class:`concurrent.futures.ProcessPoolExecutor` or on a
Dask distributed cluster and yields one flat record per job as it finishes,
:func:`results_table` orders the records into a pandas table, :func:`write_table`
writes it atomically (parquet or CSV). ``reactionless batch`` (:func:`register`)
(:mod:`reactionless_pin.cli.batch`)
is all of it on the command line.

A job never aborts the batch: any exception inside it is recorded with its
reason (``success`` False, ``reason``, ``error_type``). Every job builds its own
:class:`~reactionless_pin.robot.SpaceRobot` in its worker, and the planner is
seeded, so the same scenario and seed give bit-identical trajectories whichever
executor runs them; only the timings differ.

Sweep file (TOML): a ``[sweep]`` table of dotted scenario keys, each with a
non-empty list of values; the jobs take the cartesian product, in file order::

    [sweep]
    "planner.goal_bias" = [0.3, 0.6, 1.0]
    "limits.acceleration" = [0.5, 1.0]
    "obstacles.0.position" = [[2.0, 1.0, 0.0], [2.0, 1.5, 0.0]]   # list entries by index
"""

from __future__ import annotations

import copy
import itertools
import multiprocessing
import re
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import InputError, ScenarioError
from .files import atomic_write, load_toml
from .workers import connect, default_workers

#: Columns of every record, in table order; the sweep's keys follow ``seed``.
COLUMNS = (
    "scenario",  # the scenario as given (built-in name or path)
    "sweep_index",  # index of the sweep combination (0 without a sweep)
    "seed",
    "success",
    "reason",  # one-line error message, "" on success
    "error_type",  # exception class name, "" on success
    "planning_time",  # s, the planner's own clock
    "job_time",  # s, the whole job: robot, capture, planning, check, save
    "nodes",
    "iterations",
    "best_distance",  # rad, closest the tree came to the start
    "base_rate",  # rad/s, max base angular rate of the check report
    "attitude_change",  # rad, integrated
    "start_error",  # rad
    "capture_error",  # rad or rad/s
    "duration",  # s, rest to capture
    "min_clearance",  # m, None when the check does not compute it
    "trajectory",  # saved file, "" when not saved
)
_INT_COLUMNS = ("nodes", "iterations")
_FLOAT_COLUMNS = (
    "planning_time",
    "job_time",
    "best_distance",
    "base_rate",
    "attitude_change",
    "start_error",
    "capture_error",
    "duration",
    "min_clearance",
)
#: Sort order of the table: independent of the order in which jobs finish.
SORT_KEYS = ("scenario", "sweep_index", "seed")
_SUFFIXES = (".parquet", ".pq", ".csv")


class SeedsError(InputError):
    """A ``--seeds`` specification does not parse.

    Attributes:
        text: The specification.
        why: What is wrong.
    """

    def __init__(self, text: str, why: str):
        self.text = text
        self.why = why
        super().__init__(
            f"--seeds {text!r}: {why}; write seeds as 7, 0-19 or 0,3,5 (non-negative integers, "
            f"ranges inclusive)"
        )


class SweepError(InputError):
    """A sweep file is malformed, or one of its combinations makes a scenario invalid.

    Attributes:
        path: The sweep file.
        key: The dotted scenario key concerned ("" for the whole file).
        why: What is wrong and what to change.
    """

    def __init__(self, path: str | Path, key: str, why: str):
        self.path = str(path)
        self.key = key
        self.why = " ".join(why.split())
        where = f"{self.path}: [sweep] {key!r}" if key else self.path
        super().__init__(f"{where} {self.why}")


# ------------------------------------------------------------------ seeds
def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"7"``, ``"0-19"`` (inclusive) or ``"0,3,5"`` (and mixes: ``"0-4,10"``).

    Returns:
        The seeds in the order written.

    Raises:
        SeedsError: Empty parts, non-integers, negative numbers, a descending
            range, or a seed listed twice.
    """
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        match = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if not match:
            why = "an empty item" if not part else f"{part!r} is not an integer or a range a-b"
            raise SeedsError(text, why)
        lo = int(match.group(1))
        hi = int(match.group(2)) if match.group(2) is not None else lo
        if hi < lo:
            raise SeedsError(text, f"range {part!r} runs backwards; write {hi}-{lo}")
        seeds.extend(range(lo, hi + 1))
    twice = sorted(s for s, count in Counter(seeds).items() if count > 1)
    if twice:
        raise SeedsError(text, f"seeds listed twice: {twice}")
    return seeds


# ------------------------------------------------------------------ sweeps
@dataclass(frozen=True)
class Sweep:
    """A parameter sweep: dotted scenario keys and the values each takes.

    Attributes:
        path: The sweep file.
        keys: Dotted scenario keys, in file order, e.g. ``"planner.goal_bias"``.
        values: One non-empty tuple of values per key.
    """

    path: Path
    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]

    def combinations(self) -> list[dict[str, Any]]:
        """The cartesian product, the last key varying fastest; its index is the sweep index."""
        product = itertools.product(*self.values)
        return [dict(zip(self.keys, combo, strict=True)) for combo in product]


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    return type(value).__name__


def _flatten(table: dict, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """``{"planner": {"goal_bias": [...]}}`` and ``{"planner.goal_bias": [...]}`` alike."""
    for key, value in table.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from _flatten(value, dotted)
        else:
            yield dotted, value


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file: a ``[sweep]`` table of dotted scenario keys → lists of values.

    Keys may be quoted (``"planner.goal_bias" = [...]``) or plain TOML dotted keys
    (``planner.goal_bias = [...]``). Whether a key exists in the scenario format
    is checked when it is applied (:func:`make_jobs`), by the scenario loader.

    Raises:
        SweepError: The file is missing or not TOML, has no ``[sweep]`` table or
            other top-level keys, a value is not a non-empty list of one kind
            (numbers, booleans, strings or arrays), or the key is ``planner.seed``
            (use the seeds instead).
    """
    path = Path(path)
    if not path.is_file():
        raise SweepError(path, "", "does not exist; give the path of a sweep .toml file")
    data = load_toml(path, lambda why: SweepError(path, "", why))
    extra = [k for k in data if k != "sweep"]
    if extra or not isinstance(data.get("sweep"), dict) or not data["sweep"]:
        why = f"has top-level keys {extra}; " if extra else ""
        raise SweepError(
            path, "", f'{why}a sweep file holds one [sweep] table, e.g. "planner.goal_bias" = [0.3]'
        )
    keys, values = [], []
    for key, vals in _flatten(data["sweep"]):
        if key == "planner.seed":
            raise SweepError(path, key, "is set by the seeds (--seeds 0-19), not by the sweep")
        if not isinstance(vals, list) or not vals:
            raise SweepError(path, key, f"must be a non-empty list of values, got {vals!r}")
        kinds = sorted({_kind(v) for v in vals})
        if len(kinds) > 1 or kinds[0] not in ("number", "boolean", "string", "array"):
            raise SweepError(
                path,
                key,
                f"values must be of one kind (numbers, booleans, strings or arrays), "
                f"got {', '.join(kinds)}",
            )
        keys.append(key)
        values.append(tuple(vals))
    return Sweep(path, tuple(keys), tuple(values))


def apply_params(data: dict, params: dict[str, Any]) -> dict:
    """A deep copy of parsed scenario TOML with dotted keys set (``"obstacles.0.size"`` indexes).

    Missing tables on the way are created; whether the final key is allowed is
    left to :func:`reactionless_pin.scenario.scenario_from_dict`.

    Raises:
        KeyError: With a one-line reason, when a step of a key is not a table
            (or, for a list, not an index within it).
    """
    out = copy.deepcopy(data)
    for key, value in params.items():
        steps = key.split(".")
        if not all(steps):
            raise KeyError(f"{key!r} has an empty step; write table.key")
        node: Any = out
        for step in steps[:-1]:
            if isinstance(node, dict):
                node = node.setdefault(step, {})
            elif isinstance(node, list):
                node = node[_index(node, step, key)]
            else:
                raise KeyError(f"{key!r} goes through a value that is not a table")
        leaf = steps[-1]
        if isinstance(node, dict):
            node[leaf] = copy.deepcopy(value)
        elif isinstance(node, list):
            node[_index(node, leaf, key)] = copy.deepcopy(value)
        else:
            raise KeyError(f"{key!r} goes through a value that is not a table")
    return out


def _index(node: list, step: str, key: str) -> int:
    if not step.isdigit() or int(step) >= len(node):
        raise KeyError(f"{step!r} in {key!r} must index the list there (0 to {len(node) - 1})")
    return int(step)


# ------------------------------------------------------------------ jobs
@dataclass(frozen=True)
class Job:
    """One planning job.

    Attributes:
        scenario: The scenario as given (built-in name or path): the table's key.
        seed: Planner seed (overrides ``planner.seed``).
        sweep_index: Index of the sweep combination (0 without a sweep).
        params: The swept dotted keys and their values in this job.
        spec: The validated scenario, swept values applied.
        trajectory: Where the worker saves the trajectory ("" for nowhere).
    """

    scenario: str
    seed: int
    sweep_index: int
    params: dict[str, Any]
    spec: Any  # reactionless_pin.scenario.Scenario (imported lazily)
    trajectory: str = ""


def _slugs(scenarios: Sequence[str]) -> list[str]:
    """File-name stems of the scenarios, made unique by their position where they clash."""
    stems = [re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(s).stem) or "scenario" for s in scenarios]
    counts = Counter(stems)
    return [f"{s}-{i}" if counts[s] > 1 else s for i, s in enumerate(stems)]


def make_jobs(
    scenarios: Sequence[str | Path],
    seeds: Sequence[int],
    sweep: Sweep | None = None,
    traj_dir: str | Path | None = None,
) -> list[Job]:
    """Jobs for every scenario × sweep combination × seed, validated before anything runs.

    Scenarios are loaded like ``reactionless plan`` (a file, or a built-in name);
    each sweep combination is applied to the scenario's TOML data and validated
    by :func:`~reactionless_pin.scenario.scenario_from_dict`, exactly as a file
    would be. Checks that need the robot or the planner happen in the job.

    Args:
        scenarios: Scenario files or built-in names, each once.
        seeds: Planner seeds.
        sweep: Optional parameter sweep.
        traj_dir: Folder for the trajectories (created if missing, its parent
            must exist); trajectories are not saved if None. File names are
            ``{scenario}-seed{seed}.npz``, or ``{scenario}-sweep{i}-seed{seed}.npz``.

    Returns:
        The jobs, ordered by scenario, sweep index, seed.

    Raises:
        ScenarioError: A scenario is neither a file nor a built-in name, or invalid.
        SweepError: A sweep combination makes a scenario invalid.
        InputError: No scenarios or seeds, a scenario listed twice, or the
            trajectory folder cannot be created.
    """
    from .scenario import load_scenario, read_scenario_toml

    labels = [str(s) for s in scenarios]
    if not labels or not seeds:
        raise InputError("a batch needs at least one scenario and one seed")
    twice = sorted(s for s, count in Counter(labels).items() if count > 1)
    if twice:
        raise InputError(f"scenarios listed twice: {twice}; list each once")
    folder = None
    if traj_dir is not None:
        folder = Path(traj_dir).resolve()
        if not folder.parent.is_dir():
            raise InputError(f"--traj-dir {traj_dir}: folder {folder.parent} does not exist")
        folder.mkdir(exist_ok=True)
    combos = sweep.combinations() if sweep is not None else [{}]
    jobs = []
    for label, slug in zip(labels, _slugs(labels), strict=True):
        base = load_scenario(label)
        data = None
        if sweep is not None:
            data = read_scenario_toml(base.path)
        for index, params in enumerate(combos):
            spec = base if sweep is None else _swept(sweep, label, base.path, data, params)
            for seed in seeds:
                if folder is None:
                    out = ""
                else:
                    name = f"{slug}-sweep{index}-seed{seed}" if sweep else f"{slug}-seed{seed}"
                    out = str(folder / f"{name}.npz")
                jobs.append(Job(label, int(seed), index, dict(params), spec, out))
    return jobs


def _swept(sweep: Sweep, label: str, path: Path, data: dict, params: dict[str, Any]):
    from .scenario import scenario_from_dict

    shown = ", ".join(f"{k} = {v!r}" for k, v in params.items())
    try:
        swept = apply_params(data, params)
    except KeyError as exc:
        raise SweepError(sweep.path, "", f"cannot apply to {label}: {exc.args[0]}") from exc
    try:
        return scenario_from_dict(swept, path=path, folder=path.resolve().parent)
    except ScenarioError as exc:
        raise SweepError(
            sweep.path, exc.key, f"({shown}) makes {label} invalid: {exc.why}"
        ) from exc


# ------------------------------------------------------------------ one job
def _record(job: Job) -> dict[str, Any]:
    rec: dict[str, Any] = dict.fromkeys(COLUMNS)
    rec.update(scenario=job.scenario, sweep_index=job.sweep_index, seed=job.seed)
    rec.update(job.params)
    rec.update(success=False, reason="", error_type="", trajectory="")
    return rec


def failure_record(job: Job, exc: BaseException, job_time: float | None = None) -> dict[str, Any]:
    """The record of a job that raised ``exc`` (or whose worker failed with it).

    The planner's statistics are kept where the exception carries them
    (:class:`~reactionless_pin.errors.PlanningFailed`: nodes, elapsed, best distance).
    """
    rec = _record(job)
    reason = " ".join(str(exc).split()) or repr(exc)
    rec.update(reason=reason, error_type=type(exc).__name__, job_time=job_time)
    for column, attribute in (
        ("nodes", "nodes"),
        ("planning_time", "elapsed"),
        ("best_distance", "best_distance"),
    ):
        value = getattr(exc, attribute, None)
        if isinstance(value, int | float) and not isinstance(value, bool):
            rec[column] = value
    return rec


def run_job(job: Job, plan: Callable | None = None) -> dict[str, Any]:
    """Run one job in this process and return its flat record (never raises ``Exception``).

    Args:
        job: The job.
        plan: ``plan(scenario, seed=...)`` returning an
            :class:`~reactionless_pin.pipeline.Outcome`; default
            :func:`~reactionless_pin.pipeline.plan_scenario` (replaceable in tests).

    Returns:
        The record: the columns of :data:`COLUMNS` and one per swept key.
    """
    if plan is None:  # imported here: the first job of a fresh worker pays the import
        from .pipeline import plan_scenario as plan
    t0 = time.perf_counter()
    try:
        outcome = plan(job.spec, seed=job.seed)
        rec = _record(job)
        p, report = outcome.plan, outcome.report
        rec.update(
            success=True,
            planning_time=float(p.elapsed),
            nodes=int(p.nodes),
            iterations=int(p.iterations),
            best_distance=float(p.best_distance),
            base_rate=float(report.max_base_rate),
            attitude_change=float(report.attitude_change),
            start_error=_float_or_none(report.start_error),
            capture_error=_float_or_none(report.capture_error),
            duration=float(outcome.trajectory.duration),
            min_clearance=_float_or_none(report.min_clearance),
        )
        if job.trajectory:
            rec["trajectory"] = str(outcome.trajectory.save(job.trajectory))
    except Exception as exc:  # recorded, never raised: one job must not abort the batch
        return failure_record(job, exc, time.perf_counter() - t0)
    rec["job_time"] = time.perf_counter() - t0
    return rec


def _float_or_none(value) -> float | None:
    return None if value is None else float(value)


# ------------------------------------------------------------------ executors
def iter_results(
    jobs: Sequence[Job],
    workers: int | None = None,
    scheduler: Any = None,
    job_fn: Callable[[Job], dict] = run_job,
    connect_timeout: float = 10.0,
) -> Iterator[dict[str, Any]]:
    """Run the jobs and yield their records as they finish (completion order).

    Locally by default: a :class:`~concurrent.futures.ProcessPoolExecutor` of
    ``workers`` processes started with ``spawn`` (no fork of a threaded parent).
    With ``scheduler``: a Dask distributed cluster, ``Client.map(job_fn, jobs,
    pure=False)`` and ``distributed.as_completed``. Either way a job whose worker
    fails is yielded as a failure record and the batch goes on; a worker process
    that dies (a crash in native code) breaks the local pool, so every job not yet
    finished then is recorded as failed with ``BrokenProcessPool``, while Dask
    restarts the worker and retries the job (``KilledWorker`` after its retries).
    If the iteration stops early (Ctrl-C), the local workers are terminated and
    the cluster's pending jobs cancelled.

    Spawned workers import the caller's main module: a script that calls this
    must guard its entry point with ``if __name__ == "__main__":``.

    Args:
        jobs: From :func:`make_jobs`.
        workers: Local processes; default: the cores available, at most one per job.
        scheduler: A Dask scheduler address (``tcp://host:8786``) or a connected
            ``distributed.Client``. The workers must have reactionless_pin
            installed, and reach ``Job.trajectory`` paths (a shared folder).
        job_fn: The function a worker runs on a job (picklable); default :func:`run_job`.
        connect_timeout: How long to try to reach the scheduler [s].

    Raises:
        workers.SchedulerUnreachable: No scheduler answers at the address.
        InputError: ``workers`` < 1.
    """
    if not jobs:
        return
    if scheduler is not None:
        yield from _dask_results(jobs, scheduler, job_fn, connect_timeout)
        return
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    n = min(len(jobs), workers or default_workers())
    pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))
    finished = False
    try:
        futures = {pool.submit(job_fn, job): job for job in jobs}
        for future in as_completed(futures):
            yield _result(future, futures[future])
        finished = True
    finally:
        if not finished:
            _terminate(pool)
        pool.shutdown(wait=finished, cancel_futures=True)


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the pool's workers now rather than after their current jobs.

    Uses the executor's process table, the one way before Python 3.14's
    ``terminate_workers``.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5.0)
        if process.is_alive():
            process.kill()
            process.join()


def _result(future, job: Job) -> dict[str, Any]:
    try:
        return future.result()
    except (Exception, CancelledError) as exc:  # the worker, not the job, failed
        return failure_record(job, exc)


def _dask_results(
    jobs: Sequence[Job], scheduler: Any, job_fn: Callable[[Job], dict], connect_timeout: float
) -> Iterator[dict[str, Any]]:
    from distributed import as_completed as dask_completed

    with connect(scheduler, connect_timeout) as client:
        futures = []
        try:
            futures = client.map(job_fn, list(jobs), pure=False)
            job_of = {future.key: job for future, job in zip(futures, jobs, strict=True)}
            for future in dask_completed(futures, loop=client.loop):
                record = _result(future, job_of[future.key])
                future.release()
                yield record
        finally:
            client.cancel([f for f in futures if not f.done()])


# ------------------------------------------------------------------ the table
def results_table(records: Sequence[dict[str, Any]], params: Sequence[str] = ()):
    """The records as a pandas DataFrame sorted by :data:`SORT_KEYS`.

    Args:
        records: From :func:`iter_results`, in any order.
        params: The swept keys (columns after ``seed``).

    Returns:
        ``pandas.DataFrame`` with :data:`COLUMNS` and the swept keys; ``nodes`` and
        ``iterations`` are nullable integers, missing numbers are NaN.
    """
    import pandas as pd

    columns = [*COLUMNS[:3], *params, *COLUMNS[3:]]
    df = pd.DataFrame.from_records(list(records), columns=columns)
    for col in _INT_COLUMNS:
        df[col] = df[col].astype("Int64")
    for col in _FLOAT_COLUMNS:
        df[col] = df[col].astype("float64")
    df["success"] = df["success"].astype(bool)
    df["seed"] = df["seed"].astype("int64")
    df["sweep_index"] = df["sweep_index"].astype("int64")
    return df.sort_values(list(SORT_KEYS), kind="stable").reset_index(drop=True)


def check_out(path: str | Path) -> Path:
    """The output path of a table, if its folder exists and its suffix is known.

    Raises:
        InputError: The suffix is not .parquet, .pq or .csv, the path is a folder,
            or its folder does not exist.
    """
    path = Path(path)
    if path.suffix.lower() not in _SUFFIXES:
        raise InputError(
            f"--out {path}: unknown table format {path.suffix!r}; end it in .parquet or .csv"
        )
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"output folder {folder} does not exist; create it or pick another --out")
    if path.is_dir():
        raise InputError(f"--out {path} is a folder; give a file name ending in .parquet or .csv")
    return path


def write_table(df, path: str | Path) -> Path:
    """Write the table atomically: parquet (pyarrow), or CSV when the suffix is ``.csv``.

    Raises:
        InputError: See :func:`check_out`.
    """

    path = check_out(path)
    if path.suffix.lower() == ".csv":
        return atomic_write(path, lambda handle: df.to_csv(handle, index=False))
    return atomic_write(path, lambda handle: df.to_parquet(handle, engine="pyarrow", index=False))


def run_batch(
    jobs: Sequence[Job],
    workers: int | None = None,
    scheduler: Any = None,
    job_fn: Callable[[Job], dict] = run_job,
    on_result: Callable[[dict[str, Any]], None] | None = None,
):
    """Run the jobs (see :func:`iter_results`) and return :func:`results_table` of them.

    Args:
        on_result: Called with every record as it arrives (a progress bar).
    """
    params: list[str] = []
    for job in jobs:
        params.extend(k for k in job.params if k not in params)
    records = []
    for record in iter_results(jobs, workers=workers, scheduler=scheduler, job_fn=job_fn):
        records.append(record)
        if on_result is not None:
            on_result(record)
    return results_table(records, params)


def summary(df) -> str:
    """``"N jobs, M succeeded, K failed"``, then one line per kind of failure."""
    failed = df[~df["success"]]
    lines = [f"{len(df)} jobs, {len(df) - len(failed)} succeeded, {len(failed)} failed"]
    for error_type, group in failed.groupby("error_type", sort=True):
        first = group.iloc[0]
        lines.append(
            f"  {len(group)} x {error_type}, e.g. {first['scenario']} seed {first['seed']}: "
            f"{first['reason']}"
        )
    return "\n".join(lines)
