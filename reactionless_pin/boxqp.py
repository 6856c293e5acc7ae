"""The extend step's QP solved exactly, and a proof when it has no solution.

The extend QP of eq. (7)-(10) has the identity as Hessian, a few equality rows
(the reaction constraints, m ≤ 3) and box bounds, so it is the Euclidean
projection of a point v onto a polytope::

    min ½|x - v|²   s.t.   A x = b,   lo ≤ x ≤ hi.

*Solution.* For multipliers λ (m,) the box minimiser of the Lagrangian is
x(λ) = clip(v + Aᵀλ, lo, hi); the dual function
φ(λ) = ½|x(λ) - v|² - λᵀ(A x(λ) - b) is concave and once differentiable with
∇φ = b - A x(λ), so λ* is a root of the m-dimensional piecewise-linear map
b - A x(λ). :func:`project` finds it by semismooth Newton (generalised Jacobian
A_F A_Fᵀ over the unclipped components F) with a backtracking line search on φ.

*Emptiness.* By Farkas' lemma the set {A x = b} ∩ box is empty iff some y has
yᵀb > σ(Aᵀy), where σ(c) = Σ_i max(c_i lo_i, c_i hi_i) is the support function of
the box. :func:`certify_empty` takes y from an LP phase 1 solved by HiGHS and
checks the inequality itself; with |y|₁ = 1 the gap yᵀb - σ(Aᵀy) is a lower
bound on |A x - b|∞ over the whole box, so a gap above the acceptance tolerance
of a solution proves that no point the caller would accept exists.

Units are the caller's (the extend step: accelerations [rad/s²], rows of A of
unit norm).
"""

from __future__ import annotations

import numpy as np

__all__ = ["certify_empty", "project", "separation"]

#: Most Newton iterations of :func:`project` (each a line search of at most
#: :data:`_BACKTRACKS` halvings); the dual map has at most 3^n pieces, but
#: a solve from the least-squares multipliers takes a handful.
_NEWTON_STEPS = 100
_BACKTRACKS = 60
#: Armijo constant of the line search.
_ARMIJO = 1e-4


def _dual(lam, v, A, b, lo, hi):
    """(x(λ), residual b - A x(λ), φ(λ)) of the dual at multipliers λ."""
    x = np.clip(v + A.T @ lam, lo, hi)
    r = b - A @ x
    phi = 0.5 * float(np.dot(x - v, x - v)) + float(np.dot(lam, r))
    return x, r, phi


def _newton_direction(lam, v, A, lo, hi, r):
    """Regularised semismooth Newton step (A_F A_Fᵀ + μ I)⁻¹ r on the dual."""
    z = v + A.T @ lam
    free = (z > lo) & (z < hi)
    AF = A[:, free]
    # μ ~ |r|: superlinear near the root, bounded steps where few components are
    # free (A_F A_Fᵀ singular: the dual is flat along some direction there).
    mu = 1e-3 * float(np.linalg.norm(r)) + 1e-14
    J = AF @ AF.T + mu * np.eye(A.shape[0])
    return np.linalg.solve(J, r)


def project(
    v: np.ndarray, A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float
) -> np.ndarray | None:
    """The projection of ``v`` onto {A x = b} ∩ [lo, hi], by Newton on the dual.

    Args:
        v: The point to project (n,).
        A: Equality rows (m, n), of full row rank.
        b: Right-hand side (m,).
        lo, hi: Box (n,), lo ≤ hi.
        tol: Accepted residual |A x - b|∞ of the result.

    Returns:
        x inside the box with |A x - b|∞ ≤ ``tol`` (the QP's solution up to the
        tolerance), or None if the iteration did not get there (an empty set
        makes the dual unbounded: λ diverges and the residual stalls).
    """
    lam = np.linalg.lstsq(A @ A.T, b - A @ v, rcond=None)[0]
    x, r, phi = _dual(lam, v, A, b, lo, hi)
    for _ in range(_NEWTON_STEPS):
        if np.abs(r).max() <= tol:
            return x
        d = _newton_direction(lam, v, A, lo, hi, r)
        slope, t = float(np.dot(r, d)), 1.0
        for _ in range(_BACKTRACKS):
            trial = _dual(lam + t * d, v, A, b, lo, hi)
            # φ is concave and increases along d; the round-off slack lets a
            # step that only reduces the residual at the last bits through
            if trial[2] >= phi + _ARMIJO * t * slope - 1e-15 * abs(phi):
                break
            t *= 0.5
        else:
            return None
        lam = lam + t * d
        x, r, phi = trial
    return x if np.abs(r).max() <= tol else None


def separation(y: np.ndarray, A: np.ndarray, b: np.ndarray, lo, hi) -> float:
    """Farkas gap (yᵀb - σ(Aᵀy)) / |y|₁: a lower bound on |A x - b|∞ over the box.

    Positive only if {A x = b} ∩ [lo, hi] is empty (0 if y = 0).
    """
    norm = float(np.abs(y).sum())
    if norm == 0.0 or not np.all(np.isfinite(y)):
        return 0.0
    c = A.T @ y
    support = float(np.maximum(c * lo, c * hi).sum())
    return (float(np.dot(y, b)) - support) / norm


def certify_empty(
    A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float, slack: float = 0.0
) -> np.ndarray | None:
    """A verified Farkas certificate that no point of the box meets A x = b within ``tol``.

    The LP phase 1 ``min Σ(s⁺ + s⁻)  s.t.  A x + s⁺ - s⁻ = b, lo ≤ x ≤ hi, s ≥ 0``
    is solved by HiGHS; its equality duals are the candidate y, and the
    inequality is then checked here (:func:`separation`), not taken from HiGHS.

    Args:
        A, b, lo, hi: The set, as in :func:`project`.
        tol: Residual |A x - b|∞ a caller would accept.
        slack: How far outside the box [lo, hi] a caller would accept a point.

    Returns:
        y (m,) with ``separation(y) > tol + slack |Aᵀy|₁/|y|₁``: no point within
        ``slack`` of the box has a residual ≤ ``tol``. None if none was found
        (the set may or may not be empty).
    """
    m, n = A.shape
    eye = np.eye(m)
    from scipy.optimize import linprog  # 0.4 s to import: only when a proof is sought

    res = linprog(
        np.concatenate([np.zeros(n), np.ones(2 * m)]),
        A_eq=np.hstack([A, eye, -eye]),
        b_eq=b,
        bounds=[*zip(lo, hi, strict=True)] + [(0.0, None)] * (2 * m),
        method="highs",
    )
    duals = getattr(getattr(res, "eqlin", None), "marginals", None)
    if duals is None:
        return None
    for y in (np.asarray(duals, float), -np.asarray(duals, float)):
        norm = float(np.abs(y).sum())
        if norm == 0.0:
            continue
        margin = tol + slack * float(np.abs(A.T @ y).sum()) / norm
        if separation(y, A, b, lo, hi) > margin:
            return y / norm
    return None
