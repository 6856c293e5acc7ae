"""The built-in scenarios plan the same trajectories, bit for bit, as when the digests were stored.

``tests/data/digests.json`` holds the SHA-256 of the raw bytes of ``t, q, qd, qdd`` of
each built-in scenario planned with its own settings and seed 0. A refactor must not
change them. A change of the planner's behaviour that is meant regenerates them
deliberately, and says why in its commit message:

    .venv/bin/python tests/test_digests.py --write
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.scenario import builtin_scenarios

DIGESTS = Path(__file__).resolve().parent / "data" / "digests.json"
KEYS = ("t", "q", "qd", "qdd")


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
    assert name in stored, f"no stored digest for {name}; run tests/test_digests.py --write"
    assert digests(name) == stored[name]


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_digests.py --write   (regenerates the stored digests)")
    table = {name: digests(name) for name in builtin_scenarios()}
    DIGESTS.write_text(json.dumps(table, indent=2, sort_keys=True) + "\n")
    print(f"wrote {DIGESTS}")
