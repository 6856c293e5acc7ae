"""Nonlinear time scaling of a sampled path to a prescribed duration (paper Section IV).

A path θ(t), t ∈ [t_1, t_k], is retimed to a new time τ by the piecewise scaling
function of eq. (15),

    dt/dτ = s(t) = 1 / (a_r (t - t_r) + b_r),   t ∈ [t_r, t_{r+1}],  r = 1..k-1,

so that the geometric path is unchanged and only the speed along it changes. A
motion that satisfies a homogeneous constraint A(θ) θ̇ = 0 (reactionless:
R(θ) θ̇ = 0) keeps satisfying it, since θ̇(τ) = θ'(t) s (eq. 12).

Conventions (read these before comparing with the paper):

* The constants are in *local* segment time, u = t - t_r. This is what makes the
  paper's total time (18), T = Σ a_r/2 L_r² + b_r L_r with L_r = t_{r+1} - t_r,
  the exact integral of dτ/dt; the paper's global-time constants are a_r and
  b_r - a_r t_r.
* The rate ρ(t) = dτ/dt = 1/s is piecewise *linear* and continuous (continuity of
  s at the interior boundaries, eq. 19). The optimisation variables are its values
  ρ_r at the boundaries: b_r = ρ_r, a_r = (ρ_{r+1} - ρ_r)/L_r. Positivity of s
  everywhere is then ρ_r ≥ 1/max_scale > 0 at the boundaries, and the duration (18)
  is linear, T = Σ L_r (ρ_r + ρ_{r+1})/2.
* τ is measured from the path start: τ(t_1) = 0, τ(t_k) = T.
* With d/dτ = s d/dt, θ_τ = θ' s, θ_ττ = θ'' s² + θ' s ds/dt = (θ'' ρ - θ' a_r)/ρ³
  (eq. 16) and θ_τττ = (θ''' ρ² - 3 a_r θ'' ρ + 3 a_r² θ')/ρ⁵. The paper's eq. (17)
  prints the second term over (a_r t + b_r)²; differentiating (16) gives the cube
  used here (checked against finite differences in the tests).

Joint torques (``torque``, a :data:`TorqueMap`): for a robot whose torques are
Ā(θ) θ̈ + c(θ, θ̇) with c quadratic in θ̇ (free floating, zero momentum, no gravity),
the retimed torque is τ = (P ρ - Q a_r)/ρ³ with P = Ā θ'' + c(θ, θ') and Q = Ā θ', the
form of θ_ττ above, so |τ| ≤ τ_max is one more limit of the same solve.

Segment boundaries and the jerk: s is only C0 at interior boundaries, so θ_ττ jumps
there by Δ = -θ'(t_r)(a_r - a_{r-1})/ρ_r³ (the paper's design). In continuous time
the jerk is an impulse at a boundary; in the discrete model, resampled at spacing
dt, the jump appears as an extra jerk |Δ|/dt over one sample interval. Inside the
segments the jerk is θ_τττ above; it can be constrained (``enforce_jerk``). The
jumps are kept small by the objective of :func:`time_scale` and reported.

The solve (:func:`time_scale`, :func:`minimum_time_scaling`). The limits hold on the
check grid: the solver grid (per segment its ends, the path knots inside it and
``grid_per_segment`` uniform points) with every interval split into 10. IPOPT sees
only an active set of (point, limit) rows (exchange method): first the 3 largest
local maxima of each limit per segment at the initial scaling; after each solve
every limit is recomputed on the check grid, each run of violated points adds its
ends, quartiles and worst point, and IPOPT solves again from the last solution,
until no point exceeds a limit by more than 1e-8 (relative). This keeps the NLP
small (tens to hundreds of rows) whatever the path length.

The objective of :func:`time_scale` (the paper's is min 0) is the smoothest
scaling, Σ (jump of θ_ττ at an interior boundary / a_max)² + 1e-3 Σ (jump of dρ/dt ·
mean adjacent segment length)². It vanishes for a single linear rate, so when that
is feasible the result has no acceleration jump at all; otherwise it bends only
where the limits force it, which keeps the jerk impulses at the boundaries as small
as the limits allow.

A duration :func:`time_scale` does not reach. The program is nonconvex and solved
locally, so its minimum-time solve is a local minimum, not a proof. The proof is
:mod:`reactionless_pin.topp`: the convex minimum-time program of the same path without
the jerk limit, which contains every scaling. Below its bound the duration is refused
as impossible (:class:`~reactionless_pin.errors.InfeasibleDuration`, exit code 2);
between the bound and the shortest scaling the minimum-time solve finds it is "not
found" (:class:`~reactionless_pin.errors.DurationNotFound`, exit code 1).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from . import topp
from .errors import DurationNotFound, InfeasibleDuration, InputError, TimeScalingFailed
from .ipopt import SUCCESS, nlpsol
from .limits import Limits
from .path import PathEvaluator, TorqueMap, as_path
from .settings import TimeScaleSettings

#: Relative excess of any limit on the dense check grid that counts as a violation.
VIOLATION_TOL = 1e-6
#: Relative excess on the check grid above which a point joins the active set.
_REFINE_TOL = 1e-8
#: Local maxima per segment and limit in the first active set.
_INITIAL_PER_SEGMENT = 3
#: Exchange rounds (re-solves with more active points) before giving up.
_MAX_ROUNDS = 30
#: Dense check grid: every solver-grid interval is split into this many parts.
_CHECK_FACTOR = 10
#: Weight of the scaling's own curvature in the smoothness objective (makes it unique).
_CURVATURE_WEIGHT = 1e-3
_IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-10,
    "ipopt.max_iter": 500,
    "ipopt.mu_strategy": "adaptive",
}

#: ``velocity_constraint``: (A_fn, c) with A_fn(θ) -> (m, n) and c (m,) > 0.
VelocityConstraint = tuple[Callable[[np.ndarray], np.ndarray], Sequence[float]]


@dataclass(frozen=True)
class LimitExcess:
    """The largest relative excess (ratio to the limit less 1, at least 0) of each kind
    of limit on a scaling's dense check grid.

    Attributes:
        acceleration: Of the acceleration limits.
        velocity: Of the velocity limits (|θ' s| ≤ v_max and A θ' s ≤ c together).
        jerk: Of the jerk limits, when enforced (else None).
        effort: Of the torque limits, when some are finite (else None).
    """

    acceleration: float
    velocity: float
    jerk: float | None = None
    effort: float | None = None

    def largest(self) -> float:
        """The largest excess of the kinds checked."""
        return max(x for x in (self.acceleration, self.velocity, self.jerk, self.effort)
                   if x is not None)  # fmt: skip


@dataclass(frozen=True, eq=False)
class TimeScaling:
    """Piecewise scaling dt/dτ = 1/(a_r (t - t_r) + b_r) of eq. (15), with its report.

    Attributes:
        a: Slopes of dτ/dt per segment (k-1,) [1/s] (local segment time, see module).
        b: dτ/dt at each segment start (k-1,) [-].
        boundaries: Segment boundaries t_1..t_k (k,) [s] in path time.
        status: IPOPT return status.
        success: IPOPT reached its full tolerance ("Solve_Succeeded"); a returned
            scaling has always passed the dense-grid check, success or not.
        max_violation: Largest relative excess of an enforced limit on a grid 10x
            denser than the solver's, recomputed here (not IPOPT's number); 0 when every
            limit holds.
        violations: That excess per kind of limit (:class:`LimitExcess`).
        T: Achieved duration [s], eq. (18) with the solution.
        requested: Requested duration [s]; None for a minimum-time scaling.
        solve_time: Wall time of the whole solve (grid, NLP builds, IPOPT, checks) [s].
        iterations: IPOPT iterations over all exchange rounds.
        rounds: Exchange rounds: re-solves after adding violated grid points.
        active_rows: (point, limit) rows IPOPT saw in the last round.
        grid_points: Points of the solver grid (per segment, ends included); the
            check grid splits each of its intervals into 10.
        acceleration_ratio: max |θ_ττ| / a_max over the dense grid [-].
        jerk_ratio: max |θ_τττ| / j_max inside the segments over the dense grid [-].
        acceleration_jump: Largest jump of θ_ττ at an interior boundary [rad/s²];
            resampled at spacing dt it adds |jump|/dt to the jerk over one sample.
    """

    a: np.ndarray
    b: np.ndarray
    boundaries: np.ndarray
    status: str
    success: bool
    max_violation: float
    violations: LimitExcess
    T: float
    requested: float | None
    solve_time: float
    iterations: int
    rounds: int
    active_rows: int
    grid_points: int
    acceleration_ratio: float
    jerk_ratio: float
    acceleration_jump: float
    tau_boundaries: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        L = np.diff(self.boundaries)
        object.__setattr__(
            self,
            "tau_boundaries",
            np.concatenate([[0.0], np.cumsum(self.a / 2 * L**2 + self.b * L)]),
        )

    @property
    def k(self) -> int:
        """Number of boundary points."""
        return self.boundaries.size

    @property
    def s1(self) -> float:
        """dt/dτ at the start [-]."""
        return float(1.0 / self.b[0])

    @property
    def s2(self) -> float:
        """dt/dτ at the end [-]."""
        L = self.boundaries[-1] - self.boundaries[-2]
        return float(1.0 / (self.a[-1] * L + self.b[-1]))

    def _segment(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.boundaries, t, side="right") - 1, 0, self.k - 2)

    def _rate(self, t):
        t = np.asarray(t, dtype=float)
        r = self._segment(t)
        return self.a[r] * (t - self.boundaries[r]) + self.b[r], r

    def tau_of_t(self, t):
        """New time τ(t) = a_r u²/2 + b_r u + c_r, u = t - t_r (eq. 14) [s].

        c_r = τ(t_r) makes τ continuous; τ(t_1) = 0.
        """
        t = np.asarray(t, dtype=float)
        r = self._segment(t)
        u = t - self.boundaries[r]
        return self.a[r] / 2 * u**2 + self.b[r] * u + self.tau_boundaries[r]

    def t_of_tau(self, tau):
        """Path time t(τ) [s], the positive root of eq. (14) per segment.

        u = 2Δ / (b_r + sqrt(b_r² + 2 a_r Δ)) with Δ = τ - c_r, free of cancellation
        for a_r → 0 (the square root is the rate ρ(t) > 0). τ is clamped to [0, T].
        """
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, self.tau_boundaries[-1])
        r = np.clip(np.searchsorted(self.tau_boundaries, tau, side="right") - 1, 0, self.k - 2)
        d = tau - self.tau_boundaries[r]
        root = np.sqrt(np.maximum(self.b[r] ** 2 + 2 * self.a[r] * d, 0.0))
        t = self.boundaries[r] + 2 * d / (self.b[r] + root)
        return np.minimum(t, self.boundaries[r + 1])

    def scale(self, t):
        """s(t) = dt/dτ = 1/(a_r (t - t_r) + b_r) (eq. 15) [-]."""
        rho, _ = self._rate(t)
        return 1.0 / rho

    def dscale(self, t):
        """ds/dt = -a_r/(a_r (t - t_r) + b_r)² [1/s] (right-sided at a boundary)."""
        rho, r = self._rate(t)
        return -self.a[r] / rho**2


# -------------------------------------------------------------- boundary choice
def select_boundaries(path, k: int) -> np.ndarray:
    """k segment boundaries, preferring local maxima of the joint speed (paper IV-B).

    The speed is ||θ'_j / max|θ'_j| ||₂ at the knots (every moving joint counts
    alike). The interior boundaries start at k-2 equally spaced times; each moves
    to the fastest local speed maximum within a third of the spacing, if any, so the
    boundaries stay spread (at least a third of the spacing apart).

    Args:
        path: The path (:class:`PathEvaluator` or t, q, qd, qdd).
        k: Number of boundaries, ≥ 2 (t_1 = path start, t_k = path end).

    Returns:
        Boundary times (k,) [s], strictly increasing.

    Raises:
        InputError: k < 2.
    """
    path = as_path(path)
    k = _check_k(k)
    t = path.t
    if k == 2:
        return np.array([t[0], t[-1]])
    peak = np.abs(path.qd).max(axis=0)
    v = path.qd[:, peak > 0] / peak[peak > 0]
    speed = np.linalg.norm(v, axis=1)
    i = np.arange(1, t.size - 1)
    peaks = i[(speed[i] >= speed[i - 1]) & (speed[i] > speed[i + 1])]
    spacing = path.duration / (k - 1)
    chosen = []
    for target in t[0] + spacing * np.arange(1, k - 1):
        near = peaks[np.abs(t[peaks] - target) <= spacing / 3]
        chosen.append(t[near[np.argmax(speed[near])]] if near.size else target)
    return np.concatenate([[t[0]], chosen, [t[-1]]])


# ------------------------------------------------------------- the NLP (eq. 19)
def _check_k(k) -> int:
    try:
        ok = int(k) == k and k >= 2
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"k = {k!r} segment boundaries: give an integer k >= 2")
    return int(k)


@dataclass
class _Settings:
    path: PathEvaluator
    limits: Limits
    boundaries: np.ndarray
    s1: float | None
    s2: float
    velocity_constraint: VelocityConstraint | None
    grid_per_segment: int
    enforce_jerk: bool
    max_scale: float
    torque: TorqueMap | None = None
    joint_names: Sequence[str] | None = None
    # the check grid of these settings, built once (:func:`_grid`)
    check_grid: _Grid | None = None


def _settings(
    path,
    limits,
    settings: TimeScaleSettings,
    velocity_constraint: VelocityConstraint | None,
    torque: TorqueMap | None,
    joint_names: Sequence[str] | None,
) -> _Settings:
    """Validate the options shared by :func:`time_scale` and :func:`minimum_time_scaling`."""
    if not isinstance(settings, TimeScaleSettings):
        raise InputError(f"settings must be a TimeScaleSettings, got {type(settings).__name__}")
    settings.validate()
    path = as_path(path)
    if not isinstance(limits, Limits):
        raise InputError(f"limits must be a Limits, got {type(limits).__name__}")
    if limits.acceleration.shape != (path.n,):
        raise InputError(f"limits are for {limits.acceleration.size} joints, the path has {path.n}")
    s1, s2 = settings.s1, settings.s2
    boundaries = _checked_boundaries(path, settings.k, settings.boundaries)
    if s1 is None and np.abs(path.qd[0]).max() > 1e-9 * max(np.abs(path.qd).max(), 1e-300):
        raise InputError(
            "s1=None (free start scaling) needs a path that starts at rest; give s1 "
            "(1.0 keeps the start velocity)"
        )
    if velocity_constraint is not None:
        velocity_constraint = _checked_velocity_constraint(velocity_constraint)
    if s1 is not None and boundaries.size == 2:
        raise InputError(
            "k = 2 with s1 given leaves nothing to choose (s1, s2 fix the duration); use k >= 3 "
            "or s1=None"
        )
    return _Settings(
        path,
        limits,
        boundaries,
        None if s1 is None else float(s1),
        float(s2),
        velocity_constraint,
        int(settings.grid_per_segment),
        bool(settings.enforce_jerk),
        float(settings.max_scale),
        torque if np.isfinite(limits.effort).any() else None,
        None if joint_names is None else [str(name) for name in joint_names],
    )


def _checked_boundaries(path: PathEvaluator, k, boundaries) -> np.ndarray:
    """The given boundaries [s] (ends snapped to the path's), or :func:`select_boundaries`.

    Raises:
        InputError: Fewer than 2, not strictly increasing, or not spanning the path.
    """
    if boundaries is None:
        return select_boundaries(path, k)
    boundaries = np.asarray(boundaries, dtype=float)
    _check_k(boundaries.size)
    span = 1e-12 * max(path.duration, 1.0)
    if abs(boundaries[0] - path.t_start) > span or abs(boundaries[-1] - path.t_end) > span:
        raise InputError(
            f"boundaries must start at the path start {path.t_start:.6g} s and end at its end "
            f"{path.t_end:.6g} s, got {boundaries[0]:.6g} .. {boundaries[-1]:.6g}"
        )
    if np.any(np.diff(boundaries) <= 0):
        raise InputError("boundaries must be strictly increasing")
    boundaries = boundaries.copy()
    boundaries[[0, -1]] = path.t_start, path.t_end
    return boundaries


def _checked_velocity_constraint(velocity_constraint) -> VelocityConstraint:
    """(A_fn, c) with c as a float array (m,).

    Raises:
        InputError: A_fn is not callable or some c ≤ 0.
    """
    A_fn, c = velocity_constraint
    c = np.asarray(c, dtype=float).ravel()
    if not callable(A_fn) or not np.all(c > 0):
        raise InputError(
            "velocity_constraint must be (A_fn, c) with A_fn(theta) -> (m, n) and every "
            "c > 0; rows with c = 0 (A θ̇ = 0) are invariant under time scaling: check "
            "them on the path instead"
        )
    return A_fn, c


def _solver_grid(cfg: _Settings) -> tuple[np.ndarray, np.ndarray]:
    """Solver grid: per segment its two ends, the path knots inside, uniform points.

    Returns:
        times (G,) and segment index (G,), ordered by segment then time; an interior
        boundary appears twice, once per adjacent segment (the acceleration jumps there).
    """
    times, segs = [], []
    knots = cfg.path.t
    for r, (lo, hi) in enumerate(zip(cfg.boundaries[:-1], cfg.boundaries[1:], strict=True)):
        inside = knots[(knots > lo) & (knots < hi)]
        pts = np.unique(np.concatenate([np.linspace(lo, hi, cfg.grid_per_segment + 2), inside]))
        times.append(pts)
        segs.append(np.full(pts.size, r))
    return np.concatenate(times), np.concatenate(segs)


@dataclass
class _Grid:
    """The check grid (solver grid split 10x) with the path quantities on it."""

    t: np.ndarray  # (D,) [s]
    seg: np.ndarray  # (D,) segment index
    u: np.ndarray  # (D,) t - t_r [s]
    d1: np.ndarray  # θ' (D, n)
    d2: np.ndarray  # θ''
    d3: tuple[np.ndarray, np.ndarray]  # θ''' from the right and from the left of knots
    rate_min: np.ndarray  # (D,) ρ ≥ rate_min ⇔ |θ' s| ≤ v_max and A θ' s ≤ c
    solver_points: int  # size of the solver grid it splits
    # torque τ = (P ρ - Q a_r) / ρ³ along the path (TorqueMap), or None
    torque: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def columns(self) -> int:
        """Limit columns: n accelerations, 1 velocity, 2n jerks (right, left), then n
        torques when the torques are limited."""
        n = self.d1.shape[1]
        return 3 * n + 1 + (n if self.torque is not None else 0)


def _grid(cfg: _Settings) -> _Grid:
    """The check grid of ``cfg`` with the path (and torques) on it, built on first use:
    a failed solve's explanation and its minimum-time solve reuse it."""
    if cfg.check_grid is None:
        cfg.check_grid = _check_grid(cfg)
    return cfg.check_grid


def _check_grid(cfg: _Settings) -> _Grid:
    times, segs = _solver_grid(cfg)
    same = segs[1:] == segs[:-1]
    lo, hi = times[:-1][same], times[1:][same]
    frac = np.arange(_CHECK_FACTOR) / _CHECK_FACTOR
    t = np.concatenate(
        [(lo[:, None] + (hi - lo)[:, None] * frac).ravel(), times[np.append(~same, True)]]
    )
    seg = np.concatenate([np.repeat(segs[:-1][same], _CHECK_FACTOR), segs[np.append(~same, True)]])
    order = np.lexsort((t, seg))
    t, seg = t[order], seg[order]
    theta, d1, d2, d3 = cfg.path.evaluate(t, order=3, side="right")
    d3_left = cfg.path.evaluate(t, order=3, side="left")[3]
    lim = cfg.limits
    rate_min = np.zeros(t.size)
    finite = np.isfinite(lim.velocity)
    if finite.any():
        rate_min = np.max(np.abs(d1[:, finite]) / lim.velocity[finite], axis=1)
    if cfg.velocity_constraint is not None:
        A_fn, c = cfg.velocity_constraint
        Av = np.array(
            [np.asarray(A_fn(th), dtype=float) @ w for th, w in zip(theta, d1, strict=True)]
        )
        rate_min = np.maximum(rate_min, np.max(Av / c, axis=1))
    fixed = [("end", -1, cfg.s2)] + ([] if cfg.s1 is None else [("start", 0, cfg.s1)])
    for where, i, s in fixed:
        if rate_min[i] * s > 1.0 + VIOLATION_TOL:
            raise InputError(
                f"the path's {where} velocity scaled by s = {s:g} exceeds the velocity limits "
                f"(or velocity_constraint) {rate_min[i] * s:.4g} times; no scaling with this "
                f"s{1 if i == 0 else 2} can meet them: change s{1 if i == 0 else 2} or the limits"
            )
    torque = None if cfg.torque is None else tuple(np.asarray(x) for x in cfg.torque(theta, d1, d2))
    return _Grid(
        t, seg, t - cfg.boundaries[seg], d1, d2, (d3, d3_left), rate_min, times.size, torque
    )


def _node_rates(cfg: _Settings, x):
    """Boundary rates ρ_1..ρ_k from the free variables (CasADi or numpy)."""
    head = [] if cfg.s1 is None else [1.0 / cfg.s1]
    if isinstance(x, np.ndarray):
        return np.concatenate([head, x, [1.0 / cfg.s2]])
    return ca.vertcat(*head, x, 1.0 / cfg.s2)


def _n_free(cfg: _Settings) -> int:
    return cfg.boundaries.size - 1 - (cfg.s1 is not None)


def _duration_weights(cfg: _Settings) -> np.ndarray:
    """w with T = w · ρ_nodes (eq. 18 for a continuous piecewise-linear rate)."""
    L = np.diff(cfg.boundaries)
    w = np.zeros(cfg.boundaries.size)
    w[:-1] += L / 2
    w[1:] += L / 2
    return w


def _ratios(cfg: _Settings, grid: _Grid, rho_nodes: np.ndarray) -> np.ndarray:
    """|limit quantity| / limit on the grid (D, 3n+1): θ_ττ, velocity, θ_τττ (right, left)."""
    lim = cfg.limits
    slope = (np.diff(rho_nodes) / np.diff(cfg.boundaries))[grid.seg][:, None]
    rho = rho_nodes[grid.seg][:, None] + slope * grid.u[:, None]
    acc = np.abs(grid.d2 * rho - grid.d1 * slope) / rho**3 / lim.acceleration
    jerks = [
        np.abs(d3 * rho**2 - 3 * slope * grid.d2 * rho + 3 * slope**2 * grid.d1) / rho**5 / lim.jerk
        for d3 in grid.d3
    ]
    columns = [acc, grid.rate_min[:, None] / rho, *jerks]
    if grid.torque is not None:
        P, Q = grid.torque
        columns.append(np.abs(P * rho - Q * slope) / rho**3 / lim.effort)
    return np.hstack(columns)


def _enforced(cfg: _Settings, grid: _Grid) -> np.ndarray:
    """Which of the 3n+1 ratio columns are constraints."""
    n = cfg.path.n
    cols = np.zeros(grid.columns, dtype=bool)
    cols[: n + 1] = True
    cols[n + 1 : 3 * n + 1] = cfg.enforce_jerk
    if grid.torque is not None:
        cols[3 * n + 1 :] = np.isfinite(cfg.limits.effort)
    return cols


def _local_maxima(grid: _Grid, values: np.ndarray) -> np.ndarray:
    """Points that are local maxima along t within their segment, per column (D, C)."""
    neg = np.full((1, values.shape[1]), -np.inf)
    prev = np.vstack([neg, values[:-1]])
    nxt = np.vstack([values[1:], neg])
    new_seg = np.append(True, grid.seg[1:] != grid.seg[:-1])[:, None]
    end_seg = np.append(grid.seg[1:] != grid.seg[:-1], True)[:, None]
    prev = np.where(new_seg, -np.inf, prev)
    nxt = np.where(end_seg, -np.inf, nxt)
    return (values >= prev) & (values >= nxt)


def _initial_active(cfg: _Settings, grid: _Grid, ratio: np.ndarray) -> np.ndarray:
    """Start set: the _INITIAL_PER_SEGMENT largest local maxima per segment and limit."""
    peaks = _local_maxima(grid, ratio) & _enforced(cfg, grid)[None, :] & (ratio > 0)
    active = np.zeros_like(peaks)
    for r in range(cfg.boundaries.size - 1):
        rows = np.flatnonzero(grid.seg == r)
        for c in np.flatnonzero(peaks[rows].any(axis=0)):
            cand = rows[peaks[rows, c]]
            active[cand[np.argsort(ratio[cand, c])[-_INITIAL_PER_SEGMENT:]], c] = True
    return active


def _violated_samples(grid: _Grid, violated: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    """Points to add for each run of consecutive violated points (per segment and limit).

    A run gets its two ends, its worst point and its quartiles: the violated bump is
    then pinned down across its width, so the next solution does not just move it.
    """
    add = np.zeros_like(violated)
    breaks = np.append(True, grid.seg[1:] != grid.seg[:-1])
    for c in np.flatnonzero(violated.any(axis=0)):
        col = violated[:, c]
        starts = np.flatnonzero(col & (breaks | ~np.append(False, col[:-1])))
        for i0 in starts:
            i1 = i0
            while i1 + 1 < col.size and col[i1 + 1] and not breaks[i1 + 1]:
                i1 += 1
            picks = np.rint(np.linspace(i0, i1, 5)).astype(int)
            add[picks, c] = True
            add[i0 + np.argmax(ratio[i0 : i1 + 1, c]), c] = True
    return add


def _build_nlp(cfg: _Settings, grid: _Grid, active: np.ndarray, minimise_time: bool):
    """CasADi NLP of eq. (19) with the constraint rows of the active (point, limit) pairs."""
    n = cfg.path.n
    lim = cfg.limits
    x = ca.SX.sym("rho", _n_free(cfg))
    rho_n = _node_rates(cfg, x)
    L = np.diff(cfg.boundaries)
    slopes = (rho_n[1:] - rho_n[:-1]) / ca.DM(L)
    g, lbg, ubg = [], [], []
    for c in np.flatnonzero(active.any(axis=0)):
        idx = np.flatnonzero(active[:, c])
        seg = grid.seg[idx].tolist()
        a = slopes[seg, 0]
        rho = rho_n[seg] + a * ca.DM(grid.u[idx])
        if c == n:  # velocity: ρ ≥ rate_min, linear
            g.append(rho)
            lbg.append(grid.rate_min[idx])
            ubg.append(np.full(idx.size, np.inf))
            continue
        if c < n:
            expr = (ca.DM(grid.d2[idx, c]) * rho - ca.DM(grid.d1[idx, c]) * a) / (
                lim.acceleration[c] * rho**3
            )
        elif c > 3 * n:  # the torque of joint j: (P ρ - Q a_r) / ρ³
            j, (P, Q) = int(c) - 3 * n - 1, grid.torque
            expr = (ca.DM(P[idx, j]) * rho - ca.DM(Q[idx, j]) * a) / (lim.effort[j] * rho**3)
        else:
            side, j = divmod(int(c) - n - 1, n)
            d3 = grid.d3[side][idx, j]
            expr = (
                ca.DM(d3) * rho**2
                - 3 * a * ca.DM(grid.d2[idx, j]) * rho
                + 3 * a**2 * ca.DM(grid.d1[idx, j])
            ) / (lim.jerk[j] * rho**5)
        g.append(expr)
        lbg.append(-np.ones(idx.size))
        ubg.append(np.ones(idx.size))
    T_expr = ca.dot(ca.DM(_duration_weights(cfg)), rho_n)
    if minimise_time:
        f = T_expr
    else:
        g.append(T_expr)
        lbg.append(np.zeros(1))  # set to the requested duration by the caller
        ubg.append(np.zeros(1))
        f = _smoothness(cfg, rho_n, L)
    nlp = {"x": x, "f": f, "g": ca.vertcat(*g)}
    solver = nlpsol("timescale", nlp, _IPOPT_OPTIONS)
    return solver, np.concatenate(lbg), np.concatenate(ubg)


def _smoothness(cfg: _Settings, rho_n, L):
    """Σ (θ_ττ jump / a_max)² at interior boundaries + small curvature of the rate."""
    if cfg.boundaries.size < 3:
        return ca.SX(0)
    beta_b = cfg.path.evaluate(cfg.boundaries[1:-1], order=1)[1] / cfg.limits.acceleration
    slopes = (rho_n[1:] - rho_n[:-1]) / ca.DM(L)
    dslope = slopes[1:] - slopes[:-1]
    jump = ca.repmat(dslope / rho_n[1:-1] ** 3, 1, cfg.path.n) * ca.DM(beta_b)
    span = (L[1:] + L[:-1]) / 2
    return ca.sumsqr(jump) + _CURVATURE_WEIGHT * ca.sumsqr(dslope * ca.DM(span))


def _acceleration_jump(cfg: _Settings, rho_nodes: np.ndarray) -> float:
    """Largest |Δθ_ττ| at an interior boundary [rad/s²]."""
    if cfg.boundaries.size < 3:
        return 0.0
    slopes = np.diff(rho_nodes) / np.diff(cfg.boundaries)
    d1 = cfg.path.evaluate(cfg.boundaries[1:-1], order=1)[1]
    return float(np.abs(d1 * (np.diff(slopes) / rho_nodes[1:-1] ** 3)[:, None]).max())


# ------------------------------------------------------------------- solving
def _initial_rates(cfg: _Settings, duration: float | None) -> np.ndarray:
    """A constant rate on the free nodes that meets the duration (or 1 for min time)."""
    nfree = _n_free(cfg)
    if duration is None:
        return np.ones(nfree)
    w = _duration_weights(cfg)
    fixed = np.zeros(cfg.boundaries.size)
    fixed[-1] = 1.0 / cfg.s2
    if cfg.s1 is not None:
        fixed[0] = 1.0 / cfg.s1
    free_w = w[0 if cfg.s1 is None else 1 : -1]
    level = (duration - w @ fixed) / free_w.sum()
    return np.full(nfree, max(level, 2.0 / cfg.max_scale))


def _polish_duration(cfg: _Settings, x: np.ndarray, duration: float) -> np.ndarray:
    """Shift the free rates equally so that eq. (18) gives exactly the duration."""
    w = _duration_weights(cfg)
    free_w = w[0 if cfg.s1 is None else 1 : -1]
    return x + (duration - w @ _node_rates(cfg, x)) / free_w.sum()


@dataclass(frozen=True, eq=False)
class _Exchange:
    """Where the exchange of violated grid points ended.

    Attributes:
        x: The free boundary rates of the last solve.
        ratio: Each grid point's ratio to its limits at x (points, rows).
        active: The grid rows the last NLP enforced (points, rows).
        status: IPOPT's status of the last solve.
        iterations: IPOPT iterations over the rounds.
        rounds: Rounds that added rows.
    """

    x: np.ndarray
    ratio: np.ndarray
    active: np.ndarray
    status: str
    iterations: int
    rounds: int


def _solve(cfg: _Settings, duration: float | None) -> TimeScaling:
    """Solve eq. (19) (min T if duration is None) by exchange of violated grid points."""
    start = time.perf_counter()
    grid = _grid(cfg)
    return _scaling(cfg, grid, _exchange(cfg, grid, duration), duration, start)


def _exchange(cfg: _Settings, grid: _Grid, duration: float | None) -> _Exchange:
    """Solve the NLP on the active grid rows and activate the rows its solution breaks,
    until none is added, IPOPT fails or :data:`_MAX_ROUNDS` rounds have added rows."""
    enforced = _enforced(cfg, grid)
    floor = 1.0 / cfg.max_scale
    x = _initial_rates(cfg, duration)
    ratio = _ratios(cfg, grid, _node_rates(cfg, x))
    active = _initial_active(cfg, grid, ratio)
    iterations = rounds = 0
    while True:
        solver, lbg, ubg = _build_nlp(cfg, grid, active, minimise_time=duration is None)
        if duration is not None:
            lbg[-1] = ubg[-1] = duration
        sol = solver(x0=np.maximum(x, floor), lbx=np.full(x.size, floor), lbg=lbg, ubg=ubg)
        stats = solver.stats()
        status = str(stats["return_status"])
        iterations += int(stats.get("iter_count", 0))
        x = np.maximum(np.asarray(sol["x"]).ravel(), floor)
        if duration is not None:
            x = _polish_duration(cfg, x, duration)
        ratio = _ratios(cfg, grid, _node_rates(cfg, x))
        if status not in SUCCESS or rounds == _MAX_ROUNDS:
            break
        new = _violated_samples(grid, (ratio > 1.0 + _REFINE_TOL) & enforced[None, :], ratio)
        if not (new & ~active).any():
            break
        active |= new
        rounds += 1
    return _Exchange(x, ratio, active, status, iterations, rounds)


def _violations(cfg: _Settings, grid: _Grid, excess: np.ndarray) -> LimitExcess:
    """Largest relative excess (ratio to the limit less 1, at least 0) of each kind of
    limit over the grid; ``excess``: the grid's ratios less 1 (points, rows)."""
    n = cfg.path.n
    jerk = effort = None
    if cfg.enforce_jerk:
        jerk = float(max(excess[:, n + 1 : 3 * n + 1].max(), 0.0))
    if grid.torque is not None:
        limited = np.isfinite(cfg.limits.effort)
        effort = float(max(excess[:, 3 * n + 1 :][:, limited].max(), 0.0))
    return LimitExcess(
        float(max(excess[:, :n].max(), 0.0)), float(max(excess[:, n].max(), 0.0)), jerk, effort
    )


def _scaling(
    cfg: _Settings, grid: _Grid, ex: _Exchange, duration: float | None, start: float
) -> TimeScaling:
    """The scaling of the exchange's rates, checked on the grid; ``start``: when the
    solve began (:func:`time.perf_counter` [s])."""
    rho_nodes = _node_rates(cfg, ex.x)
    ratio = ex.ratio
    violations = _violations(cfg, grid, ratio - 1.0)
    n = cfg.path.n
    L = np.diff(cfg.boundaries)
    a = np.diff(rho_nodes) / L
    b = rho_nodes[:-1].copy()
    return TimeScaling(
        a=a,
        b=b,
        boundaries=cfg.boundaries.copy(),
        status=ex.status,
        success=ex.status == "Solve_Succeeded",
        max_violation=violations.largest(),
        violations=violations,
        T=float(np.sum(a / 2 * L**2 + b * L)),
        requested=duration,
        solve_time=time.perf_counter() - start,
        iterations=ex.iterations,
        rounds=ex.rounds,
        active_rows=int(ex.active.sum()),
        grid_points=grid.solver_points,
        acceleration_ratio=float(ratio[:, :n].max()),
        jerk_ratio=float(ratio[:, n + 1 : 3 * n + 1].max()),
        acceleration_jump=_acceleration_jump(cfg, rho_nodes),
    )


def _ok(result: TimeScaling) -> bool:
    return result.status in SUCCESS and result.max_violation <= VIOLATION_TOL


def minimum_time_scaling(
    path,
    limits: Limits,
    settings: TimeScaleSettings = TimeScaleSettings(),
    *,
    velocity_constraint: VelocityConstraint | None = None,
    torque: TorqueMap | None = None,
    joint_names: Sequence[str] | None = None,
) -> TimeScaling:
    """The fastest scaling of this family: eq. (19) with min T (eq. 18) as the objective.

    Same constraints as :func:`time_scale` without the duration equality. The result
    is checked on the dense grid like any other.

    Returns:
        The minimum-time scaling; its ``T`` is the minimum duration [s] for these
        limits, boundaries (or k) and end values.

    Raises:
        InputError: As :func:`time_scale`.
        TimeScalingFailed: IPOPT failed or the check found a violation.
    """
    cfg = _settings(path, limits, settings, velocity_constraint, torque, joint_names)
    result = _solve(cfg, None)
    if not _ok(result):
        raise TimeScalingFailed(
            result.status,
            result.max_violation,
            "minimum-time problem; check that the path itself is within the limits near its end "
            "(s2 fixes the end speed) or relax the limits",
        )
    return result


def minimum_duration(
    path, limits: Limits, settings: TimeScaleSettings = TimeScaleSettings(), **problem
) -> float:
    """Shortest duration [s] this family of scalings reaches: :func:`minimum_time_scaling`
    with the same arguments (``problem``: its keyword arguments)."""
    return minimum_time_scaling(path, limits, settings, **problem).T


def time_scale(
    path,
    duration: float,
    limits: Limits,
    settings: TimeScaleSettings = TimeScaleSettings(),
    *,
    velocity_constraint: VelocityConstraint | None = None,
    torque: TorqueMap | None = None,
    joint_names: Sequence[str] | None = None,
) -> TimeScaling:
    """Scale a path to traverse it in exactly ``duration`` (paper eq. 13-19).

    Feasibility program (19) over the boundary rates ρ_r = dτ/dt(t_r):
    eq. (18) T = duration; continuity of dt/dτ at interior boundaries (built in);
    dt/dτ(t_1) = s1 (free if None), dt/dτ(t_k) = s2 (exact); 0 < dt/dτ ≤ max_scale;
    |θ_ττ| ≤ a_max (eq. 16/17, with the derived 1/ρ³) and |θ' s| ≤ v_max, and
    A(θ) θ' s ≤ c if given; optionally |θ_τττ| ≤ j_max inside the segments and the
    joint torques |τ| ≤ τ_max (``torque``); all on the dense check grid. Objective:
    the smoothest such scaling (module docstring).

    Args:
        path: The path (:class:`PathEvaluator` or an object with t, q, qd, qdd).
        duration: Requested duration T [s] > 0.
        limits: Per-joint limits; acceleration (and jerk if enforced) must be
            finite, velocity may be inf.
        settings: The family of scalings and what it bounds: segment boundaries (or
            their number k), end values s1 and s2, check grid, jerk, largest dt/dτ
            (:class:`~reactionless_pin.settings.TimeScaleSettings`).
        velocity_constraint: (A_fn, c): A_fn(θ) -> (m, n), c (m,) > 0, enforced as
            A θ' s ≤ c on the grid.
        torque: The joint torques along the path (:data:`TorqueMap`), enforced as
            |τ| ≤ ``limits.effort`` [N m] on the grid for the joints with a finite
            effort limit; None (or no finite effort) leaves the torques free.
        joint_names: Names of the path's joints, used in error messages (else their
            0-based indices).

    Returns:
        The scaling; T equals ``duration`` to round-off and max_violation ≤ 1e-6.

    Raises:
        SettingError: A setting out of its range (k < 2, s1/s2 ≤ 0, max_scale ≤ 1, ...).
        InputError: duration ≤ 0, bad boundaries, limits of the wrong size, s1=None
            for a path that does not start at rest, k = 2 with s1 given,
            c ≤ 0 in velocity_constraint, or an end velocity (fixed by s2, or s1)
            beyond the velocity limits.
        InfeasibleDuration: The duration is below the proved lower bound of every
            scaling of the path (:func:`~reactionless_pin.topp.minimum_duration_bound`,
            without the jerk limit); it carries the bound and the limits that set it.
        DurationNotFound: The duration is above that bound but below the shortest the
            minimum-time solve (:func:`minimum_time_scaling`) finds; it carries both.
        TimeScalingFailed: IPOPT failed for a duration above the shortest found, or the
            dense-grid check found a violation.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration = {duration} s must be a positive number of seconds")
    cfg = _settings(path, limits, settings, velocity_constraint, torque, joint_names)
    result = _solve(cfg, float(duration))
    if not _ok(result):
        _explain_failure(cfg, duration, result)
    return result


def _explain_failure(cfg: _Settings, duration: float, result: TimeScaling) -> None:
    """Raise why no scaling of ``duration`` [s] was found: proved impossible, or not found.

    The proof is :func:`~reactionless_pin.topp.minimum_duration_bound` of the same path,
    limits (relaxed by the check's tolerance, so that it bounds every scaling the check
    accepts), end values and positivity bound, without the jerk limit (and without
    ``velocity_constraint``: fewer constraints keep it a lower bound). The minimum-time
    solve checks it independently: a scaling it finds shorter than the bound would
    disprove it, and nothing is refused on it then.

    Raises:
        InfeasibleDuration: The duration is below the proved bound (which it carries,
            with the limits that set it).
        DurationNotFound: The duration is between the bound and the shortest scaling the
            minimum-time solve finds (both carried, with the limits that set the latter).
        TimeScalingFailed: Otherwise (or when the bound's program itself has no
            solution, or a scaling found is shorter than it), with what to change.
    """
    loose = 1.0 + VIOLATION_TOL
    lim = cfg.limits
    try:
        bound = topp.minimum_duration_bound(
            cfg.path,
            replace(
                lim,
                acceleration=lim.acceleration * loose,
                velocity=lim.velocity * loose,
                effort=lim.effort * loose,
            ),
            s1=cfg.s1,
            s2=cfg.s2,
            torque=cfg.torque,
            max_scale=cfg.max_scale,
            joint_names=cfg.joint_names,
        )
    except topp.NoTimeScaling as exc:
        raise TimeScalingFailed(
            result.status, result.max_violation, f"{exc.why}; check the path against the limits"
        ) from exc
    fastest = _solve(cfg, None)
    k = cfg.boundaries.size
    if _ok(fastest) and bound.bound > fastest.T:
        raise TimeScalingFailed(
            result.status,
            result.max_violation,
            f"the lower bound {bound.bound:.6g} s exceeds the scaling found for k = {k}, "
            f"{fastest.T:.6g} s: the bound's discretisation is too coarse for this path, report "
            f"it; the minimum-time scaling (--min-duration) stands",
        )
    if duration < bound.bound:
        named = [name for name, share in bound.active.items() if share >= 0.1] or [bound.binding]
        raise InfeasibleDuration(duration, bound.bound, f"set by {', '.join(named)}")
    if _ok(fastest) and duration < fastest.T:
        detail = f"k = {k}; the shortest found is set by {_binding(cfg, fastest)}"
        raise DurationNotFound(duration, bound.bound, fastest.T, detail)
    detail = (
        f"duration {duration:.6g} s, minimum {fastest.T:.6g} s for k = {k}; a "
        f"duration far above the path's own ({cfg.path.duration:.6g} s) needs a steep slow-down "
        f"before the fixed end speed: use more segments or a shorter duration"
        if _ok(fastest)
        else "the minimum-time problem failed too: check the path against the limits"
    )
    raise TimeScalingFailed(result.status, result.max_violation, detail)


def _binding(cfg: _Settings, scaling: TimeScaling) -> str:
    """The limits a (minimum-time) scaling meets, e.g. "the effort of joint4": what
    prevents a shorter duration."""
    grid = _grid(cfg)
    ratio = _ratios(cfg, grid, np.append(scaling.b, 1.0 / cfg.s2))
    n, met = cfg.path.n, np.flatnonzero((ratio.max(axis=0) >= 1.0 - 1e-4) & _enforced(cfg, grid))
    label = cfg.joint_names or [f"joint {j}" for j in range(n)]
    names = []
    for c in met:
        if c < n:
            names.append(f"the acceleration of {label[c]}")
        elif c == n:
            names.append("the velocity limits")
        elif c <= 3 * n:
            names.append(f"the jerk of {label[(c - n - 1) % n]}")
        else:
            names.append(f"the effort of {label[c - 3 * n - 1]}")
    return ", ".join(dict.fromkeys(names)) or "the end speed (s2)"


# ------------------------------------------------------------------ resampling
def retime_samples(
    path,
    scaling: TimeScaling,
    *,
    dt: float = 0.01,
    project: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Resample the retimed path on a uniform grid in τ.

    τ_i = i T/M, M = ceil(T/dt) (spacing ≤ dt, last sample exactly at T). Positions
    are the path's, θ(t(τ)), so the geometric path is unchanged. Velocities and
    accelerations by the chain rule (eq. 12, 16) with d/dτ = s d/dt:
    qd = θ'(t) s, qdd = θ''(t) s² + θ'(t) s ds/dt = (θ'' ρ - θ' a_r)/ρ³. At an
    interior boundary the acceleration of the segment that starts there is used.

    Args:
        path: The path the scaling was computed for.
        scaling: Result of :func:`time_scale` or :func:`minimum_time_scaling`.
        dt: Largest sample spacing [s] > 0.
        project: Optional (θ, θ') -> θ' applied to θ'(t) before scaling (e.g.
            ``robot.project`` to put interpolated velocities exactly into the
            reactionless null space; between knots the interpolant is only
            approximately in it). The projected θ' is used in qd and in the θ' s ds/dt
            term of qdd; θ'' is not projected.

    Returns:
        tau (M+1,) [s] from 0, q (M+1, n) [rad], qd [rad/s], qdd [rad/s²].

    Raises:
        InputError: dt ≤ 0, or the scaling's boundaries do not span the path.
    """
    path = as_path(path)
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt = {dt} s must be a positive sample spacing")
    span = 1e-9 * max(path.duration, 1.0)
    if (
        abs(scaling.boundaries[0] - path.t_start) > span
        or abs(scaling.boundaries[-1] - path.t_end) > span
    ):
        raise InputError(
            "the scaling was computed for another path (its boundaries do not span it)"
        )
    T = scaling.T
    m = int(np.ceil(T / dt * (1 - 1e-12)))
    tau = np.linspace(0.0, T, max(m, 1) + 1)
    t = scaling.t_of_tau(tau)
    t[0], t[-1] = path.t_start, path.t_end
    theta, d1, d2 = path(t)
    if project is not None:
        d1 = np.array([project(th, w) for th, w in zip(theta, d1, strict=True)])
    s = scaling.scale(t)[:, None]
    ds = scaling.dscale(t)[:, None]
    return tau, theta, d1 * s, d2 * s**2 + d1 * s * ds
