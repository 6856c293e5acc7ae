"""File helpers: atomic writes, JSON encoding, TOML reading."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin.errors import InputError, OutputNotEmpty, ScenarioError
from reactionless_pin.files import (
    atomic_folder,
    atomic_write,
    json_default,
    json_default_or_text,
    load_toml,
)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    def explode(handle):
        handle.write(b"partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "out.npz", explode)
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "out.npz").write_bytes(b"old")
    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "out.npz", explode)
    assert [p.name for p in tmp_path.iterdir()] == ["out.npz"]
    assert (tmp_path / "out.npz").read_bytes() == b"old"
    with pytest.raises(InputError, match="does not exist"):
        atomic_write(tmp_path / "no" / "out.npz", explode)


def test_atomic_write_permissions(tmp_path):
    previous = os.umask(0o077)
    try:
        default = atomic_write(tmp_path / "a.bin", lambda h: h.write(b"a"))
        shared = atomic_write(tmp_path / "b.bin", lambda h: h.write(b"b"), mode=0o644)
    finally:
        os.umask(previous)
    assert _mode(default) == 0o600  # as any new file under this umask
    assert _mode(shared) == 0o644  # whatever the umask
    assert default.read_bytes() == b"a" and shared.read_bytes() == b"b"


def test_atomic_folder_appears_whole_or_not_at_all(tmp_path):
    previous = os.umask(0o022)
    try:
        with atomic_folder(tmp_path / "new") as folder:
            assert folder.parent == tmp_path and folder.name.startswith(".new.")
            (folder / "a").mkdir()
            (folder / "a" / "f.txt").write_text("x")
    finally:
        os.umask(previous)
    assert [p.name for p in tmp_path.iterdir()] == ["new"]
    assert (tmp_path / "new" / "a" / "f.txt").read_text() == "x"
    assert _mode(tmp_path / "new") == 0o755  # as any new folder under this umask
    (tmp_path / "empty").mkdir()
    with atomic_folder(tmp_path / "empty") as folder:
        (folder / "g.txt").write_text("y")
    assert [p.name for p in (tmp_path / "empty").iterdir()] == ["g.txt"]


@pytest.mark.parametrize("error", [RuntimeError("disk full"), KeyboardInterrupt()])
def test_atomic_folder_leaves_nothing_on_failure(tmp_path, error):
    with pytest.raises(type(error)), atomic_folder(tmp_path / "new") as folder:
        (folder / "half.txt").write_text("partial")
        raise error
    assert list(tmp_path.iterdir()) == []


def test_atomic_folder_refuses_what_it_would_mix_with(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "old.txt").write_text("old")
    (tmp_path / "file").write_text("file")
    for name, what in (("full", "a folder with files"), ("file", "a file")):
        with pytest.raises(OutputNotEmpty) as info, atomic_folder(tmp_path / name):
            pass
        assert info.value.path == str(tmp_path / name) and info.value.what == what
    with pytest.raises(InputError, match="does not exist"), atomic_folder(tmp_path / "no" / "x"):
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "full"]


def test_json_default_encodes_numpy_and_paths():
    data = {"a": np.array([[1.5, -0.0]]), "i": np.int64(3), "f": np.float32(0.5), "p": Path("x")}
    assert json.loads(json.dumps(data, default=json_default)) == {
        "a": [[1.5, -0.0]], "i": 3, "f": 0.5, "p": "x",
    }  # fmt: skip
    with pytest.raises(TypeError, match="set"):
        json.dumps({"s": {1}}, default=json_default)
    assert json.dumps({"s": {1}}, default=json_default_or_text) == '{"s": "{1}"}'


@pytest.mark.parametrize(
    "content, why",
    [
        (b"a = ", "is not valid TOML"),
        (b"a = '\xff'", "is not valid TOML"),
        (b"a = " + b"[" * 5000 + b"]" * 5000, "cannot be read as TOML"),
        (b"a = " + b"9" * 5000, "cannot be read as TOML"),
    ],
    ids=["syntax", "encoding", "nesting", "long integer"],
)
def test_load_toml_maps_errors_to_the_callers(tmp_path, content, why):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ScenarioError, match=why) as info:
        load_toml(path, lambda reason: ScenarioError(path, "", reason))
    assert info.value.path == str(path) and "\n" not in str(info.value)


def test_load_toml_reads_tables(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text('[planner]\nseed = 3\n"a.b" = [1.5]\n')
    assert load_toml(path, InputError) == {"planner": {"seed": 3, "a.b": [1.5]}}


def test_an_output_its_folder_does_not_take_is_bad_input_naming_it():
    """/proc takes no new file or folder, even for root: an InputError (exit 2) naming the
    output and the fix, not the operating system's exception."""
    with pytest.raises(InputError, match=r"cannot write the output /proc/x.npz in /proc \("):
        atomic_write("/proc/x.npz", lambda handle: handle.write(b""))
    folder = atomic_folder("/proc/reactionless-suite")
    with pytest.raises(InputError, match="pick an --out in a folder you can write to"), folder:
        pass
    assert not Path("/proc/x.npz").exists()
