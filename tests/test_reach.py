"""Goal-image reaching in the real MuJoCo scene: task set-up, baselines, the learned controller."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from robonet.catalog import Catalog
from robonet.control.reach import (
    InverseController,
    Lab,
    OraclePolicy,
    RandomPolicy,
    ReachConfig,
    ReachTask,
    collect_training_data,
    prepare,
    run_episodes,
    summarise,
)
from robonet.data import FrameCache
from robonet.train import TrainConfig, checkpoint, train

# An easy fixed task family: the small WidowX, one camera, the data's own viewpoint.
EASY = [ReachTask("widowx", "sim103", seed) for seed in range(4)]


def test_goal_image_is_rendered_at_the_goal_and_the_start_restored():
    config = ReachConfig()
    lab = Lab(config)
    sim = lab.robot(EASY[0])
    goal_pose, goal_image, _ = prepare(sim, EASY[0], config)
    start, start_image = sim.tool_pose(), sim.images()[0]
    assert np.linalg.norm(goal_pose[:3] - start[:3]) >= config.min_distance
    changed = np.abs(goal_image.astype(int) - start_image.astype(int)).max(axis=-1) > 20
    assert changed.sum() >= 10  # the arm moved in the picture
    again, again_image, _ = prepare(sim, EASY[0], config)
    np.testing.assert_allclose(again, goal_pose)  # seeded: the same task every time
    np.testing.assert_array_equal(again_image, goal_image)
    lab.close()


def test_oracle_reaches_and_random_actions_do_not():
    config = ReachConfig()
    lab = Lab(config)
    oracle = summarise(run_episodes(lab, EASY, OraclePolicy(config), progress=False))
    random = summarise(run_episodes(lab, EASY, RandomPolicy(config), progress=False))
    lab.close()
    assert oracle["success"] == 1.0 and oracle["distance_mean"] < 0.01
    assert random["success"] <= 0.25 and random["distance_mean"] > 3 * oracle["distance_mean"]


# The learned controller's fast path: the large Sawyer seen by one oblique camera in the plain
# lab (a fixed dressing, no distractors), 48x64 images, a short float32 training run on data
# collected here, the same tasks for the model and for random actions.
FAST_CAMERA = "sim060"
FAST_SIZE = (48, 64)
FAST = [ReachTask("sawyer", FAST_CAMERA, seed) for seed in range(8)]
FAST_TRAJECTORIES, FAST_STEPS = 100, 700


@pytest.mark.slow
def test_the_learned_controller_reaches_better_than_random(tmp_path):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the run below is seeded; one thread keeps its arithmetic the same everywhere
    try:
        data = tmp_path / "data"
        collect_training_data(data, ["sawyer"], FAST_TRAJECTORIES, cameras=[FAST_CAMERA], steps=20,
                              image_size=FAST_SIZE, progress=False)
        # Catalog and frame cache in this process: no worker pool to start for a few seconds of work.
        FrameCache.build(Catalog.build(data, workers=1, progress=False), FAST_SIZE, workers=1, progress=False)
        cfg = TrainConfig(data=str(data), out=str(tmp_path / "run"), model="inverse", steps=FAST_STEPS,
                          batch_size=32, load_T=15, lr=1e-3, img_size=FAST_SIZE, val_every=10**6,
                          checkpoint_every=10**6, gif_every=10**6, cache=True)
        model, _ = checkpoint.load_model(train(cfg))
        config = ReachConfig(image_size=FAST_SIZE)
        lab = Lab(config)
        learned = run_episodes(lab, FAST, InverseController(model, config), progress=False)
        random = summarise(run_episodes(lab, FAST, RandomPolicy(config), progress=False))
        lab.close()
    finally:
        torch.set_num_threads(threads)
    start = np.mean([e.start_distance for e in learned])
    learned_summary = summarise(learned)
    assert learned_summary["distance_mean"] < 0.6 * start, learned_summary  # it moved towards the goals
    assert learned_summary["distance_mean"] < 0.75 * random["distance_mean"], (learned_summary, random)
    assert learned_summary["success"] >= random["success"]
