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
               meshes, native, settings, workers
model          robot, robot_data, symbolic, robust, compose, urdf_geometry, collision,
               freefloating
scenario       scenario
record         record, verdict, trajectory, exchange
planning       capture, extend, steer, collocation, refine, optimize, tree, connect,
               search, shorten, planner
timing         path, topp, timescale, retime
simulation     dynamics, simulate, robustness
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

:func:`plan_scenario`, :class:`Trajectory` and the other exports are imported on
first use: ``import reactionless_pin`` loads no numerical library (the
``reactionless`` command starts in a fraction of a second), and each export loads
only the modules it needs.
"""

from importlib import import_module

#: The package's version, the one source of it (pyproject.toml reads it from here):
#: a constant, so that no command pays ~45 ms for importlib.metadata to look it up.
__version__ = "0.1.0"

#: The exports, each imported on first use from the module that defines it: ``import
#: reactionless_pin`` (and the ``reactionless`` command's start) loads none of the
#: numerical libraries until an export is used.
_LAZY = {
    "CaptureState": "capture",
    "CheckReport": "trajectory",
    "CollisionModel": "collision",
    "Limits": "limits",
    "PlanRecord": "record",
    "PlanResult": "planner",
    "PlannerSettings": "settings",
    "ReactionlessError": "errors",
    "Scenario": "scenario",
    "SpaceRobot": "robot",
    "Trajectory": "trajectory",
    "load_scenario": "scenario",
    "plan": "planner",
    "plan_scenario": "pipeline",
    "retime_trajectory": "retime",
    "solve_capture": "capture",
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
