"""URDF text for test robots the code was never tuned for."""

from __future__ import annotations

from collections.abc import Sequence


def _box_inertia(m: float, x: float, y: float, z: float) -> str:
    return (
        f'<inertia ixx="{m * (y * y + z * z) / 12}" ixy="0" ixz="0" '
        f'iyy="{m * (x * x + z * z) / 12}" iyz="0" izz="{m * (x * x + y * y) / 12}"/>'
    )


def dual_arm_urdf(
    name: str = "test_robot",
    base_mass: float = 250.0,
    base_size: Sequence[float] = (1.2, 1.0, 0.4),
    arms: Sequence[dict] = (),
    joint_type: str = "revolute",
    com_z_offset: float = 0.0,
) -> str:
    """A base with serial arms; every joint rotates about z unless the arm says ``axes``.

    Each arm dict: ``prefix``, ``mount`` (x, y, z), ``mount_yaw`` [rad], ``lengths``,
    ``masses``, optional ``axes`` (one "x y z" string per joint) and ``ee`` (frame name).
    """
    sx, sy, sz = base_size
    parts = [
        f'<?xml version="1.0"?>\n<robot name="{name}">',
        f'<link name="bus"><inertial><mass value="{base_mass}"/>'
        f"{_box_inertia(base_mass, sx, sy, sz)}</inertial>"
        f'<collision><geometry><box size="{sx} {sy} {sz}"/></geometry></collision></link>',
    ]
    for arm in arms:
        parent = "bus"
        prefix = arm["prefix"]
        axes = arm.get("axes", ["0 0 1"] * len(arm["lengths"]))
        for k, (length, mass, axis) in enumerate(
            zip(arm["lengths"], arm["masses"], axes, strict=True)
        ):
            link = f"{prefix}l{k}"
            if k == 0:
                mx, my, mz = arm["mount"]
                origin = f'<origin xyz="{mx} {my} {mz}" rpy="0 0 {arm.get("mount_yaw", 0.0)}"/>'
            else:
                origin = f'<origin xyz="{arm["lengths"][k - 1]} 0 0"/>'
            limit = (
                '<limit lower="-3.1" upper="3.1" velocity="1.5" effort="40"/>'
                if joint_type == "revolute"
                else '<limit velocity="1.5" effort="40"/>'
            )
            parts.append(
                f'<joint name="{prefix}j{k}" type="{joint_type}"><parent link="{parent}"/>'
                f'<child link="{link}"/>{origin}<axis xyz="{axis}"/>{limit}</joint>'
            )
            parts.append(
                f'<link name="{link}"><inertial><origin xyz="{length / 2} 0 {com_z_offset}"/>'
                f'<mass value="{mass}"/>{_box_inertia(mass, length, 0.1, 0.1)}</inertial>'
                f'<collision><origin xyz="{length / 2 + 0.05} 0 0"/><geometry>'
                f'<box size="{length - 0.2} 0.1 0.1"/></geometry></collision></link>'
            )
            parent = link
        ee = arm.get("ee", f"{prefix}tip")
        parts.append(
            f'<joint name="{ee}_fix" type="fixed"><parent link="{parent}"/><child link="{ee}"/>'
            f'<origin xyz="{arm["lengths"][-1]} 0 0"/></joint><link name="{ee}"/>'
        )
    parts.append("</robot>\n")
    return "\n".join(parts)


#: A planar dual-arm robot unlike the built-in one: other masses, lengths,
#: mount points (not symmetric) and frame names.
OTHER_PLANAR = dict(
    name="other_planar",
    base_mass=250.0,
    base_size=(1.2, 1.0, 0.4),
    arms=[
        dict(
            prefix="left_",
            mount=(0.3, 0.5, 0.0),
            lengths=[0.8, 0.7, 0.5],
            masses=[9.0, 7.0, 4.0],
            ee="left_gripper",
        ),
        dict(
            prefix="right_",
            mount=(-0.2, -0.5, 0.0),
            lengths=[0.9, 0.6, 0.45],
            masses=[10.0, 6.0, 3.5],
            ee="right_gripper",
        ),
    ],
)

#: A spatial dual-arm robot: three mutually perpendicular axes per arm.
SMALL_SPATIAL = dict(
    name="small_spatial",
    base_mass=300.0,
    base_size=(1.0, 1.0, 1.0),
    arms=[
        dict(
            prefix="a_",
            mount=(0.0, 0.5, 0.0),
            mount_yaw=1.5708,
            lengths=[0.3, 0.9, 0.8],
            masses=[5.0, 9.0, 7.0],
            axes=["0 0 1", "0 1 0", "0 0 1"],
            ee="a_ee",
        ),
        dict(
            prefix="b_",
            mount=(0.0, -0.5, 0.0),
            mount_yaw=-1.5708,
            lengths=[0.3, 0.9, 0.8],
            masses=[5.0, 9.0, 7.0],
            axes=["0 0 1", "0 1 0", "0 0 1"],
            ee="b_ee",
        ),
    ],
)
