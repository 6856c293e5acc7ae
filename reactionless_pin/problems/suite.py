"""A suite of problems: one folder each, in a deterministic mix of families, and an index."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .. import __version__
from ..files import atomic_write
from .families import family_plan
from .folder import INDEX_FILE, make_folder
from .generate import check_seed, generate_problem
from .problem import Problem, write_problem
from .settings import GeneratorSettings


def problem_seed(seed: int, index: int) -> int:
    """Seed of problem ``index`` of the suite with seed ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def write_suite(
    folder: str | Path,
    count: int,
    seed: int,
    *,
    settings: GeneratorSettings | None = None,
    progress: Callable[[int, int, Problem], None] | None = None,
) -> list[Path]:
    """Generate and write a suite: one folder per problem and an index ``suite.json``.

    Problem i (``folder/<i:03d>-<family tag>/``) has the family
    ``family_plan(count, settings)[i]`` and the seed ``problem_seed(seed, i)``;
    the same arguments give the same files, byte for byte. The index holds the
    suite's seed and settings and one :meth:`Problem.summary` row per problem.

    Args:
        folder: Destination; created if missing.
        count: Number of problems (>= 1).
        seed: Suite seed (non-negative integer).
        settings: What to draw from; the defaults if None.
        progress: Called after each problem with (problems done, count, problem).

    Returns:
        The problem folders, in index order.

    Raises:
        InputError: count < 1, a bad seed, or a folder that cannot be created.
        GenerationFailed: A problem found no verified candidate.
    """
    settings = settings or GeneratorSettings()
    plan = family_plan(count, settings)
    seed = check_seed(seed, "suite")
    folder = Path(folder)
    make_folder(folder)
    paths, rows = [], []
    for i, family in enumerate(plan):
        name = f"{i:03d}-{family.tag}"
        problem = generate_problem(
            problem_seed(seed, i), family=family, settings=settings, name=name
        )
        paths.append(write_problem(problem, folder / name))
        rows.append(problem.summary())
        if progress is not None:
            progress(i + 1, count, problem)
    index = {
        "seed": int(seed),
        "count": count,
        "version": __version__,
        "settings": asdict(settings),
        "problems": rows,
    }
    text = json.dumps(index, indent=2) + "\n"
    atomic_write(folder / INDEX_FILE, lambda handle: handle.write(text.encode()))
    return paths
