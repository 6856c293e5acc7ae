"""IPOPT solvers use CasADi's OpenBLAS on one thread: results do not depend on the cores."""

from __future__ import annotations

import ctypes
import math
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from reactionless_pin.ipopt import (
    _CASADI_OPENBLAS,
    REFINABLE,
    STOPPED,
    SUCCESS,
    Deadline,
    block_diagonal,
    nlpsol,
    worth_refining,
)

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


def test_worth_refining_is_convergence_or_a_nearly_feasible_iterate():
    for status in SUCCESS:
        assert worth_refining(status, math.inf)
    assert worth_refining("Maximum_Iterations_Exceeded", REFINABLE)
    assert not worth_refining("Maximum_Iterations_Exceeded", 2 * REFINABLE)
    assert not worth_refining("Infeasible_Problem_Detected", math.nan)


def _rosenbrock(deadline: Deadline | None):
    """A constrained Rosenbrock (a few dozen iterations), with the callback or without."""
    x = ca.MX.sym("x", 2)
    nlp = {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": x[0] + x[1]}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    if deadline is not None:
        opts["iteration_callback"] = deadline
    solver = nlpsol("rosenbrock", nlp, opts)
    x = np.asarray(solver(x0=[-1.5, 2.0], lbg=-np.inf, ubg=1.5)["x"]).ravel()
    return x, solver.stats()["return_status"]


def test_deadline_stops_a_solve_and_leaves_an_unstopped_one_bit_for_bit():
    plain, status = _rosenbrock(None)
    assert status in SUCCESS
    callback = Deadline(2, 1, 0)
    same, status = _rosenbrock(callback)
    assert status in SUCCESS and same.tobytes() == plain.tobytes()
    callback.deadline = -math.inf
    _, status = _rosenbrock(callback)
    assert status == STOPPED


def test_block_diagonal_places_every_block_at_its_offsets():
    """Three 2x3 blocks with a structural zero, stepped by (2, 4) from (1, 0) in a 7x12
    matrix, against the same matrix written entry by entry."""
    rng = np.random.default_rng(0)
    block = ca.Sparsity.dense(2, 3)
    block.erase([1], [0])  # entry (1, 0) is a structural zero
    values = [rng.standard_normal((2, 3)) * np.array([[1, 1, 1], [0, 1, 1]]) for _ in range(3)]
    blocks = ca.MX.sym("blocks", ca.horzcat(*[block] * 3))
    scattered = block_diagonal(blocks, block, (7, 12), 1, 0, 2, 4)
    numeric = ca.horzcat(*[ca.project(ca.DM(v), block) for v in values])
    got = np.asarray(ca.Function("f", [blocks], [ca.densify(scattered)])(numeric))
    expected = np.zeros((7, 12))
    for k, v in enumerate(values):
        expected[1 + 2 * k : 3 + 2 * k, 4 * k : 3 + 4 * k] = v
    assert np.array_equal(got, expected)  # exact: the entries are copied, not computed
