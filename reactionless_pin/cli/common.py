"""What the verb modules share: the flags, JSON output, progress bars on a terminal."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..files import json_default_or_text

_FLAG_HELP = {
    "debug": "show tracebacks on errors",
    "quiet": "no progress bar",
    "json": "print the result as JSON",
}


def add_flags(parser: argparse.ArgumentParser, *names: str) -> None:
    """Add ``--debug`` and the named shared flags (``"json"``, ``"quiet"``) to a verb's parser.

    :func:`reactionless_pin.cli.parse_args` accepts the same flags before the
    verb, for the verbs that take them.
    """
    for name in ("debug", *names):
        parser.add_argument(f"--{name}", action="store_true", help=_FLAG_HELP[name])


def print_json(data: Any) -> None:
    """Print ``data`` as indented JSON (numpy values and paths included)."""
    print(json.dumps(data, indent=2, default=json_default_or_text))


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to draw a progress bar: stderr is a terminal, and neither --quiet nor --json."""
    return not (args.quiet or getattr(args, "json", False)) and sys.stderr.isatty()


def progress_bar(total: int | None, unit: str, *, leave: bool = False):
    """A tqdm bar on stderr; it disappears when closed unless ``leave``."""
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, file=sys.stderr, leave=leave, dynamic_ncols=True)
