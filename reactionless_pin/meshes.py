"""Mesh files read once per user: trimesh's triangles, cached and never trusted blindly.

A collision mesh is read by trimesh, whose import alone takes ~0.6 s, in every process
that loads a robot with mesh geometry (UR5, Z1: a third of a short ``check``).
:func:`read_mesh` returns the triangles trimesh reads from a file, kept after the first
read so that later processes read them without trimesh.

The cache is safe by construction:

- *Key*: the SHA-256 of the file's bytes, trimesh's version and :data:`FORMAT`. An
  edited file is another key; a stale entry is never looked up.
- *Verification*: an entry is used only if it opens, holds vertices (V, 3) float64
  and faces (F, 3) int64 indexing them, and the SHA-256 of both arrays' bytes is the
  one stored beside them. Anything else is deleted and the file read again, so the
  triangles are the ones trimesh reads, to the bit, with and without the cache
  (tests/test_meshes.py).
- *Writes*: through a temporary file renamed into place (:func:`~reactionless_pin.
  files.atomic_write`); a cache that cannot be written is skipped.

Where: under ``meshes/`` of :func:`~reactionless_pin.files.cache_root`.
``REACTIONLESS_MESH_CACHE=0`` turns it off.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from .errors import ReactionlessError
from .files import atomic_write, cache_root

#: The entries' layout; part of the key, so a new layout never reads an old entry.
FORMAT = 1


def read_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The vertices (V, 3) [file units] and triangles (F, 3) of a mesh file, as trimesh
    reads them (``trimesh.load(path, force="mesh")``), from the cache when it holds them.

    Raises:
        OSError: The file cannot be read.
        Exception: What trimesh raises for a file it cannot parse (ValueError, KeyError,
            ... by format).
    """
    path = Path(path)
    if os.environ.get("REACTIONLESS_MESH_CACHE", "1") == "0":
        return _trimesh_read(path)
    entry = cache_root() / "meshes" / f"{_key(path.read_bytes())}.npz"
    cached = _load(entry)
    if cached is not None:
        return cached
    vertices, faces = _trimesh_read(path)
    if len(faces):  # a file without triangles is refused by the caller every time
        _store(entry, vertices, faces)
    return vertices, faces


def _trimesh_read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh  # ~0.6 s: only on a cache miss

    mesh = trimesh.load(str(path), force="mesh")
    vertices = np.array(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.array(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    return vertices.reshape(-1, 3), faces.reshape(-1, 3)


def _key(content: bytes) -> str:
    from importlib.metadata import version  # trimesh's version without importing it

    digest = hashlib.sha256(content)
    digest.update(f"trimesh {version('trimesh')} format {FORMAT}".encode())
    return digest.hexdigest()


def _digest(vertices: np.ndarray, faces: np.ndarray) -> str:
    return hashlib.sha256(vertices.tobytes() + faces.tobytes()).hexdigest()


def _load(entry: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """The verified arrays of an entry; None (and the entry deleted) if it does not verify."""
    if not entry.is_file():
        return None
    try:
        with np.load(entry, allow_pickle=False) as data:
            vertices, faces, digest = data["vertices"], data["faces"], str(data["digest"])
        ok = (
            vertices.dtype == np.float64
            and faces.dtype == np.int64
            and vertices.ndim == faces.ndim == 2
            and vertices.shape[1] == faces.shape[1] == 3
            and len(faces) > 0
            and int(faces.min()) >= 0
            and int(faces.max()) < len(vertices)
            and digest == _digest(vertices, faces)
        )
    except Exception:  # a truncated or foreign file: not an entry
        ok = False
    if ok:
        return vertices, faces
    entry.unlink(missing_ok=True)
    return None


def _store(entry: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write an entry; a cache folder that cannot be made or written is skipped."""
    digest = np.array(_digest(vertices, faces))
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(entry, lambda f: np.savez(f, vertices=vertices, faces=faces, digest=digest))
    except (OSError, ReactionlessError):  # unwritable: the next process reads the file again
        return
