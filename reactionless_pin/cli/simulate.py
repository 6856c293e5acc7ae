"""``reactionless simulate TRAJ.npz``: fly a trajectory on the free-floating dynamics.

Exit code 1 if a planned or simulated torque exceeds a URDF effort limit.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

from .common import add_flags, add_trajectory, load_trajectory, print_json


def register(subparsers) -> None:
    """Add ``simulate`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    from ..settings import SIMULATION_CONTROLLERS, SIMULATION_STEP

    p = subparsers.add_parser(
        "simulate",
        help="fly a trajectory on the free-floating dynamics: base attitude, tracking, torques",
        description=(
            "Integrate the full free-floating dynamics (Pinocchio ABA, zero gravity, RK4 on the "
            "manifold) while joint controllers track the trajectory; compute the planned joint "
            "torques (saved beside the trajectory) and compare peaks with the URDF effort limits. "
            "Exit code 1 if a torque exceeds an effort limit."
        ),
    )
    add_trajectory(p)
    p.add_argument("--controller", choices=SIMULATION_CONTROLLERS, default="computed-torque")
    p.add_argument(
        "--noise",
        type=float,
        default=0.0,
        metavar="STD",
        help="std of Gaussian noise on measured joint positions [rad] and velocities [rad/s]",
    )
    p.add_argument("--delay", type=float, default=0.0, metavar="S", help="torque delay [s]")
    p.add_argument(
        "--dt", type=float, default=SIMULATION_STEP, metavar="S", help="integration step [s]"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    p.add_argument("--kp", type=float, default=None, help="proportional gain (see Gains)")
    p.add_argument("--kd", type=float, default=None, help="derivative gain (see Gains)")
    p.add_argument(
        "--feedforward", action="store_true", help="pd: add the planned inverse-dynamics torque"
    )
    p.add_argument(
        "--true-robot",
        metavar="URDF",
        help="fly on this model's dynamics (the same robot, other masses or inertias) while "
        "the controllers compute with the plan's",
    )
    p.add_argument(
        "--torques-out",
        type=Path,
        default=None,
        metavar="PATH",
        help="planned torques (.npz); default: beside the trajectory, NAME_torques.npz",
    )
    add_flags(p, "json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Save the planned torques, simulate, report; exit code 1 if an effort limit is exceeded."""
    from ..dynamics import EffortLimitWarning, joint_torques, save_torques, torques_path
    from ..freefloating import FreeFloatingModel
    from ..robot import SpaceRobot
    from ..simulate import simulate

    traj, robot = load_trajectory(args)
    plant = None
    if args.true_robot is not None:
        plant = FreeFloatingModel(SpaceRobot.from_urdf(args.true_robot))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EffortLimitWarning)  # reported below instead
        profile = joint_torques(robot, traj)
    report = simulate(
        robot,
        traj,
        controller=args.controller,
        dt=args.dt,
        noise_std=args.noise,
        torque_delay=args.delay,
        seed=args.seed,
        gains=gains_from(args),
        feedforward=args.feedforward,
        plant=plant,
    )
    torques_file = save_torques(args.torques_out or torques_path(args.trajectory), profile)
    exceeded = sorted(set(profile.exceeded) | set(report.exceeded))
    if args.json:
        print_json(
            {
                "trajectory": str(args.trajectory),
                "torques_file": str(torques_file),
                "planned_torques": profile.to_dict(),
                "simulation": report.to_dict(),
                "effort_limits_exceeded": exceeded,
            }
        )
    else:
        _print_report(report, profile, torques_file, exceeded)
    return 1 if exceeded else 0


def gains_from(args: argparse.Namespace, controller: str | None = None):
    """``--kp``/``--kd`` over the default gains of the controller (``args.controller``
    unless given); None if neither is given."""
    from ..simulate import DEFAULT_GAINS, Gains

    if args.kp is None and args.kd is None:
        return None
    default = DEFAULT_GAINS[controller or args.controller]
    return Gains(
        default.kp if args.kp is None else args.kp, default.kd if args.kd is None else args.kd
    )


def _print_report(report, profile, torques_file: Path, exceeded: list[str]) -> None:
    """The simulation report and a table of peak torques against the effort limits."""
    print(report.format())
    print(f"torques [N m]     planned (inverse dynamics) -> {torques_file}")
    print(f"  {'joint':<16} {'planned':>9} {'simulated':>10} {'limit':>8} {'ratio':>6}")
    for i, name in enumerate(profile.joint_names):
        lim = profile.effort_limit[i]
        peak = max(profile.peak[i], report.peak_torque[i])
        flag = "  EXCEEDED" if peak > lim else ""
        print(
            f"  {name:<16} {profile.peak[i]:>9.3f} {report.peak_torque[i]:>10.3f} "
            f"{lim:>8.3g} {peak / lim:>6.3f}{flag}"
        )
    if exceeded:
        print(
            f"WARNING: effort limits exceeded by {', '.join(exceeded)}; retime the "
            f"trajectory to a longer duration or lower the acceleration limits"
        )
