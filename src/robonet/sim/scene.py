"""Assemble one robot, one gripper and the table-top world into a compiled MuJoCo model.

The model is compiled once per (robot, gripper) and every episode re-dresses it at run
time (object shapes, colours, lights, cameras; see ``randomize``), because compiling a
robot with its meshes costs 0.1-1 s while re-dressing costs microseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robonet.sim.assets import WORLD_CONTYPE
from robonet.sim.grippers import GRIPPERS, GripperSpec
from robonet.sim.robots import RobotSpec

MAX_OBJECTS = 4
MAX_CAMERAS = 5
# Each light costs about a tenth of a frame on the CPU rasteriser; one random light plus
# the random headlight still varies direction, colour and contrast.
N_LIGHTS = 1
N_SURFACES = 8  # table/wall materials the randomiser chooses from
TABLE_HALF = (0.45, 0.6, 0.03)
TIMESTEP = 0.002
# Sliding, torsional and rolling friction of the objects (condim 6). Rolling resistance, a
# torque of 1 cm x the normal force, stops a knocked ball or toppled capsule within a few cm,
# as on a real table. Without it three of the five shapes rolled on for 10-16 control steps
# after the tool had left them: motion no pixel of the frame foretells (docs/models.md, round 17).
OBJECT_FRICTION = (1.0, 0.005, 0.01)
# Tool frame relative to the hand: the hand's z axis (its tool axis) points down when
# the tool frame is level, so a tool pose is just (x, y, z, yaw).
_TOOL_IN_HAND_QUAT = (0.0, 1.0, 0.0, 0.0)


@dataclass
class Scene:
    """A compiled scene and the ids the simulator needs to drive and dress it."""

    robot: RobotSpec
    gripper: GripperSpec
    model: mujoco.MjModel
    home_qpos: np.ndarray  # full qpos at home, objects parked
    arm_qpos: np.ndarray  # qpos addresses of the driven arm joints
    arm_dofs: np.ndarray
    gripper_actuators: np.ndarray
    gripper_qpos: np.ndarray  # qpos addresses of the actuated gripper joints
    gripper_geoms: np.ndarray
    tool_body: int
    mocap: int  # mocap index of the target body
    object_bodies: np.ndarray
    object_geoms: np.ndarray
    object_qpos: np.ndarray  # first qpos address of each object's free joint
    cameras: np.ndarray
    table_geom: int
    wall_geoms: np.ndarray
    surface_materials: np.ndarray
    lights: np.ndarray
    pedestal_geom: int
    base_body: int


def build_scene(robot: RobotSpec, gripper_name: str | None = None) -> Scene:
    """Compile ``robot`` with ``gripper_name`` (its default if None) on the table."""
    gripper = GRIPPERS[gripper_name or robot.default_gripper]
    spec = robot.load()
    gripper_spec = gripper.load()
    for body in (*spec.bodies, *gripper_spec.bodies):
        body.gravcomp = 1.0  # the weld then only has to move the arm, not hold it up
    hand = spec.body(robot.hand_body)
    tip = _tool_point(gripper_spec, gripper.tool_body)
    hand.add_frame().attach_body(gripper_spec.body(gripper.root_body), "g_", "")
    _add_world(spec)
    hand.add_body(name="tool", pos=tip, quat=_TOOL_IN_HAND_QUAT)
    spec.worldbody.add_body(name="target", mocap=True)
    weld = spec.add_equality(name="tool_weld", type=mujoco.mjtEq.mjEQ_WELD,
                             objtype=mujoco.mjtObj.mjOBJ_BODY, name1="target", name2="tool")
    weld.data[:] = 0
    weld.data[6] = 1.0  # identity relative pose
    weld.data[10] = 1.0  # torque scale
    # The stiffest weld the 2 ms step integrates stably (time constant = 2 steps): it
    # tracks to under a millimetre, where MuJoCo's default (0.02 s) lagged by 1-4 cm.
    weld.solref = (2 * TIMESTEP, 1.0)
    model = spec.compile()
    return _index(spec, model, robot, gripper)


def _tool_point(gripper: mujoco.MjSpec, tool_body: str) -> np.ndarray:
    """Where the gripper's tool body sits relative to its mounting point (the hand)."""
    model = gripper.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool_body)].copy()


def _add_world(spec: mujoco.MjSpec) -> None:
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    quality = spec.visual.quality
    quality.offsamples = 0  # multisampling costs ~4x on a CPU rasteriser
    quality.shadowsize = 0
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 640, 480
    world = spec.worldbody
    for i in range(N_SURFACES):
        builtin = (mujoco.mjtBuiltin.mjBUILTIN_CHECKER if i % 2 else
                   mujoco.mjtBuiltin.mjBUILTIN_GRADIENT)
        spec.add_texture(name=f"surface{i}", type=mujoco.mjtTexture.mjTEXTURE_2D,
                         builtin=builtin, width=64, height=64,
                         rgb1=(0.9, 0.9, 0.9), rgb2=(0.25 + 0.08 * i, 0.3, 0.35))
        spec.add_material(name=f"surface{i}", textures=["", f"surface{i}"],
                          texrepeat=(2 + i, 2 + i), texuniform=True)
    table = world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=TABLE_HALF,
                           pos=(0, 0, -TABLE_HALF[2]), material="surface0")
    table.friction = (1.0, 0.005, 0.0001)
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=(4, 4, 0.1),
                   pos=(0, 0, -0.75), rgba=(0.45, 0.43, 0.4, 1))  # objects knocked off land
    for i, (pos, size) in enumerate((((1.6, 0, 0.4), (0.02, 2.5, 1.2)),
                                     ((0, 2.2, 0.4), (2.5, 0.02, 1.2)),
                                     ((0, -2.2, 0.4), (2.5, 0.02, 1.2)))):
        world.add_geom(name=f"wall{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=size, pos=pos,
                       material=f"surface{i + 1}", contype=0, conaffinity=0)
    world.add_geom(name="pedestal", type=mujoco.mjtGeom.mjGEOM_BOX, size=(0.08, 0.08, 0.3),
                   pos=(-1, 0, -0.4), rgba=(0.2, 0.2, 0.22, 1), contype=0, conaffinity=0)
    for i in range(N_LIGHTS):
        world.add_light(name=f"light{i}", pos=(0, 0, 2), dir=(0, 0, -1), castshadow=False)
    for i in range(MAX_OBJECTS):
        body = world.add_body(name=f"obj{i}", pos=(3 + i, 0, 0.5))
        body.add_freejoint(name=f"obj{i}_joint")
        geom = body.add_geom(name=f"obj{i}_geom", type=mujoco.mjtGeom.mjGEOM_BOX,
                             size=(0.025, 0.025, 0.025), rgba=(0.8, 0.2, 0.2, 1))
        geom.contype = geom.conaffinity = WORLD_CONTYPE
        geom.friction = OBJECT_FRICTION
        geom.condim = 6
    for i in range(MAX_CAMERAS):
        world.add_camera(name=f"cam{i}", pos=(1, 0, 0.5), fovy=45)


def _ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: list[str]) -> np.ndarray:
    return np.array([mujoco.mj_name2id(model, kind, n) for n in names], dtype=int)


def _index(spec: mujoco.MjSpec, model: mujoco.MjModel, robot: RobotSpec,
           gripper: GripperSpec) -> Scene:
    robot_joints = [j.name for j in spec.joints
                    if not j.name.startswith(("g_", "obj"))]
    if len(robot_joints) != len(robot.home_qpos):
        raise ValueError(f"{robot.name}: {len(robot_joints)} joints, "
                         f"{len(robot.home_qpos)} home values")
    joint_ids = _ids(model, mujoco.mjtObj.mjOBJ_JOINT, robot_joints)
    home = model.qpos0.copy()
    home[model.jnt_qposadr[joint_ids]] = robot.home_qpos
    driven = np.array([not n.startswith(robot.frozen_prefixes) for n in robot_joints])
    model.qpos_spring[:] = home
    # Light springs towards home pick the arm's posture in its null space; frozen joints
    # (Baxter's idle arm) get stiff ones.
    model.jnt_stiffness[joint_ids] = np.where(driven, 0.5, 500.0)
    model.dof_damping[model.jnt_dofadr[joint_ids]] = np.where(driven, 0.5, 50.0)
    model.dof_armature[model.jnt_dofadr[joint_ids]] = 0.01
    actuators = np.array([a for a in range(model.nu)
                          if model.actuator(a).name.startswith("g_")], dtype=int)
    # robosuite's finger joints are damped for its own controller and take 0.3 s to close;
    # less damping closes them within one 0.1 s control step.
    finger_dofs = model.jnt_dofadr[model.actuator_trnid[actuators, 0]]
    model.dof_damping[finger_dofs] = np.minimum(model.dof_damping[finger_dofs], 10.0)
    if gripper.max_force is not None:
        # A range without the flag is ignored: the robotiq file leaves its actuators unlimited.
        model.actuator_forcelimited[actuators] = 1
        model.actuator_forcerange[actuators] = (-gripper.max_force, gripper.max_force)
    if gripper.joint_damping is not None:
        joints = [j for j in range(model.njnt) if model.joint(j).name.startswith("g_")]
        model.dof_damping[model.jnt_dofadr[joints]] = gripper.joint_damping
    gripper_geoms = np.array(
        [g for g in range(model.ngeom) if model.geom(g).name.startswith("g_")
         or model.body(model.geom_bodyid[g]).name.startswith("g_")], dtype=int)
    if gripper.contact_solref is not None:
        model.geom_solref[gripper_geoms] = gripper.contact_solref
    object_bodies = _ids(model, mujoco.mjtObj.mjOBJ_BODY, [f"obj{i}" for i in range(MAX_OBJECTS)])
    object_joints = model.body_jntadr[object_bodies]
    arm = joint_ids[driven]
    return Scene(
        robot=robot, gripper=gripper, model=model, home_qpos=home,
        arm_qpos=model.jnt_qposadr[arm], arm_dofs=model.jnt_dofadr[arm],
        gripper_actuators=actuators,
        gripper_qpos=model.jnt_qposadr[model.actuator_trnid[actuators, 0]],
        gripper_geoms=gripper_geoms,
        tool_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "tool"),
        mocap=int(model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY,
                                                        "target")]),
        object_bodies=object_bodies,
        object_geoms=_ids(model, mujoco.mjtObj.mjOBJ_GEOM,
                          [f"obj{i}_geom" for i in range(MAX_OBJECTS)]),
        object_qpos=model.jnt_qposadr[object_joints],
        cameras=_ids(model, mujoco.mjtObj.mjOBJ_CAMERA, [f"cam{i}" for i in range(MAX_CAMERAS)]),
        table_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table"),
        wall_geoms=_ids(model, mujoco.mjtObj.mjOBJ_GEOM, [f"wall{i}" for i in range(3)]),
        surface_materials=_ids(model, mujoco.mjtObj.mjOBJ_MATERIAL,
                               [f"surface{i}" for i in range(N_SURFACES)]),
        lights=_ids(model, mujoco.mjtObj.mjOBJ_LIGHT, [f"light{i}" for i in range(N_LIGHTS)]),
        pedestal_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "pedestal"),
        base_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base"),
    )
