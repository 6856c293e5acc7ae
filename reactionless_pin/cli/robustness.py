"""``reactionless robustness TRAJ.npz``: how far the base turns when the mass model is off.

Replays the plan's joint motion on models drawn within the given mass-property errors
(:mod:`reactionless_pin.robustness`) and reports the attitude change at capture and the
peak base rate (median, 95th percentile, maximum) and the errors that cause most of it;
``--true-robot`` replays it on one given model instead. ``--replay computed-torque`` (or
``pd``) flies it through the joint controllers of ``simulate`` instead of moving the
joints exactly as planned.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import (
    add_flags,
    add_trajectory,
    load_trajectory,
    print_json,
    progress_bar,
    show_progress,
)

#: The error flags: name → (ModelErrors field, relative?, help).
ERRORS = {
    "bus-mass": ("bus_mass", True, "bus mass error, e.g. 5%%"),
    "bus-inertia": ("bus_inertia", True, "error of each principal moment of the bus, e.g. 10%%"),
    "bus-com": ("bus_com", False, "error of each coordinate of the bus's COM [m], e.g. 0.01"),
    "link-mass": ("link_mass", True, "mass error of every other link, e.g. 5%%"),
    "link-inertia": ("link_inertia", True, "principal-moment error of every other link"),
    "link-com": ("link_com", False, "COM coordinate error of every other link [m]"),
}


def register(subparsers) -> None:
    """Add ``robustness`` to the ``reactionless`` parser (``subparsers``: add_subparsers')."""
    from ..settings import SIMULATION_CONTROLLERS

    p = subparsers.add_parser(
        "robustness",
        help="replay a plan on models with mass-property errors: how far the base turns",
        description=(
            "Sample models whose masses, centres of mass and inertias are off by up to the "
            "given bounds (uniformly, independently), replay the plan's joint motion on each "
            "(the base moves as zero momentum dictates) and report the base attitude change "
            "at capture, the peak base rate and the errors that matter most."
        ),
    )
    add_trajectory(p)
    for flag, (_, relative, text) in ERRORS.items():
        p.add_argument(f"--{flag}", type=_relative if relative else _metres, default=0.0,
                       metavar="E", help=text)  # fmt: skip
    p.add_argument("--samples", type=int, default=500, help="models to sample (default 500)")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="replay the models on N local processes (default 1: this one); same result",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="replay the models on the Dask cluster of this scheduler (tcp://host:8786)",
    )
    p.add_argument(
        "--true-robot", metavar="URDF", help="replay on this model only (a URDF or built-in)"
    )
    p.add_argument(
        "--replay",
        choices=("kinematic", *SIMULATION_CONTROLLERS),
        default="kinematic",
        help="kinematic (default): the joints move exactly as planned; computed-torque or pd: "
        "they follow the plan through simulate's controllers, which compute with the nominal "
        "model, on each sampled model's dynamics (~100x slower)",
    )
    p.add_argument(
        "--dt",
        type=float,
        metavar="S",
        help="tracked replay: longest integration step [s] (default: one per plan sample)",
    )
    p.add_argument("--feedforward", action="store_true", help="pd replay: add the planned torque")
    p.add_argument("--kp", type=float, help="tracked replay: proportional gain (see simulate)")
    p.add_argument("--kd", type=float, help="tracked replay: derivative gain (see simulate)")
    p.add_argument("--out", type=Path, help="the samples and sensitivities (.npz)")
    p.add_argument("--plot", type=Path, help="histogram and worst case (.png)")
    add_flags(p, "json", "quiet")
    p.set_defaults(func=run)


def _relative(text: str) -> float:
    """'5%' or '0.05' → 0.05."""
    try:
        return float(text[:-1]) / 100.0 if text.endswith("%") else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a relative error: {text!r} (e.g. 5% or 0.05)"
        ) from None


def _metres(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a distance in metres: {text!r} (e.g. 0.01)"
        ) from None


def run(args: argparse.Namespace) -> int:
    """Sample, replay, report; exit code 0 (bad input raises: exit code 2)."""
    from ..robustness import ModelErrors, Replay, TrackedReplay, study

    tracking = _tracking(args)
    traj, robot = load_trajectory(args)
    if args.true_robot is not None:
        _print(args, _on_true_robot(args, traj, robot, tracking))
        return 0
    errors = ModelErrors(**{field: getattr(args, flag.replace("-", "_"))
                            for flag, (field, _, _) in ERRORS.items()})  # fmt: skip
    errors.validate()
    if tracking is None:
        replay = Replay(robot, traj.t, traj.q, traj.qd, traj.joint_names)
    else:
        replay = TrackedReplay(robot, traj, tracking)
    bar = progress_bar(args.samples, "model") if show_progress(args) else None
    progress = None if bar is None else lambda done: bar.update(done - bar.n)
    try:
        result = study(
            replay,
            errors,
            samples=args.samples,
            seed=args.seed,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=progress,
        )
    finally:
        if bar is not None:
            bar.close()
    if args.out is not None:
        _save(args.out, result)
    if args.plot is not None:
        _plot(args.plot, result)
    _print(args, result.summary())
    return 0


def _tracking(args: argparse.Namespace):
    """The tracked replay's settings, None for the kinematic replay.

    Raises:
        InputError: ``--dt``, ``--kp``, ``--kd`` or ``--feedforward`` without a replay
            they apply to.
    """
    from ..errors import InputError
    from ..robustness import Tracking
    from .simulate import gains_from

    if args.replay == "kinematic":
        if args.dt is not None or args.feedforward or args.kp is not None or args.kd is not None:
            raise InputError("--dt, --kp, --kd and --feedforward apply to a tracked replay: "
                             "add --replay computed-torque or --replay pd")  # fmt: skip
        return None
    tracking = Tracking(args.replay, dt=args.dt, gains=gains_from(args, args.replay),
                        feedforward=args.feedforward)  # fmt: skip
    tracking.validate()
    return tracking


def _on_true_robot(args: argparse.Namespace, traj, robot, tracking) -> dict:
    """The plan replayed on the ``--true-robot`` model alone (kinematic or tracked)."""
    from ..freefloating import FreeFloatingModel
    from ..robot import SpaceRobot
    from ..robustness import fly, replay_on

    true = SpaceRobot.from_urdf(args.true_robot)
    result = {"true_robot": str(args.true_robot), "replay": args.replay}
    if tracking is None:
        angle, rate = replay_on(true, traj.t, traj.q, traj.qd, traj.joint_names)
        return {**result, "attitude_change": float(angle[-1]), "peak_rate": float(rate.max())}
    report = fly(robot, traj, tracking, FreeFloatingModel(true))
    return {**result, "attitude_change": report.attitude_change,
            "peak_rate": report.max_base_rate, "tracking_error": report.tracking_error}  # fmt: skip


def _print(args: argparse.Namespace, summary: dict) -> None:
    if args.json:
        print_json(summary)
        return
    tracked = summary["replay"] != "kinematic"
    if "true_robot" in summary:
        print(f"on {summary['true_robot']} ({summary['replay']} replay): attitude change at "
              f"capture {summary['attitude_change']:.3e} rad, peak base rate "
              f"{summary['peak_rate']:.3e} rad/s")  # fmt: skip
        if tracked:
            print(f"tracking error {summary['tracking_error']:.3e} rad (max |theta - plan|)")
        return
    a, r = summary["attitude_change"], summary["peak_rate"]
    print(f"{summary['samples']} models (seed {summary['seed']}), {summary['replay']} replay")
    linear = "linear prediction of the kinematic replay" if tracked else "linear prediction"
    print(
        f"attitude change at capture [rad]: median {a['median']:.3e}, 95% {a['p95']:.3e}, "
        f"max {a['max']:.3e} ({linear} 95% {summary['linear_attitude_p95']:.3e})"
    )
    print(f"peak base rate [rad/s]: median {r['median']:.3e}, 95% {r['p95']:.3e}, "
          f"max {r['max']:.3e}")  # fmt: skip
    if tracked:
        e = summary["tracking_error"]
        print(f"tracking error [rad]: median {e['median']:.3e}, 95% {e['p95']:.3e}, "
              f"max {e['max']:.3e}")  # fmt: skip
    for item in summary["ranking"]:
        print(f"  {100 * item['share']:5.1f} % of the variance: {item['error']}")


def _save(path: Path, result) -> None:
    import numpy as np

    from ..files import atomic_write

    arrays = {"attitude": result.attitude, "peak_rate": result.peak_rate, "t": result.t,
              "worst": result.worst, "sensitivity": result.sensitivity,
              "names": np.array(result.names), "shares": result.shares,
              "replay": np.array(result.replay)}  # fmt: skip
    if result.tracking_error is not None:
        arrays["tracking_error"] = result.tracking_error
    atomic_write(path, lambda f: np.savez(f, **arrays))


def _plot(path: Path, result) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..files import atomic_write

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    left.hist(result.attitude, bins=30)
    left.set(xlabel="attitude change at capture [rad]", ylabel="models")
    right.plot(result.t, result.worst)
    right.set(xlabel="t [s]", ylabel="attitude of the worst model [rad]")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    plt.close(fig)
