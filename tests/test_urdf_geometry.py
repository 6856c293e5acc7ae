"""The URDF collision reader against yourdfpy, the parser it replaced, and its errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from reactionless_pin.errors import RobotError
from reactionless_pin.robot_data import robots_dir
from reactionless_pin.urdf_geometry import read_geometry

ROOT = Path(__file__).resolve().parents[1]


#: example-robot-data files that are not valid URDF: ur3.urdf names no robot (neither
#: Pinocchio nor yourdfpy reads it).
INVALID = {"ur3.urdf"}


def _urdfs() -> list[Path]:
    """The built-in robots and every valid example-robot-data URDF."""
    theirs = [p for p in sorted(robots_dir().glob("*/urdf/*.urdf")) if p.name not in INVALID]
    return sorted((ROOT / "robots" / "urdf").glob("*.urdf")) + theirs


def _yourdfpy(path: Path):
    return yourdfpy.URDF.load(
        str(path),
        build_scene_graph=False,
        build_collision_scene_graph=False,
        load_meshes=False,
        load_collision_meshes=False,
    ).robot


def _their_shape(geometry) -> tuple:
    if geometry.box is not None:
        return "box", list(geometry.box.size), "", None
    if geometry.cylinder is not None:
        return "cylinder", [geometry.cylinder.radius, geometry.cylinder.length], "", None
    if geometry.sphere is not None:
        return "sphere", [geometry.sphere.radius], "", None
    scale = geometry.mesh.scale
    return "mesh", [], geometry.mesh.filename, None if scale is None else np.asarray(scale).tolist()


@pytest.mark.parametrize("path", _urdfs(), ids=lambda p: p.name)
def test_reads_what_yourdfpy_reads_bit_for_bit(path):
    """Links, joints, shapes and origins equal yourdfpy's, origins to the last bit.

    Bit-identity (not a tolerance) because the collision model built on this reader
    must give the same distances as the one built on yourdfpy did (the plans' goldens).
    """
    theirs, ours = _yourdfpy(path), read_geometry(path)
    assert ours.links == tuple(link.name for link in theirs.links)
    assert [(j.type, j.parent, j.child) for j in ours.joints] == [
        (j.type, j.parent, j.child) for j in theirs.joints
    ]
    elements = [(link.name, c) for link in theirs.links for c in link.collisions]
    assert len(ours.collisions) == len(elements)
    for (link, collision), element in zip(elements, ours.collisions, strict=True):
        assert element.link == link
        origin = np.eye(4) if collision.origin is None else collision.origin
        assert np.array_equal(element.origin, origin)
        scale = element.shape.scale
        mine = (
            element.shape.kind,
            element.shape.size.tolist(),
            element.shape.filename,
            None if scale is None else np.asarray(scale).tolist(),
        )
        assert mine == _their_shape(collision.geometry)


def _write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "robot.urdf"
    path.write_text(f'<robot name="r"><link name="base"/>{body}</robot>')
    return path


def test_rotation_is_the_urdf_roll_pitch_yaw(tmp_path):
    """An rpy origin is Rz(yaw) Ry(pitch) Rx(roll): checked on a rotated axis."""
    path = _write(
        tmp_path,
        '<link name="a"><collision><origin xyz="1, 2, 3" rpy="0 0 1.5707963267948966"/>'
        '<geometry><box size="1,2,3"/></geometry></collision></link>',
    )
    (element,) = read_geometry(path).collisions
    np.testing.assert_allclose(element.origin[:3, :3] @ [1.0, 0, 0], [0, 1, 0], atol=1e-15)
    assert element.origin[:3, 3].tolist() == [1.0, 2.0, 3.0]
    assert element.shape.size.tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('<link name="a"><collision/></link>', "link 'a' has a <collision> without box"),
        (
            '<link name="a"><collision><geometry><capsule radius="1"/></geometry></collision>'
            "</link>",
            "without box, cylinder, sphere or mesh",
        ),
        ('<link name="a"><collision><geometry><box/></geometry></collision></link>', "'size'"),
        (
            '<link name="a"><collision><geometry><sphere radius="x"/></geometry></collision>'
            "</link>",
            "could not convert",
        ),
        ('<joint name="j" type="fixed"><child link="base"/></joint>', "no <parent link=...>"),
    ],
)
def test_bad_elements_raise_one_robot_error(tmp_path, body, message):
    with pytest.raises(RobotError, match="does not parse for collision") as caught:
        read_geometry(_write(tmp_path, body))
    assert message in str(caught.value)


def test_a_file_that_is_not_xml_raises(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text("<robot")
    with pytest.raises(RobotError, match="robot.urdf.*does not parse for collision"):
        read_geometry(path)
