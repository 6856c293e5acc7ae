"""The built-in scenarios plan the same trajectories, bit for bit, as when the digests were stored.

``tests/data/digests.json`` holds, per CPU, the SHA-256 of the raw bytes of ``t, q, qd,
qdd`` of each built-in scenario planned with its own settings and seed 0. A refactor must
not change them. A change of the planner's behaviour that is meant regenerates them
deliberately, and says why in its commit message:

    .venv/bin/python tests/test_digests.py --write   (this CPU's entry only; drops the others)
    .venv/bin/python tests/test_digests.py --add     (adds this CPU, keeps the others)

Why per CPU: the last bits of the BLAS kernels (OpenBLAS picks them by CPU: an AVX-512
Xeon and an AVX2 EPYC round differently), and the planner branches on them, so a plan
is the same bit for bit on one machine but not across CPU kinds. On a CPU without a
stored entry the test is skipped and says how to add one; same-seed determinism on any
machine is covered by the tests that plan twice (test_planner, test_cli, test_batch).
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.scenario import builtin_scenarios

DIGESTS = Path(__file__).resolve().parent / "data" / "digests.json"
KEYS = ("t", "q", "qd", "qdd")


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


def digests(name: str) -> dict[str, str]:
    """SHA-256 of each array of the planned trajectory (C order, float64 bytes)."""
    traj = plan_scenario(name).trajectory
    return {
        key: hashlib.sha256(np.ascontiguousarray(getattr(traj, key), float).tobytes()).hexdigest()
        for key in KEYS
    }


@pytest.mark.parametrize("name", builtin_scenarios())
def test_builtin_scenario_plans_the_stored_trajectory(name):
    stored = json.loads(DIGESTS.read_text())
    if cpu() not in stored:
        pytest.skip(f"no stored digests for this CPU ({cpu()}): run tests/test_digests.py --add")
    assert name in stored[cpu()], f"no stored digest for {name}; run tests/test_digests.py --add"
    assert digests(name) == stored[cpu()][name]


if __name__ == "__main__":
    if sys.argv[1:] not in (["--write"], ["--add"]):
        sys.exit("usage: python tests/test_digests.py --write | --add   (module docstring)")
    table = json.loads(DIGESTS.read_text()) if sys.argv[1] == "--add" else {}
    table[cpu()] = {name: digests(name) for name in builtin_scenarios()}
    DIGESTS.write_text(json.dumps(table, indent=2, sort_keys=True) + "\n")
    print(f"wrote {DIGESTS} for {cpu()}")
