"""Atomic outputs: a failed or interrupted command leaves no file, partial or temporary.

Every command that writes (plan, retime, replay --html, plot, simulate
--torques-out, compose) goes through a temporary file in the destination folder
(``.NAME.*.tmp``) renamed at the end. The commands run as a user runs them: the
venv's ``reactionless`` console script in a subprocess, in a folder of their own
that must look exactly as before when they fail. The planner is also stopped
mid-run with SIGINT and SIGTERM.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin import cli
from reactionless_pin.capture import start_com
from reactionless_pin.extend import Extender, KnotState
from reactionless_pin.files import atomic_write
from reactionless_pin.limits import Limits
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.scenario import BUILTIN_SCENARIOS
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_START
from .urdf_factory import SMALL_SPATIAL, dual_arm_urdf

REACTIONLESS = Path(sys.executable).with_name("reactionless")
ENV = dict(os.environ, PYTHONUNBUFFERED="1")
INTERRUPTED = "reactionless: interrupted; no output written"


def run(folder: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(REACTIONLESS), *args],
        cwd=folder,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def listing(folder: Path) -> dict[str, bytes]:
    """Every file in the folder (hidden ones included) with its content."""
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def assert_failed_cleanly(result, code: int, before: dict[str, bytes], folder: Path) -> None:
    """Exit ``code``, one line on stderr, and the folder exactly as before."""
    assert result.returncode == code, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("reactionless: error: "), result.stderr
    assert listing(folder) == before  # no output, no .NAME.*.tmp, old files untouched


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def trajectory_file(tmp_path_factory) -> Path:
    """A 1 s reactionless descent of the planar robot from rest, with its metadata."""
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    limits = Limits.for_robot(robot, 1.0, 10.0)
    ext = Extender(robot, limits)
    knots = [KnotState(TABLE1_CAPTURE, np.zeros(6), np.zeros(6))]
    for _ in range(10):
        edge = ext.extend(knots[-1], TABLE1_START)
        knots += [KnotState(*k) for k in zip(edge.theta, edge.w, edge.a, strict=True)]
    q, w, a = (np.array([getattr(k, f) for k in knots]) for f in ("theta", "w", "a"))
    meta = {
        "urdf": str(robot.urdf_path),
        "planar": True,
        "limits": {"acceleration": [1.0] * 6, "jerk": [10.0] * 6, "velocity": [1.0] * 6},
        "start": TABLE1_CAPTURE.tolist(),
    }
    com = start_com(robot, TABLE1_CAPTURE)
    traj = Trajectory.from_knots(robot, 0.01 * np.arange(len(knots)), q, w, a, com, meta)
    return traj.save(tmp_path_factory.mktemp("traj") / "descent.npz")


@pytest.fixture
def workdir(tmp_path, trajectory_file) -> Path:
    """A folder with a trajectory, a spatial URDF (the wrong robot) and an old output."""
    (tmp_path / "traj.npz").write_bytes(trajectory_file.read_bytes())
    (tmp_path / "spatial.urdf").write_text(dual_arm_urdf(**SMALL_SPATIAL))
    (tmp_path / "old.npz").write_bytes(b"the previous result")
    return tmp_path


def scenario_text(**planner) -> str:
    """planar_table1 with its URDF by built-in name and the [planner] entries replaced."""
    lines = []
    for line in (BUILTIN_SCENARIOS / "planar_table1.toml").read_text().splitlines():
        key = line.split("=")[0].strip()
        if key == "urdf":
            line = 'urdf = "planar_dual_arm"'
        elif key in planner:
            line = f"{key} = {planner[key]}"
        lines.append(line)
    return "\n".join(lines) + "\n"


# ------------------------------------------------------ failures leave nothing
def test_plan_with_a_bad_scenario(workdir):
    (workdir / "bad.toml").write_text(scenario_text().replace("goal_bias", "goal_bais"))
    before = listing(workdir)
    result = run(workdir, "plan", "bad.toml", "--out", "plan.npz")
    assert_failed_cleanly(result, 2, before, workdir)
    assert "goal_bais" in result.stderr


def test_plan_that_fails_to_connect_overwrites_nothing(workdir):
    # Slow limits and a 0.3 s budget: the tree cannot reach the start (exit 1).
    text = scenario_text(time_limit="0.3", goal_bias="0.3")
    text = text.replace("acceleration = 1.0", "acceleration = 0.05")
    (workdir / "short.toml").write_text(text.replace("jerk = 10.0", "jerk = 0.2"))
    before = listing(workdir)
    result = run(workdir, "plan", "short.toml", "--out", "old.npz")
    assert_failed_cleanly(result, 1, before, workdir)
    assert "planning failed" in result.stderr


def test_retime_to_an_infeasible_duration(workdir):
    before = listing(workdir)
    for out in ("retimed.npz", "old.npz"):
        result = run(workdir, "retime", "traj.npz", "--duration", "0.05", "--out", out)
        assert_failed_cleanly(result, 2, before, workdir)
        assert "the limits allow no less than" in result.stderr  # the proved bound


@pytest.mark.parametrize(
    "args",
    [
        ("replay", "traj.npz", "--robot", "spatial.urdf", "--html", "replay.html"),
        ("plot", "traj.npz", "--robot", "spatial.urdf", "--out", "fig.png"),
        ("plot", "traj.npz", "--out", "missing/fig.png"),
        ("simulate", "traj.npz", "--robot", "spatial.urdf", "--torques-out", "tau.npz"),
        ("simulate", "traj.npz", "--torques-out", "missing/tau.npz"),
        ("compose", "z1", "--out", "missing/robot.urdf"),
        ("compose", "z1", "--out", "robot.urdf", "--base-mass", "-1"),
    ],
    ids=lambda args: " ".join(args[:1] + args[-2:]),
)
def test_failing_writers_leave_nothing(workdir, args):
    before = listing(workdir)
    assert_failed_cleanly(run(workdir, *args), 2, before, workdir)


# ------------------------------------------------------------- interruptions
def _handles_sigterm(pid: int) -> bool:
    """Whether the process has installed its SIGTERM handler (cli.main did, after parsing)."""
    status = Path(f"/proc/{pid}/status").read_text()
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


def _cpu_seconds(pid: int) -> float:
    """CPU time (user + system) the process has used [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_planner_exits_promptly_and_writes_nothing(tmp_path, signum):
    # Slow limits, goal_bias 0.3, no steering and no optimization: the search runs for its
    # whole 60 s budget. (With steering it now plans in 3 s, since an extend step is
    # refused only on a proof about the step itself; and an IPOPT solve, which CasADi
    # interrupts with a warning of its own on stderr, would be what the signal meets.)
    planner = "0.3\nexact_start = false\noptimize = false"
    text = scenario_text(time_limit="60.0", goal_bias=planner)
    text = text.replace("acceleration = 1.0", "acceleration = 0.05")
    (tmp_path / "slow.toml").write_text(text.replace("jerk = 10.0", "jerk = 0.2"))
    before = listing(tmp_path)
    proc = subprocess.Popen(
        [str(REACTIONLESS), "plan", "slow.toml", "--out", "plan.npz", "--json"],
        cwd=tmp_path,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # Mid-run, whatever the machine's load: 1.5 s of CPU time, of which start-up up
        # to the planner's first nodes takes ~0.85 s. (Earlier, during the lazy imports of
        # `plan`, trimesh's `except BaseException` import guards swallow the interrupt.)
        while proc.poll() is None and not (
            _handles_sigterm(proc.pid) and _cpu_seconds(proc.pid) >= 1.5
        ):
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()  # still planning
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=5)  # prompt: within 5 s of the signal
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130  # cli.main: KeyboardInterrupt (SIGTERM is mapped to it)
    assert err.splitlines() == [INTERRUPTED] and out == ""
    assert listing(tmp_path) == before


# ------------------------------------------------- atomic_write, in process
def _half_then(action):
    """A writer that writes half of the data, then does ``action``."""

    def write(handle):
        handle.write(b"x" * 4096)
        handle.flush()
        action()
        handle.write(b"never")

    return write


def _raise():
    raise OSError("disk full")


@pytest.mark.parametrize(
    "action, error",
    [
        (_raise, OSError),
        (lambda: os.kill(os.getpid(), signal.SIGINT), KeyboardInterrupt),
        (lambda: os.kill(os.getpid(), signal.SIGTERM), KeyboardInterrupt),
    ],
    ids=["error", "SIGINT", "SIGTERM"],
)
def test_atomic_write_interrupted_midway_leaves_the_old_file(tmp_path, action, error):
    target = tmp_path / "out.npz"
    target.write_bytes(b"old")
    # The handlers of the command line (a test runner may have replaced SIGINT's).
    previous = (
        signal.signal(signal.SIGINT, signal.default_int_handler),
        signal.signal(signal.SIGTERM, cli._on_signal),
    )
    try:
        with pytest.raises(error):
            atomic_write(target, _half_then(action))
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
    assert listing(tmp_path) == {"out.npz": b"old"}
