"""check, simulate, replay and plot on a file another program wrote (cli/common.load_trajectory).

The file has t, q, joint_names, metadata of another layout and no limits: the
limits come from the URDF and ``--acceleration``/``--jerk``; what the file lacked
is computed and noted, the metadata it does not know ignored with a note.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from reactionless_pin.cli import main
from reactionless_pin.pipeline import plan_scenario

OTHER_META = {"generator": "other-planner 2.1", "units": "SI"}
#: The first 1.5 s of a planned motion: a valid file, and a short simulation.
SAMPLES = 151


@pytest.fixture(scope="module")
def planned():
    traj = plan_scenario("planar_table1").trajectory
    return {key: getattr(traj, key)[:SAMPLES] for key in ("t", "q", "qd", "qdd", "base")}, traj


def foreign(tmp_path, planned, *keys):
    arrays, traj = planned
    path = tmp_path / "foreign.npz"
    extra = {key: arrays[key] for key in keys}
    np.savez(path, t=arrays["t"], q=arrays["q"], joint_names=np.array(traj.joint_names),
             meta=np.array(json.dumps(OTHER_META)), **extra)  # fmt: skip
    return path


def test_check_and_simulate_from_the_command_line(tmp_path, planned):
    """The done-when: another tool's metadata, no limits, checked and simulated."""
    path = foreign(tmp_path, planned, "qd", "qdd", "base")
    cli = [sys.executable, "-m", "reactionless_pin.cli"]

    def run(*args):
        return subprocess.run([*cli, *args], capture_output=True, text=True, timeout=300)

    proc = run("check", str(path), "--robot", "planar_dual_arm")
    assert proc.returncode == 2 and "--acceleration VALUE --jerk VALUE" in proc.stderr
    proc = run("check", str(path), "--robot", "planar_dual_arm", "--acceleration", "1",
               "--jerk", "10")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    ignored = "metadata keys this toolkit does not read are ignored: generator, units"
    assert f"note              {ignored}" in proc.stdout
    assert proc.stdout.splitlines()[-1] == "verdict           ok"
    torques = tmp_path / "torques.npz"
    proc = run("simulate", str(path), "--robot", "planar_dual_arm", "--torques-out", str(torques))
    assert proc.returncode == 0, proc.stderr
    assert "base rate" in proc.stdout and torques.is_file()
    assert f"reactionless: note: {path}: {ignored}" in proc.stderr


def test_t_q_and_names_only(tmp_path, planned, capsys):
    path = foreign(tmp_path, planned)
    code = main(["check", str(path), "--robot", "planar_dual_arm", "--acceleration", "1",
                 "--jerk", "10", "--json"])  # fmt: skip
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["ok"], report  # the spline's velocities of a reactionless plan
    assert [note.split(":")[0] for note in report["notes"]] == [
        "qd is not in the file",
        "qdd is not in the file",
        "base is not in the file",
        "metadata keys this toolkit does not read are ignored",
    ]
    # The spline's derivative of a reactionless motion: the base rate is its error, within
    # the foreign default of 1e-6 rad/s.
    assert report["max_base_rate"] <= 1e-6
    skipped = {g["key"] for g in report["gates"] if g["passed"] is None}
    assert {"qd_consistency", "qdd_consistency", "base_position", "clearance"} <= skipped


def test_replay_and_plot(tmp_path, planned, capsys):
    path = foreign(tmp_path, planned, "qd")
    html, png = tmp_path / "r.html", tmp_path / "f.png"
    assert main(["replay", str(path), "--robot", "planar_dual_arm", "--html", str(html)]) == 0
    assert main(["plot", str(path), "--robot", "planar_dual_arm", "--out", str(png),
                 "--acceleration", "1", "--jerk", "10"]) == 0  # fmt: skip
    assert html.stat().st_size > 0 and png.stat().st_size > 0
    err = capsys.readouterr().err
    assert err.count("qdd is not in the file") == 2 and "qd is not" not in err


def test_a_malformed_contracted_field_exits_2_naming_it(tmp_path, planned, capsys):
    arrays, traj = planned
    path = tmp_path / "bad.npz"
    np.savez(path, t=arrays["t"], q=arrays["q"], joint_names=np.array(traj.joint_names),
             meta=np.array(json.dumps({"limits": {"max_velocity": 2.0}})))  # fmt: skip
    assert main(["check", str(path), "--robot", "planar_dual_arm"]) == 2
    assert "'meta.limits.acceleration' is missing" in capsys.readouterr().err


def test_a_file_that_is_not_an_npz_is_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "notes.npz"
    path.write_text("not an archive")
    assert main(["check", str(path), "--robot", "planar_dual_arm"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not an .npz file" in err and "pickle" not in err
