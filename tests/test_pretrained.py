"""The models that ship in the package: found by name, described by their cards; the video
model carries designated pixels where a real simulated push takes them, and the object
model's planner pushes objects towards their goals."""

from __future__ import annotations

import numpy as np
import pytest
import torch

pytest.importorskip("robonet.sim.env")  # sets MUJOCO_GL before MuJoCo loads

from robonet.control.execute import step_autograsp  # noqa: E402
from robonet.control.tasks.push import PushScene, PushTask  # noqa: E402
from robonet.models import ModelError, ObjectMotionModel, VideoPredictor  # noqa: E402
from robonet.models.pixel_maps import expected_pixels, point_maps  # noqa: E402
from robonet.models.shipped import card, pretrained, pretrained_names, pretrained_path  # noqa: E402
from robonet.projection import pixel_rc  # noqa: E402

NAME = "push-base"


def test_push_base_ships_small_with_its_card():
    assert NAME in pretrained_names()
    assert pretrained_path(NAME).stat().st_size < 5e6
    info = card(NAME)
    assert info["command"].startswith("python benchmarks/bench_train.py") and info["cameras"] and info["robots"]
    model = pretrained(NAME)
    assert isinstance(model, VideoPredictor) and not model.training


def test_push_object_ships_small_with_its_card():
    info = card("push-object")
    assert pretrained_path("push-object").stat().st_size < 2e6
    assert "benchmarks/bench_object_seeds.py" in info["command"] and len(info["commands"]) == 4
    assert info["cameras"] == ["workspace-top"] and info["planner"]["push_path_weight"] > 0
    assert 0 < info["scores"]["learned_success"] <= info["scores"]["oracle_success"]
    model = pretrained("push-object")
    assert isinstance(model, ObjectMotionModel) and not model.training


def test_push_object_ensemble_ships_with_its_card_and_plans_as_its_models_mean():
    """Ten object models in one file, each as it was trained; the card holds the commands that
    made them (the collections' digests too), the planner's weights, the ensemble's row and its
    members' row alone."""
    from robonet.control.learned import EnsemblePredictor, load_predictor

    name = "push-object-ensemble"
    info = card(name)
    assert pretrained_path(name).stat().st_size < 8e6
    assert info["models"] == len(info["members"]) == 10 and info["kind"] == "object"
    assert [m["train_config"]["seed"] for m in info["members"]] == list(range(10))
    assert len(info["commands"]) == 2 + 10 + 2 and set(info["samples_digest"]) == {"motion", "motion15"}
    assert info["cameras"] == ["workspace-top"] and info["planner"] == card("push-object")["planner"]
    scores = info["scores"]
    assert scores["alone_learned_models"] == 10 and scores["learned_tasks"] == 150
    assert 0 < scores["alone_learned_success"] < scores["learned_success"] <= scores["oracle_success"]
    ensemble = pretrained(name)
    assert len(ensemble) == 10 and all(isinstance(m, ObjectMotionModel) and not m.training for m in ensemble.members)
    first, second = (dict(m.named_parameters())["step.0.weight"] for m in ensemble.members[:2])
    assert not torch.equal(first, second)  # ten seeds, not one model ten times
    assert isinstance(load_predictor(pretrained_path(name)), EnsemblePredictor)


def test_push_hybrid_ships_the_top_video_model_with_the_object_ensemble_and_its_planner():
    """The demo's video model: its file holds a video model filmed from the object models'
    camera and the shipped ensemble's ten models as they are, with the ensemble's planner."""
    from robonet.control.learned import HybridLearnedPredictor, load_predictor, planner_step
    from robonet.models.hybrid import HybridVideoPredictor

    name = "push-hybrid"
    info = card(name)
    assert pretrained_path(name).stat().st_size < 9e6
    assert info["kind"] == "hybrid" and info["command"].startswith("robonet model hybrid")
    assert info["cameras"] == card("push-object-ensemble")["cameras"] == ["workspace-top"]
    assert info["planner"] == card("push-object-ensemble")["planner"]
    model = pretrained(name)
    assert isinstance(model, HybridVideoPredictor) and isinstance(model.video, VideoPredictor)
    assert model.video.config.tool_points and len(model.members) == 10
    for ours, shipped in zip(model.members, pretrained("push-object-ensemble").members, strict=True):
        for x, y in zip(ours.state_dict().values(), shipped.state_dict().values(), strict=True):
            assert torch.equal(x, y)
    assert isinstance(load_predictor(pretrained_path(name)), HybridLearnedPredictor)
    assert planner_step(str(pretrained_path(name)), None) == 0.015


@pytest.mark.slow
def test_the_hybrid_foresees_a_push_its_planner_makes(tmp_path):
    """As many decisions into a seeded task as the demo shows, the planner pushes; the shipped
    hybrid's rollout of that plan (real frames from a real scene) carries the designated pixel
    with the object: the object really moves, and the pixel ends within half its displacement
    of it. (Four decisions in, the object models of round 35 plan a knock there that throws the
    object 19.8 px, and their pixel ends 13.6 px off: a knock is what no model here foresees.)"""
    from robonet.control.foresight import foresee
    from robonet.control.learned import planner_step
    from robonet.control.policies.push import PushPolicySpec
    from robonet.control.push_config import push_planner
    from robonet.demo import FORESEEN_AFTER
    from robonet.errors import ConfigError

    path = str(pretrained_path("push-hybrid"))
    spec = PushPolicySpec("learned", push_planner(step=planner_step(path, None)), ckpt=path,
                          **card("push-hybrid")["planner"])
    seen = foresee(PushTask("sawyer", 0, 0, camera="workspace-top"), spec, tmp_path / "f.gif", after=FORESEEN_AFTER)
    moved = np.linalg.norm(seen.true_px[-1] - seen.start_px)
    assert moved > 3.0, moved
    assert seen.error_px[-1] < 0.5 * moved, (seen.error_px, moved)
    assert (tmp_path / "f.gif").stat().st_size > 10_000
    with pytest.raises(ConfigError, match="needs a learned planner"):
        foresee(PushTask("sawyer", 0, 0), PushPolicySpec("random"), tmp_path / "g.gif")


def test_the_demos_object_model_pushes_objects_towards_their_goals(tmp_path):
    """The demo's last stage on two seeded tasks per robot (real scenes, the card's planner):
    objects end nearer their goals than they began, one of them within the success radius."""
    from robonet.demo import push_objects

    report = push_objects(tmp_path, seed=0, per_robot=2)
    episodes = report["episodes"]["learned"]
    assert len(episodes) == 6 and len(list((tmp_path / "gifs").glob("learned_*.gif"))) == 6
    initial = np.mean([e["initial_distance"] for e in episodes])
    final = np.mean([e["final_distance"] for e in episodes])
    assert final < initial - 0.02, (initial, final)
    assert any(e["success"] for e in episodes)


def test_an_unknown_name_lists_the_shipped_ones():
    with pytest.raises(ModelError, match=f"push-huge.*{NAME}"):
        pretrained("push-huge")


@pytest.mark.parametrize("robot", ["panda", "widowx"])
def test_the_tool_pixel_follows_a_push_on_an_unseen_task(robot):
    """Benchmark task seeds (0) are never training data (1000 on): the tool heads at the
    object for 6 steps; the model, given only the frames and actions, must carry the tool's
    pixel within 50% of its true displacement and the right way."""
    info = card(NAME)
    task = PushTask(robot, 3, 0, camera=info["cameras"][0])
    model = pretrained(NAME)
    scene = PushScene(task)
    try:
        tool = int(scene.robot.scene.tool_body)
        (first, second), (still,), _ = scene.start()
        start = pixel_rc(scene.matrix, scene.robot.data.xpos[[tool]])
        heading = scene.object_position()[:2] - scene.robot.data.xpos[tool][:2]
        step = 0.03 * heading / np.linalg.norm(heading)
        actions = [step_autograsp(scene.robot, np.array([*step, 0.0, 0.0]), t)[:4] for t in range(1, 7)]
        true = pixel_rc(scene.matrix, scene.robot.data.xpos[[tool]])
        context = torch.stack([first, second])[None]
    finally:
        scene.close()
    out = model.predict(context, torch.tensor(still[:4])[None, None].float(),
                        torch.tensor(np.stack(actions))[None].float(),
                        pixel_maps=point_maps(torch.from_numpy(start).float(), scene.plan_size)[None])
    predicted = expected_pixels(out.maps[0, -1]).numpy()
    moved = np.linalg.norm(true - start)
    assert moved > 2.0  # the push really moved the tool in the image
    assert np.linalg.norm(predicted - true) < 0.5 * moved, (predicted, true, start)
    assert float(((predicted - start) * (true - start)).sum()) > 0
