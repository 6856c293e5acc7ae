"""IPOPT solvers whose results do not depend on the machine's number of cores.

IPOPT's linear solver (MUMPS) calls the OpenBLAS that CasADi bundles, and a
multi-threaded OpenBLAS sums in an order that depends on its thread count: the
same NLP then converges to iterates that differ in their last bits with the
number of cores or ``OPENBLAS_NUM_THREADS``, and a planner that branches on them
plans another trajectory. :func:`nlpsol` builds every IPOPT solver of the toolkit
with that OpenBLAS on one thread (the toolkit's NLPs are small and sparse, so
this costs nothing measurable), which makes a plan a function of its inputs alone.
"""

from __future__ import annotations

import ctypes
from functools import cache
from pathlib import Path

import casadi as ca

#: The OpenBLAS shipped inside the casadi package (loaded by its IPOPT plugin).
_CASADI_OPENBLAS = "libcasadi-tp-openblas.so.0"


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
