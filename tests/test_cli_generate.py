"""``reactionless generate``: a verified suite in a new or empty folder, or nothing at all."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from reactionless_pin import problems
from reactionless_pin.cli import main
from reactionless_pin.errors import InputError
from reactionless_pin.problems import (
    INDEX_FILE,
    SCENARIO_FILE,
    URDF_FILE,
    WITNESS_FILE,
    GenerationFailed,
)

#: Seed 1 gives a one-arm spatial robot and a two-arm spatial robot with a sphere (seconds).
SEED = "1"


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """A 2-problem suite written into an existing empty folder, and the JSON printed."""
    parent = tmp_path_factory.mktemp("generate")
    out = parent / "suite"
    out.mkdir()
    code = main(["--json", "generate", "--count", "2", "--seed", SEED, "--out", str(out)])
    return code, parent, out


def test_writes_a_suite_with_its_index(generated, capsys):
    code, parent, out = generated
    assert code == 0
    assert [p.name for p in parent.iterdir()] == ["suite"]  # no temporary folder left
    index = json.loads((out / INDEX_FILE).read_text())
    assert index["count"] == 2 and index["seed"] == int(SEED)
    names = [row["name"] for row in index["problems"]]
    assert sorted(p.name for p in out.iterdir()) == sorted([*names, INDEX_FILE])
    for name in names:
        files = sorted(p.name for p in (out / name).iterdir())
        assert files == sorted([URDF_FILE, SCENARIO_FILE, WITNESS_FILE])


def test_the_moved_suite_still_verifies(generated):
    """The suite is written elsewhere and renamed: its problems must not refer to that place."""
    _, _, out = generated
    index = json.loads((out / INDEX_FILE).read_text())
    verification = problems.verify_problem(out / index["problems"][-1]["name"])
    assert verification.ok, verification.failures


def test_same_seed_same_bytes_as_the_library(generated, tmp_path):
    _, _, out = generated
    problems.write_suite(tmp_path, 2, int(SEED))
    for path in sorted(out.rglob("*")):
        if path.is_file():
            assert path.read_bytes() == (tmp_path / path.relative_to(out)).read_bytes(), path


def test_prints_one_line_per_problem(tmp_path, capsys, monkeypatch):
    _fake_suite(monkeypatch)
    assert main(["generate", "--count", "2", "--out", str(tmp_path / "s")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3 and lines[0].startswith("000-fake") and "null space 2" in lines[0]
    assert lines[-1].startswith(f"wrote {tmp_path / 's'}: 2 problems (seed 0)")


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--count", "0"], "count >= 1"),
        (["--count", "2", "--seed", "-1"], "seed must be a non-negative integer"),
        (["--count", "2", "--out", "{full}"], "is a folder with files"),
        (["--count", "2", "--out", "{file}"], "is a file"),
        (["--count", "2", "--out", "{missing}/suite"], "does not exist"),
    ],
    ids=["count", "seed", "not empty", "a file", "no parent"],
)
def test_bad_input_exits_2_with_one_line_and_changes_nothing(tmp_path, capsys, argv, needle):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "old.txt").write_text("keep me")
    (tmp_path / "file").write_text("keep me too")
    paths = {"full": tmp_path / "full", "file": tmp_path / "file", "missing": tmp_path / "no"}
    argv = [a.format(**paths) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "new")]
    before = _listing(tmp_path)
    assert main(["generate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("reactionless: error: ") and needle in err
    assert _listing(tmp_path) == before


def test_an_output_folder_that_cannot_be_created_is_bad_input(capfd):
    """/proc takes no new folder (even for root): one line naming the folder and the fix."""
    assert main(["generate", "--count", "2", "--out", "/proc/reactionless-suite"]) == 2
    out, err = capfd.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("reactionless: error: cannot write the output ")
    assert "/proc/reactionless-suite" in err and "pick an --out in a folder you can write" in err
    assert not Path("/proc/reactionless-suite").exists()


def test_the_library_names_a_folder_it_cannot_create():
    with pytest.raises(InputError, match="cannot create the output folder /proc/reactionless"):
        problems.write_suite("/proc/reactionless-suite", 1, 0)


def test_a_failed_generation_leaves_nothing(tmp_path, capsys, monkeypatch):
    """The first problem is written, the second finds no candidate: exit 1, no folder."""

    def write_suite(folder, count, seed, *, settings=None, progress=None):
        (Path(folder) / "000-partial").mkdir()
        (Path(folder) / "000-partial" / URDF_FILE).write_text("<robot/>")
        family = problems.Family(2, False, True)
        raise GenerationFailed(seed, family, 40, Counter({"no collision-free start": 40}))

    monkeypatch.setattr(problems, "write_suite", write_suite)
    assert main(["generate", "--count", "2", "--out", str(tmp_path / "suite")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no feasible spatial-2arm-sphere problem" in err
    assert list(tmp_path.iterdir()) == []


def _listing(folder: Path) -> dict[str, bytes | None]:
    """Every path below the folder (hidden ones included), with the files' contents."""
    return {
        str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None
        for p in folder.rglob("*")
    }


def _fake_suite(monkeypatch) -> None:
    """``write_suite`` writing only an index of two rows (for the output format)."""

    def write_suite(folder, count, seed, *, settings=None, progress=None):
        rows = [
            {"name": f"00{i}-fake", "joints": 3, "null_space_dimension": 2, "witness_duration": 1.5}
            for i in range(count)
        ]
        index = {"seed": seed, "count": count, "problems": rows}
        (Path(folder) / INDEX_FILE).write_text(json.dumps(index))

    monkeypatch.setattr(problems, "write_suite", write_suite)
