"""Goldens: the planner plans the same trajectories, bit for bit, as when they were stored.

``tests/data/digests.json`` holds, per CPU and per case, the SHA-256 of the raw bytes of
``t, q, qd, qdd`` of the planned trajectory, the deterministic part of the plan's
summary (its counters, the steering and optimization reports; wall times left out) and
its record (the planning time left out, paths reduced to file names). The cases: each
built-in scenario with its own settings, with ``optimize = false``, and with the paper's
settings (``goal_bias = 1``, ``exact_start = false``, ``optimize = false``); and three
generated problems stored under ``tests/data/goldens/`` (``reactionless generate --count
50 --seed 0``, problems 003-005; 004 connects through the clearance-repairing
optimization). A refactor must not change any of them. A change of the planner's
behaviour that is meant regenerates them deliberately, and says which plan changed and
why in its commit message:

    .venv/bin/python tests/test_digests.py --write   (this CPU's entry; keeps the others)

Why per CPU: the last bits of the BLAS kernels (OpenBLAS picks them by CPU: an AVX-512
Xeon and an AVX2 EPYC round differently), and the planner branches on them, so a plan
is the same bit for bit on one machine but not across CPU kinds. On a CPU without a
stored entry the test is skipped and says how to add one; same-seed determinism on any
machine is covered by the tests that plan twice (test_planner, test_cli, test_batch).
Every case plans well inside its time budgets (the slowest takes ~10 s of a 60 s
budget), so no wall-clock cap decides a plan and the goldens hold under load.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin.errors import PlanningFailed
from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.scenario import builtin_scenarios, load_scenario

DATA = Path(__file__).resolve().parent / "data"
DIGESTS = DATA / "digests.json"
GENERATED = DATA / "goldens"
ARRAYS = ("t", "q", "qd", "qdd")
#: Summary and record keys that hold wall times [s]: they vary from run to run.
WALL_TIMES = frozenset({"elapsed", "steer_time", "solve_time", "time", "planning_time"})
#: The settings of each variant of a built-in scenario (``[planner]`` overrides).
VARIANTS: dict[str, dict] = {
    "": {},
    "no-optimize": {"optimize": False},
    "paper": {"goal_bias": 1.0, "exact_start": False, "optimize": False},
}


def cpu() -> str:
    """This machine's CPU: architecture, model name and, where the CPU has AVX-512, the
    tag ``avx512`` (the key of the stored digests). Model names can hide the difference
    that matters: two machines both called "AMD EPYC", one with AVX2 only and one with
    AVX-512, run different OpenBLAS kernels and plan different bits."""
    model, flags = None, ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and model is None:
                model = line.split(":", 1)[1].strip()
            elif line.startswith("flags") and not flags:
                flags = line
    except OSError:
        pass
    name = f"{platform.machine()} {model or platform.processor() or 'unknown CPU'}"
    return f"{name} avx512" if " avx512f" in flags else name


def cases() -> list[str]:
    """Case names: ``<built-in>`` or ``<built-in>:<variant>``, then ``generated/<problem>``."""
    builtin = [f"{name}:{v}" if v else name for name in builtin_scenarios() for v in VARIANTS]
    return builtin + [f"generated/{p.name}" for p in sorted(GENERATED.iterdir())]


def scenario(case: str):
    """The scenario a case plans."""
    if case.startswith("generated/"):
        return load_scenario(GENERATED / case.removeprefix("generated/") / "scenario.toml")
    name, _, variant = case.partition(":")
    sc = load_scenario(name)
    return replace(sc, planner=replace(sc.planner, **VARIANTS[variant]))


def _deterministic(value):
    """``value`` without its wall times, its paths reduced to file names."""
    if isinstance(value, dict):
        return {k: _deterministic(v) for k, v in value.items() if k not in WALL_TIMES}
    if isinstance(value, list):
        return [_deterministic(v) for v in value]
    if isinstance(value, str) and value.startswith("/"):
        return Path(value).name
    return value


def golden(case: str) -> dict:
    """What is stored of a case: array digests, summary and record; or, for a case
    whose planning fails (the paper's settings stall on planar_obstacle), the error's
    class and its fields but the elapsed time."""
    try:
        outcome = plan_scenario(scenario(case))
    except PlanningFailed as exc:
        return {"failed": {"error": type(exc).__name__, **_deterministic(vars(exc))}}
    traj = outcome.trajectory
    arrays = {
        key: hashlib.sha256(np.ascontiguousarray(getattr(traj, key), float).tobytes()).hexdigest()
        for key in ARRAYS
    }
    # Through JSON as the CLI writes them: tuples become lists, floats keep every bit.
    summary = json.loads(json.dumps(outcome.plan.summary()))
    record = json.loads(traj.record.to_json())
    return {
        "arrays": arrays,
        "summary": _deterministic(summary),
        "record": _deterministic(record),
    }


@pytest.mark.parametrize("case", cases())
def test_the_planner_plans_the_stored_golden(case):
    stored = json.loads(DIGESTS.read_text())
    if cpu() not in stored:
        pytest.skip(f"no stored digests for this CPU ({cpu()}): run tests/test_digests.py --write")
    assert case in stored[cpu()], f"no stored golden for {case}; run tests/test_digests.py --write"
    expected, actual = stored[cpu()][case], golden(case)
    assert actual.get("failed") == expected.get("failed")
    assert actual.get("arrays") == expected.get("arrays")
    assert actual.get("summary") == expected.get("summary")
    assert actual.get("record") == expected.get("record")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_digests.py --write   (module docstring)")
    table = json.loads(DIGESTS.read_text()) if DIGESTS.exists() else {}
    table[cpu()] = {case: golden(case) for case in cases()}
    DIGESTS.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    print(f"wrote {DIGESTS} for {cpu()}")
