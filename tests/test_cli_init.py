"""``reactionless init``: the template it writes plans from the command line; files are kept."""

from __future__ import annotations

import json

import tomllib

from reactionless_pin.cli import main


def test_init_writes_a_template_that_plans(tmp_path, capsys):
    out = tmp_path / "mine.toml"
    assert main(["init", "spatial_dual_arm", "--out", str(out), "--name", "mine"]) == 0
    assert f"wrote {out}; plan it: reactionless plan {out}" in capsys.readouterr().out
    assert tomllib.loads(out.read_text())["name"] == "mine"
    traj = tmp_path / "traj.npz"
    assert main(["plan", str(out), "--out", str(traj), "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["check"]["ok"] and summary["check"]["max_base_rate"] <= 1e-12
    assert main(["check", str(traj)]) == 0


def test_init_keeps_an_existing_file_unless_forced(tmp_path, capsys):
    out = tmp_path / "mine.toml"
    out.write_text("# my edits\n")
    assert main(["init", "planar_dual_arm", "--out", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert out.read_text() == "# my edits\n"
    assert main(["init", "planar_dual_arm", "--out", str(out), "--force"]) == 0
    assert "[start.joints]" in out.read_text()


def test_init_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    assert main(["init", "no_such_robot", "--out", str(tmp_path / "x.toml")]) == 2
    assert "built-in robot: dual_z1, planar_dual_arm, spatial_dual_arm" in capsys.readouterr().err
    assert main(["init", "planar_dual_arm", "--out", str(tmp_path / "no" / "x.toml")]) == 2
    assert "output folder" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
