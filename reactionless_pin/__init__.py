"""reactionless_pin: reactionless motion planning for free-floating space robots.

Pipeline (one direction): URDF → :class:`SpaceRobot` → capture state →
reverse-time RRT (:func:`plan`) → exact connect (steering) → time scaling →
:class:`Trajectory` file.

The modules, in layers along that flow. A module imports only modules of its
own layer or of an earlier one (``tests/test_layers.py`` checks every import);
``viz`` and ``cli`` stand for their subpackages. Why flat modules and not
subpackages: ``notes/layout.md``.

=============  ===============================================================
layer          modules
=============  ===============================================================
foundation     errors, files, boxqp, ipopt, knots, limits, obstacles, protocols,
               settings
model          robot, robot_data, symbolic, compose, collision, freefloating
scenario       scenario
record         record, verdict, trajectory, exchange
planning       capture, extend, steer, collocation, refine, optimize, tree, connect,
               search, shorten, planner
timing         timescale, topp, retime
simulation     dynamics, simulate
orchestration  pipeline, problems, batch, template
views          viz
entry          cli
=============  ===============================================================

The workflow in a few lines::

    from reactionless_pin import plan_scenario, retime_trajectory

    outcome = plan_scenario("planar_table1")
    outcome.trajectory.save("traj.npz")
    retimed = retime_trajectory(outcome.robot, outcome.trajectory, 12.0).trajectory
    print(retimed.check(outcome.robot).format())

:func:`plan_scenario`, :func:`load_scenario`, :func:`retime_trajectory`,
:class:`Scenario` and :class:`CollisionModel` are imported on first use: their
modules load the collision and NLP libraries, which a bare ``import
reactionless_pin`` does not need.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("reactionless_pin")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from .capture import CaptureState, solve_capture
from .errors import ReactionlessError
from .limits import Limits
from .planner import PlanResult, plan
from .record import PlanRecord
from .robot import SpaceRobot
from .settings import PlannerSettings
from .trajectory import CheckReport, Trajectory

#: Exports imported on first use, by the module that defines them.
_LAZY = {
    "CollisionModel": "collision",
    "Scenario": "scenario",
    "load_scenario": "scenario",
    "plan_scenario": "pipeline",
    "retime_trajectory": "retime",
}

__all__ = [
    "CaptureState",
    "CheckReport",
    "CollisionModel",
    "Limits",
    "PlanRecord",
    "PlanResult",
    "PlannerSettings",
    "ReactionlessError",
    "Scenario",
    "SpaceRobot",
    "Trajectory",
    "__version__",
    "load_scenario",
    "plan",
    "plan_scenario",
    "retime_trajectory",
    "solve_capture",
]


def __getattr__(name: str):
    """Import a lazy export (PEP 562); AttributeError for any other name."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
