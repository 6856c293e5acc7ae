"""IPOPT solvers whose results do not depend on the machine's number of cores.

IPOPT's linear solver (MUMPS) calls the OpenBLAS that CasADi bundles, and a
multi-threaded OpenBLAS sums in an order that depends on its thread count: the
same NLP then converges to iterates that differ in their last bits with the
number of cores or ``OPENBLAS_NUM_THREADS``, and a planner that branches on them
plans another trajectory. :func:`nlpsol` builds every IPOPT solver of the toolkit
with that OpenBLAS on one thread (the toolkit's NLPs are small and sparse, so
this costs nothing measurable), which makes a plan a function of its inputs alone.

The rest of the plumbing every IPOPT solve of the toolkit shares lives here too:
the statuses a solve ends with (:data:`SUCCESS`, :data:`STOPPED`), when a last
iterate is still worth refining (:data:`REFINABLE`, :func:`worth_refining`), the
iteration callback that stops a solve at a wall-clock deadline (:class:`Deadline`),
the scatter of per-knot derivative blocks into IPOPT's sparse Jacobian and Hessian
(:func:`block_diagonal`), and the two functions that hand them to IPOPT
(:func:`derivative_functions`).
"""

from __future__ import annotations

import ctypes
import time
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

#: The OpenBLAS shipped inside the casadi package (loaded by its IPOPT plugin).
_CASADI_OPENBLAS = "libcasadi-tp-openblas.so.0"

#: IPOPT's return statuses of a converged solve: to its tolerances, or to its
#: "acceptable" ones (``acceptable_tol``, ``acceptable_iter``).
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: IPOPT's return status when an iteration callback (:class:`Deadline`) stopped it.
STOPPED = "User_Requested_Stop"
#: Largest violation of an NLP's constraints (g outside its bounds, in the rows' own
#: units) by a last iterate that IPOPT did not call converged (e.g. at its iteration
#: limit) for which steering and the whole-motion optimization still refine and check
#: the iterate: their objectives only regularise or shorten the motion, so a nearly
#: feasible iterate is worth as much as an optimal one, and the independent checks
#: after the refinement, not IPOPT's optimality test, decide whether it is accepted.
REFINABLE = 1e-6


@cache
def _single_threaded_blas() -> bool:
    """Set CasADi's OpenBLAS to one thread; False if this casadi build has none of its own."""
    path = Path(ca.__file__).resolve().parent / _CASADI_OPENBLAS
    if not path.is_file():
        return False  # a casadi built against the system BLAS: nothing bundled to pin
    lib = ctypes.CDLL(str(path))  # the same handle the IPOPT plugin uses
    lib.openblas_set_num_threads(1)
    return lib.openblas_get_num_threads() == 1


def nlpsol(name: str, nlp: dict, options: dict) -> ca.Function:
    """``casadi.nlpsol(name, "ipopt", nlp, options)`` with a single-threaded BLAS.

    Args:
        name: Name of the CasADi function.
        nlp: The problem (``x``, ``p``, ``f``, ``g``).
        options: CasADi and IPOPT options.

    Returns:
        The solver.
    """
    _single_threaded_blas()
    return ca.nlpsol(name, "ipopt", nlp, options)


def worth_refining(status: str, violation: float) -> bool:
    """Whether a solve's last iterate goes on to the refinement and the checks.

    Args:
        status: IPOPT's return status.
        violation: Largest violation of the constraints by the iterate (g outside
            its bounds, in the rows' units); nan counts as infeasible.

    Returns:
        True when IPOPT converged (:data:`SUCCESS`) or the iterate is nearly feasible
        (violation ≤ :data:`REFINABLE`).
    """
    return status in SUCCESS or violation <= REFINABLE


class Deadline(ca.Callback):
    """IPOPT iteration callback that stops the solve once ``deadline`` has passed.

    Pass it as the ``iteration_callback`` option of :func:`nlpsol`. ``deadline`` is a
    :func:`time.perf_counter` value [s] set before each solve (inf: never stop); a
    stopped solve returns the status :data:`STOPPED`. It only reads the clock, so a
    solve that ends before the deadline is the same, bit for bit, as without it.

    Args:
        nx: Number of variables of the NLP.
        ng: Number of constraints.
        n_par: Number of parameters.
    """

    def __init__(self, nx: int, ng: int, n_par: int):
        ca.Callback.__init__(self)
        self.deadline = float("inf")
        self._sizes = {"x": nx, "lam_x": nx, "f": 1, "g": ng, "lam_g": ng, "lam_p": n_par}
        self.construct("deadline", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)])

    def eval(self, arg):
        return [1 if time.perf_counter() > self.deadline else 0]


def block_diagonal(
    blocks: ca.MX,
    block: ca.Sparsity,
    shape: tuple[int, int],
    row0: int,
    col0: int,
    row_step: int,
    col_step: int,
) -> ca.MX:
    """Sparse MX of ``shape`` holding mapped blocks at staggered places.

    The blocks (e.g. the Jacobian or Hessian block of one knot's nonlinear rows,
    ``Function.map``-ped over the knots) come horizontally concatenated; block k goes
    to rows ``row0 + k row_step`` and columns ``col0 + k col_step``, k = 0, 1, ...
    With ``col_step`` at least a block's width, every column belongs to one block, so
    the column-major order of the result is the order of the blocks' nonzeros and they
    are taken over as they are.

    Args:
        blocks: The blocks side by side, each of sparsity ``block``.
        block: Sparsity of one block.
        shape: (rows, columns) of the result.
        row0, col0: Position of block 0's top-left corner.
        row_step, col_step: Offset from one block to the next; ``col_step`` ≥ the
            width of a block.

    Returns:
        The scattered matrix (its other entries structural zeros).
    """
    count = blocks.shape[1] // block.size2()
    rows, cols = block.get_triplet()
    k = np.repeat(np.arange(count), len(rows))
    pattern = ca.Sparsity.triplet(
        shape[0],
        shape[1],
        (np.tile(rows, count) + row0 + k * row_step).tolist(),
        (np.tile(cols, count) + col0 + k * col_step).tolist(),
    )
    return ca.MX(pattern, ca.vec(blocks.nz[:]))


def derivative_functions(X, P, lam_f, lam_g, g, jac, hess) -> tuple[ca.Function, ca.Function]:
    """The assembled derivatives as the functions IPOPT's CasADi interface takes.

    Args:
        X, P: The NLP's variables and parameters (MX symbols).
        lam_f, lam_g: Multiplier symbols of the objective (scalar) and the constraints.
        g: The constraints.
        jac: ∂g/∂x (sparse).
        hess: Upper triangle of ∇²ₓ(λ_f f + λ_gᵀ g).

    Returns:
        ``nlp_jac_g`` (x, p) → (g, ∂g/∂x) and ``nlp_hess_l`` (x, p, λ_f, λ_g) → triu
        Hessian, for the ``jac_g`` and ``hess_lag`` options of ``nlpsol``.
    """
    jac_g = ca.Function("nlp_jac_g", [X, P], [g, jac], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function(
        "nlp_hess_l",
        [X, P, lam_f, lam_g],
        [hess],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    return jac_g, hess_lag
