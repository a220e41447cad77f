"""The robot-agnostic collection layer, driven by a small kinematic robot (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

import robonet
from robonet.collect import (
    GRIPPER_CLOSE,
    GRIPPER_OPEN,
    Autograsp,
    Bounds,
    CorrelatedPolicy,
    GaussianPolicy,
    Observation,
    PolicyConfig,
    RandomGripperFlips,
    RecordConfig,
    Robot,
    record,
    record_file,
)
from robonet.format import MANDATORY_METADATA

BOUNDS = Bounds(low=(-0.2, -0.2, 0.0, -np.pi / 2, -1.0), high=(0.2, 0.2, 0.3, np.pi / 2, 1.0))


class PointRobot(Robot):
    """A tool point that reaches each commanded pose exactly, seen by a top-down camera."""

    def __init__(self, holds_object: bool = False):
        super().__init__(BOUNDS)
        self.pose = np.zeros(4)
        self.closed = False
        self.holds_object = holds_object
        self.moves: list[np.ndarray] = []

    def _reset(self, rng):
        self.pose = np.array([*rng.uniform(-0.1, 0.1, 2), 0.2, 0.0])
        self.closed = False

    def move_to(self, pose, close_gripper):
        self.moves.append(np.array(pose))
        self.pose = np.array(pose)
        self.closed = close_gripper

    def tool_pose(self):
        return self.pose.copy()

    def gripper_value(self):
        return 1.0 if self.closed else -1.0

    def finger_sensor(self):
        return float(self.closed and self.holds_object)

    def images(self):
        frame = np.zeros((16, 16, 3), np.uint8)
        col, row = (self.bounds.normalize_xyz(self.pose[:3])[:2] * 15).astype(int)
        frame[row, col] = 255
        return [frame]

    def joint_positions(self):
        return self.pose.copy()

    def metadata(self):
        return {"robot": "point", "gripper": "none", "camera_configuration": "top",
                "camera_type": "ideal", "background": "none", "bin_type": "none",
                "bin_insert": "none", "object_classes": ["none"],
                "environment_size": self.bounds.high[:3] - self.bounds.low[:3]}


def test_commands_are_clipped_into_the_bounds():
    robot = PointRobot()
    robot.reset(np.random.default_rng(0))
    applied = robot.step(np.array([1.0, -1.0, 1.0, 3.0, 0.2]))
    np.testing.assert_allclose(robot.commanded_pose, [0.2, -0.2, 0.3, np.pi / 2])
    np.testing.assert_allclose(robot.moves[-1], robot.commanded_pose)
    # The executed delta is what actually moved the command, not what was asked for.
    np.testing.assert_allclose(robot.commanded_pose, robot.moves[-1])
    assert applied[4] == GRIPPER_CLOSE
    assert robot.step(np.array([0, 0, 0, 0, -0.01]))[4] == GRIPPER_OPEN


def test_state_normalises_xyz_and_keeps_yaw_and_gripper_raw():
    state = BOUNDS.state(np.array([0.2, -0.2, 0.15, 0.7]), -1.0)
    np.testing.assert_allclose(state, [1.0, 0.0, 0.5, 0.7, -1.0])
    np.testing.assert_allclose(BOUNDS.denormalize_xyz(state[:3]), [0.2, -0.2, 0.15])
    with pytest.raises(ValueError):
        Bounds(low=np.zeros(5), high=np.zeros(5))


def _obs(z=0.5, finger=0.0, gripper=GRIPPER_OPEN):
    return Observation(np.array([0.5, 0.5, z, 0.0, -1.0]), finger, gripper, 0)


def test_gaussian_policy_is_truncated_with_the_given_std():
    policy = GaussianPolicy(std=(0.01, 0.02, 0.03, 0.04), truncate=1.5)
    policy.reset(np.random.default_rng(0))
    deltas = np.array([policy.act(_obs())[:4] for _ in range(4000)])
    assert np.all(np.abs(deltas) <= 1.5 * np.array(policy.std) + 1e-12)
    # A normal truncated at 1.5 std keeps 0.743 of its std.
    np.testing.assert_allclose(deltas.std(axis=0) / policy.std, 0.743, atol=0.03)
    assert "std=[0.01,0.02,0.03,0.04]" in policy.policy_desc
    assert policy.adim == 5 and policy.action_space == "x,y,z,theta,gripper"


def test_correlated_policy_is_smooth_and_biased_down():
    policy = CorrelatedPolicy(beta=0.9, z_bias=-0.01)
    policy.reset(np.random.default_rng(1))
    deltas = np.array([policy.act(_obs())[:4] for _ in range(4000)])
    lag1 = np.corrcoef(deltas[:-1, 0], deltas[1:, 0])[0, 1]
    assert 0.85 < lag1 < 0.95
    assert deltas[:, 2].mean() < -0.005
    assert "beta=0.9" in policy.policy_desc and "z_bias=-0.01" in policy.policy_desc


def test_autograsp_closes_low_and_reopens_when_lifted_empty():
    policy = Autograsp(GaussianPolicy(), close_z=0.15, reopen_z=0.3)
    policy.reset(np.random.default_rng(0))
    assert policy.act(_obs(z=0.5))[4] == GRIPPER_OPEN
    assert policy.act(_obs(z=0.1))[4] == GRIPPER_CLOSE
    assert policy.act(_obs(z=0.2, gripper=GRIPPER_CLOSE))[4] == GRIPPER_CLOSE
    assert policy.act(_obs(z=0.4, gripper=GRIPPER_CLOSE, finger=1.0))[4] == GRIPPER_CLOSE
    assert policy.act(_obs(z=0.4, gripper=GRIPPER_CLOSE, finger=0.0))[4] == GRIPPER_OPEN
    assert policy.adim == 4 and policy.primitives == "autograsp"
    assert "autograsp(close_z=0.15,reopen_z=0.3)" in policy.policy_desc


def test_random_flips_happen_at_the_given_rate():
    policy = RandomGripperFlips(GaussianPolicy(), p=0.15)
    policy.reset(np.random.default_rng(2))
    flipped = np.mean([policy.act(_obs())[4] == GRIPPER_CLOSE for _ in range(4000)])
    assert abs(flipped - 0.15) < 0.02
    assert policy.policy_desc.endswith("+gripper_flips(p=0.15)")


def test_policy_config_builds_the_described_policy():
    assert PolicyConfig().build().policy_desc.startswith("gaussian(")
    policy = PolicyConfig(noise="correlated", autograsp=False, flip_p=0.15).build()
    assert policy.policy_desc.startswith("correlated(") and "gripper_flips(p=0.15)" in policy.policy_desc
    assert policy.adim == 5 and policy.primitives == "none"
    with pytest.raises(ValueError):
        PolicyConfig(noise="brownian").build()


def test_record_writes_a_complete_trajectory(tmp_path):
    robot = PointRobot()
    traj = record(robot, Autograsp(CorrelatedPolicy()), np.random.default_rng(3), RecordConfig(12))
    assert traj.T == 13 and traj.actions.shape == (12, 4)
    assert traj.images[0].shape == (13, 16, 16, 3)
    for name in (*MANDATORY_METADATA, "environment_size", "term_t", "low_bound", "high_bound"):
        assert name in traj.metadata, name
    assert traj.metadata["primitives"] == "autograsp"
    assert traj.metadata["action_space"] == "x,y,z,theta"
    assert traj.misc == {"traj_ok": True}
    # Stored actions are the executed deltas: summing them retraces the command.
    start = BOUNDS.denormalize_xyz(traj.states[0, :3])
    np.testing.assert_allclose(start + traj.actions[:, :3].sum(axis=0), robot.commanded_pose[:3])
    path = tmp_path / "point.hdf5"
    robonet.write(traj, path)
    back = robonet.read(path)
    written = record_file(str(tmp_path / "again.hdf5"), PointRobot(), Autograsp(CorrelatedPolicy()),
                          np.random.default_rng(3), RecordConfig(12))
    np.testing.assert_array_equal(robonet.read(tmp_path / "again.hdf5").states, written.states)
    np.testing.assert_allclose(back.states, traj.states)
    assert back.metadata["policy_desc"] == traj.metadata["policy_desc"]


def test_record_is_deterministic_given_the_seed():
    a = record(PointRobot(), GaussianPolicy(), np.random.default_rng(5))
    b = record(PointRobot(), GaussianPolicy(), np.random.default_rng(5))
    np.testing.assert_array_equal(a.actions, b.actions)
    np.testing.assert_array_equal(a.images[0], b.images[0])


def test_collect_does_not_import_mujoco():
    import subprocess
    import sys

    code = "import robonet.collect, sys; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
