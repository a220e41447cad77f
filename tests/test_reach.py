"""Goal-image reaching in the real MuJoCo scene: task set-up, baselines, the learned controller."""

from __future__ import annotations

import numpy as np
import pytest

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
    assert np.abs(goal_image.astype(int) - start_image.astype(int)).mean() > 1  # the arm moved in the picture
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


@pytest.mark.slow
def test_the_learned_controller_reaches_better_than_random(tmp_path):
    data = tmp_path / "data"
    collect_training_data(data, ["widowx"], 24, cameras=["sim103"], steps=20, progress=False)
    cfg = TrainConfig(data=str(data), out=str(tmp_path / "run"), model="inverse", steps=700, batch_size=32,
                      load_T=15, lr=2e-3, val_every=10**6, checkpoint_every=10**6, gif_every=10**6)
    model, _ = checkpoint.load_model(train(cfg))
    config = ReachConfig()
    lab = Lab(config)
    learned = run_episodes(lab, EASY, InverseController(model, config), progress=False)
    random = summarise(run_episodes(lab, EASY, RandomPolicy(config), progress=False))
    lab.close()
    start = np.mean([e.start_distance for e in learned])
    learned_summary = summarise(learned)
    assert learned_summary["distance_mean"] < 0.6 * start, learned_summary  # it moved towards the goals
    assert learned_summary["distance_mean"] < random["distance_mean"]
    assert learned_summary["success"] >= random["success"]
