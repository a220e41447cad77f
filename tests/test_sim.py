"""The simulated lab with real MuJoCo scenes: stability, tracking, clipping, grippers,
rendering, annotations, determinism and state save/restore."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

# Through robonet.sim, so that MUJOCO_GL is set before MuJoCo loads.
pytest.importorskip("robonet.sim.env")
if importlib.util.find_spec("robosuite") is None:  # its model files, not its code
    pytest.skip("needs: pip install --no-deps robosuite==1.5.2", allow_module_level=True)

import mujoco  # noqa: E402

import robonet  # noqa: E402
from robonet.collect import GaussianPolicy, RandomGripperFlips, RecordConfig, record  # noqa: E402
from robonet.sim import (  # noqa: E402
    GRIPPERS,
    NAMED_CAMERAS,
    ROBOTS,
    SceneRandomization,
    SimConfig,
    SimRobot,
    random_camera,
)
from robonet.sim.names import ROBOT_NAMES  # noqa: E402
from robonet.sim.scene import TABLE_HALF  # noqa: E402

# Tracking error at the end of each 0.1 s step, measured at about 0.1 mm in free space;
# contacts with the table or objects push it up, so the test allows a margin.
MEAN_TRACKING_M = 0.002
MAX_TRACKING_M = 0.01


def _random_actions(rng, n):
    deltas = np.clip(rng.standard_normal((n, 4)), -2, 2) * [0.035, 0.035, 0.08, np.pi / 18]
    return np.concatenate([deltas, rng.choice([-1.0, 1.0], (n, 1))], axis=1)


@pytest.fixture(scope="module")
def panda():
    robot = SimRobot(SimConfig(robot="panda"))
    yield robot
    robot.close()


def test_registry_matches_the_cli_list():
    assert set(ROBOT_NAMES) == set(ROBOTS)
    for spec in ROBOTS.values():
        assert len(spec.grippers) >= 2
        assert all(g in GRIPPERS for g in spec.grippers)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_robot_takes_30_random_steps_stably_and_tracks(name):
    robot = SimRobot(SimConfig(robot=name))
    rng = np.random.default_rng(7)
    robot.reset(rng)
    errors = []
    for action in _random_actions(rng, 30):
        robot.step(action)
        assert robot.healthy()
        errors.append(np.linalg.norm(robot.commanded_pose[:3] - robot.tool_pose()[:3]))
        assert np.all(np.isfinite(robot.state()))
    assert np.mean(errors) < MEAN_TRACKING_M, errors
    assert np.max(errors) < MAX_TRACKING_M, errors
    poses = robot.annotations()["env/object_poses"]
    on_table = (np.abs(poses[:, 0]) < TABLE_HALF[0]) & (np.abs(poses[:, 1]) < TABLE_HALF[1])
    # Objects rest on the table, or have fallen off it: nothing sinks into it.
    assert np.all(poses[on_table, 2] > 0.0)
    assert np.all(poses[:, 2] > -0.76)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_commands_outside_the_bounds_are_clipped(name):
    robot = SimRobot(SimConfig(robot=name, randomization=SceneRandomization(n_objects=(1, 1))))
    robot.reset(np.random.default_rng(0))
    for _ in range(8):
        robot.step(np.array([0.1, -0.1, 0.2, 1.0, -1.0]))
    high, low = robot.bounds.high, robot.bounds.low
    np.testing.assert_allclose(robot.commanded_pose, [high[0], low[1], high[2], high[3]])
    # The arm reaches the corner of its workspace (Baxter's wrist gets within 0.06 rad).
    np.testing.assert_allclose(robot.tool_pose()[:3], robot.commanded_pose[:3], atol=0.005)
    assert abs(robot.tool_pose()[3] - high[3]) < 0.1
    np.testing.assert_allclose(robot.state()[:3], [1.0, 0.0, 1.0], atol=0.03)


@pytest.mark.parametrize("name,gripper", [(r, g) for r in sorted(ROBOTS)
                                          for g in ROBOTS[r].grippers])
def test_every_gripper_closes_and_opens(name, gripper):
    robot = SimRobot(SimConfig(robot=name, gripper=gripper))
    robot.reset(np.random.default_rng(1))
    for _ in range(3):  # up and away from the objects
        robot.step(np.array([0.0, 0.0, 0.1, 0.0, -1.0]))
    opened = robot.gripper_value()
    for _ in range(3):
        robot.step(np.array([0.0, 0.0, 0.0, 0.0, 1.0]))
    closed = robot.gripper_value()
    for _ in range(3):
        robot.step(np.array([0.0, 0.0, 0.0, 0.0, -1.0]))
    assert opened < -0.8 and robot.gripper_value() < -0.8
    assert closed > 0.0, closed  # jaws meet (or their limits) well past half-way
    assert robot.healthy()


@pytest.mark.parametrize("name,gripper", list({g: (r, g) for r in sorted(ROBOTS)
                                               for g in ROBOTS[r].grippers}.values()))
def test_every_gripper_closes_within_two_control_steps_without_swinging_past_its_limits(name, gripper):
    """As robosuite's file comes, the robotiq's fingers are undamped and unlimited: they shut in
    6 ms and swung 79% of their travel past their limit, which flung pushed objects off the table."""
    robot = SimRobot(SimConfig(robot=name, gripper=gripper))
    robot.reset(np.random.default_rng(1))
    for _ in range(3):  # up and away from the objects
        robot.step(np.array([0.0, 0.0, 0.1, 0.0, -1.0]))
    model, data, scene = robot.model, robot.data, robot.scene
    data.ctrl[scene.gripper_actuators] = scene.gripper.closed_ctrl
    low, high = model.jnt_range[model.actuator_trnid[scene.gripper_actuators, 0]].T
    track = []
    for _ in range(round(0.2 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        track.append(data.qpos[scene.gripper_qpos].copy())
    track = np.array(track)
    assert (np.maximum(track - high, low - track).max(axis=0) < 0.15 * (high - low)).all()
    open_, shut = np.array(scene.gripper.open_ctrl), np.array(scene.gripper.closed_ctrl)
    assert (np.abs(track[-1] - open_) > 0.9 * np.abs(shut - open_)).all()


@pytest.mark.parametrize("name,gripper", [("panda", "panda"), ("sawyer", "rethink"),
                                          ("widowx", "widowx")])
def test_a_scripted_grasp_lifts_an_object(name, gripper):
    robot = SimRobot(SimConfig(robot=name, gripper=gripper,
                               randomization=SceneRandomization(n_objects=(1, 1))))
    robot.reset(np.random.default_rng(0))  # one small box
    start = robot.annotations()["env/object_poses"][0]
    height = robot.sample.objects[0].half_height()

    def move(x, y, z, grip, steps):
        for _ in range(steps):
            delta = np.clip(np.array([x, y, z, 0.0]) - robot.commanded_pose, -0.05, 0.05)
            robot.step(np.array([*delta, grip]))

    move(start[0], start[1], 0.12, -1.0, 8)
    move(start[0], start[1], height, -1.0, 6)
    move(start[0], start[1], height, 1.0, 4)
    move(start[0], start[1], 0.2, 1.0, 6)
    lifted = robot.annotations()["env/object_poses"][0][2] - start[2]
    assert lifted > 0.1, lifted
    assert robot.finger_sensor() == 1.0
    assert robot.gripper_value() < 0.9  # the box holds the jaws apart


def test_frames_change_where_the_arm_moves(panda):
    panda.reset(np.random.default_rng(2))
    before = panda.images()[0].astype(int)
    start = panda.annotations()
    for _ in range(4):
        panda.step(np.array([0.0, 0.0, -0.05, 0.0, -1.0]))
    after = panda.images()[0].astype(int)
    changed = np.abs(after - before).sum(axis=2) > 30
    assert changed.mean() > 0.002
    assert changed.mean() < 0.5  # the scene did not change as a whole
    # The changed pixels lie around where the tool was and went (projected ground truth).
    matrix = start["env/camera_matrices"][0]
    rows, cols = np.nonzero(changed)
    path = [start["env/eef_pose"][:3], panda.tool_pose()[:3]]
    hom = matrix @ np.concatenate([np.array(path), np.ones((2, 1))], axis=1).T
    pixels = (hom[:2] / hom[2]).T
    centre = np.array([cols.mean(), rows.mean()])
    assert np.min(np.linalg.norm(pixels - centre, axis=1)) < 40


def test_object_pixels_lie_in_their_annotation_boxes():
    robot = SimRobot(SimConfig(robot="kuka", image_size=(96, 128),
                               randomization=SceneRandomization(n_objects=(4, 4), n_cams=(3, 3))))
    robot.reset(np.random.default_rng(4))
    boxes = robot.annotations()["env/bbox_annotations"]
    assert boxes.shape == (3, 4, 2, 2)
    renderer = robot.renderer
    renderer.enable_segmentation_rendering()
    ratios = []
    try:
        for c, cam in enumerate(robot.scene.cameras[:3]):
            renderer.update_scene(robot.data, camera=int(cam), scene_option=robot.scene_option)
            ids = renderer.render()[..., 0]
            for k, geom in enumerate(robot.scene.object_geoms[:4]):
                rows, cols = np.nonzero(ids == geom)
                if len(rows) < 4:
                    continue  # hidden behind the arm or out of view
                (y0, x0), (y1, x1) = boxes[c, k]  # (row, column) corners, as the original loader reads them
                assert x0 - 1 <= cols.min() and cols.max() <= x1 + 1
                assert y0 - 1 <= rows.min() and rows.max() <= y1 + 1
                pixel_area = (np.ptp(cols) + 1) * (np.ptp(rows) + 1)
                ratios.append((x1 - x0 + 1) * (y1 - y0 + 1) / pixel_area)
    finally:
        renderer.disable_segmentation_rendering()
    assert len(ratios) >= 6
    # Boxes bound the whole object, so a partly hidden one has a larger box than its
    # pixels; the rest are tight up to the pixel rounding of small boxes.
    assert np.median(ratios) < 2, ratios


def test_trajectory_round_trip_at_96x128(tmp_path, panda):
    policy = RandomGripperFlips(GaussianPolicy())
    traj = record(panda, policy, np.random.default_rng(5), RecordConfig(steps=10))
    path = tmp_path / "panda.hdf5"
    robonet.write(traj, path)
    back = robonet.read(path)
    assert back.images[0].shape == (11, 96, 128, 3)
    assert back.actions.shape == (10, 5)
    assert back.metadata["robot"] == "panda" and back.metadata["contains_annotation"]
    assert back.metadata["camera_configuration"] in NAMED_CAMERAS
    nobj = len(back.metadata["object_classes"])
    assert back.extra["env/bbox_annotations"].shape == (11, 1, nobj, 2, 2)
    assert back.metadata["annotated_objects"] == nobj  # the original loader reads files with 2 at most
    assert back.extra["env/object_poses"].shape == (11, nobj, 7)
    # Lossy video, but close: mean absolute error of a few grey levels.
    assert np.abs(back.images[0].astype(int) - traj.images[0]).mean() < 6


def test_same_seed_gives_identical_trajectories():
    runs = [record(SimRobot(SimConfig(robot="widowx")), GaussianPolicy(),
                   np.random.default_rng(11), RecordConfig(steps=8)) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].states, runs[1].states)
    np.testing.assert_array_equal(runs[0].actions, runs[1].actions)
    np.testing.assert_array_equal(runs[0].images[0], runs[1].images[0])
    assert runs[0].metadata.keys() == runs[1].metadata.keys()
    for key, value in runs[0].metadata.items():
        assert np.all(value == runs[1].metadata[key]), key


def test_state_save_and_restore_replays_exactly(panda):
    rng = np.random.default_rng(6)
    panda.reset(rng)
    actions = _random_actions(rng, 5)
    saved = panda.get_state()
    first = [panda.step(a) is not None and panda.state() for a in actions]
    frame = panda.images()[0]
    panda.set_state(saved)
    second = [panda.step(a) is not None and panda.state() for a in actions]
    np.testing.assert_array_equal(np.array(first), np.array(second))
    np.testing.assert_array_equal(frame, panda.images()[0])


def test_named_cameras_are_many_distinct_and_fixed():
    assert len(NAMED_CAMERAS) >= 100
    positions = np.array([c.position() for c in NAMED_CAMERAS.values()])
    assert len(np.unique(positions.round(3), axis=0)) == len(NAMED_CAMERAS)
    # Fixed by name: the same viewpoint in every process and release.
    assert NAMED_CAMERAS["sim000"].azimuth == pytest.approx(
        random_camera(np.random.default_rng(113)).azimuth)
    for camera in NAMED_CAMERAS.values():
        quat = camera.quaternion()
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        forward = -rot.reshape(3, 3)[:, 2]
        to_target = np.asarray(camera.lookat) - camera.position()
        assert np.dot(forward, to_target / np.linalg.norm(to_target)) > 0.999


def test_multiple_and_random_cameras():
    robot = SimRobot(SimConfig(robot="widowx", image_size=(48, 64),
                               randomization=SceneRandomization(n_cams=(5, 5), cameras="random")))
    robot.reset(np.random.default_rng(0))
    frames = robot.images()
    assert len(frames) == 5 and frames[0].shape == (48, 64, 3)
    assert robot.metadata()["camera_configuration"] == "+".join(["random"] * 5)
    assert len({f.tobytes() for f in frames}) == 5


def test_a_knocked_ball_comes_to_rest_within_a_few_centimetres():
    """Rolling resistance: without it a ball sent off by the tool rolled on across the table
    for seconds (docs/models.md, round 17), motion that nothing in the frames foretells."""
    robot = SimRobot(SimConfig(robot="panda", randomization=SceneRandomization(n_objects=(1, 1))))
    try:
        for seed in range(100):
            robot.reset(np.random.default_rng(seed))
            if robot.sample.objects[0].shape == "sphere":
                break
        model, data = robot.model, robot.data
        body = int(robot.scene.object_bodies[0])
        dof = model.jnt_dofadr[model.body_jntadr[body]]
        start = data.xpos[body].copy()
        heading = -start[:2] / np.linalg.norm(start[:2])  # towards the table's centre, away from its edge
        data.qvel[dof:dof + 2] = 0.3 * heading  # 30 cm/s; the table's friction soon turns the slide into a roll
        mujoco.mj_step(model, data, nstep=round(1.0 / model.opt.timestep))
        travelled = np.linalg.norm(data.xpos[body][:2] - start[:2])
        speed = np.linalg.norm(data.qvel[dof:dof + 2])
        assert travelled < 0.05, (seed, travelled)
        assert speed < 0.01, (seed, speed)
    finally:
        robot.close()
