"""The import graph runs one way: no module imports a module of a later layer.

The layers are the table in ``reactionless_pin/__init__.py``'s docstring (the
one place they are written down); every import of every module of the package is
read with ``ast``: at module level, inside functions (deferred imports) and under
``if TYPE_CHECKING:`` (annotations only, which this rule does not bind: they name
a parameter's type and load nothing at run time). ``from . import __version__``
is allowed everywhere: the root defines it before it imports anything.
Subpackages (``viz``, ``cli``, ``problems``) are one entry of the table each; the
modules inside one share names that are public in their module, never a private
(underscore) name of another module.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

import reactionless_pin

PACKAGE = Path(reactionless_pin.__file__).parent
ROOT = "reactionless_pin"


@dataclass(frozen=True)
class Import:
    """One import statement's target, as a module of the package."""

    importer: str  # dotted name below the package, e.g. "viz.figures" ("" for the root)
    target: str  # the same for the imported module
    names: tuple[str, ...]  # names taken from the target (from-imports)
    deferred: bool  # inside a function
    annotation: bool  # under `if TYPE_CHECKING:`
    line: int


def layer_table() -> dict[str, int]:
    """Layer index of every table entry (module or subpackage), from the root docstring."""
    # the body of the table: between its second and third ===== border lines
    parts = re.split(r"^=+ +=+$", reactionless_pin.__doc__, flags=re.MULTILINE)
    assert len(parts) >= 4, "no layer table in reactionless_pin/__init__.py's docstring"
    # a row is "layer  modules"; a line of modules alone continues the row above it
    lines = re.findall(r"^(\w*) {2,}(\w[\w, ]*?),?$", parts[2], flags=re.MULTILINE)
    rows: list[list[str]] = []
    for layer, modules in lines:
        if layer == "layer":
            continue
        if layer:
            rows.append([])
        rows[-1] += modules.split(", ")
    assert rows, "no layer table in reactionless_pin/__init__.py's docstring"
    table = {}
    for index, names in enumerate(rows):
        for name in names:
            assert name not in table, f"{name} is listed twice in the layer table"
            table[name] = index
    return table


def modules() -> dict[str, Path]:
    """Every module of the package by dotted name below it ("" for the root)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def entry_of(module: str, table: dict[str, int]) -> str | None:
    """The table entry a module falls under (its own name or its subpackage's)."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in table:
            return ".".join(parts[:k])
    return None


def imports(module: str, path: Path, known: dict[str, Path]) -> list[Import]:
    """Every import of the package's modules in one file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    package = [p for p in package if p]
    found = []

    def walk(node, deferred: bool, annotation: bool) -> None:
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.extend(_targets(node, module, package, known, deferred, annotation))
            return
        deferred = deferred or isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for stmt in node.body:
                walk(stmt, deferred, True)
            for stmt in node.orelse:
                walk(stmt, deferred, annotation)
            return
        for child in ast.iter_child_nodes(node):
            walk(child, deferred, annotation)

    walk(tree, False, False)
    return found


def _targets(node, module, package, known, deferred, annotation) -> list[Import]:
    """The package modules an import statement loads."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names if a.name.split(".")[0] == ROOT]
        targets = [(n.removeprefix(ROOT).lstrip("."), ()) for n in names]
    else:
        if node.level == 0:
            if not (node.module or "").startswith(ROOT):
                return []
            base = node.module.removeprefix(ROOT).lstrip(".").split(".")
        else:
            up = package[: len(package) - (node.level - 1)]
            base = up + (node.module.split(".") if node.module else [])
        base = [p for p in base if p]
        targets = []
        for alias in node.names:
            sub = ".".join([*base, alias.name])
            if sub in known:  # `from . import steer`: the submodule
                targets.append((sub, ()))
            else:
                targets.append((".".join(base), (alias.name,)))
    return [Import(module, t, names, deferred, annotation, node.lineno) for t, names in targets]


@pytest.fixture(scope="module")
def graph() -> list[Import]:
    known = modules()
    return [imp for name, path in known.items() for imp in imports(name, path, known)]


def test_every_module_is_in_exactly_one_layer():
    table = layer_table()
    missing = [m for m in modules() if m and entry_of(m, table) is None]
    assert not missing, f"add {missing} to the layer table in reactionless_pin/__init__.py"
    stale = [e for e in table if e not in modules()]
    assert not stale, f"the layer table lists {stale}, which are not modules of the package"


def test_no_module_imports_a_later_layer(graph):
    table = layer_table()
    wrong = []
    for imp in graph:
        if imp.annotation or imp.target == "" and imp.names == ("__version__",):
            continue
        if imp.target == "":
            wrong.append(f"{imp.importer}:{imp.line} imports the package root {imp.names}")
            continue
        a, b = entry_of(imp.importer, table), entry_of(imp.target, table)
        if a is None or b is None or table[b] <= table[a]:
            continue
        wrong.append(
            f"{imp.importer}:{imp.line} ({a}, layer {table[a]}) imports {b} (layer {table[b]})"
        )
    assert not wrong, "imports against the layers:\n" + "\n".join(wrong)


def test_no_module_imports_a_private_name(graph):
    """A name another module uses is public in its module (or lives where it is used)."""
    wrong = [
        f"{imp.importer}:{imp.line} imports {name} from {imp.target or ROOT}"
        for imp in graph
        for name in imp.names
        if name.startswith("_") and not (name.startswith("__") and name.endswith("__"))
    ]
    assert not wrong, "private names imported from another module:\n" + "\n".join(wrong)


def test_no_cycle_among_module_level_imports(graph):
    edges: dict[str, set[str]] = {}
    for imp in graph:
        if not (imp.deferred or imp.annotation) and imp.target and imp.target != imp.importer:
            edges.setdefault(imp.importer, set()).add(imp.target)
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(edges.get(node, ())):
            assert state.get(nxt) != 1, f"import cycle: {' -> '.join([*path, node, nxt])}"
            if nxt not in state:
                visit(nxt, [*path, node])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])


def test_the_reader_finds_every_kind_of_import(tmp_path):
    """Module level, deferred, relative (up a level too), submodules and TYPE_CHECKING."""
    source = tmp_path / "figures.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "import numpy\n"
        "import reactionless_pin.robot\n"
        "from .. import __version__, steer\n"
        "from ..errors import InputError\n"
        "from . import poses_at\n"
        "if TYPE_CHECKING:\n"
        "    from ..scenario import Scenario\n"
        "def draw():\n"
        "    from ..pipeline import prepare\n"
    )
    found = {
        (i.target, i.names, i.deferred, i.annotation)
        for i in imports("viz.figures", source, modules())
    }
    assert found == {
        ("robot", (), False, False),
        ("", ("__version__",), False, False),
        ("steer", (), False, False),
        ("errors", ("InputError",), False, False),
        ("viz", ("poses_at",), False, False),
        ("scenario", ("Scenario",), False, True),
        ("pipeline", ("prepare",), True, False),
    }


def test_the_readme_lists_the_layers_in_order():
    """README's "How it works" has one numbered item per layer, naming its modules."""
    text = (PACKAGE.parent / "README.md").read_text()
    section = text.split("## How it works", 1)[1].split("\n## ", 1)[0]
    items = [item.split("\n\n")[0] for item in re.split(r"^\d+\. ", section, flags=re.M)[1:]]
    listed = [set(re.findall(r"`(\w+)(?:\.py|/)`", item)) for item in items]
    table = layer_table()
    rows = [{name for name, layer in table.items() if layer == k} for k in range(len(listed))]
    assert len(listed) == max(table.values()) + 1 and listed == rows
