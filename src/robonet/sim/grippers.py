"""Grippers: where their files are and which actuator values mean open and closed."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco

from robonet.sim.assets import load_part, robosuite_assets
from robonet.sim.widowx import build_gripper


@dataclass(frozen=True)
class GripperSpec:
    """A gripper: how to load it, its root and tool bodies, and its actuator set-points."""

    name: str
    load: Callable[[], mujoco.MjSpec]
    root_body: str
    open_ctrl: tuple[float, ...]
    closed_ctrl: tuple[float, ...]
    tool_body: str = "eef"
    max_force: float | None = None  # overrides the file's actuator force limit
    joint_damping: float | None = None  # overrides the damping of every gripper joint
    contact_solref: tuple[float, float] | None = None  # overrides its geoms' contact spring


def _robosuite(file: str) -> Callable[[], mujoco.MjSpec]:
    return lambda: load_part(robosuite_assets() / "grippers" / file)


def _widowx(opening: float, finger_length: float) -> Callable[[], mujoco.MjSpec]:
    return lambda: build_gripper(opening, finger_length)


GRIPPERS: dict[str, GripperSpec] = {
    g.name: g
    for g in (
        GripperSpec("panda", _robosuite("panda_gripper.xml"), "right_gripper",
                    open_ctrl=(0.04, -0.04), closed_ctrl=(0.0, 0.0)),
        GripperSpec("rethink", _robosuite("rethink_gripper.xml"), "gripper_base",
                    open_ctrl=(-0.0115, 0.0115), closed_ctrl=(0.0115, -0.0115)),
        GripperSpec("robotiq140", _robosuite("robotiq_gripper_140.xml"), "right_gripper",
                    open_ctrl=(0.0, 0.0), closed_ctrl=(0.7, -0.7),
                    # As the file comes, the fingers are undamped springs of unlimited force
                    # with bouncy pads (solref 0.01 s, damping ratio 0.25): they shut in 6 ms,
                    # swing 0.5 rad past their limit and flung objects 15-19 cm a step (10% of
                    # kuka's pushing samples, 12% of ur5e's). With these they close in 0.15 s
                    # and no kuka sample leaves the frame (docs/models.md, round 27). The pads
                    # get MuJoCo's default contact, as the other grippers have.
                    max_force=1.0, joint_damping=0.2, contact_solref=(0.02, 1.0)),
        GripperSpec("widowx", _widowx(0.03, 0.05), "gripper_base",
                    open_ctrl=(0.03, 0.03), closed_ctrl=(0.0, 0.0)),
        GripperSpec("widowx_wide", _widowx(0.045, 0.07), "gripper_base",
                    open_ctrl=(0.045, 0.045), closed_ctrl=(0.0, 0.0)),
        GripperSpec("jaco3", _robosuite("jaco_three_finger_gripper.xml"), "right_gripper",
                    open_ctrl=(0.0, 0.0, 0.0), closed_ctrl=(1.51, 1.51, 1.51),
                    # The file's 0.3 Nm takes a second to close the fingers.
                    max_force=3.0),
    )
}
