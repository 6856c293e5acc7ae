"""Native builds of the NLPs' knot functions: the same values to the bit, a plan the same
with and without them, and a cache that never trusts a file it did not verify."""

from __future__ import annotations

import subprocess

import casadi as ca
import numpy as np
import pytest

from reactionless_pin import native as native_module
from reactionless_pin.native import cache_dir, compiler, native
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.symbolic import SymbolicRobot

pytestmark = pytest.mark.skipif(
    not any(map(__import__("shutil").which, ("cc", "gcc"))), reason="no C compiler"
)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """Native builds on, in an empty cache of this test's own."""
    monkeypatch.setenv("REACTIONLESS_NATIVE", "1")
    monkeypatch.setenv("REACTIONLESS_CACHE", str(tmp_path))
    return tmp_path / "native"


def _blocks(name: str):
    sym = SymbolicRobot(SpaceRobot.from_urdf(name))
    return sym, vars(sym.reaction_blocks)


@pytest.mark.parametrize("name", ["planar_dual_arm", "spatial_dual_arm"])
def test_a_build_gives_the_virtual_machines_values_to_the_bit(cache, name):
    sym, blocks = _blocks(name)
    n, m = sym.n, (1 if sym.robot.planar else 3)
    rng = np.random.default_rng(1)
    for key in ("jacobian", "hessian"):
        plain = blocks[key]
        built = native(plain, wait=True)
        assert built.class_name() == "External" and plain.class_name() == "SXFunction"
        for _ in range(20):
            args = [rng.normal(scale=2.0, size=n), rng.normal(scale=2.0, size=n)]
            args += [rng.normal(size=m)] if key == "hessian" else []
            a, b = plain.call(args)[0], built.call(args)[0]
            assert a.sparsity() == b.sparsity()
            assert np.array_equal(np.asarray(a.nonzeros()), np.asarray(b.nonzeros()))
    assert sorted(p.suffix for p in cache.iterdir()) == [".so", ".so"]  # no lock, no source


def test_a_plan_is_the_same_with_and_without_the_builds(cache, monkeypatch):
    from reactionless_pin.pipeline import plan_scenario

    monkeypatch.setenv("REACTIONLESS_NATIVE", "0")
    without = plan_scenario("planar_table1").trajectory
    monkeypatch.setenv("REACTIONLESS_NATIVE", "1")
    sym, blocks = _blocks("planar_dual_arm")
    for key in ("jacobian", "hessian"):  # warm the cache: the plan's robot finds them
        assert native(blocks[key], wait=True).class_name() == "External"
    planned = SymbolicRobot(sym.robot).reaction_blocks
    assert planned.hessian.class_name() == "External"
    with_builds = plan_scenario("planar_table1").trajectory
    for key in ("t", "q", "qd", "qdd"):
        assert np.array_equal(getattr(without, key), getattr(with_builds, key)), key


def test_a_miss_builds_in_the_background_and_returns_the_function(cache):
    """A miss returns the function itself at once and starts one build (one at a time:
    the robot's Jacobian block may be building already); a later call gets the build."""
    import time

    _, blocks = _blocks("planar_dual_arm")
    plain = blocks["hessian"]
    assert native(plain) is plain  # nothing cached yet: the virtual machine serves
    found, end = plain, time.monotonic() + 60.0  # a planar block compiles in ~0.2 s
    while found is plain and time.monotonic() < end:
        time.sleep(0.05)
        found = native(plain)
    assert found.class_name() == "External"
    assert len(list(cache.glob("*.so"))) >= 1


def test_a_corrupt_or_wrong_build_is_deleted_and_not_used(cache):
    _, blocks = _blocks("planar_dual_arm")
    plain, other = blocks["hessian"], blocks["jacobian"]
    native(plain, wait=True)
    native(other, wait=True)
    key = native_module._key(plain, compiler(), native_module._flags(plain))
    (library,) = [p for p in cache.glob("*.so") if p.stem == key]
    library.write_bytes(b"not a shared library")
    assert native(plain) is plain and not library.exists()
    # a library that loads but is another function's: refused by its values
    (jacobian,) = [p for p in cache.glob("*.so") if p != library]
    wrong = native_module._renamed(other, library.stem)
    generator = ca.CodeGenerator(native_module._symbol(library.stem), {"with_header": False})
    generator.add(wrong)
    source = cache / "wrong.c"
    source.write_text(generator.dump())
    subprocess.run([compiler(), "-shared", "-fPIC", str(source), "-o", str(library)], check=True)
    assert library.exists() and native(plain) is plain and not library.exists()
    assert jacobian.exists()


def test_off_without_a_compiler_or_when_asked(cache, monkeypatch):
    monkeypatch.setenv("REACTIONLESS_NATIVE", "0")
    _, blocks = _blocks("planar_dual_arm")
    plain = blocks["hessian"]
    assert compiler() is None and native(plain, wait=True) is plain
    monkeypatch.setenv("REACTIONLESS_NATIVE", "1")
    monkeypatch.setenv("CC", "no-such-compiler")
    monkeypatch.setenv("PATH", "/nonexistent")
    assert compiler() is None and native(plain, wait=True) is plain
    assert not cache.exists()


def test_the_cache_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("REACTIONLESS_CACHE", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c" / "native"
    monkeypatch.delenv("REACTIONLESS_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert cache_dir() == tmp_path / "x" / "reactionless_pin" / "native"
