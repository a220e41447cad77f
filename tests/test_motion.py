"""Learnability: a short real training run in the synthetic pushing world, where the end
effector's image track is known, gives a model that moves a designated pixel with it.

The model before coarse-to-fine flow learned to copy the last frame (its transported pixel
stayed put); the legacy test trains that architecture the same way and checks it still fails,
so the first test measures the fix, not an easy world.
"""

from __future__ import annotations

import dataclasses
import time

import pytest

torch = pytest.importorskip("torch")

from robonet.models import get_config, register_config  # noqa: E402
from robonet.models.configs import LEGACY_DEFAULTS  # noqa: E402
from robonet.synthetic import write_dataset  # noqa: E402
from robonet.train import TrainConfig, checkpoint, train  # noqa: E402
from robonet.train.motion import MotionProbe, measure_motion, probe_world  # noqa: E402

SIZE = (24, 32)  # about 2.4 px of end-effector motion per step
# Motion in the table's plane only: the end effector is a disk translated by the action.
WORLD = dataclasses.replace(probe_world(*SIZE), action_std=(0.035, 0.035, 0.0, 0.0))
CLIP = 6  # 2 context + 4 predicted frames
STEPS = 250  # the transported pixel follows by then (error ratio ~0.05); it drifts up with longer runs


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("synthetic-motion")
    write_dataset(root, 300, seed=0, config=WORLD, progress=False)
    return root


@pytest.fixture(scope="module")
def probe():
    return MotionProbe.synthetic(clips=48, length=CLIP, world=WORLD)


def _train(world, probe, tmp_path, model: str) -> tuple[dict, float]:
    cfg = TrainConfig(data=str(world), out=str(tmp_path / model), model=model, load_T=CLIP, img_size=SIZE,
                      batch_size=16, steps=STEPS, lr=2e-3, loss="pyramid_l1", precision="fp32", cache=True,
                      val_every=10**9, checkpoint_every=10**9, gif_every=10**9, seed=0)
    began = time.time()
    model_, _ = checkpoint.load_model(train(cfg))
    return measure_motion(model_, probe, "fp32"), time.time() - began


@pytest.mark.slow
def test_short_run_learns_to_move_the_end_effector_pixel(world, probe, tmp_path):
    motion, seconds = _train(world, probe, tmp_path, "tiny")
    # The transported pixel follows the true motion over the first predicted steps...
    for step in range(2):
        assert motion["ee_error_ratio"][step] < 0.3, motion
    assert min(motion["ee_true_px"][:2]) > 1.5  # ...and there was motion to follow
    # ...and the frames beat copying the last one.
    assert all(p > c for p, c in zip(motion["psnr"], motion["copy_psnr"], strict=True)), motion
    print(f"trained in {seconds:.0f} s; error ratio per step {motion['ee_error_ratio']}")


@pytest.mark.slow
def test_legacy_half_resolution_flow_does_not(world, probe, tmp_path):
    register_config(get_config("tiny").replace(name="tiny-legacy", **LEGACY_DEFAULTS))
    motion, _ = _train(world, probe, tmp_path, "tiny-legacy")
    assert motion["ee_error_ratio"][0] > 0.5, motion
    print(f"legacy error ratio per step {motion['ee_error_ratio']}")
