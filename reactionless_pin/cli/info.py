"""``reactionless info URDF [--scenario S]``: joints in order, masses, null-space dimension."""

from __future__ import annotations

import argparse
import sys

from .common import add_flags, print_json


def register(subparsers) -> None:
    """Add ``info`` to the ``reactionless`` parser (``subparsers``: from ``add_subparsers``)."""
    p = subparsers.add_parser("info", help="joints, masses and null-space dimension of a URDF")
    p.add_argument("urdf", help="URDF file or built-in robot name")
    p.add_argument(
        "--scenario", help="also check its capture configuration for a dynamic singularity"
    )
    add_flags(p, "json")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the robot's description (and the capture's singularity check); exit code 0."""
    from ..robot import SpaceRobot

    robot = SpaceRobot.from_urdf(args.urdf)
    info = robot_info(robot, _capture_singularity(args.scenario, robot))
    if args.json:
        print_json(info)
    else:
        _print_info(info, robot)
    return 0


def robot_info(robot, capture: dict | None) -> dict:
    """What ``info`` reports of a robot: joints with their limits, masses, null space."""
    model = robot.model
    return {
        "urdf": str(robot.urdf_path),
        "planar": robot.planar,
        "plane_normal": None if robot.plane_normal is None else robot.plane_normal.tolist(),
        "joints": [
            {
                "name": name,
                "lower": float(robot.lower[i]),
                "upper": float(robot.upper[i]),
                "velocity": float(robot.velocity_limit[i]),
                "effort": float(robot.effort_limit[i]),
            }
            for i, name in enumerate(robot.joint_names)
        ],
        "body_masses": {model.names[i]: model.inertias[i].mass for i in range(1, model.njoints)},
        "total_mass": robot.total_mass,
        "reaction_constraints": robot.n_constraints,
        "null_space_dimension": robot.null_space_dimension(),
        "capture": capture,
    }


def _capture_singularity(scenario: str | None, robot) -> dict | None:
    """With a scenario: the smallest singular value of [J; R] at its capture configuration."""
    if not scenario:
        return None
    from ..capture import (
        SINGULARITY_WARNING,
        solve_capture_configuration,
        stacked_singular_values,
    )
    from ..scenario import load_scenario, validate_against

    sc = load_scenario(scenario)
    validate_against(sc, robot)
    cap, frames = sc.capture, list(sc.robot.end_effectors)
    theta = cap.joints
    if theta is None:  # the configuration only: the velocity may be what the singularity spoils
        theta = solve_capture_configuration(
            robot, sc.start, frames, cap.ee_position, cap.ee_orientation
        )
    sv = stacked_singular_values(robot, theta, frames)
    return {
        "scenario": sc.name,
        "smallest_singular_value": float(sv[-1]),
        "near_singularity": bool(sv[-1] < SINGULARITY_WARNING),
        "threshold": SINGULARITY_WARNING,
    }


def _print_info(info: dict, robot) -> None:
    """The human-readable form of :func:`robot_info`; a near-singular capture warns on stderr."""
    print(f"robot        {info['urdf']}")
    kind = f"planar (normal {info['plane_normal']})" if info["planar"] else "spatial"
    print(f"kind         {kind}")
    print(f"total mass   {info['total_mass']:.3f} kg")
    print(f"joints       {robot.n} (in order):")
    for j in info["joints"]:
        print(
            f"  {j['name']:<20} [{j['lower']:+.4f}, {j['upper']:+.4f}] rad, "
            f"{j['velocity']:.3g} rad/s, {j['effort']:.3g} N m"
        )
    print("body masses:")
    for name, mass in info["body_masses"].items():
        print(f"  {name:<20} {mass:.3f} kg")
    print(
        f"null space   dimension {info['null_space_dimension']} "
        f"({robot.n} joints - {robot.n_constraints} base-rotation constraints)"
    )
    singular = info["capture"]
    if singular is None:
        return
    print(
        f"capture      smallest singular value of [J; R] (unit rows) "
        f"{singular['smallest_singular_value']:.3e} at the capture of {singular['scenario']}"
    )
    if singular["near_singularity"]:
        print(
            f"warning: the capture configuration is near a dynamic singularity (smallest "
            f"singular value {singular['smallest_singular_value']:.3e} < "
            f"{singular['threshold']:g}); move the capture state away from it",
            file=sys.stderr,
        )
