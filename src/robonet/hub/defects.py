"""Trajectory files with one planted defect each, and the check that must catch it.

They are RoboNet-shaped synthetic files (``robonet.synthetic``) spoiled in one way, so the
tests and ``benchmarks/bench_hub.py`` measure the checks' detection rate on known faults.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from collections.abc import Callable

import numpy as np

from robonet.format.trajectory import Trajectory
from robonet.format.writer import write
from robonet.synthetic import SyntheticConfig, make_trajectory


def file_bytes(traj: Trajectory) -> bytes:
    """The bytes of ``traj`` written as a RoboNet file."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "traj.hdf5")
        write(traj, path)
        with open(path, "rb") as f:
            return f.read()


def _images(traj: Trajectory, fn: Callable[[np.ndarray, int], np.ndarray]) -> Trajectory:
    return dataclasses.replace(traj, images=[fn(im, cam).astype(np.uint8) for cam, im in enumerate(traj.images)])


def _flicker(im: np.ndarray, _: int) -> np.ndarray:
    # A camera that sees only a still scene under flickering light: frames change, nothing moves.
    wave = 3 * np.sin(np.arange(len(im)))[:, None, None, None]
    return np.clip(np.repeat(im[:1], len(im), axis=0) + wave, 0, 255)


def _spoil(name: str, seed: int) -> Trajectory | bytes:
    if name == "wrong_frame_size":
        return make_trajectory(seed, config=SyntheticConfig(height=64, width=256))
    traj = make_trajectory(seed)
    if name == "actions_out_of_bounds":
        return dataclasses.replace(traj, actions=traj.actions * 20)
    if name == "wrong_action_dimension":
        return dataclasses.replace(traj, actions=np.hstack([traj.actions, np.zeros((len(traj.actions), 3))]))
    if name == "states_out_of_bounds":
        states = traj.states.copy()
        states[:, :3] = states[:, :3] * 3 + 1
        return dataclasses.replace(traj, states=states)
    if name == "missing_metadata":
        return dataclasses.replace(traj, metadata={k: v for k, v in traj.metadata.items() if k != "robot"})
    if name == "frozen_video":
        return _images(traj, lambda im, _: np.repeat(im[:1], len(im), axis=0))
    if name == "robot_not_visible":
        return _images(traj, _flicker)
    if name == "black_video":
        return _images(traj, lambda im, _: im // 16)
    if name == "overexposed_video":
        return _images(traj, lambda im, _: np.minimum(im.astype(np.int16) + 200, 255))
    if name == "truncated":
        data = file_bytes(traj)
        return data[: len(data) // 2]
    if name == "random_bytes":
        return np.random.default_rng(seed).integers(0, 256, 20_000, dtype=np.uint8).tobytes()
    raise KeyError(name)


# Defect name -> the check whose failure catches it.
DEFECTS: dict[str, str] = {
    "wrong_frame_size": "frame_size",
    "actions_out_of_bounds": "action_magnitude",
    "wrong_action_dimension": "action_space",
    "states_out_of_bounds": "state_bounds",
    "missing_metadata": "metadata",
    "frozen_video": "frozen",
    "robot_not_visible": "robot_visible",
    "black_video": "black",
    "overexposed_video": "overexposed",
    "truncated": "readable",
    "random_bytes": "readable",
}


def planted(name: str, seed: int = 0) -> bytes:
    """The bytes of a file carrying defect ``name`` (a key of :data:`DEFECTS`)."""
    spoiled = _spoil(name, seed)
    return spoiled if isinstance(spoiled, bytes) else file_bytes(spoiled)
