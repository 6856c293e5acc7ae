"""The ``reactionless`` command: one module per verb, one registration convention.

Every verb module of :data:`VERBS` has ``register(subparsers)``, which adds its
parser with ``set_defaults(func=run)`` (``run(args)`` returns the exit code), its
shared flags through :func:`~reactionless_pin.cli.common.add_flags`, and nothing
else. This module holds :func:`main`, the mapping of errors to exit codes and
the signal handling.

Exit codes: 0 success, 1 planning/solver failure or a result that fails its own
check, 2 bad input, 130 interrupted. Errors are one line; ``--debug`` shows the
traceback. ``--debug``, ``--quiet`` and ``--json`` may stand before or after the
verb. Output files are written atomically, so a failed command leaves none behind.
"""

from __future__ import annotations

import argparse
import keyword
import signal
import sys
import traceback
from importlib import import_module

from .. import __version__
from ..errors import ReactionlessError, SolverError

#: The verbs of ``reactionless``, in the order ``--help`` lists them; each is the module of
#: its name (a Python keyword with a trailing underscore: ``import_``).
VERBS = (
    "plan",
    "check",
    "retime",
    "compose",
    "simulate",
    "robustness",
    "replay",
    "plot",
    "batch",
    "generate",
    "info",
    "init",
    "export",
    "import",
)

#: Flags every verb may take after its name, and :func:`main` also before it:
#: name → help of the form before the verb.
GLOBAL_FLAGS = {
    "debug": "show tracebacks on errors",
    "quiet": "no progress bar (plan, batch, generate, robustness)",
    "json": "print the result as JSON (plan, check, retime, simulate, robustness, generate, info)",
}


def build_parser() -> argparse.ArgumentParser:
    """The ``reactionless`` parser with every verb of :data:`VERBS` registered."""
    parser = argparse.ArgumentParser(
        prog="reactionless",
        description="Reactionless motion planning for free-floating space robots.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    for flag, text in GLOBAL_FLAGS.items():
        # Its own destination: a subparser's default would overwrite a shared one.
        parser.add_argument(f"--{flag}", dest=f"{flag}_before_verb", action="store_true", help=text)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for verb in VERBS:
        module = f"{verb}_" if keyword.iskeyword(verb) else verb
        import_module(f".{module}", __name__).register(sub)
    return parser


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse a command line; a flag before the verb counts as if it stood after it.

    Raises:
        SystemExit: Usage error (exit code 2), e.g. a flag the verb does not take.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    for flag in GLOBAL_FLAGS:
        if getattr(args, f"{flag}_before_verb"):
            if not hasattr(args, flag):
                parser.error(f"--{flag} does not apply to `reactionless {args.command}`")
            setattr(args, flag, True)
    return args


#: Set by SIGINT/SIGTERM. Some libraries swallow KeyboardInterrupt (trimesh's
#: optional imports, CasADi during an IPOPT solve), so long commands also poll it.
_interrupted = False


def _on_signal(signum, frame):
    global _interrupted
    _interrupted = True
    raise KeyboardInterrupt


def consume_interrupt() -> None:
    """Forget a signal that a command took as its normal end (Ctrl-C stops a replay)."""
    global _interrupted
    _interrupted = False


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if a signal arrived, even if a library swallowed it."""
    if _interrupted:
        raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``reactionless`` console script; returns the exit code."""
    args = parse_args(argv)
    global _interrupted
    _interrupted = False
    previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _run(args)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _run(args) -> int:
    """Run a parsed command; map errors to one line and an exit code."""
    try:
        code = args.func(args)
        check_interrupt()
        return code
    except KeyboardInterrupt:
        print("reactionless: interrupted; no output written", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `reactionless check ... | head`
        sys.stderr.close()
        return 0
    except ReactionlessError as exc:
        if _interrupted:  # a solver turned the interrupt into a failure
            print("reactionless: interrupted; no output written", file=sys.stderr)
            return 130
        if args.debug:
            traceback.print_exc()
        print(f"reactionless: error: {_one_line(exc)}", file=sys.stderr)
        return 1 if isinstance(exc, SolverError) else 2
    except Exception as exc:  # a bug: still one line unless --debug
        if args.debug:
            traceback.print_exc()
        print(
            f"reactionless: internal error: {type(exc).__name__}: {_one_line(exc)} "
            f"(rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return 1


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
