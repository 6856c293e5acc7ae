"""The collocation NLP of the whole-motion optimization: the knot model with a free duration.

N segments of durations H_k = τ T_ref Δs_k, with Σ Δs_k = 1 (the grid, a parameter), a
reference duration T_ref and the duration scale τ a variable (T = τ T_ref). The knots
(θ_k, w_k, a_k) are physical [rad, rad/s, rad/s²]; the knot model
(:mod:`reactionless_pin.knots`) is written with H_k multiplied through, so every row
is polynomial in τ:

    θ_{k+1} - θ_k - H_k w_k - H_k² (a_k/3 + a_{k+1}/6) = 0
    w_{k+1} - w_k - H_k (a_k + a_{k+1})/2 = 0
    R(θ_k) w_k = 0                                                      (eq. 2)
    R(θ_c) a_N + Ṙ(θ_c, θ̇_c) θ̇_c = 0                 (eq. 2 differentiated, at capture)
    |w_k| ≤ v,  |a_k| ≤ a_max,  lower ≤ θ_k ≤ upper          (variable bounds; eq. 9)
    |a_{k+1} - a_k| ≤ j H_k                                             (eq. 10)
    ±(γ a_k + G w_k / τ + (D θ_k + β) / τ²) ≤ τ_i                         (joint torques)
    ∇d(θ̄)ᵀ θ(σ) ≥ margin - d(θ̄) + ∇d(θ̄)ᵀ θ̄(σ)                         (clearance)

Knot 0 is the start at rest (θ_s, 0, 0) and knot N the capture state (θ_c, θ̇_c, a_N),
so both ends hold exactly. A motion that stays reactionless up to the capture has
d/dt (R θ̇) = 0 there too, which fixes m components of a_N (linear: θ_c and θ̇_c are
given); without it the refined fine knots carry an alternating acceleration that turns
the base between them, growing towards the capture (notes/verdict.md). At the start
(θ̇ = 0, a_0 = 0) it holds already. The torques τ = Ā θ̈ + c of the free-floating robot and
the signed distances d are linearised at a reference motion (θ̄, θ̄̇, θ̄̈) and passed as
parameters: E torque rows per knot and K clearance rows per segment, θ(σ) the
segment's cubic at the fraction σ, linear in the segment's knots for a given τ. A
torque row is joint i's first-order expansion about the reference *time-scaled* by τ
(θ̄, θ̄̇/τ, θ̄̈/τ²), along which the torque is τ̄_i/τ² exactly (c is quadratic in θ̇):
γ = Ā_i(θ̄), G = ∂c_i/∂θ̇, D = ∂τ_i/∂θ at the reference and β = -c_i - D θ̄, so the
row equals τ̄_i/τ² on the scaled reference and follows a change of the path's shape
to first order.
The objective is τ plus a small multiple of the squared jerk.

*Robust variant* (given an :class:`~reactionless_pin.robust.ErrorSensitivity`: the
robust stage, issue 26.4). The variables gain z (3·errors,), the weighted first-order
attitude change at capture by the trapezoid rule over the knots,

    z = σ τ T_ref Σ_k ω_k g(θ_k, w_k),    ω_k = (Δs_{k-1} + Δs_k)/2 (ω_N = Δs_{N-1}/2),

with g the weighted attitude rate (:attr:`~reactionless_pin.robust.ErrorSensitivity.
weighted`: |z|²/σ² is E|φ|² [rad²]) and σ a scale (a parameter: 1/√ of the nominal
motion's variance, so |z|² starts near 1); the objective becomes |z|² +
:data:`ROBUST_DURATION_WEIGHT` τ plus the squared jerk. Every other row is the same;
the duration's bound is the caller's (the stage bounds τ).

Only R w is nonlinear in a knot's own variables; its Jacobian and Hessian come from
one small SX block per knot scattered into place
(:func:`~reactionless_pin.ipopt.block_diagonal`, as in :mod:`reactionless_pin.steer`).
So do the torque and clearance rows' (linear in the knots, polynomial in τ), from one
block per knot or segment: as expressions of the whole vector their derivatives took
most of the NLP's construction (14 joints, 40 segments: 2.2 s with 28 torque rows per
knot, 0.9 s with 4 clearance rows per segment; 0.6 and 0.35 s by blocks). The model
and jerk rows come from SX functions of the whole vector.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .ipopt import Deadline, block_diagonal, derivative_functions, nlpsol
from .robust import ErrorSensitivity
from .symbolic import SymbolicRobot

#: IPOPT options: feasibility is held tight (and verified afterwards); optimality to 1e-4
#: (1e-6 cost 30 % more iterations on 8 generated problems, for durations within 4 %:
#: each round relinearises anyway).
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.mu_strategy": "adaptive",
    "ipopt.tol": 1e-4,
    "ipopt.acceptable_tol": 1e-3,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.max_iter": 150,
}

#: Options of :attr:`MotionNLP.warm_solver`, started from the multipliers of a solve of the
#: same NLP (the last round's, relinearised). From its last optimum with the default cold
#: start, IPOPT's barrier pushed a measured round out to 8x the duration and crawled back
#: at μ = 1e-11 (150 iterations, 6 s); warm, the round took 33 (notes/optimization.md,
#: session 14).
WARM_OPTIONS = {"ipopt.warm_start_init_point": "yes"}

#: Weight of τ in the robust variant's objective (against |z|², ~1 at the nominal motion):
#: among motions that turn the base alike, the shorter.
ROBUST_DURATION_WEIGHT = 1e-2

#: Coefficients per clearance row: gradient (n), the weights (c0, c1, c2, c3) of θ_k,
#: τ w_k, τ² a_k, τ² a_{k+1} in θ(σ), and the right-hand side.
CLEARANCE_EXTRA = 5


def torque_width(n: int) -> int:
    """Coefficients per torque row: γ, G, D (n each), β and the cap."""
    return 3 * n + 2


class ParameterLayout:
    """Names, sizes and order of the NLP's parameter vector."""

    def __init__(self, n: int, N: int, E: int, K: int, m: int, J: int = 0):
        self.n, self.N, self.E, self.K, self.m, self.J = n, N, E, K, m, J
        self.sizes = {
            "start": n,
            "theta_end": n,
            "w_end": n,
            "t_ref": 1,
            "spacing": N,
            "jerk": n,
            "jerk_weight": n * N,
            "smoothness": 1,
            "torque": N * E * torque_width(n),
            "clearance": N * K * (n + CLEARANCE_EXTRA),
            "end_reaction": m * n,
            "end_drift": m,
        }
        if J:  # the robust variant's scale σ
            self.sizes["robust_scale"] = 1
        self.size = sum(self.sizes.values())

    def split(self, P) -> dict:
        """The parameter vector cut into named (and reshaped) pieces."""
        out, offset = {}, 0
        for name, size in self.sizes.items():
            out[name] = P[offset : offset + size]
            offset += size
        n, N = self.n, self.N
        out["spacing"] = ca.reshape(out["spacing"], 1, N)
        out["jerk_weight"] = ca.reshape(out["jerk_weight"], n, N)
        out["torque"] = ca.reshape(out["torque"], torque_width(n), N * self.E)
        out["clearance"] = ca.reshape(out["clearance"], n + CLEARANCE_EXTRA, N * self.K)
        out["end_reaction"] = ca.reshape(out["end_reaction"], self.m, n)
        return out

    def pack(self, values: dict) -> np.ndarray:
        """The parameter vector from arrays; row tables are (rows, coefficients), matrices
        (n, N) and (m, n) are packed column-major."""
        parts = []
        for name, size in self.sizes.items():
            value = np.asarray(values[name], dtype=float)
            by_column = name in ("jerk_weight", "end_reaction")
            parts.append(value.T.ravel() if by_column else value.ravel())
            if parts[-1].size != size:
                raise ValueError(f"parameter {name}: {parts[-1].size} values, expected {size}")
        return np.concatenate(parts)


class MotionNLP:
    """IPOPT on N segments with E torque rows per knot and K clearance rows per segment.

    Built once per (robot, N, E, K, robust) and solved many times.

    Args:
        sym: The robot's symbolic model.
        N, E, K: Segments, torque rows per knot, clearance rows per segment.
        robust: The errors' attitude rate for the robust variant (module docstring);
            None: the shortest motion.

    Attributes:
        layout: The parameter layout (with the sizes n, N, E, K and J = size of z).
        nx: Number of variables, x = [τ; (θ_k, w_k, a_k), k = 1..N-1; a_N; z].
        lbg, ubg: Constraint bounds.
        constraints, objective: Functions (x, p) → g and f.
        jacobian, hessian: The assembled derivatives IPOPT uses (``nlp_jac_g``,
            ``nlp_hess_l``).
        deadline: The IPOPT iteration callback; set its ``deadline`` before a solve.
        solver: The IPOPT solver (CasADi ``nlpsol``) of x given p.
        warm_solver: The same with :data:`WARM_OPTIONS`: pass ``lam_x0`` and ``lam_g0``.
    """

    def __init__(
        self, sym: SymbolicRobot, N: int, E: int, K: int, robust: ErrorSensitivity | None = None
    ):
        n, m = sym.n, (1 if sym.robot.planar else 3)
        J = 0 if robust is None else robust.weighted.size1_out(0)
        self.nx = 1 + 3 * n * (N - 1) + n + J
        self.layout = ParameterLayout(n, N, E, K, m, J)
        first = 2 * n * N  # the R w rows follow the model rows
        rest = _RestFunctions(self.layout, self.nx, first, m * (N - 1))
        self.lbg, self.ubg = rest.lbg, rest.ubg
        X, P = ca.MX.sym("x", self.nx), ca.MX.sym("p", self.layout.size)
        knots = knot_matrices(X, self.layout.split(P), n, N, ca.MX)
        jac_g, hess_lag, g = _derivatives(sym, X, P, rest, knots, first)
        if robust is not None:
            jac_g, hess_lag, g, attitude = _robust_rows(robust, X, P, self.layout, knots, jac_g,
                                                        hess_lag, g)  # fmt: skip
            self._attitude = ca.Function("attitude", [X, P], [attitude])
        self.constraints = ca.Function("g", [X, P], [g])
        self.jacobian, self.hessian = jac_g, hess_lag
        self.objective = rest.objective
        self.deadline = Deadline(self.nx, g.shape[0], P.shape[0])
        options = {
            **IPOPT_OPTIONS,
            "jac_g": jac_g,
            "hess_lag": hess_lag,
            "iteration_callback": self.deadline,
        }
        nlp = {"x": X, "p": P, "f": rest.objective(X, P), "g": g}
        self.solver = nlpsol("motion", nlp, options)
        self.warm_solver = nlpsol("motion_warm", nlp, {**options, **WARM_OPTIONS})

    def pack(self, tau: float, knots: np.ndarray, params: np.ndarray | None = None) -> np.ndarray:
        """Variables from τ and knots (N+1, 3n); the robust variant's z follows from them
        and the parameters ``params`` (required then)."""
        x = np.concatenate([[tau], knots[1:-1].ravel(), knots[-1, 2 * self.layout.n :]])
        if not self.layout.J:
            return x
        x = np.concatenate([x, np.zeros(self.layout.J)])
        x[-self.layout.J :] = np.asarray(self._attitude(x, params)).ravel()
        return x

    def unpack(self, x: np.ndarray, start, theta_end, w_end) -> tuple[float, np.ndarray]:
        """τ and the knots (N+1, 3n) of a variable vector."""
        n, N = self.layout.n, self.layout.N
        inner = x[1 : 1 + 3 * n * (N - 1)].reshape(N - 1, 3 * n)
        first = np.concatenate([start, np.zeros(2 * n)])
        last = np.concatenate([theta_end, w_end, x[1 + 3 * n * (N - 1) : 1 + 3 * n * N - 2 * n]])
        return float(x[0]), np.vstack([first, inner, last])

    def bounds(self, knot_lower, knot_upper, tau_range) -> tuple[np.ndarray, np.ndarray]:
        """lbx, ubx from the interior knots' bounds (N-1, 3n), the last acceleration's
        (taken from the interior acceleration bounds) and τ's range."""
        n, free = self.layout.n, np.full(self.layout.J, np.inf)
        lbx = np.concatenate([[tau_range[0]], knot_lower.ravel(), knot_lower[0, 2 * n :], -free])
        ubx = np.concatenate([[tau_range[1]], knot_upper.ravel(), knot_upper[0, 2 * n :], free])
        return lbx, ubx


def knot_matrices(X, par: dict, n: int, N: int, kind):
    """Θ, W, A (n, N+1) and τ from the variables and the parameters."""
    tau = X[0]
    inner = ca.reshape(X[1 : 1 + 3 * n * (N - 1)], 3 * n, N - 1)
    Th = ca.horzcat(par["start"], inner[:n, :], par["theta_end"])
    W = ca.horzcat(kind.zeros(n), inner[n : 2 * n, :], par["w_end"])
    A = ca.horzcat(kind.zeros(n), inner[2 * n :, :], X[1 + 3 * n * (N - 1) : 1 + 3 * n * N - 2 * n])
    return Th, W, A, tau


class _RestFunctions:
    """SX functions of everything but R w = 0: constraint values (with zero R rows), their
    Jacobian, the objective and the Hessian of the Lagrangian's rest; in the robust
    variant the last rows are z (the rest of z's rows is :func:`_robust_rows`')."""

    def __init__(self, layout: ParameterLayout, nx: int, first: int, rw_rows: int):
        n, N = layout.n, layout.N
        self.layout = layout
        X, P = ca.SX.sym("x", nx), ca.SX.sym("p", layout.size)
        par = layout.split(P)
        Th, W, A, tau = knot_matrices(X, par, n, N, ca.SX)
        rest, lbg, ubg = _constraints(Th, W, A, tau, par, N)
        # rows of g: model, R w, jerk, torque, clearance, end, z
        self.torque_row0 = first + rw_rows + 2 * n * N
        self.clearance_row0 = self.torque_row0 + N * layout.E
        z, zero = X[nx - layout.J :], np.zeros(layout.J)
        g = ca.vertcat(rest[:first], ca.SX.zeros(rw_rows), rest[first:], z)
        self.lbg = np.concatenate([lbg[:first], np.zeros(rw_rows), lbg[first:], zero])
        self.ubg = np.concatenate([ubg[:first], np.zeros(rw_rows), ubg[first:], zero])
        jerk = (A[:, 1:] - A[:, :-1]) * par["jerk_weight"]
        if layout.J:
            f = ca.sumsqr(z) + ROBUST_DURATION_WEIGHT * tau + par["smoothness"] * ca.sumsqr(jerk)
        else:
            f = tau + par["smoothness"] * ca.sumsqr(jerk)
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
        self.values = ca.Function("rest", [X, P], [g])
        self.objective = ca.Function("objective", [X, P], [f])
        self.jacobian = ca.Function("rest_jacobian", [X, P], [ca.jacobian(g, X)])
        lagrangian = lam_f * f + ca.dot(lam_g, g)
        self.hessian = ca.Function(
            "rest_hessian", [X, P, lam_f, lam_g], [ca.triu(ca.hessian(lagrangian, X)[0])]
        )
        self.size = g.shape[0]


def _constraints(Th, W, A, tau, par, N: int):
    """Every row but R w = 0, with its bounds: model, jerk, torque (zeros), clearance
    (zeros), and the reaction rate's derivative at the capture."""
    n = Th.shape[0]
    H_ref = par["t_ref"] * ca.repmat(par["spacing"], n, 1)  # (n, N) reference segment durations
    H = tau * H_ref
    e_theta = (Th[:, 1:] - Th[:, :-1]) / H_ref - tau * W[:, :-1]
    e_theta -= tau * H * (A[:, :-1] / 3 + A[:, 1:] / 6)
    e_w = W[:, 1:] - W[:, :-1] - H * (A[:, :-1] + A[:, 1:]) / 2
    rows = [ca.vec(e_theta), ca.vec(e_w)]
    bounds = [(0.0, 0.0, n * N), (0.0, 0.0, n * N)]
    jump, cap = A[:, 1:] - A[:, :-1], ca.repmat(par["jerk"], 1, N) * H
    rows.extend([ca.vec(jump - cap), ca.vec(jump + cap)])
    bounds.extend([(-np.inf, 0.0, n * N), (0.0, np.inf, n * N)])
    # the torque and clearance rows: zeros here, their values and derivatives come knot
    # by knot (_TorqueBlocks, _ClearanceBlocks)
    E = par["torque"].shape[1] // N
    rows.append(ca.SX.zeros(N * E))
    bounds.append((-np.inf, 0.0, N * E))
    K = par["clearance"].shape[1] // N
    rows.append(ca.SX.zeros(N * K))
    bounds.append((0.0, np.inf, N * K))
    m = par["end_reaction"].shape[0]
    rows.append(par["end_reaction"] @ A[:, N] + par["end_drift"])  # d/dt (R θ̇) = 0 at capture
    bounds.append((0.0, 0.0, m))
    lbg = np.concatenate([np.full(c, lo) for lo, _, c in bounds])
    ubg = np.concatenate([np.full(c, hi) for _, hi, c in bounds])
    return ca.vertcat(*rows), lbg, ubg


def _torque_rows(Th, W, A, tau, C, N: int, E: int):
    """γᵀ a_k + Gᵀ w_k / τ + (Dᵀ θ_k + β) / τ² - cap (≤ 0), E rows per knot k = 1..N:
    one side of one joint's torque [N m], expanded about the time-scaled reference
    (module docstring). Built column-wise (one expression per coefficient block) rather
    than row by row, which made the NLP's construction slow for many rows."""
    n = A.shape[0]
    knot = [k + 1 for k in range(N) for _ in range(E)]  # the knot of each row
    acceleration = ca.sum1(C[:n, :] * A[:, knot])
    velocity = ca.sum1(C[n : 2 * n, :] * W[:, knot])
    scaled = ca.sum1(C[2 * n : 3 * n, :] * Th[:, knot]) + C[3 * n, :]
    return ca.vec(acceleration + velocity / tau + scaled / tau**2 - C[3 * n + 1, :])


def _clearance_rows(Th, W, A, tau, C, N: int, K: int):
    """gᵀ(c0 θ_k + c1 τ w_k + c2 τ² a_k + c3 τ² a_{k+1}) - rhs (≥ 0), K rows per segment."""
    n = Th.shape[0]
    out = []
    for k in range(N):
        for r in range(K):
            c = C[:, k * K + r]
            point = (
                c[n] * Th[:, k]
                + c[n + 1] * tau * W[:, k]
                + tau**2 * (c[n + 2] * A[:, k] + c[n + 3] * A[:, k + 1])
            )
            out.append(ca.dot(c[:n], point) - c[n + 4])
    return ca.vertcat(*out)


def _derivatives(sym: SymbolicRobot, X, P, rest: _RestFunctions, knots, first: int):
    """IPOPT's constraints, their Jacobian and the Lagrangian's Hessian.

    Returns:
        ``nlp_jac_g``, ``nlp_hess_l`` (the signatures IPOPT's CasADi interface expects)
        and the constraint expression g.
    """
    n, m = sym.n, (1 if sym.robot.planar else 3)
    Th, W, _, _ = knots
    N = Th.shape[1] - 1
    blocks = sym.reaction_blocks
    value, knot_jac, knot_hess = (f.map(N - 1) for f in (blocks.value, blocks.jacobian,
                                                          blocks.hessian))  # fmt: skip
    rw_rows = m * (N - 1)
    g_rest = rest.values(X, P)
    torque, clearance = _TorqueBlocks(X, P, rest, knots), _ClearanceBlocks(X, P, rest, knots)
    r0, r1 = rest.torque_row0, rest.clearance_row0 + clearance.rows
    g = ca.vertcat(
        g_rest[:first],
        ca.vec(value(Th[:, 1:-1], W[:, 1:-1])),
        g_rest[first + rw_rows : r0],
        torque.values,
        clearance.values,
        g_rest[r1:],
    )
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", rest.size)
    lam_rw = ca.reshape(lam_g[first : first + rw_rows], m, N - 1)
    nx = X.shape[0]
    jac = (
        rest.jacobian(X, P)
        + torque.jacobian
        + clearance.jacobian
        + block_diagonal(knot_jac(Th[:, 1:-1], W[:, 1:-1]), blocks.jacobian_sparsity,
                         (rest.size, nx), first, 1, m, 3 * n)
    )  # fmt: skip
    hess = (
        rest.hessian(X, P, lam_f, lam_g)
        + torque.hessian(lam_g[r0 : rest.clearance_row0])
        + clearance.hessian(lam_g[rest.clearance_row0 : r1])
        + block_diagonal(knot_hess(Th[:, 1:-1], W[:, 1:-1], lam_rw), blocks.hessian_sparsity,
                         (nx, nx), 1, 1, 3 * n, 3 * n)
    )  # fmt: skip
    return (*derivative_functions(X, P, lam_f, lam_g, g, jac, hess), g)


class _RowBlocks:
    """What the torque and clearance rows share: ``per`` rows at each of N knots or
    segments, their values and Jacobian (set by the subclass; without rows, none and
    zero), and the Hessian of λᵀ rows, whose only row is τ's: the (τ, τ) entry, summed
    over the knots, and the subclass's (τ, knot) blocks (:meth:`_tau_row`).

    Attributes:
        rows: Number of rows (N per).
        values: The rows (N per,), knot- or segment-major (MX).
        jacobian: Their Jacobian, in the constraints' rows (MX, sparse).
    """

    def __init__(self, per: int, N: int, constraints: int, nx: int):
        self.rows, self._per, self._N, self._nx = N * per, per, N, nx
        self.values, self.jacobian = ca.MX(0, 1), ca.MX(constraints, nx)

    def hessian(self, lam):
        """The upper triangle of ∇²ₓ(λᵀ rows) for the rows' multipliers ``lam`` (N per,)."""
        nx = self._nx
        if not self.rows:
            return ca.MX(nx, nx)
        at_tau, cross = self._tau_row(ca.reshape(lam, self._per, self._N))
        return ca.MX(ca.Sparsity.triplet(nx, nx, [0], [0]), ca.sum2(at_tau)) + cross

    def _tau_row(self, lam):
        """Every knot's (τ, τ) entry (1, N) and the scattered (τ, knot) blocks, for the
        multipliers ``lam`` (per, N)."""
        raise NotImplementedError


class _TorqueBlocks(_RowBlocks):
    """The torque rows knot by knot: their values, Jacobian and Hessian from one small SX
    function of a knot's (θ, w, a), τ and its E rows' coefficients, mapped over the
    knots 1..N and scattered into place (building them as expressions of the whole
    vector took most of the NLP's construction time: 1.2 of 1.3 s at 14 joints, 22
    rows per knot). Knot N's θ and w are the capture's (parameters): its rows depend on
    a_N and τ only. A row depends on τ through w/τ and θ/τ², so the Hessian has the
    (τ, θ_k), (τ, w_k) and (τ, τ) entries only. Values knot-major.
    """

    def __init__(self, X, P, rest: _RestFunctions, knots):
        Th, W, A, tau = knots
        n, N = Th.shape[0], Th.shape[1] - 1
        E = rest.layout.E
        super().__init__(E, N, rest.size, X.shape[0])
        if not E:
            return
        coefficients = rest.layout.split(P)["torque"]  # (width, N E), knot-major
        th, w, a, t = (ca.SX.sym(name, size) for name, size in
                       (("theta", n), ("w", n), ("a", n), ("tau", 1)))  # fmt: skip
        c, lam = ca.SX.sym("c", torque_width(n), E), ca.SX.sym("lam", E)
        before = ca.SX.zeros(n, 1)  # _torque_rows reads knot k + 1 of k = 0..N-1
        row = _torque_rows(*(ca.horzcat(before, x) for x in (th, w, a)), t, c, 1, E)
        z = ca.vertcat(th, w, a)
        lagrangian = ca.dot(lam, row)
        first = ca.Function("torque_rows", [th, w, a, t, c],
                            [row, ca.densify(ca.jacobian(row, z)),
                             ca.densify(ca.jacobian(row, t))]).map(N)  # fmt: skip
        cross = ca.densify(ca.jacobian(ca.gradient(lagrangian, t), ca.vertcat(th, w)))
        at_tau = ca.hessian(lagrangian, t)[0]
        self._second = ca.Function("torque_hessian", [th, w, t, c, lam], [cross, at_tau]).map(N)
        self._args = (Th[:, 1:], W[:, 1:], tau, coefficients)
        values, jac_z, jac_tau = first(Th[:, 1:], W[:, 1:], A[:, 1:], tau, coefficients)
        self.values = ca.vec(values)
        shape, r0, col_N = (rest.size, self._nx), rest.torque_row0, 1 + 3 * n * (N - 1)
        dense = ca.Sparsity.dense
        self.jacobian = (
            block_diagonal(jac_z[:, : 3 * n * (N - 1)], dense(E, 3 * n), shape, r0, 1, E, 3 * n)
            + block_diagonal(
                jac_z[:, 3 * n * (N - 1) + 2 * n :],
                dense(E, n),
                shape,
                r0 + (N - 1) * E,
                col_N,
                E,
                n,
            )  # fmt: skip
            + block_diagonal(jac_tau, dense(E, 1), shape, r0, 0, E, 0)
        )

    def _tau_row(self, lam):
        Th, W, tau, coefficients = self._args
        n, N, nx = Th.shape[0], Th.shape[1], self._nx
        cross, at_tau = self._second(Th, W, tau, coefficients, lam)
        return at_tau, block_diagonal(cross[:, : 2 * n * (N - 1)], ca.Sparsity.dense(1, 2 * n),
                                      (nx, nx), 0, 1, 0, 3 * n)  # fmt: skip


class _ClearanceBlocks(_RowBlocks):
    """The clearance rows segment by segment, like :class:`_TorqueBlocks`: a row of
    segment k depends on knot k's (θ, w, a), on a_{k+1} and on τ (through τ w_k and
    τ² a); knot 0 is the start (parameters), and a_N sits where knot N's θ would.
    Values segment-major.
    """

    def __init__(self, X, P, rest: _RestFunctions, knots):
        Th, W, A, tau = knots
        n, N = Th.shape[0], Th.shape[1] - 1
        K = rest.layout.K
        super().__init__(K, N, rest.size, X.shape[0])
        if not K:
            return
        coefficients = rest.layout.split(P)["clearance"]  # (n + 5, N K), segment-major
        th, w, a, after = (ca.SX.sym(name, n) for name in ("theta", "w", "a", "after"))
        t = ca.SX.sym("tau")
        c, lam = ca.SX.sym("c", n + CLEARANCE_EXTRA, K), ca.SX.sym("lam", K)
        pad = ca.SX.zeros(n, 1)  # _clearance_rows reads knot k + 1's acceleration only
        row = _clearance_rows(ca.horzcat(th, pad), ca.horzcat(w, pad), ca.horzcat(a, after),
                              t, c, 1, K)  # fmt: skip
        own, lagrangian = ca.vertcat(th, w, a), ca.dot(lam, row)
        first = ca.Function(
            "clearance_rows",
            [th, w, a, after, t, c],
            [row, *(ca.densify(ca.jacobian(row, v)) for v in (own, after, t))],
        ).map(N)
        slope = ca.gradient(lagrangian, t)
        self._second = ca.Function(
            "clearance_hessian",
            [th, w, a, after, t, c, lam],
            [ca.densify(ca.jacobian(slope, own)), ca.densify(ca.jacobian(slope, after)),
             ca.hessian(lagrangian, t)[0]],
        ).map(N)  # fmt: skip
        self._args = (Th[:, :-1], W[:, :-1], A[:, :-1], A[:, 1:], tau, coefficients)
        values, jac_own, jac_after, jac_tau = first(*self._args)
        self.values = ca.vec(values)
        shape, r0, dense = (rest.size, self._nx), rest.clearance_row0, ca.Sparsity.dense
        self.jacobian = (
            block_diagonal(jac_own[:, 3 * n :], dense(K, 3 * n), shape, r0 + K, 1, K, 3 * n)
            + block_diagonal(jac_after[:, : n * (N - 1)], dense(K, n), shape, r0, 1 + 2 * n, K,
                             3 * n)
            + block_diagonal(jac_after[:, n * (N - 1) :], dense(K, n), shape, r0 + (N - 1) * K,
                             1 + 3 * n * (N - 1), K, n)
            + block_diagonal(jac_tau, dense(K, 1), shape, r0, 0, K, 0)
        )  # fmt: skip

    def _tau_row(self, lam):
        n, N, nx = self._args[0].shape[0], self._args[0].shape[1], self._nx
        own, after, at_tau = self._second(*self._args, lam)
        shape, dense = (nx, nx), ca.Sparsity.dense
        cross = (
            block_diagonal(own[:, 3 * n :], dense(1, 3 * n), shape, 0, 1, 0, 3 * n)
            + block_diagonal(after[:, : n * (N - 1)], dense(1, n), shape, 0, 1 + 2 * n, 0, 3 * n)
            + block_diagonal(after[:, n * (N - 1) :], dense(1, n), shape, 0,
                             1 + 3 * n * (N - 1), 0, n)
        )  # fmt: skip
        return at_tau, cross


def _robust_rows(robust: ErrorSensitivity, X, P, layout: ParameterLayout, knots, jac_g, hess_l, g):
    """The robust variant: z - σ τ T_ref Σ_k ω_k g(θ_k, w_k) = 0 in the last J rows (their
    ``z`` part is the rest's), with its Jacobian and Hessian blocks added to IPOPT's.

    Returns:
        ``nlp_jac_g``, ``nlp_hess_l``, the constraint expression and z's consistent
        value σ τ T_ref Σ_k ω_k g_k (for a start).
    """
    n, N, J = layout.n, layout.N, layout.J
    par = layout.split(P)
    Th, W, _, tau = knots
    nx, rows = X.shape[0], g.shape[0]
    th, w, lam = ca.SX.sym("theta", n), ca.SX.sym("w", n), ca.SX.sym("lam", J)
    z = ca.vertcat(th, w)
    rate = robust.weighted(th, w)
    jac_block = ca.densify(ca.jacobian(rate, z))
    hess_block, grad_block = ca.hessian(ca.dot(lam, rate), z)
    hess_block = ca.triu(hess_block)
    inner = ca.Function("rate", [th, w], [rate]).map(N - 1)(Th[:, 1:-1], W[:, 1:-1])
    ds = par["spacing"]
    omega = (ds[:, :-1] + ds[:, 1:]) / 2  # (1, N-1): knots 1..N-1
    scale = par["robust_scale"] * par["t_ref"]
    total = inner @ omega.T + robust.weighted(Th[:, N], W[:, N]) * ds[:, N - 1] / 2
    attitude = scale * tau * total
    g = ca.vertcat(g[: rows - J], g[rows - J :] - attitude)
    weights = ca.repmat(ca.kron(omega, ca.DM.ones(1, 2 * n)), J, 1)
    blocks = ca.Function("rate_jacobian", [th, w], [jac_block]).map(N - 1)
    knot_jac = -scale * tau * weights * blocks(Th[:, 1:-1], W[:, 1:-1])
    row0 = rows - J
    dense = ca.Sparsity.dense
    jac = (
        jac_g(X, P)[1]
        + block_diagonal(knot_jac, dense(J, 2 * n), (rows, nx), row0, 1, 0, 3 * n)
        + block_diagonal(-scale * total, dense(J, 1), (rows, nx), row0, 0, 0, 1)
    )
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", rows)
    lam_z = lam_g[row0:]
    second = ca.Function("rate_hessian", [th, w, lam], [hess_block, ca.densify(grad_block.T)])
    hess_blocks, grads = second.map(N - 1)(Th[:, 1:-1], W[:, 1:-1], ca.repmat(lam_z, 1, N - 1))
    spread = ca.kron(omega, ca.DM.ones(1, 2 * n))
    knot_hess = -scale * tau * hess_blocks * ca.kron(omega, ca.DM.ones(2 * n, 2 * n))
    cross = -scale * grads * spread  # d²/dτ dx_k: row τ, the knots' columns
    hess = (
        hess_l(X, P, lam_f, lam_g)
        + block_diagonal(knot_hess, hess_block.sparsity(), (nx, nx), 1, 1, 3 * n, 3 * n)
        + block_diagonal(cross, dense(1, 2 * n), (nx, nx), 0, 1, 0, 3 * n)
    )
    return (
        *derivative_functions(X, P, lam_f, lam_g, g, jac, hess),
        g,
        attitude,
    )
