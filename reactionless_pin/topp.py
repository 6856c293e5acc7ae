"""The proved lower bound of a path's duration: time-optimal path parameterisation (TOPP).

The time scaling of :mod:`reactionless_pin.timescale` (paper Section IV) searches a
nonconvex family (a piecewise-linear rate, jerk-limited) with a local solver: its
minimum-time solve finds *a* minimum, not a proof that nothing shorter exists. This
module computes a duration that no scaling of the same path can beat, from a convex
program that contains every such scaling.

The program. The path θ(t), t ∈ [t_start, t_end] (its own time, the trajectory's t),
is retimed to τ by any monotone t(τ); with s = dt/dτ, write b = s² ≥ 0 and
u = d²t/dτ² = s ds/dt = b'/2 (b' = db/dt). Then (chain rule, eq. 12 and 16)

    θ_τ    = θ' s,              |θ'_j| √b ≤ v_j
    θ_ττ   = θ'' b + θ' u,      |θ''_j b + θ'_j u| ≤ a_j
    torque = P b + Q u,         |P_j b + Q_j u| ≤ τ_j   (joints with a finite effort)

with P = Ā θ'' + c(θ, θ') and Q = Ā θ' of the torque map
(:data:`~reactionless_pin.path.TorqueMap`; the time scaling's (P ρ - Q a_r)/ρ³
is the same expression in ρ = 1/s, a_r = dρ/dt), and 0 < s ≤ ``max_scale`` (the
scaling's own positivity bound, b ≤ max_scale²). Every constraint is linear in (b, u)
at a given t; the duration T = ∫ dt / √b is convex in b. The end condition is the
retimer's: s2 = 1 keeps the path's end (capture) velocity, b(t_end) = 1/s2². The
path starts at rest (θ'(t_start) = 0), so the departure scaling s1 is free: b(t_start)
is any feasible value, as the time scaling's s1 is (fixing b(t_start) = 0 would not
contain the scalings with s1 > 0); or b(t_start) = s1² when s1 is given.

Why it bounds the time scaling's duration from below. A scaling of
:func:`~reactionless_pin.timescale.time_scale` is one particular b(t) = 1/ρ(t)²
(ρ piecewise linear) that meets all of the above *and* the jerk limit (and, if
given, the extra velocity constraint A θ̇ ≤ c, left out here). Dropping constraints
only enlarges the feasible set, so the minimum over the larger set (this module) is
≤ the minimum over the family, whatever the family's segments or the local solver's
luck: a requested duration below it is impossible for every scaling of the path.

The discretisation (toppra's reachability analysis, Pham & Pham 2018, its
"collocation" scheme). The grid t_0 < ... < t_N is the path's knots, each interval
split into an even number of equal parts. Unknowns b_i = b(t_i); u is constant on
[t_i, t_{i+1}], so b is linear there: b_{i+1} = b_i + 2 Δ_i u_i. The acceleration and
torque rows are imposed at t_i with (b_i, u_i) (stages 0..N-1), the velocity and
scale rows at every t_i. Each stage is an LP in two variables (b_i, u_i); the
backward pass computes the controllable sets K_i = {b_i : some u_i meets stage i's
rows and lands in K_{i+1}}, K_N = {1/s2²}; the forward pass starts at max K_0 (or
s1²) and takes the largest u_i that stays in K_{i+1}, which gives the pointwise
largest feasible b and so the least T = Σ 2 Δ_i / (√b_i + √b_{i+1}) (∫ dt/√b, exact
for b linear on each interval). The stage LP is solved exactly by eliminating u
(Fourier-Motzkin: every lower bound of u below every upper bound), which leaves
linear bounds on b (``_Stages.reach``; checked against HiGHS in the tests).

What "proved" rests on. The relaxation argument above is exact; the number is not
the continuous program's minimum but the discretised one's, corrected by an estimate
of its error. Between grid points the rows are not imposed, and b' is replaced by
each interval's forward difference: the discretised optimum is *not* a lower bound
by itself. In every case measured it converges from above, at first order in the
spacing (the straight line of ``tests/test_topp.py``, exact 2.2333 s: +5.5e-4 s at
4000 stages, +2.8e-4 s at 8000; the built-in scenarios in ``notes/timing.md``). So
:attr:`DurationBound.discretisation`, the change from the grid with half as many
stages (every other point), estimates the fine grid's error, and
:attr:`DurationBound.bound` subtracts twice it (:data:`SAFETY`): about one error
below the continuous minimum. This is an a-posteriori estimate, not an enclosure;
a rigorous one would impose each row integrated over its interval with enclosures
of θ'' and of the torque terms there.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InputError, SolverError, TimeScalingFailed
from .limits import Limits
from .path import TorqueMap, as_path

#: Stages of the default grid (at least; every knot interval is split into an even number
#: of equal parts, so that every other grid point is again the knots split equally).
DEFAULT_STAGES = 4000
#: The bound is the fine grid's optimum minus this many times its change from the half grid.
SAFETY = 2.0
#: Largest relative excess of any constraint by the returned profile (round-off).
RESIDUAL_TOL = 1e-9
#: A limit counts as active on the profile within this relative distance of it.
ACTIVE_TOL = 1e-6
#: Stages per chunk when pairing the rows of every stage (bounds the memory).
_CHUNK = 512


class NoTimeScaling(SolverError):
    """The discretised program has no solution: no retiming of the path was found within
    the limits and end values (not found, exit code 1: the discretisation is no proof).

    Attributes:
        time: Path time [s] at which the controllable set becomes empty (going back
            from the end), or of the start for an s1 outside it.
        why: What fails and what to change.
    """

    def __init__(self, time: float, why: str):
        self.time = float(time)
        self.why = why
        super().__init__(f"no retiming of this path within the limits was found: {why}")


@dataclass(frozen=True, eq=False)
class DurationBound:
    """The minimum duration of a fixed path without the jerk limit (module docstring).

    Attributes:
        bound: The lower bound of every scaling's duration [s]: ``optimum`` minus
            :data:`SAFETY` times ``discretisation``.
        optimum: The discretised program's minimum duration on the fine grid [s].
        discretisation: |optimum - the same on the grid with half the stages| [s].
        grid: Path times t_0..t_N (N+1,) [s].
        b: The time-optimal profile b_i = (dt/dτ)² at the grid (N+1,) [-].
        u: d²t/dτ² on each interval (N,) [1/s] (b linear between grid points).
        controllable: The controllable sets K_i as [lower, upper] (N+1, 2) [-].
        residuals: The profile's largest relative excess of each kind of constraint,
            recomputed from the path (not the solver's rows): ``"acceleration"``,
            ``"velocity"``, ``"effort"`` (when limited), ``"scale"`` (b ≤ max_scale²),
            ``"end"`` (b_N = 1/s2²), ``"start"`` (b_0 = s1², when given), ``"sign"``
            (b ≥ 0); 0 when met.
        active: Each limit the profile meets (within 1e-6 relative), e.g. ``"the
            effort of joint4"``, with the share of the bound's duration it is met for
            [-], largest first.
        binding_stage: The stage in the middle of the longest run of stages where the
            first of ``active`` is met.
        solve_time: Wall time of both grids, evaluation and checks included [s].
    """

    bound: float
    optimum: float
    discretisation: float
    grid: np.ndarray
    b: np.ndarray
    u: np.ndarray
    controllable: np.ndarray
    residuals: dict[str, float]
    active: dict[str, float]
    binding_stage: int
    solve_time: float

    @property
    def stages(self) -> int:
        """Number of stages N (grid intervals) of the fine grid."""
        return self.grid.size - 1

    @property
    def max_residual(self) -> float:
        """Largest of :attr:`residuals` [-]."""
        return max(self.residuals.values())

    @property
    def binding(self) -> str:
        """The limit met for the largest share of the duration, e.g. "the effort of
        joint4" ("the end speed (s2)" if the profile meets none)."""
        return next(iter(self.active), "the end speed (s2)")

    @property
    def binding_time(self) -> float:
        """Path time of :attr:`binding_stage` [s]."""
        return float(self.grid[self.binding_stage])


def minimum_duration_bound(
    path,
    limits: Limits,
    *,
    s1: float | None = None,
    s2: float = 1.0,
    torque: TorqueMap | None = None,
    max_scale: float = 100.0,
    stages: int = DEFAULT_STAGES,
    joint_names: Sequence[str] | None = None,
) -> DurationBound:
    """The least duration [s] of any retiming of ``path`` within the limits, jerk free.

    Solves min T = ∫ dt/√b subject to, on the grid, |θ'| √b ≤ v_max,
    |θ'' b + θ' u| ≤ a_max (eq. 16 in b = (dt/dτ)², u = d²t/dτ²), |P b + Q u| ≤ τ_max
    where the effort is finite, √b ≤ max_scale, b_N = 1/s2² and b_0 = s1² (or free),
    by reachability analysis (module docstring); twice, on the fine grid and on every
    other point of it, twice the difference being subtracted as the discretisation
    allowance. The returned profile is checked against every stage's constraints.

    Args:
        path: The path (:class:`~reactionless_pin.path.PathEvaluator` or an object
            with t, q, qd, qdd); its parameter is its own time t.
        limits: Per-joint limits; the acceleration, velocity and effort bounds are used
            (the jerk is not: that is the relaxation).
        s1: dt/dτ at the start; None leaves it free (a path that starts at rest), 0
            starts the retimed motion at b_0 = 0.
        s2: dt/dτ at the end; 1 keeps the end (capture) velocity.
        torque: The joint torques along the path (:data:`~reactionless_pin.timescale.
            TorqueMap`), for the joints with a finite ``limits.effort``; None leaves the
            torques free.
        max_scale: Upper bound of dt/dτ (the time scaling's positivity bound).
        stages: Least number of stages N of the fine grid; each of the path's knot
            intervals is split into 2 ceil(N / (2 intervals)) equal parts.
        joint_names: Names of the joints for :attr:`DurationBound.active` (else
            "joint 0", ...).

    Returns:
        The bound, the profile, its residuals and the limits it meets.

    Raises:
        InputError: Limits of the wrong size, s1 < 0, s2 ≤ 0, max_scale ≤ 1, stages < 2,
            s1=None for a path that does not start at rest, or a ``joint_names`` of the
            wrong length.
        NoTimeScaling: A controllable set is empty: the discretised program has no
            retiming within the limits and end values (e.g. the path itself exceeds
            them near its end).
        TimeScalingFailed: The returned profile violates a constraint by more than
            1e-9 relative (round-off beyond reason; never expected).
    """
    start = time.perf_counter()
    path = as_path(path)
    _check(path, limits, s1, s2, max_scale, stages, joint_names)
    names = list(joint_names) if joint_names is not None else [f"joint {j}" for j in range(path.n)]
    effort = torque is not None and bool(np.isfinite(limits.effort).any())
    fine = _Stages.on_path(path, limits, torque if effort else None, max_scale, int(stages))
    half = fine.every_other()
    b, u, sets = _parameterise(fine, s1, s2)
    optimum = _duration(fine.t, b)
    coarse = _duration(half.t, _parameterise(half, s1, s2)[0])
    residuals = fine.residuals(b, u, s1, s2)
    if max(residuals.values()) > RESIDUAL_TOL:
        worst = max(residuals, key=residuals.get)
        raise TimeScalingFailed(
            "reachability",
            residuals[worst],
            f"the time-optimal profile violates the {worst} constraints: report this path",
        )
    active, stage = fine.active(b, u, names)
    discretisation = abs(optimum - coarse)
    return DurationBound(
        bound=optimum - SAFETY * discretisation,
        optimum=optimum,
        discretisation=discretisation,
        grid=fine.t,
        b=b,
        u=u,
        controllable=sets,
        residuals=residuals,
        active=active,
        binding_stage=stage,
        solve_time=time.perf_counter() - start,
    )


def _check(path, limits, s1, s2, max_scale, stages, joint_names) -> None:
    """Raise InputError for options :func:`minimum_duration_bound` cannot use."""
    if not isinstance(limits, Limits):
        raise InputError(f"limits must be a Limits, got {type(limits).__name__}")
    if limits.acceleration.shape != (path.n,):
        raise InputError(f"limits are for {limits.acceleration.size} joints, the path has {path.n}")
    if s1 is not None and not (np.isfinite(s1) and s1 >= 0):
        raise InputError(f"s1 = {s1} must be a scaling value dt/dτ >= 0 (or None: free)")
    if not (np.isfinite(s2) and s2 > 0):
        raise InputError(f"s2 = {s2} must be a positive scaling value dt/dτ")
    if not (np.isfinite(max_scale) and max_scale > 1.0):
        raise InputError(f"max_scale = {max_scale} must be finite and > 1")
    try:
        whole = int(stages) == stages and stages >= 2
    except (TypeError, ValueError, OverflowError):
        whole = False
    if not whole:
        raise InputError(f"stages = {stages!r} must be an integer >= 2")
    if s1 is None and np.abs(path.qd[0]).max() > 1e-9 * max(np.abs(path.qd).max(), 1e-300):
        raise InputError(
            "s1=None (free start scaling) needs a path that starts at rest; give s1 "
            "(1.0 keeps the start velocity)"
        )
    if joint_names is not None and len(joint_names) != path.n:
        raise InputError(f"joint_names has {len(joint_names)} names, the path has {path.n} joints")


class _Stages:
    """The constraint rows of every stage, normalised by their limits.

    Row r of stage i: -1 ≤ p b_i + w u_i ≤ 1 with w ≥ 0 (the sign folded into p),
    one row per joint's acceleration and per finite effort; ``cap`` (N+1,) bounds b_i
    by the velocity limits and max_scale².
    """

    def __init__(self, t, d1, d2, P, Q, limits: Limits, max_scale: float):
        self.t, self.d1, self.d2, self.P, self.Q = t, d1, d2, P, Q
        self.limits, self.max_scale = limits, max_scale
        self._rows()

    @classmethod
    def on_path(cls, path, limits, torque, max_scale, stages) -> _Stages:
        """The rows on the path's knots, each interval split into equal parts so that
        there are at least ``stages`` stages."""
        parts = 2 * int(np.ceil(stages / (2 * (path.t.size - 1))))
        frac = np.arange(parts) / parts
        h = np.diff(path.t)
        t = np.append((path.t[:-1, None] + h[:, None] * frac).ravel(), path.t[-1])
        theta, d1, d2 = path(t)
        P = Q = None
        if torque is not None:
            P, Q = (np.asarray(x, dtype=float) for x in torque(theta, d1, d2))
        return cls(t, d1, d2, P, Q, limits, max_scale)

    def every_other(self) -> _Stages:
        """The same rows on every other grid point (half the stages; the end kept)."""
        keep = np.arange(0, self.t.size, 2)
        if keep[-1] != self.t.size - 1:
            keep = np.append(keep, self.t.size - 1)
        P, Q = (None, None) if self.P is None else (self.P[keep], self.Q[keep])
        return _Stages(
            self.t[keep], self.d1[keep], self.d2[keep], P, Q, self.limits, self.max_scale
        )

    def _rows(self) -> None:
        lim = self.limits
        g, e = [self.d2 / lim.acceleration], [self.d1 / lim.acceleration]
        self.limited = np.isfinite(lim.effort)
        if self.P is not None:
            g.append(self.P[:, self.limited] / lim.effort[self.limited])
            e.append(self.Q[:, self.limited] / lim.effort[self.limited])
        g, e = np.hstack(g)[:-1], np.hstack(e)[:-1]  # stages 0..N-1
        sign = np.where(e < 0, -1.0, 1.0)
        self.p, self.w = g * sign, e * sign
        self.h = np.diff(self.t)
        finite = np.isfinite(lim.velocity)
        speed = np.zeros(self.t.size)
        if finite.any():
            speed = np.max(np.abs(self.d1[:, finite]) / lim.velocity[finite], axis=1)
        with np.errstate(divide="ignore"):
            self.cap = np.minimum(self.max_scale**2, 1.0 / speed**2)
        self.own = self._own_bounds()

    def _own_bounds(self) -> np.ndarray:
        """Per stage, the largest b for which the stage's rows admit a common u (N,).

        Pairing row k's upper bound of u, (1 - p_k b)/w_k, with row l's lower bound,
        (-1 - p_l b)/w_l (Fourier-Motzkin), gives |w_l p_k - w_k p_l| b ≤ w_k + w_l.
        """
        out = np.empty(self.p.shape[0])
        for lo in range(0, out.size, _CHUNK):
            p, w = self.p[lo : lo + _CHUNK], self.w[lo : lo + _CHUNK]
            C = np.abs(w[:, None, :] * p[:, :, None] - w[:, :, None] * p[:, None, :])
            D = w[:, :, None] + w[:, None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(C > 0, D / C, np.inf)
            out[lo : lo + _CHUNK] = ratio.reshape(ratio.shape[0], -1).min(axis=1)
        return out

    def reach(self, i: int, nxt: tuple[float, float]) -> tuple[float, float]:
        """K_i: the b_i from which some u_i meets stage i's rows and lands in ``nxt``.

        With b_{i+1} = b_i + 2Δ u_i ∈ [K_lo, K_hi], row r needs some b_{i+1} in it with
        -2Δ ≤ (2Δ p - w) b_i + w b_{i+1} ≤ 2Δ: w K_lo - 2Δ ≤ (w - 2Δ p) b_i ≤ w K_hi + 2Δ.
        Returns (lower, upper); lower > upper when empty.
        """
        k_lo, k_hi = nxt
        two_h = 2.0 * self.h[i]
        c = self.w[i] - two_h * self.p[i]
        lo_r, hi_r = self.w[i] * k_lo - two_h, self.w[i] * k_hi + two_h
        upper, lower = min(self.cap[i], self.own[i]), 0.0
        pos, neg = c > 0, c < 0
        if pos.any():
            upper = min(upper, float(np.min(hi_r[pos] / c[pos])))
            lower = max(lower, float(np.max(lo_r[pos] / c[pos])))
        if neg.any():
            upper = min(upper, float(np.min(lo_r[neg] / c[neg])))
            lower = max(lower, float(np.max(hi_r[neg] / c[neg])))
        zero = ~(pos | neg)
        if np.any(lo_r[zero] > 0) or np.any(hi_r[zero] < 0):
            return 1.0, 0.0
        return lower, upper

    def step(self, i: int, b: float, nxt: tuple[float, float]) -> float:
        """The largest b_{i+1} in ``nxt`` that stage i's rows allow from b_i = b."""
        k_lo, k_hi = nxt
        w = self.w[i]
        moving = w > 0
        best = k_hi
        if moving.any():
            reach = b + 2.0 * self.h[i] * (1.0 - self.p[i][moving] * b) / w[moving]
            best = min(best, float(reach.min()))
        return min(max(best, k_lo), k_hi)

    def residuals(self, b, u, s1, s2) -> dict[str, float]:
        """Each kind of constraint's largest relative excess by the profile (b, u),
        recomputed from the path's θ', θ'' and torques (0 when met)."""
        lim = self.limits
        bi = b[:-1, None]
        acc = np.abs(self.d2[:-1] * bi + self.d1[:-1] * u[:, None]) / lim.acceleration
        speed = np.sqrt(b)[:, None] * np.abs(self.d1) / lim.velocity
        out = {
            "acceleration": float(acc.max()) - 1.0,
            "velocity": float(speed.max()) - 1.0,
            "scale": float(np.sqrt(b).max()) / self.max_scale - 1.0,
            "end": abs(float(b[-1]) * s2**2 - 1.0),
        }
        if self.P is not None:
            tau = np.abs(self.P[:-1] * bi + self.Q[:-1] * u[:, None])[:, self.limited]
            out["effort"] = float((tau / lim.effort[self.limited]).max()) - 1.0
        if s1 is not None:
            out["start"] = abs(float(b[0]) - s1**2) / max(s1**2, 1.0)
        out["sign"] = -float(b.min())  # b = (dt/dτ)² ≥ 0
        return {key: max(value, 0.0) for key, value in out.items()}

    def active(self, b, u, names) -> tuple[dict[str, float], int]:
        """The limits the profile meets, by their share of its duration, and the stage in
        the middle of the longest run of the first (see :class:`DurationBound`)."""
        lim = self.limits
        dtau = 2.0 * self.h / (np.sqrt(b[:-1]) + np.sqrt(b[1:]))
        bi = b[:-1, None]
        met = {}
        acc = np.abs(self.d2[:-1] * bi + self.d1[:-1] * u[:, None]) / lim.acceleration
        for j, name in enumerate(names):
            met[f"the acceleration of {name}"] = acc[:, j] >= 1.0 - ACTIVE_TOL
        speed = np.sqrt(bi) * np.abs(self.d1[:-1]) / lim.velocity
        for j, name in enumerate(names):
            met[f"the velocity of {name}"] = speed[:, j] >= 1.0 - ACTIVE_TOL
        if self.P is not None:
            tau = np.abs(self.P[:-1] * bi + self.Q[:-1] * u[:, None]) / lim.effort
            for j in np.flatnonzero(self.limited):
                met[f"the effort of {names[j]}"] = tau[:, j] >= 1.0 - ACTIVE_TOL
        met["the scale bound (max_scale)"] = np.sqrt(b[:-1]) >= self.max_scale * (1 - ACTIVE_TOL)
        total = dtau.sum()
        share = {name: float(dtau[mask].sum() / total) for name, mask in met.items() if mask.any()}
        share = dict(sorted(share.items(), key=lambda item: -item[1]))
        if not share:
            return share, self.t.size - 1
        return share, _middle_of_longest_run(met[next(iter(share))])


def _middle_of_longest_run(mask: np.ndarray) -> int:
    """Index in the middle of the longest run of True in ``mask`` (which has one)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    starts, ends = edges[::2], edges[1::2]
    longest = int(np.argmax(ends - starts))
    return int((starts[longest] + ends[longest] - 1) // 2)


def _parameterise(stages: _Stages, s1, s2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Backward pass of controllable sets, then the greedy forward pass.

    Returns:
        b (N+1,), u (N,) and the controllable sets (N+1, 2).

    Raises:
        NoTimeScaling: A controllable set is empty, or s1² is outside K_0.
    """
    n = stages.t.size - 1
    sets = np.empty((n + 1, 2))
    end = 1.0 / s2**2
    if end > stages.cap[-1] * (1 + RESIDUAL_TOL):
        raise NoTimeScaling(
            stages.t[-1], f"the end velocity scaled by s2 = {s2:g} exceeds the velocity limits"
        )
    sets[n] = end, end
    for i in range(n - 1, -1, -1):
        lower, upper = stages.reach(i, (sets[i + 1, 0], sets[i + 1, 1]))
        if lower > upper:
            if lower - upper > RESIDUAL_TOL * max(upper, 1.0):
                raise NoTimeScaling(
                    stages.t[i],
                    f"from t = {stages.t[i]:.6g} s on the path cannot reach its end velocity "
                    f"(s2 = {s2:g}) within the acceleration or effort limits; relax them, or "
                    f"replan a path that is within them near its end",
                )
            lower = upper  # round-off: a single point
        sets[i] = lower, upper
    if s1 is None:
        first = sets[0, 1]
    else:
        first = s1**2
        if not sets[0, 0] * (1 - RESIDUAL_TOL) <= first <= sets[0, 1] * (1 + RESIDUAL_TOL):
            raise NoTimeScaling(
                stages.t[0],
                f"starting at s1 = {s1:g}, the path cannot reach its end within the limits "
                f"(s1 must lie in [{np.sqrt(sets[0, 0]):.6g}, {np.sqrt(sets[0, 1]):.6g}])",
            )
        first = min(max(first, sets[0, 0]), sets[0, 1])
    b = np.empty(n + 1)
    b[0] = first
    for i in range(n):
        b[i + 1] = stages.step(i, b[i], (sets[i + 1, 0], sets[i + 1, 1]))
    b[n] = end
    u = np.diff(b) / (2.0 * stages.h)
    return b, u, sets


def _duration(t: np.ndarray, b: np.ndarray) -> float:
    """T = Σ 2 Δ_i / (√b_i + √b_{i+1}) [s]: ∫ dt/√b for b linear on each interval.

    Raises:
        NoTimeScaling: The profile stops on an interval (b_i = b_{i+1} = 0).
    """
    root = np.sqrt(b)
    speed = root[:-1] + root[1:]
    if np.any(speed <= 0):
        i = int(np.argmax(speed <= 0))
        raise NoTimeScaling(t[i], f"the fastest retiming stops at t = {t[i]:.6g} s")
    return float(np.sum(2.0 * np.diff(t) / speed))
