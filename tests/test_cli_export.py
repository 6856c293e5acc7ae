"""``reactionless export`` and ``import``: CSV out and back to the last bit, ROS YAML out."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from reactionless_pin.cli import main
from reactionless_pin.trajectory import Trajectory

KEYS = ("t", "q", "qd", "qdd", "base")


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "traj.npz"
    assert main(["plan", "planar_table1", "--out", str(out), "--quiet"]) == 0
    return out


def test_export_import_round_trip(planned, tmp_path, capsys):
    csv, back = tmp_path / "traj.csv", tmp_path / "back.npz"
    assert main(["export", str(planned), "--csv", str(csv)]) == 0
    assert main(["import", str(csv), "--robot", "planar_dual_arm", "--out", str(back)]) == 0
    out = capsys.readouterr().out
    assert f"wrote {csv}" in out and f"wrote {back}" in out
    a, b = Trajectory.load(planned), Trajectory.load(back)
    for key in KEYS:
        assert np.abs(getattr(a, key) - getattr(b, key)).max() <= 1e-12
    # The imported file records the robot, not the limits: check it with them given.
    assert main(["check", str(back), "--acceleration", "1", "--jerk", "10"]) == 0
    assert "verdict           ok" in capsys.readouterr().out


def test_export_ros(planned, tmp_path):
    path = tmp_path / "traj.yaml"
    assert main(["export", str(planned), "--ros", str(path)]) == 0
    message = yaml.load(path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    traj = Trajectory.load(planned)
    assert message["joint_names"] == traj.joint_names and len(message["points"]) == traj.t.size
    np.testing.assert_array_equal(message["points"][-1]["velocities"], traj.qd[-1])


def test_export_needs_one_format_and_import_a_robot(planned, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["export", str(planned)])
    assert info.value.code == 2
    with pytest.raises(SystemExit):
        main(["import", str(tmp_path / "x.csv"), "--out", str(tmp_path / "x.npz")])
    (tmp_path / "x.csv").write_text("t,q.joint1\n0.0,0.0\n")
    code = main(["import", str(tmp_path / "x.csv"), "--robot", "planar_dual_arm", "--out",
                 str(tmp_path / "x.npz")])  # fmt: skip
    assert code == 2 and "lacks the columns q.joint2" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()
