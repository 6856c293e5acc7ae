"""CasADi functions compiled to native code once per user, and never trusted blindly.

The solvers' heaviest evaluations are a few small SX functions per robot (the R w
block of one knot and its derivatives, mapped over the knots): in CasADi's virtual
machine the Hessian block of a 6-joint spatial robot costs ~50 µs a knot, compiled
~3 µs. :func:`native` returns such a function compiled by the C compiler when a build
is in the cache, and the function itself otherwise, starting the build in the
background (a detached compiler process at the lowest priority; the next process
finds it).

The cache is safe by construction:

- *Key*: the SHA-256 of the function's serialized graph, the compiler command and
  CasADi's version. A changed function is another key; a stale entry is never looked up.
- *Verification*: a loaded build is evaluated on fixed pseudo-random inputs and its
  outputs compared with the virtual machine's to the bit; a build that does not load
  or differs in any bit is deleted and the function itself returned. CasADi's C code
  performs the virtual machine's operations in its order, and the compiler is told not
  to fuse or reorder them (``-ffp-contract=off``, no fast-math), so the results agree
  to the bit and a plan is the same with and without the cache (tests/test_native.py).
- *Writes*: the library is compiled to a temporary name and renamed into place, so a
  reader never sees half a file; one lock file lets one build run at a time, at the
  lowest priority.

Where: ``$REACTIONLESS_CACHE`` or ``$XDG_CACHE_HOME/reactionless_pin`` or
``~/.cache/reactionless_pin``, under ``native/``. ``REACTIONLESS_NATIVE=0`` turns it off
(every function stays in the virtual machine); without a C compiler (``$CC``, ``cc``,
``gcc``) it is off by itself.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import time
from pathlib import Path

import casadi as ca
import numpy as np

from .files import cache_root

#: The compiler's options: position-independent, no contraction of a multiply and an
#: add into one rounding (the virtual machine rounds twice).
FLAGS = ("-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
#: Functions of more SX instructions than this are compiled without optimisation: at
#: -O1 a 14-joint robot's Hessian block (40 000 instructions) takes gcc 30 s and 1 GB,
#: at -O0 3 s, and runs 4x faster than in the virtual machine instead of 13x.
OPTIMISED_UP_TO = 20_000
#: A lock older than this [s] belongs to a build that died: it is taken over.
STALE_LOCK = 600.0


def cache_dir() -> Path:
    """The folder of the native builds (module docstring)."""
    return cache_root() / "native"


def compiler() -> str | None:
    """The C compiler, or None when there is none or ``REACTIONLESS_NATIVE=0``."""
    if os.environ.get("REACTIONLESS_NATIVE", "1") == "0":
        return None
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def native(function: ca.Function, *, wait: bool = False) -> ca.Function:
    """``function`` compiled to native code if a verified build is cached, else itself.

    Args:
        function: An SX function (no free variables).
        wait: On a cache miss, build now and return the build (for tests and for
            warming a cache); otherwise the build runs in the background.

    Returns:
        A function with the same inputs, outputs and values to the bit.
    """
    cc = compiler()
    if cc is None:
        return function
    flags = _flags(function)
    key = _key(function, cc, flags)
    library = cache_dir() / f"{key}.so"
    if not library.exists():
        if wait:  # another process may hold the cache's build: let it end first
            _wait_for(cache_dir() / "build.lock")
        _build(function, [cc, *flags], key, wait)
    if library.exists():
        loaded = _load(function, library)
        if loaded is not None:
            return loaded
    return function


def _wait_for(lock: Path, most: float = 300.0) -> None:
    """Until ``lock`` is gone or ``most`` seconds have passed."""
    end = time.monotonic() + most
    while lock.exists() and time.monotonic() < end:
        time.sleep(0.05)


def _flags(function: ca.Function) -> tuple[str, ...]:
    level = "-O1" if function.n_instructions() <= OPTIMISED_UP_TO else "-O0"
    return (level, *FLAGS)


def _key(function: ca.Function, cc: str, flags: tuple[str, ...]) -> str:
    digest = hashlib.sha256(function.serialize().encode())
    digest.update(" ".join((cc, *flags, ca.__version__)).encode())
    return digest.hexdigest()[:32]


def _symbol(key: str) -> str:
    return f"rl_{key}"


def _build(function: ca.Function, command: list[str], key: str, wait: bool) -> None:
    """Generate the C code and compile it to ``<key>.so`` with ``command`` (the compiler
    and its flags), in the background unless ``wait``. One build at a time per cache
    (``build.lock``): while another runs, nothing is started (a later process will), so
    processes that each meet a new robot, as a generated suite's do, do not pile up
    compilers."""
    folder = cache_dir()
    lock = folder / "build.lock"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if lock.exists() and time.time() - lock.stat().st_mtime > STALE_LOCK:
            lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except OSError:  # not writable, or another build runs
        return
    os.close(fd)
    source = folder / f"{key}.{os.getpid()}.c"
    try:
        generator = ca.CodeGenerator(_symbol(key), {"with_header": False})
        generator.add(_renamed(function, key))
        source.write_text(generator.dump())
    except Exception:  # no code for this function: it stays in the virtual machine
        source.unlink(missing_ok=True)
        lock.unlink(missing_ok=True)
        return
    partial, library = folder / f"{key}.{os.getpid()}.so.part", folder / f"{key}.so"
    # at the lowest priority: on a busy machine the build waits, the planners do not
    nice = ["nice", "-n", "19"] if shutil.which("nice") else []
    compile_ = [*nice, *command, str(source), "-o", str(partial)]
    script = (
        f"{shlex.join(compile_)} && mv -f {shlex.quote(str(partial))} "
        f"{shlex.quote(str(library))}; rm -f {shlex.quote(str(source))} "
        f"{shlex.quote(str(partial))} {shlex.quote(str(lock))}"
    )
    quiet = {"stdin": subprocess.DEVNULL, "stdout": subprocess.DEVNULL,
             "stderr": subprocess.DEVNULL}  # fmt: skip
    if wait:
        subprocess.run(["sh", "-c", script], check=False, **quiet)
    else:
        subprocess.Popen(["sh", "-c", script], start_new_session=True, **quiet)


def _renamed(function: ca.Function, key: str) -> ca.Function:
    """The function under the library's symbol name (same graph)."""
    names_in, names_out = function.name_in(), function.name_out()
    args = [ca.SX.sym(name, function.sparsity_in(i)) for i, name in enumerate(names_in)]
    return ca.Function(_symbol(key), args, function.call(args), names_in, names_out)


def _load(function: ca.Function, library: Path) -> ca.Function | None:
    """The verified build, or None (the file deleted) if it does not load or differs."""
    key = library.stem
    try:
        loaded = ca.external(_symbol(key), str(library))
        if _same_values(function, loaded):
            return loaded
    except Exception:  # a build that does not load is not trusted, whatever the reason
        pass
    library.unlink(missing_ok=True)
    return None


def _same_values(function: ca.Function, loaded: ca.Function) -> bool:
    """Whether both give the same outputs, to the bit, on fixed pseudo-random inputs."""
    if (loaded.n_in(), loaded.n_out()) != (function.n_in(), function.n_out()):
        return False
    rng = np.random.default_rng(20261225)
    args = [ca.DM(function.sparsity_in(i), rng.uniform(-1.5, 1.5, function.nnz_in(i)))
            for i in range(function.n_in())]  # fmt: skip
    for _ in range(2):
        expected, got = function.call(args), loaded.call(args)
        for a, b in zip(expected, got, strict=True):
            if a.sparsity() != b.sparsity():
                return False
            if not np.array_equal(np.asarray(a.nonzeros()), np.asarray(b.nonzeros())):
                return False
        args = [ca.DM(a.sparsity(), rng.normal(size=a.nnz())) for a in args]
    return True
