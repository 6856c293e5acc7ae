"""IPOPT solvers use CasADi's OpenBLAS on one thread: results do not depend on the cores."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import pytest

from reactionless_pin.ipopt import _CASADI_OPENBLAS, nlpsol

_LIB = Path(ca.__file__).resolve().parent / _CASADI_OPENBLAS

#: An NLP with a dense Hessian of 300 variables: MUMPS factorises it with the bundled BLAS's
#: multi-threaded kernels, whose summation order (and so IPOPT's last bits) follows the thread
#: count. The argument picks the toolkit's ``nlpsol`` or CasADi's own (the control).
_SCRIPT = """
import sys
import casadi as ca, numpy as np
from reactionless_pin.ipopt import nlpsol
n = 300
rng = np.random.default_rng(0)
Q = rng.standard_normal((n, n))
Q = (Q + Q.T) / (2 * n) + 2 * np.eye(n)  # no matmul: numpy's BLAS stays out of it
x = ca.MX.sym("x", n)
nlp = {"x": x, "f": ca.bilin(ca.DM(Q), x, x) + ca.sumsqr(ca.sin(x)),
       "g": ca.vertcat(ca.sum1(x) - 10, ca.dot(x, x) - 40)}
opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
if sys.argv[1] == "toolkit":
    solver = nlpsol("t", nlp, opts)
else:
    solver = ca.nlpsol("t", "ipopt", nlp, opts)
print(np.asarray(solver(x0=np.ones(n), lbg=0, ubg=0)["x"]).ravel().tobytes().hex())
"""


def _solutions(build: str) -> set[str]:
    """Solution bits of the NLP solved with OPENBLAS_NUM_THREADS = 1 and = 2."""
    out = set()
    for threads in ("1", "2"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads}
        run = subprocess.run(
            [sys.executable, "-c", _SCRIPT, build],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        out.add(run.stdout.strip().splitlines()[-1])
    return out


@pytest.mark.skipif(not _LIB.is_file(), reason="this casadi build bundles no OpenBLAS")
def test_solver_build_pins_the_bundled_blas_to_one_thread():
    x = ca.SX.sym("x")
    nlpsol("one", {"x": x, "f": x**2}, {"ipopt.print_level": 0, "print_time": False})
    assert ctypes.CDLL(str(_LIB)).openblas_get_num_threads() == 1


def test_same_solution_bits_whatever_the_thread_setting():
    if len(_solutions("casadi")) == 1:
        pytest.skip("this machine's BLAS gives the same bits on 1 and 2 threads: nothing to show")
    assert len(_solutions("toolkit")) == 1
