"""OMPL's control-based planners against this planner, on the same reactionless problem.

Usage:
    .venv/bin/python benchmarks/compare_ompl.py [--seeds 20] [--budget 30] [--quick]
        [--scenarios NAME ...] [--planners reactionless_pin RRT KPIECE1 EST SST PDST]
        [--control jerk|acceleration] [--runs rows.json]

``--quick`` is 3 seeds and a 5 s budget (checks that the script works). Writes
markdown to stdout and to benchmarks/results/ompl.md (assembled into
benchmarks/RESULTS.md by benchmarks/report.py). Runs are measured one at a
time in this process. OMPL (``pip install ompl``, 2.0.1) is a benchmark-only
dependency, never needed by the toolkit.

The problem handed to OMPL is the one our planner solves (see ``SETUP`` below
for the exact wording that goes into the report): the scenario is loaded as
:func:`reactionless_pin.pipeline.plan_scenario` loads it (same robot, limits,
capture state, collision model), the state is (θ, θ̇, θ̈) and the control the
jerk (``--control jerk``, the default: the same acceleration *and* jerk limits),
one OMPL propagation step is one knot (h = 0.01 s) of the shared discrete model
of notes/HELPERS.md with the velocity projected onto the reactionless null
space, and the tree grows in reverse time from the capture state, like ours.
``--control acceleration`` is the easier variant of the issue's wording: state
(θ, θ̇), control θ̈, no jerk limit.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import RESULTS, machine_line, median_iqr, revision, versions  # noqa: E402

from reactionless_pin.capture import CaptureState  # noqa: E402
from reactionless_pin.collision import CollisionModel  # noqa: E402
from reactionless_pin.errors import PlanningFailed, ReactionlessError  # noqa: E402
from reactionless_pin.knots import Step  # noqa: E402
from reactionless_pin.limits import Limits  # noqa: E402
from reactionless_pin.pipeline import plan_scenario, prepare  # noqa: E402
from reactionless_pin.robot import SpaceRobot  # noqa: E402
from reactionless_pin.scenario import (  # noqa: E402
    builtin_scenarios,
    load_scenario,
)

#: Knot spacing = OMPL propagation step [s], the planner's default h.
H = 0.01
#: OMPL's goal tolerance [rad, max-norm]: the paper's "about two degrees".
GOAL_TOLERANCE = 0.035
#: Time scale [s] that turns velocity and acceleration errors into the goal's
#: radian units: at rest means |θ̇| ≤ tol / τ and |θ̈| ≤ tol / τ².
GOAL_TIME_SCALE = 1.0
#: Control durations OMPL may choose [knots]: one to ten, our edge length.
MIN_STEPS, MAX_STEPS = 1, 10
#: Relative slack on the realised jerk / acceleration test (round-off of the projection).
LIMIT_SLACK = 1e-9
#: Passes of the fixed point "acceleration → position → projected velocity → acceleration".
FIXED_POINT_PASSES = 6
#: Position half-range [rad] used where a joint has no finite limit.
UNBOUNDED_RANGE = 2.0 * math.pi

PLANNERS = ("RRT", "KPIECE1", "EST", "SST", "PDST")
OURS = "reactionless_pin"

SETUP = """\
Setup, identical for every planner unless stated:

- **Problem.** Each scenario is loaded exactly as `reactionless_pin.pipeline.plan_scenario`
  loads it (`load_scenario`, `validate_against`, `limits_for`, `solve_capture`,
  `collision_model`): same robot model, limits, capture state and collision model.
- **Direction.** Reverse time, like ours: OMPL's tree is rooted at the capture state with
  reversed velocity (θ_c, −θ̇_c, θ̈ = 0), exactly; the goal is rest at the start configuration.
  This is the fairer of the two directions: the end that OMPL reaches only to a tolerance is
  the rest state, where a residual velocity of ≤ {tol} rad/s is braked in ~0.1 s within
  ~0.002 rad (j_max = 10 rad/s³), whereas a tolerance at the capture end would miss the
  capture state itself.
- **Goal.** OMPL: max(|θ − θ_s|∞, {tau:g} s·|θ̇|∞, {tau:g} s²·|θ̈|∞) ≤ {tol} (the paper's 2°:
  within 0.035 rad of the start with |θ̇| ≤ 0.035 rad/s and |θ̈| ≤ 0.035 rad/s²), checked at
  tree nodes; the goal is sampleable (RRT's default goal bias 0.05 samples θ_s at rest). Ours
  (`exact_start`, the default) reaches the start **exactly**, at rest (steering): a strictly
  harder goal.
- **State / control ({control}).** {state_text}
- **Propagator.** One OMPL propagation step = one knot, h = {h} s; control durations
  {lo}–{hi} knots (OMPL's default, and our edge length). {prop_text} So every knot keeps
  R(θ) θ̇ = 0 to round-off.
- **Validity.** Every knot: state bounds (joint limits, velocity limits, |θ̈| ≤ a_max), the
  realised {realised} (a knot that violates it is rejected; OMPL keeps the motion up to the
  previous knot), and `CollisionModel.is_free` (self-collision, the scenario's obstacles and
  margin).
- **Budget and seeds.** {budget:g} s wall-clock per run, seeds 0–{last};
  `ompl.util.RNG.setSeed(seed + 1)` before the planner is created (OMPL ignores seed 0). Runs
  one at a time on this machine. Ours: `plan_scenario(scenario with planner.time_limit =
  {budget:g} s, seed=seed)`; time = its own planning time (tree + steering, excluding the
  loading, as for OMPL); success = planned within the budget and `Trajectory.check` ok.
- **Counting.** Exact solutions only; an approximate OMPL solution is a failure (*approx.*
  counts them, the next column is the median of their goal distances). Nodes: OMPL's planner
  data vertex count, our tree size, at the solution or at the end of the budget. Times: median
  and quartiles over the successful runs. Every exact OMPL solution is re-checked (interpolated
  path: R θ̇, bounds, jerk, goal).
- **OMPL defaults otherwise**: Euclidean metric on the state, default projection for
  KPIECE1/EST (a random linear projection of the state), default goal bias, one control sample
  per extension. Syclop needs a workspace decomposition and is not run.
"""

STATE_TEXT = {
    "jerk": "x = (θ, θ̇, θ̈) ∈ R^3n, control u = θ⃛ ∈ [−j_max, j_max]^n: the same acceleration and "
    "jerk limits as ours (OMPL's controls are piecewise constant over a propagation step, so with "
    "acceleration as the control the jerk between steps would be unbounded; putting θ̈ into the "
    "state makes it bounded).",
    "acceleration": "x = (θ, θ̇) ∈ R^2n, control u = θ̈ ∈ [−a_max, a_max]^n. **No jerk limit**: "
    "OMPL's controls are piecewise constant over a propagation step, so the jerk between steps is "
    "unbounded; this is an easier problem than ours.",
}
PROP_TEXT = {
    "jerk": "The knot of notes/HELPERS.md with constant jerk u: a' = a + h u, "
    "θ' = θ + h w + h²/3 a + h²/6 a', w' = P(θ') (w + h/2 (a + a')) with `robot.project`, "
    "then a' re-derived from w' (fixed point, as in extend.py).",
    "acceleration": "Constant acceleration u over the step: θ' = θ + h w + h²/2 u, "
    "w' = P(θ') (w + h u) with `robot.project`.",
}
REALISED = {
    "jerk": "jerk |a' − a|/h ≤ j_max (the projection changes a')",
    "acceleration": "acceleration |w' − w|/h ≤ a_max (the projection changes it)",
}


@dataclass
class Problem:
    """One scenario, loaded as the pipeline loads it."""

    name: str
    robot: SpaceRobot
    limits: Limits
    start: np.ndarray
    capture: CaptureState
    collision: CollisionModel


def load_problem(name: str) -> Problem:
    """Load a scenario exactly like :func:`reactionless_pin.pipeline.plan_scenario`.

    Raises:
        ReactionlessError: As ``plan_scenario`` (invalid scenario, unreachable
            capture, start or capture in collision).
    """
    sc = load_scenario(name)
    p = prepare(sc)
    return Problem(name, p.robot, p.limits, np.asarray(sc.start, float), p.capture, p.collision)


# --------------------------------------------------------------------------- dynamics
class ReactionlessDynamics:
    """The reactionless discrete model as an OMPL state propagator.

    With ``control="jerk"`` the state is (θ, w, a) (3n) and the control the jerk;
    with ``"acceleration"`` the state is (θ, w) (2n) and the control θ̈. Each
    call advances one knot of ``h`` seconds; the result's velocity lies in the
    null space of R at the result's position.

    Args:
        robot: The robot.
        limits: Joint limits.
        control: ``"jerk"`` or ``"acceleration"``.
        h: Knot spacing [s].
    """

    def __init__(self, robot: SpaceRobot, limits: Limits, control: str = "jerk", h: float = H):
        if control not in STATE_TEXT:
            raise ValueError(f"control must be one of {list(STATE_TEXT)}, got {control!r}")
        self.robot = robot
        self.limits = limits
        self.control = control
        self.h = float(h)
        self.n = robot.n
        self.dim = 3 * self.n if control == "jerk" else 2 * self.n
        self._jerk = limits.jerk * (1.0 + LIMIT_SLACK)
        self._acc = limits.acceleration * (1.0 + LIMIT_SLACK)

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray | None:
        """State one knot later, or None if the realised jerk (acceleration) exceeds its limit."""
        n, h = self.n, self.h
        theta, w = x[:n], x[n : 2 * n]
        if self.control == "acceleration":
            theta1 = theta + h * w + 0.5 * h * h * u
            w1 = self.robot.project(theta1, w + h * u)
            if np.any(np.abs(w1 - w) > self._acc * h):
                return None
            return np.concatenate([theta1, w1])
        a = x[2 * n :]
        step = Step.from_knot(theta, w, a, h)
        a1 = a + h * u
        for _ in range(FIXED_POINT_PASSES):
            theta1 = step.position(a1)
            w1 = self.robot.project(theta1, step.velocity(a1))
            a_new = step.acceleration(w1)
            done = np.abs(a_new - a1).max() <= 1e-13 * (1.0 + np.abs(a1).max())
            a1 = a_new
            if done:
                break
        if np.any(np.abs(a1 - a) > self._jerk * h):
            return None
        return np.concatenate([theta1, w1, a1])

    def propagate(self, start, control, duration: float, result) -> None:
        """OMPL's propagator signature; an inadmissible knot is written as +inf (out of bounds)."""
        x = np.array(start[0 : self.dim])
        u = np.array([control[i] for i in range(self.n)])
        for _ in range(max(1, round(duration / self.h))):
            x = self.step(x, u)
            if x is None:
                result[0 : self.dim] = [math.inf] * self.dim
                return
        result[0 : self.dim] = x.tolist()


# ------------------------------------------------------------------------------ OMPL
def _position_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = problem.limits.lower, problem.limits.upper
    return (
        np.where(np.isfinite(lo), lo, -UNBOUNDED_RANGE),
        np.where(np.isfinite(hi), hi, UNBOUNDED_RANGE),
    )


@dataclass
class OmplSetup:
    """An OMPL ``control.SimpleSetup`` and the Python objects it calls back into.

    OMPL holds only references to the callbacks, the goal and the spaces: they
    must stay alive as long as the setup (``keep``).
    """

    ss: object
    dynamics: ReactionlessDynamics
    goal: object
    root: object
    keep: tuple


def build_setup(problem: Problem, planner: str, control: str = "jerk") -> OmplSetup:
    """An OMPL ``control.SimpleSetup`` for the problem, with the planner set.

    Raises:
        RuntimeError: The bindings cannot construct the planner (message kept).
    """
    from ompl import base as ob
    from ompl import control as oc

    dyn = ReactionlessDynamics(problem.robot, problem.limits, control)
    n, lim = dyn.n, problem.limits
    lo, hi = _position_bounds(problem)
    vel = np.where(np.isfinite(lim.velocity), lim.velocity, 1e3)
    low = np.concatenate([lo, -vel] + ([-lim.acceleration] if control == "jerk" else []))
    high = np.concatenate([hi, vel] + ([lim.acceleration] if control == "jerk" else []))
    space = ob.RealVectorStateSpace(dyn.dim)
    bounds = ob.RealVectorBounds(dyn.dim)
    for i in range(dyn.dim):
        bounds.setLow(i, float(low[i]))
        bounds.setHigh(i, float(high[i]))
    space.setBounds(bounds)
    umax = lim.jerk if control == "jerk" else lim.acceleration
    cspace = oc.RealVectorControlSpace(space, n)
    cbounds = ob.RealVectorBounds(n)
    for i in range(n):
        cbounds.setLow(i, -float(umax[i]))
        cbounds.setHigh(i, float(umax[i]))
    cspace.setBounds(cbounds)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()
    com = problem.capture.com

    def valid(state) -> bool:
        if not si.satisfiesBounds(state):  # also rejects the +inf of an inadmissible knot
            return False
        return problem.collision.is_free(np.array(state[0:n]), com)

    ss.setStateValidityChecker(valid)
    ss.setStatePropagator(dyn.propagate)
    si.setPropagationStepSize(dyn.h)
    si.setMinMaxControlDuration(MIN_STEPS, MAX_STEPS)
    root = si.allocState()
    x0 = [*problem.capture.theta, *(-problem.capture.theta_dot)]
    root[0 : dyn.dim] = x0 + [0.0] * (dyn.dim - len(x0))
    ss.addStartState(root)
    goal = _rest_goal(si, problem.start, dyn.dim)
    ss.setGoal(goal)
    try:
        ompl_planner = getattr(oc, planner)(si)
    except (TypeError, AttributeError) as exc:
        raise RuntimeError(str(exc)) from exc
    ss.setPlanner(ompl_planner)
    return OmplSetup(ss, dyn, goal, root, (valid, space, cspace, bounds, cbounds, ompl_planner))


def _rest_goal(si, start: np.ndarray, dim: int):
    from ompl import base as ob

    n = start.size
    tau = np.concatenate(
        [np.ones(n), np.full(n, GOAL_TIME_SCALE)]
        + ([np.full(n, GOAL_TIME_SCALE**2)] if dim == 3 * n else [])
    )
    target = np.concatenate([start, np.zeros(dim - n)])

    class RestGoal(ob.GoalSampleableRegion):
        """Within GOAL_TOLERANCE of (θ_s, 0, 0) in the time-scaled max-norm."""

        def __init__(self):
            super().__init__(si)
            self.setThreshold(GOAL_TOLERANCE)

        def distanceGoal(self, state) -> float:  # noqa: N802 (OMPL's name)
            return float(np.max(np.abs(np.array(state[0:dim]) - target) * tau))

        def sampleGoal(self, state) -> None:  # noqa: N802 (OMPL's name)
            state[0:dim] = target.tolist()

        def maxSampleCount(self) -> int:  # noqa: N802 (OMPL's name)
            return 1

    return RestGoal()


def verify_path(setup: OmplSetup, problem: Problem) -> dict:
    """Independent check of an exact OMPL solution at every knot of the interpolated path."""
    ss, dyn = setup.ss, setup.dynamics
    path = ss.getSolutionPath()
    path.interpolate()
    xs = np.array([s[0 : dyn.dim] for s in path.getStates()])
    n = dyn.n
    rates = []
    for x in xs:
        R = problem.robot.reaction_matrix(x[:n])
        scale = np.linalg.norm(R, 2) * max(np.linalg.norm(x[n : 2 * n]), 1e-300)
        rates.append(np.linalg.norm(R @ x[n : 2 * n]) / scale)
    out = {"knots": len(xs), "rel_reaction": float(max(rates))}
    if dyn.control == "jerk":
        jerk = np.abs(np.diff(xs[:, 2 * n :], axis=0)) / dyn.h
        out["jerk_ratio"] = float((jerk / problem.limits.jerk).max()) if len(xs) > 1 else 0.0
    lo, hi = _position_bounds(problem)
    out["within_limits"] = bool(np.all(xs[:, :n] >= lo) and np.all(xs[:, :n] <= hi))
    out["goal_distance"] = float(setup.goal.distanceGoal(path.getState(path.getStateCount() - 1)))
    return out


def run_ompl(problem: Problem, planner: str, seed: int, budget: float, control: str) -> dict:
    """One OMPL run: seed, build, solve with the time budget, count."""
    from ompl import base as ob
    from ompl import util as ou

    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # "random generation already started": expected, we reseed
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(level)
    try:
        setup = build_setup(problem, planner, control)
    except RuntimeError as exc:
        return {"seed": seed, "ok": False, "constructible": False, "why": str(exc)}
    ss = setup.ss
    t0 = time.perf_counter()
    status = ss.solve(budget)
    elapsed = time.perf_counter() - t0
    data = ob.PlannerData(ss.getSpaceInformation())
    ss.getPlannerData(data)
    pdef = ss.getProblemDefinition()
    exact = bool(pdef.hasExactSolution())
    row = {
        "seed": seed,
        "ok": exact,
        "constructible": True,
        "status": status.asString(),
        "approximate": bool(not exact and pdef.hasApproximateSolution()),
        "time": elapsed,
        "nodes": int(data.numVertices()),
        "distance": float(pdef.getSolutionDifference()) if pdef.hasSolution() else math.nan,
    }
    if exact:
        row["verify"] = verify_path(setup, problem)
    return row


def run_ours(name: str, seed: int, budget: float) -> dict:
    """One run of our planner through the pipeline, with the same time budget."""
    sc = load_scenario(name)
    sc = replace(sc, planner=replace(sc.planner, time_limit=budget))
    t0 = time.perf_counter()
    try:
        outcome = plan_scenario(sc, seed=seed)
    except PlanningFailed as exc:
        return {"seed": seed, "ok": False, "time": exc.elapsed, "nodes": exc.nodes, "why": str(exc)}
    except ReactionlessError as exc:
        return {"seed": seed, "ok": False, "time": time.perf_counter() - t0, "why": str(exc)}
    elapsed = outcome.plan.elapsed
    row = {
        "seed": seed,
        # The budget is checked between extensions; a run that ends after it
        # (a last steering solve) is not counted, as OMPL stops at the budget.
        "ok": bool(outcome.report.ok) and elapsed <= budget,
        "time": elapsed,
        "nodes": outcome.plan.nodes,
        "start_error": outcome.report.start_error,
        "base_rate": outcome.report.max_base_rate,
    }
    if not row["ok"]:
        row["why"] = "over the budget" if elapsed > budget else "trajectory check failed"
    return row


# ---------------------------------------------------------------------------- report
COLUMNS = [
    "scenario",
    "planner",
    "success",
    "median time [s]",
    "quartiles [s]",
    "median nodes (all runs)",
    "approx.",
    "median approx. goal distance",
    "our median / this median",
]


def _stats(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["ok"]]
    med, q1, q3 = median_iqr([r["time"] for r in ok])
    return {
        "n": len(rows),
        "ok": len(ok),
        "rate": len(ok) / len(rows) if rows else 0.0,
        "median": med,
        "q1": q1,
        "q3": q3,
        "nodes": median_iqr([r["nodes"] for r in rows if "nodes" in r])[0],
        "approx": sum(bool(r.get("approximate")) for r in rows),
        "distance": median_iqr([r["distance"] for r in rows if r.get("approximate")])[0],
    }


def _ratio(ours: dict, other: dict, budget: float) -> str:
    if ours["ok"] == 0:
        return "ours never solved"
    if other["ok"] == 0:
        return f"< {ours['median'] / budget:.3g} (never solved in {budget:g} s)"
    return f"{ours['median'] / other['median']:.3g}"


def _fmt(value: float, spec: str) -> str:
    return "–" if value is None or not math.isfinite(value) else format(value, spec)


def scenario_table(name: str, results: dict[str, list[dict]], budget: float) -> list[str]:
    """Rows of one scenario and the headline ratio against the best OMPL planner."""
    lines = []
    stats = {
        p: _stats(rows)
        for p, rows in results.items()
        if rows and rows[0].get("constructible", True)
    }
    ours = stats.get(OURS)
    for planner, rows in results.items():
        if planner not in stats:
            why = rows[0]["why"] if rows else "not run"
            cells = [name, f"oc.{planner}", "not constructible", "–", "–", "–", "–", "–", why]
            lines.append("| " + " | ".join(cells) + " |")
            continue
        s = stats[planner]
        label = OURS if planner == OURS else f"oc.{planner}"
        ratio = "–" if planner == OURS or ours is None else _ratio(ours, s, budget)
        cells = [
            name,
            label,
            f"{s['ok']}/{s['n']}",
            _fmt(s["median"], ".3f"),
            f"{_fmt(s['q1'], '.3f')}–{_fmt(s['q3'], '.3f')}" if s["ok"] else "–",
            _fmt(s["nodes"], ".0f"),
            "–" if planner == OURS else str(s["approx"]),
            "–" if planner == OURS else _fmt(s["distance"], ".3g"),
            ratio,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def headline(name: str, results: dict[str, list[dict]], budget: float) -> str:
    """One sentence: our median time against the fastest OMPL planner, with the success rates.

    The goal (issue 7) is met when our median is ≤ 0.1 × the fastest OMPL median and our
    success rate is at least that planner's.
    """
    stats = {p: _stats(r) for p, r in results.items() if r and r[0].get("constructible", True)}
    ours = stats.pop(OURS, None)
    if ours is None or not stats:
        return f"- {name}: nothing to compare."
    if ours["ok"] == 0:
        return f"- {name}: our planner solved no run in {budget:g} s."
    solved = {p: s for p, s in stats.items() if s["ok"]}
    bound = ours["median"] / budget
    if not solved:
        return (
            f"- {name}: no OMPL planner found an exact solution in any run ({budget:g} s "
            f"each); ours solved {ours['ok']}/{ours['n']} with median {ours['median']:.3f} s. "
            f"OMPL's time would exceed the budget, so the ratio is < {bound:.3g} (a bound, "
            f"{'goal of ≤ 0.1 met' if bound <= 0.1 else 'too short a budget to tell'})."
        )
    best = min(solved, key=lambda p: solved[p]["median"])
    b = solved[best]
    ratio = ours["median"] / b["median"]
    met = ratio <= 0.1 and ours["rate"] >= b["rate"]
    return (
        f"- {name}: fastest OMPL planner by median: oc.{best} ({b['ok']}/{b['n']}, median "
        f"{b['median']:.3f} s); ours {ours['ok']}/{ours['n']}, median {ours['median']:.3f} s: "
        f"ratio {ratio:.3g}, our success rate {'≥' if ours['rate'] >= b['rate'] else '<'} its "
        f"({'goal met' if met else 'goal not met'})."
    )


def render(all_results: dict, args, command: str) -> str:
    setup = SETUP.format(
        tol=GOAL_TOLERANCE,
        tau=GOAL_TIME_SCALE,
        control=args.control,
        state_text=STATE_TEXT[args.control],
        prop_text=PROP_TEXT[args.control],
        realised=REALISED[args.control],
        h=H,
        lo=MIN_STEPS,
        hi=MAX_STEPS,
        budget=args.budget,
        last=args.seeds - 1,
    )
    lines = [
        f"## Against OMPL's control planners (`benchmarks/compare_ompl.py`, "
        f"control = {args.control}, {args.seeds} seeds, {args.budget:g} s budget)",
        "",
        f"Machine: {machine_line()}; {versions(('ompl',))}",
        "",
        f"Source: {'; '.join(args.sources) if args.sources else revision()}",
        "",
        f"Command: `{command}`",
        "",
        *([args.note, ""] if args.note else []),
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    for name, results in all_results.items():
        if isinstance(results, str):
            lines.append(
                f"| {name} | – | scenario does not load: {results} |" + " |" * (len(COLUMNS) - 3)
            )
            continue
        lines += scenario_table(name, results, args.budget)
    loads = []
    for name, results in all_results.items():
        if isinstance(results, str):
            continue
        per = [
            f"{'ours' if p == OURS else 'oc.' + p} {np.median([r['load'] for r in rows]):.1f}"
            for p, rows in results.items()
            if rows and rows[0].get("constructible", True) and all("load" in r for r in rows)
        ]
        if per:
            loads.append(f"{name}: {', '.join(per)}")
    if loads:
        lines += [
            "",
            f"Median 1-minute load average at the end of the runs ({os.cpu_count()} cores; a "
            f"load above the number of cores slows every planner): {'; '.join(loads)}.",
        ]
    deterministic = [n for n, notes in args.notes.items() if notes.get("goal_bias", 0) >= 1.0]
    if deterministic:
        lines += [
            "",
            f"{', '.join(deterministic)}: `planner.goal_bias = 1` (the paper's 100 % bias), so "
            "our planner draws no random sample and every seed gives the same plan; its spread "
            "over seeds is timing noise only.",
        ]
    lines += [
        "",
        "Ratio of medians (goal: ours ≤ 0.1 × the fastest OMPL planner's, at an equal or "
        "higher success rate):",
        "",
    ]
    for name, results in all_results.items():
        if not isinstance(results, str):
            lines.append(headline(name, results, args.budget))
    lines += ["", setup]
    failures = [
        f"- {name} {OURS} seed {r['seed']}: {r['why']}"
        for name, results in all_results.items()
        if not isinstance(results, str)
        for r in results.get(OURS, [])
        if "why" in r
    ]
    if failures:
        lines += ["Failures of our planner:", "", *failures, ""]
    checks = [
        (name, p, r["seed"], r["verify"])
        for name, results in all_results.items()
        if not isinstance(results, str)
        for p, rows in results.items()
        for r in rows
        if "verify" in r
    ]
    if checks:
        worst_rel = max(c[3]["rel_reaction"] for c in checks)
        worst_jerk = max(c[3].get("jerk_ratio", 0.0) for c in checks)
        worst_goal = max(c[3]["goal_distance"] for c in checks)
        inside = all(c[3]["within_limits"] for c in checks)
        lines += [
            f"Re-check of the {len(checks)} exact OMPL solutions: max |R θ̇| / (|R| |θ̇|) = "
            f"{worst_rel:.1e}, max jerk / limit = {worst_jerk:.3g}, max goal distance = "
            f"{worst_goal:.3g} (tolerance {GOAL_TOLERANCE}), joint limits "
            f"{'respected' if inside else 'VIOLATED'}.",
            "",
        ]
    return "\n".join(lines)


def _load_runs(path: Path | None, args) -> tuple[dict, list[str]]:
    """Rows of earlier runs with the same budget and control (``--runs``), and the source
    revisions that made them; both empty if there are none."""
    if path is None or not path.is_file():
        return {}, []
    saved = json.loads(path.read_text())
    if (saved["budget"], saved["control"]) != (args.budget, args.control):
        return {}, []
    return saved["results"], list(saved.get("sources", []))


def _save_runs(path: Path | None, args, results: dict) -> None:
    """Write every row so far, and the revisions of the code that produced them."""
    if path is not None:
        if revision() not in args.sources:
            args.sources.append(revision())
        payload = {
            "budget": args.budget,
            "control": args.control,
            "sources": args.sources,
            "results": results,
        }
        path.write_text(json.dumps(payload, indent=1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds per scenario and planner")
    parser.add_argument("--budget", type=float, default=30.0, help="time budget per run [s]")
    parser.add_argument("--quick", action="store_true", help="3 seeds, 5 s budget")
    parser.add_argument("--scenarios", nargs="*", default=None, help="default: all built-in")
    parser.add_argument(
        "--planners", nargs="*", default=[OURS, *PLANNERS], choices=[OURS, *PLANNERS]
    )
    parser.add_argument("--control", default="jerk", choices=sorted(STATE_TEXT))
    parser.add_argument("--out", type=Path, default=RESULTS / "ompl.md")
    parser.add_argument(
        "--runs",
        type=Path,
        default=None,
        help="JSON file of per-run rows: saved after every run, and runs already in it (same "
        "budget and control) are not repeated, so an interrupted comparison resumes; the "
        "report's Source line then lists the revisions that made the rows",
    )
    parser.add_argument(
        "--note", default="", help="a sentence for the report on how the runs were made"
    )
    args = parser.parse_args()
    if args.quick:
        args.seeds, args.budget = 3, 5.0
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    command = (
        f".venv/bin/python benchmarks/compare_ompl.py --seeds {args.seeds} "
        f"--budget {args.budget:g} --control {args.control}"
    )
    saved, args.sources = _load_runs(args.runs, args)
    args.notes = {}
    all_results: dict[str, dict[str, list[dict]] | str] = {}
    for name in args.scenarios or builtin_scenarios():
        try:
            problem = load_problem(name)
        except ReactionlessError as exc:
            all_results[name] = str(exc)
            continue
        results: dict[str, list[dict]] = {}
        all_results[name] = results
        args.notes[name] = {"goal_bias": load_scenario(name).planner.goal_bias}
        for planner in args.planners:
            rows = saved.get(name, {}).get(planner, [])
            done = {r["seed"]: r for r in rows}
            results[planner] = []
            for seed in range(args.seeds):
                if seed in done:
                    row = done[seed]
                elif planner == OURS:
                    row = run_ours(name, seed, args.budget)
                else:
                    row = run_ompl(problem, planner, seed, args.budget, args.control)
                row.setdefault("load", os.getloadavg()[0])
                results[planner].append(row)
                if seed not in done:
                    print(f"{name} {planner} {row}", file=sys.stderr, flush=True)
                    saved.setdefault(name, {})[planner] = results[planner]
                    _save_runs(args.runs, args, saved)
                if not row.get("constructible", True):
                    break
    text = render(all_results, args, command)
    args.out.parent.mkdir(exist_ok=True)
    args.out.write_text(text)
    print(text, flush=True)
    sys.stderr.flush()
    # The OMPL 2.0.1 bindings leak nanobind instances and print a screen of
    # "leaked instance" warnings at interpreter shutdown: skip the shutdown.
    os._exit(0)


if __name__ == "__main__":
    main()
