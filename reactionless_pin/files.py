"""File helpers every writer and reader shares: atomic writes, JSON encoding, TOML reading.

* :func:`atomic_write`: write through a temporary file in the same folder, then
  rename, so that a failure (or Ctrl-C) leaves the old file or none, never half.
* :func:`atomic_folder`: the same for a folder of files (a generated suite).
* :func:`json_default` / :func:`json_default_or_text`: ``json.dumps(default=...)``
  for numpy arrays and scalars and paths (the trajectory metadata, ``--json``).
* :func:`load_toml`: parse a TOML file, its errors mapped to the caller's
  exception (scenario and sweep files).
* :func:`cache_root`: the per-user cache folder (native builds, meshes).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from .errors import InputError, OutputNotEmpty, ReactionlessError

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: no standard TOML reader
    tomllib = None


def atomic_write(
    path: str | Path, write: Callable[[BinaryIO], Any], *, mode: int | None = None
) -> Path:
    """Write a file through a temporary file in the same folder, then rename.

    Args:
        path: Destination.
        write: Callable taking an open binary file object.
        mode: Permission bits of the file; None for those of any new file (the
            umask applies).

    Returns:
        The destination path.

    Raises:
        InputError: The destination folder does not exist or takes no new file.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"output folder {folder} does not exist; create it or pick another --out")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise _unwritable(path, folder, exc) from exc
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
        if mode is None:  # mkstemp creates the file 0600
            mode = 0o666 & ~_umask()
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


@contextmanager
def atomic_folder(path: str | Path) -> Iterator[Path]:
    """Fill a folder through a temporary sibling, renamed to ``path`` when the block succeeds.

    The ``with`` block writes into the yielded temporary folder (``.NAME.*.tmp``
    beside ``path``); if it raises (or is interrupted), the temporary folder is
    removed and ``path`` is left as it was.

    Args:
        path: Destination: a folder that does not exist yet, or an empty one.

    Yields:
        The temporary folder to fill.

    Raises:
        InputError: The parent folder does not exist or takes no new folder.
        OutputNotEmpty: ``path`` is a file, or a folder that is not empty.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"output folder {parent} does not exist; create it or pick another --out")
    if path.exists() and not (path.is_dir() and not any(path.iterdir())):
        raise OutputNotEmpty(path, "a file" if not path.is_dir() else "a folder with files")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent))
    except OSError as exc:
        raise _unwritable(path, parent, exc) from exc
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates the folder 0700
        os.replace(tmp, path)  # an empty folder at path is replaced
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _unwritable(path: Path, folder: Path, exc: OSError) -> InputError:
    """The error of an output that its folder does not take (e.g. ``/proc``, read-only)."""
    return InputError(
        f"cannot write the output {path} in {folder} ({exc.strerror or exc}); pick an --out "
        f"in a folder you can write to"
    )


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def cache_root() -> Path:
    """The per-user cache folder: ``$REACTIONLESS_CACHE``, else
    ``$XDG_CACHE_HOME/reactionless_pin``, else ``~/.cache/reactionless_pin``."""
    root = os.environ.get("REACTIONLESS_CACHE")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "reactionless_pin"


def json_default(obj: Any) -> Any:
    """JSON encoding of numpy arrays and scalars and of paths (``json.dumps(default=...)``).

    Raises:
        TypeError: Anything else (as ``json.dumps`` expects of a default).
    """
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__}")


def json_default_or_text(obj: Any) -> Any:
    """As :func:`json_default`, and anything else as its text (for printed reports)."""
    try:
        return json_default(obj)
    except TypeError:
        return str(obj)


def load_toml(path: str | Path, error: Callable[[str], ReactionlessError]) -> dict:
    """Parse a TOML file.

    Args:
        path: The file; it must exist (the caller says what to do otherwise).
        error: Builds the caller's exception from a one-line reason, e.g.
            ``lambda why: ScenarioError(path, "", why)``.

    Returns:
        The parsed tables, as ``tomllib`` returns them.

    Raises:
        ReactionlessError: ``error(why)`` when the file is not valid TOML (syntax,
            encoding, nesting too deep, an integer too long) or Python lacks tomllib.
    """
    if tomllib is None:
        raise error("reading TOML needs Python >= 3.11 (tomllib); upgrade")
    try:
        with Path(path).open("rb") as handle:
            return tomllib.load(handle)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"is not valid TOML: {exc}; fix the syntax there") from exc
    except (RecursionError, ValueError) as exc:  # tomllib: too deep, or an int of > 4300 digits
        raise error(f"cannot be read as TOML: {exc}") from exc
