"""Fuzzing the loaders: only the project's errors escape, or the input loads correctly.

The inputs and targets live in ``fuzz/harness.py``; ``fuzz/fuzz_scenario.py`` and
``fuzz/fuzz_trajectory.py`` run the same campaigns at 10,000 inputs each (``make
fuzz``). Here each campaign runs 300 derandomized inputs, and every bug the long
runs found is pinned as an explicit input.
"""

from __future__ import annotations

import io
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
import tomllib
from hypothesis import HealthCheck, given, settings

from fuzz import fuzz_scenario, fuzz_trajectory
from fuzz.harness import (
    LoaderLeak,
    Nested,
    _npy_bytes,
    check,
    check_scenario_dict,
    check_scenario_text,
    check_trajectory_bytes,
    materialise,
    npz_bytes,
    scenario_dicts,
    scenario_texts,
    seed_scenario_dicts,
    seed_scenario_text,
    seed_trajectory_bytes,
    to_toml,
    trajectory_files,
)
from reactionless_pin.errors import ScenarioError

FUZZ = settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.large_base_example,
    ],
)

with tempfile.TemporaryDirectory() as _folder:
    SEED_NPZ = seed_trajectory_bytes(Path(_folder))


# ---------------------------------------------------------------- the harness
def test_seeds_are_valid_inputs(tmp_path):
    assert check_scenario_text(seed_scenario_text().encode(), tmp_path) == "accepted"
    for seed in seed_scenario_dicts():
        assert check_scenario_dict(seed) == "accepted"
        # The TOML writer of the structured mutations reproduces the seed exactly.
        assert tomllib.loads(to_toml(seed)) == seed
        assert check_scenario_text(to_toml(seed).encode(), tmp_path) == "accepted"
    assert check_trajectory_bytes(SEED_NPZ, tmp_path) == "accepted"


def test_harness_tells_leaks_from_rejections():
    def leaky():
        return {}["missing"]

    def rejecting():
        raise ScenarioError("<x>", "key", "why")

    with pytest.raises(LoaderLeak, match="KeyError"):
        check("loader", leaky, lambda _: None)
    assert check("loader", rejecting, lambda _: None) == "rejected"

    def broken_promise(_):
        raise AssertionError("accepted a bad result")

    with pytest.raises(LoaderLeak, match="breaks its promise"):
        check("loader", lambda: 1, broken_promise)


def test_nested_values_are_written_and_built_without_recursion():
    deep = Nested(1.0, 5000)
    assert to_toml({"a": deep}) == '"a" = ' + "[" * 5000 + "1.0" + "]" * 5000 + "\n"
    value = materialise({"a": Nested(2, 3, "table")})
    assert value == {"a": {"a": {"a": {"a": 2}}}}


# --------------------------------------------------------------- the campaigns
@FUZZ
@given(scenario_texts())
def test_load_scenario_raises_only_scenario_errors(data):
    with tempfile.TemporaryDirectory() as folder:
        check_scenario_text(data, Path(folder))


@FUZZ
@given(scenario_dicts())
def test_scenario_from_dict_raises_only_scenario_errors(data):
    check_scenario_dict(data)


@FUZZ
@given(trajectory_files(SEED_NPZ))
def test_trajectory_load_raises_only_trajectory_file_errors(data):
    with tempfile.TemporaryDirectory() as folder:
        check_trajectory_bytes(data, Path(folder))


# ----------------------------------------------- what the 10,000-input runs found
def _table1(**changes) -> dict:
    data = seed_scenario_dicts()[0]
    for dotted, value in changes.items():
        table, key = dotted.split("__")
        data[table][key] = value
    return data


def _with_int_key() -> dict:
    data = seed_scenario_dicts()[0]
    data["planner"][3] = 1
    return data


def _deep(value, depth=3000):
    for _ in range(depth):
        value = [value]
    return value


FOUND_IN_DICTS = {
    "integer beyond the float range (OverflowError)": _table1(limits__jerk=10**400),
    "integer of 5000 digits in a message (ValueError from repr)": _table1(
        planner__seed=-(10**5000)
    ),
    "list nested 3000 deep in a message (RecursionError from repr)": _table1(
        start__joints=[_deep(1.0)]
    ),
    "non-string key (TypeError from difflib)": _with_int_key(),
    "urdf name longer than a file name (OSError)": _table1(robot__urdf="é" * 300),
}


@pytest.mark.parametrize("data", FOUND_IN_DICTS.values(), ids=FOUND_IN_DICTS.keys())
def test_found_dict_inputs_are_rejected(data):
    assert check_scenario_dict(data) == "rejected"


FOUND_IN_TOML = {
    "array nested 5000 deep (RecursionError from tomllib)": 'name = "x"\n'
    + "a = "
    + "[" * 5000
    + "]" * 5000,
    "integer of 5000 digits (ValueError from tomllib)": "a = " + "9" * 5000,
    "integer of 400 digits as a limit (OverflowError)": to_toml(_table1(limits__jerk=10**400)),
}


@pytest.mark.parametrize("text", FOUND_IN_TOML.values(), ids=FOUND_IN_TOML.keys())
def test_found_toml_inputs_are_rejected(text, tmp_path):
    assert check_scenario_text(text.encode(), tmp_path) == "rejected"


def _seed_members() -> dict[str, bytes]:
    with np.load(io.BytesIO(SEED_NPZ)) as data:
        return {f"{k}.npy": _npy_bytes(data[k]) for k in data.files}


def _npz(**replace: bytes) -> bytes:
    members = _seed_members()
    members.update({f"{k}.npy": v for k, v in replace.items()})
    return npz_bytes(list(members.items()))


FOUND_IN_NPZ = {
    "member without the .npy magic (AttributeError on bytes)": _npz(joint_names=b"no magic"),
    "meta nested 100000 deep (RecursionError from json)": _npz(
        meta=_npy_bytes(np.array("[" * 100_000 + "]" * 100_000))
    ),
    "complex positions (imaginary part dropped silently)": _npz(
        q=_npy_bytes(np.zeros((25, 6), dtype=complex))
    ),
    "meta that is valid JSON but no object": _npz(meta=_npy_bytes(np.array(json.dumps([1])))),
}


@pytest.mark.parametrize("data", FOUND_IN_NPZ.values(), ids=FOUND_IN_NPZ.keys())
def test_found_npz_inputs_are_rejected(data, tmp_path):
    assert check_trajectory_bytes(data, tmp_path) == "rejected"


# ------------------------------------------------------------------ the scripts
@pytest.mark.parametrize(
    "script, campaigns",
    [(fuzz_scenario, ("load_scenario", "scenario_from_dict")), (fuzz_trajectory, ("Trajectory",))],
)
def test_fuzz_scripts_report_their_counts(script, campaigns, capsys):
    assert script.main(["--count", "25", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    for name in campaigns:
        assert f"{name}" in out
    assert out.count("25 inputs") == len(campaigns) and "0 failures" in out
