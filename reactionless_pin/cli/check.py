"""``reactionless check TRAJ.npz``: the independent check of a trajectory file — the verdict.

Every promise is a gate with its bound (:mod:`reactionless_pin.verdict`): the base
rate at the samples and between them, the attitude change, the samples'
consistency with the positions, the limits on the saved derivatives and on finite
differences, the start at rest, the start and capture states, the clearance. A file
the toolkit planned or retimed is held to the bounds it recorded (its own); a file
of another program to the documented defaults. ``--base-rate``, ``--attitude``,
``--consistency`` and ``--state-error`` set them. A file of another program may lack
``qd``/``qdd`` (finite differences), ``base`` (from the COM) and its limits
(``--acceleration``, ``--jerk``; ``--velocity`` defaults to the URDF's); the report
notes what was computed. ``--scenario`` gives what the file does not record: the
start, the capture state and the collision model (without a collision model the
clearance is reported as not checked). Exit code 0 when every gate holds, 1 when one
does not (named in the report).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_flags, add_limits, add_trajectory, given_limits, load_trajectory, print_json

#: Flags of the user-settable bounds: flag → (Tolerances fields, help).
TOLERANCE_FLAGS = {
    "base-rate": (
        ("base_rate", "base_rate_between"),
        "bound of the base angular rate at and between the samples [rad/s] (default: the "
        "file's recorded bounds, else 1e-6; the paper's motions reach ~1e-4)",
    ),
    "attitude": (("attitude",), "bound of the base attitude change [rad] (default 1e-5)"),
    "consistency": (
        ("velocity_consistency",),
        "bound of the saved velocities' difference from the positions' derivative [rad/s] "
        "(default 1e-3)",
    ),
    "state-error": (
        ("state",),
        "bound of the start speed and the start and capture errors [rad, rad/s] (default 1e-9)",
    ),
}


def register(subparsers) -> None:
    """Add ``check`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "check", help="check a trajectory: reactionless, consistent, within limits, clear"
    )
    add_trajectory(p)
    add_limits(p)
    p.add_argument(
        "--scenario",
        type=Path,
        help="scenario TOML (or built-in name) giving the start, the capture state and the "
        "collision model (default: the file's recorded scenario)",
    )
    for flag, (_, text) in TOLERANCE_FLAGS.items():
        p.add_argument(f"--{flag}", type=float, metavar="VALUE", help=text)
    add_flags(p, "json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report (with the notes on what the file lacked); exit 0 if it passes, 1 if not."""
    traj, robot = load_trajectory(args, notes=False)
    tolerances = traj.tolerances().with_bounds(
        **{
            field: getattr(args, flag.replace("-", "_"))
            for flag, (names, _) in TOLERANCE_FLAGS.items()
            for field in names
        }
    )
    options = _scenario_options(args, robot) if args.scenario else _recorded(traj, robot)
    limits = given_limits(args, traj, robot, fallback=options.pop("limits", None))
    report = traj.check(robot, limits=limits, tolerances=tolerances, **options)
    if args.json:
        print_json(report.to_dict())
    else:
        print(report.format())
    return 0 if report.ok else 1


def _recorded(traj, robot) -> dict:
    """The file's own collision model (its recorded scenario's), or why there is none."""
    collision = traj.record.collision_model(robot)
    return {"collision": collision, "unchecked_clearance": "no scenario; give --scenario"}


def _same_robot(a, b) -> bool:
    """The same joints and the same kinematics and inertias (two files of one model agree)."""
    if a.joint_names != b.joint_names or a.model.nv != b.model.nv:
        return False
    if a.urdf_path.resolve() == b.urdf_path.resolve():
        return True
    inertias = [(a.model.inertias[i], b.model.inertias[i]) for i in range(a.model.njoints)]
    placements = [
        (a.model.jointPlacements[i], b.model.jointPlacements[i]) for i in range(1, a.model.njoints)
    ]
    return all(x.isApprox(y) for x, y in inertias + placements)


def _scenario_options(args: argparse.Namespace, robot) -> dict:
    """Start, capture state, collision model and limits of ``--scenario``, for ``robot``.

    Raises:
        ScenarioError: The scenario is invalid or is not for this robot.
    """
    from ..errors import ScenarioError
    from ..pipeline import prepare
    from ..scenario import load_scenario

    sc = load_scenario(args.scenario)
    prepared = prepare(sc)
    if not _same_robot(prepared.robot, robot):
        raise ScenarioError(
            str(args.scenario),
            "robot",
            f"is {prepared.robot.urdf_path.name} (joints {prepared.robot.joint_names}), the "
            f"trajectory's robot {robot.urdf_path.name} (joints {robot.joint_names}); give the "
            f"scenario of this trajectory",
        )
    cap = prepared.capture
    return {
        "start": sc.start,
        "capture": (cap.theta, cap.theta_dot),
        "collision": prepared.collision,
        "limits": prepared.limits,
    }
