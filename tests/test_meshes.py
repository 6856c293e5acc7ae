"""The per-user mesh cache: trimesh's triangles to the bit, stale and corrupt entries."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from reactionless_pin import meshes
from reactionless_pin.meshes import read_mesh


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """The cache on, in a folder of this test's (the suite turns it off: conftest)."""
    monkeypatch.setenv("REACTIONLESS_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("REACTIONLESS_MESH_CACHE", "1")
    return tmp_path / "cache" / "meshes"


@pytest.fixture
def mesh_file(tmp_path):
    """A binary STL of a rounded shape (hundreds of triangles, vertices merged on load)."""
    path = tmp_path / "part.stl"
    trimesh.creation.capsule(height=0.3, radius=0.05).export(path)
    return path


def _trimesh(path):
    mesh = trimesh.load(str(path), force="mesh")
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces)


def test_cold_and_warm_reads_are_trimeshs_triangles_to_the_bit(cache, mesh_file):
    expected_vertices, expected_faces = _trimesh(mesh_file)
    cold = read_mesh(mesh_file)
    assert len(list(cache.glob("*.npz"))) == 1
    warm = read_mesh(mesh_file)
    for got in (cold, warm):
        assert got[0].tobytes() == expected_vertices.tobytes()
        assert got[1].tobytes() == expected_faces.astype(np.int64).tobytes()
        assert got[0].shape == expected_vertices.shape and len(got[1]) > 100


def test_a_warm_read_does_not_import_trimesh(cache, mesh_file):
    read_mesh(mesh_file)  # fills the cache
    code = (
        "import sys; from reactionless_pin.meshes import read_mesh; "
        f"v, f = read_mesh({str(mesh_file)!r}); "
        "print(len(f), 'trimesh' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)  # fmt: skip
    faces, imported = out.stdout.split()
    assert int(faces) > 100 and imported == "False"


@pytest.mark.parametrize("damage", ["truncated", "vertex changed", "not an npz"])
def test_a_corrupt_entry_is_deleted_and_the_file_read_again(cache, mesh_file, damage):
    expected = read_mesh(mesh_file)
    (entry,) = cache.glob("*.npz")
    if damage == "truncated":
        entry.write_bytes(entry.read_bytes()[:200])
    elif damage == "vertex changed":  # a valid file whose digest no longer matches
        with np.load(entry) as data:
            vertices, faces, digest = data["vertices"].copy(), data["faces"], data["digest"]
        vertices[0, 0] += 1e-12
        np.savez(entry, vertices=vertices, faces=faces, digest=digest)
    else:
        entry.write_text("not an npz")
    again = read_mesh(mesh_file)
    assert again[0].tobytes() == expected[0].tobytes()
    assert again[1].tobytes() == expected[1].tobytes()
    with np.load(entry) as data:  # rewritten, and it verifies
        assert data["vertices"].tobytes() == expected[0].tobytes()


def test_an_edited_file_is_another_entry(cache, mesh_file):
    read_mesh(mesh_file)
    trimesh.creation.box(extents=(0.1, 0.2, 0.3)).export(mesh_file)
    vertices, faces = read_mesh(mesh_file)
    assert len(faces) == 12 and len(list(cache.glob("*.npz"))) == 2


def test_the_cache_can_be_turned_off_or_be_unwritable(cache, mesh_file, monkeypatch, tmp_path):
    monkeypatch.setenv("REACTIONLESS_MESH_CACHE", "0")
    off = read_mesh(mesh_file)
    assert not cache.exists()
    monkeypatch.setenv("REACTIONLESS_MESH_CACHE", "1")
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    monkeypatch.setenv("REACTIONLESS_CACHE", str(blocker))
    unwritable = read_mesh(mesh_file)
    assert unwritable[0].tobytes() == off[0].tobytes()


def test_the_key_covers_the_bytes_trimesh_and_the_format(monkeypatch):
    one = meshes._key(b"solid a")
    assert one != meshes._key(b"solid b")
    monkeypatch.setattr(meshes, "FORMAT", meshes.FORMAT + 1)
    assert one != meshes._key(b"solid a")
