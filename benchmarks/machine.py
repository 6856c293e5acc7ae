"""Machine and version description shared by the benchmark scripts."""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def versions(
    packages=("reactionless_pin", "pin", "proxsuite", "casadi", "numpy", "python-fcl"),
) -> str:
    out = []
    for name in packages:
        try:
            out.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            out.append(f"{name} (not installed)")
    return ", ".join(out)


def native_state() -> str:
    """Whether the solvers' knot functions run as native builds (reactionless_pin.native),
    and how many builds the cache holds."""
    from reactionless_pin.native import cache_dir, compiler

    if compiler() is None:
        return "native builds off"
    held = len(list(cache_dir().glob("*.so"))) if cache_dir().exists() else 0
    return f"native builds on ({held} in the cache)"


def machine_line() -> str:
    return (
        f"{cpu_model()}, {os.cpu_count()} cores, {platform.machine()}, "
        f"Python {platform.python_version()}; {versions()}; {native_state()}"
    )


def median_iqr(values):
    import numpy as np

    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    q1, med, q3 = np.percentile(values, [25, 50, 75])
    return float(med), float(q1), float(q3)


@functools.cache
def revision() -> str:
    """Git commit of the tree the runs used, and whether it had uncommitted changes.

    Read once per process (two git calls), when the code was already imported: later
    edits to the tree do not change what this process runs.
    """
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "reactionless_pin"],
            cwd=root,
            capture_output=True,
            text=True,
        ).stdout.strip()
    except OSError:
        return "git not available"
    return f"commit {head or '?'}" + (
        " with uncommitted or untracked files in reactionless_pin/" if dirty else ""
    )
