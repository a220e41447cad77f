"""A WidowX-like low-cost 5-DOF arm and its parallel grippers, built from primitives.

No WidowX model ships offline, so this one follows the WidowX 250's published link
lengths (about 0.11 m base, 0.25 m upper arm and forearm, 0.065 m wrist) with capsules
and boxes; visual and collision shapes are separate so the collision ones stay hidden.
"""

from __future__ import annotations

import mujoco

from robonet.sim.assets import prepare_part

_BLACK = (0.08, 0.08, 0.09, 1.0)
_GREY = (0.35, 0.36, 0.38, 1.0)
_CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
_BOX = mujoco.mjtGeom.mjGEOM_BOX
_CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER


def _link(parent, name, pos, mass, quat=(1, 0, 0, 0)):
    body = parent.add_body(name=name, pos=pos, quat=quat)
    body.mass = mass
    body.ipos = (0, 0, 0)
    body.inertia = (mass * 1e-3,) * 3
    body.explicitinertial = True
    return body


def _shape(body, kind, rgba, collide, **geometry):
    """A visual geom and, when ``collide``, an identical hidden one for contacts."""
    body.add_geom(type=kind, rgba=rgba, contype=0, conaffinity=0, group=1, **geometry)
    if collide:
        body.add_geom(type=kind, rgba=rgba, **geometry)


def _hinge(body, name, axis, lo, hi):
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis,
                   range=(lo, hi), limited=mujoco.mjtLimited.mjLIMITED_TRUE)


def build_arm() -> mujoco.MjSpec:
    """The arm alone: bodies ``base`` ... ``wrist_roll_link`` (the hand, tool along +z)."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False  # ranges below are radians
    base = _link(spec.worldbody, "base", (0, 0, 0), 1.0)
    _shape(base, _CYLINDER, _BLACK, True, size=(0.055, 0.035, 0), pos=(0, 0, 0.035))
    shoulder = _link(base, "shoulder_link", (0, 0, 0.072), 0.3)
    _hinge(shoulder, "waist", (0, 0, 1), -3.1, 3.1)
    _shape(shoulder, _CYLINDER, _GREY, False, size=(0.035, 0.02, 0), pos=(0, 0, 0.02))
    upper = _link(shoulder, "upper_arm_link", (0, 0, 0.039), 0.3)
    _hinge(upper, "shoulder", (0, 1, 0), -1.88, 1.99)
    _shape(upper, _CAPSULE, _BLACK, True, size=(0.02, 0, 0), fromto=(0, 0, 0, 0.05, 0, 0.25))
    forearm = _link(upper, "forearm_link", (0.05, 0, 0.25), 0.25)
    _hinge(forearm, "elbow", (0, 1, 0), -2.15, 1.6)
    _shape(forearm, _CAPSULE, _BLACK, True, size=(0.018, 0, 0), fromto=(0, 0, 0, 0.25, 0, 0))
    wrist = _link(forearm, "wrist_link", (0.25, 0, 0), 0.1)
    _hinge(wrist, "wrist_angle", (0, 1, 0), -1.75, 2.15)
    _shape(wrist, _BOX, _GREY, False, size=(0.03, 0.022, 0.018), pos=(0.03, 0, 0))
    # The hand's z axis is the tool axis, as on the robosuite arms.
    hand = _link(wrist, "wrist_roll_link", (0.065, 0, 0), 0.1, quat=(0, 0.7071068, 0, 0.7071068))
    _hinge(hand, "wrist_rotate", (0, 0, 1), -3.1, 3.1)
    prepare_part(spec)
    return spec


def build_gripper(opening: float = 0.03, finger_length: float = 0.05,
                  rgba: tuple[float, ...] = _GREY) -> mujoco.MjSpec:
    """A parallel-jaw gripper: root ``gripper_base``, tool body ``eef`` between the tips.

    Each finger slides by up to ``opening``; 0 is closed (tips touching).
    """
    spec = mujoco.MjSpec()
    root = _link(spec.worldbody, "gripper_base", (0, 0, 0), 0.1)
    _shape(root, _BOX, _BLACK, True, size=(0.02, opening + 0.015, 0.012), pos=(0, 0, 0.012))
    for side, sign in (("left", 1), ("right", -1)):
        finger = _link(root, f"{side}_finger", (0, sign * 0.006, 0.024), 0.02)
        joint = finger.add_joint(name=f"{side}_finger_joint", type=mujoco.mjtJoint.mjJNT_SLIDE,
                                 axis=(0, sign, 0), range=(0, opening),
                                 limited=mujoco.mjtLimited.mjLIMITED_TRUE)
        joint.damping[0] = 5.0  # about critical for the servo below; undamped, it rings
        _shape(finger, _BOX, rgba, True, size=(0.01, 0.004, finger_length / 2),
               pos=(0, 0, finger_length / 2))
        actuator = spec.add_actuator(name=f"{side}_finger", target=f"{side}_finger_joint",
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=300)
        actuator.ctrlrange = (0, opening)
        actuator.forcerange = (-15, 15)
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    root.add_body(name="eef", pos=(0, 0, 0.024 + finger_length * 0.75))
    prepare_part(spec)
    return spec
