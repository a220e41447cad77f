"""A video model whose designated objects move as object models say (robonet.models.hybrid)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from robonet.models.compositing import composite_objects, object_masks, object_sources
from robonet.models.exceptions import ModelError
from robonet.models.pixel_maps import expected_pixels, point_maps

# A video model of the current lab filmed from workspace-top (benchmarks/checkpoints/README.md),
# the camera the shipped object models were trained with.
TOP_VIDEO = Path(__file__).resolve().parents[1] / "benchmarks" / "checkpoints" / "lab5.pt"


def test_an_objects_source_moves_a_map_by_its_step_and_leaves_the_rest_as_predicted():
    torch.manual_seed(0)
    now, after = torch.tensor([[[20.3, 30.6]]]), torch.tensor([[[21.1, 33.2]]])
    previous = point_maps(now[0], (48, 64))[None]  # (1, 1, H, W)
    step = object_sources(now, after, (48, 64), 3.0)
    # A video model that copies leaves the map where it was: swept, so it goes with the object.
    copied = composite_objects(previous, previous, step, "zeros")
    torch.testing.assert_close(copied.sum(), torch.tensor(1.0))
    torch.testing.assert_close(expected_pixels(copied)[0, 0], after[0, 0], atol=1e-4, rtol=0)
    predicted = torch.rand(1, 1, 48, 64)  # whatever the video model put there
    out = composite_objects(previous, predicted, step, "zeros")
    masks = object_masks(now, after, (48, 64), 3.0)[0, 0]
    assert masks[20, 30] == 1 and masks[21, 33] == 1 and masks[20, 32] == 1  # both ends and the swept path
    outside = masks == 0
    assert outside.sum() > 48 * 64 - 80  # a capsule about 6 px wide and 9 long
    torch.testing.assert_close(out[0, 0][outside], predicted[0, 0][outside], rtol=0, atol=0)
    # The object's own map moves by its step alone, whatever the video model did with it.
    own = composite_objects(previous, predicted, step, "zeros", own_maps=True)
    torch.testing.assert_close(own, copied, rtol=0, atol=0)
    # An object that stays keeps its map, and a frame's source is the previous frame moved.
    image = torch.rand(1, 3, 48, 64)
    torch.testing.assert_close(composite_objects(image, torch.zeros_like(image),
                                                 object_sources(now, now, (48, 64), 3.0), "border")
                               [..., 19:23, 29:33], image[..., 19:23, 29:33])


def _start(camera: str = "workspace-top"):
    """A real pushing start: the two context frames, the still action, the states, and the
    commanded footprints of 6 sequences of 8 steps that sweep towards the object."""
    from robonet.control.footprints import CommandedFootprints
    from robonet.control.tasks.push import PushScene, PushTask
    from robonet.projection import pixel_rc

    scene = PushScene(PushTask("sawyer", 1, 0, camera=camera))
    try:
        (first, second), (still,), states = scene.start()
        obj = pixel_rc(scene.matrix, scene.robot.data.xpos[[scene.body]])
        rng = np.random.default_rng(0)
        tool_xy = scene.robot.tool_pose()[:2]
        towards = scene.object_position()[:2] - tool_xy
        towards = 0.015 * towards / np.linalg.norm(towards)
        actions = np.zeros((6, 8, 4))
        actions[..., :2] = towards + rng.normal(0, 0.004, (6, 8, 2))
        tool = CommandedFootprints(scene, 2).from_command(scene.robot.commanded_pose, [still], actions)
        return (torch.stack([first, second])[None], torch.tensor(still[:4])[None, None].float(),
                torch.tensor(actions).float(), torch.from_numpy(obj).float(), tool,
                torch.from_numpy(np.stack(states))[None].float())
    finally:
        scene.close()


def test_the_hybrid_moves_the_designated_object_as_its_object_model_does_and_the_frame_with_it():
    """On a real start, through the real shipped object model and a real video model: the
    designated object's map goes where the object model's track goes, the frame changes only
    where an object's step sweeps, and a second designated pixel left to the video model (a
    point on the tool) moves as the video model alone moves it."""
    from robonet.models.hybrid import HybridVideoPredictor
    from robonet.models.loading import load_model
    from robonet.models.shipped import pretrained

    video, _ = load_model(TOP_VIDEO)
    objects = pretrained("push-object")
    hybrid = HybridVideoPredictor(video, objects)
    frames, still, actions, obj, tool, states = _start()
    tool_point = tool[0, 1, :2][None]  # where the tool is now, (1, 2)
    maps = point_maps(torch.cat([obj, tool_point]), (48, 64))[None]  # (1, 2, H, W)
    out = hybrid.predict(frames, still, actions, maps, tool, objects=1)
    track = objects.track(frames[0, -1], obj, tool[:, -9:])[:, :, 0]  # (6, 8, 2)
    assert (track[:, -1] - obj).norm(dim=-1).max() > 1.0  # some sequences push it
    moved = expected_pixels(out.maps[:, :, 0])
    assert (moved - track).norm(dim=-1).max() < 0.1
    alone = video.predict(frames, still, actions, pixel_maps=maps, tool_points=tool[..., :3])
    # The video model alone leaves the pushed object behind (round 1-19's copying).
    assert (expected_pixels(alone.maps[:, -1, 0]) - track[:, -1]).norm(dim=-1).mean() > 0.5
    # The first frame is the video model's own wherever the object's first step did not sweep;
    # later ones differ anywhere, since the video model reads the frame it was given back.
    swept = object_masks(obj.expand(6, 1, 2), track[:, :1], (48, 64), 3.0)[:, 0] > 0  # (6, H, W)
    first = (out.frames[:, 0] - alone.frames[:, 0]).abs().amax(dim=1)
    assert first[~swept].max() < 1e-4 and first[swept].max() > 0.05
    far = (track - tool_point).norm(dim=-1).min(dim=1).values > 8  # sequences whose object stays clear of it
    if far.any():
        torch.testing.assert_close(out.maps[far][:, :, 1], alone.maps[far][:, :, 1], atol=1e-4, rtol=0)


def test_robonet_model_hybrid_writes_one_file_that_plans_and_refuses_what_cannot_be_one(tmp_path, capsys):
    from robonet.cli import main
    from robonet.control.learned import HybridLearnedPredictor, load_predictor, planner_step
    from robonet.models.hybrid import HybridVideoPredictor
    from robonet.models.loading import load_model, model_config, read_state
    from robonet.models.shipped import checkpoint_card, pretrained_path

    objects = str(pretrained_path("push-object"))
    out = tmp_path / "hybrid.pt"
    assert main(["model", "hybrid", "--video", str(TOP_VIDEO), "--objects", objects, "--out", str(out)]) == 0
    assert "frames with its objects moved by" in capsys.readouterr().out
    card = checkpoint_card(out)
    assert card["kind"] == "hybrid" and card["cameras"] == ["workspace-top"] and card["radius"] == 3.0
    model, _ = load_model(out)
    assert isinstance(model, HybridVideoPredictor) and not model.training and model.radius == 3.0
    for x, y in zip(model.video.state_dict().values(), load_model(TOP_VIDEO)[0].state_dict().values(), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)
    predictor = load_predictor(out)
    assert isinstance(predictor, HybridLearnedPredictor) and predictor.reads_tool_points
    assert planner_step(str(out), None, 0.06) == 0.015  # the object models' step, as they record it
    frames, still, actions, obj, tool, _ = _start()
    rollout = predictor.predict(frames, still, actions, point_maps(obj, (48, 64))[None], tool_points=tool)
    assert rollout.frames.shape == (6, 8, 3, 48, 64) and rollout.maps.shape == (6, 8, 1, 48, 64)
    with pytest.raises(ModelError, match="a hybrid of a video model and object models, where one model"):
        model_config(read_state(out), str(out))

    base = str(pretrained_path("push-base"))
    for bad, says in ((["--video", base, "--objects", objects], "a hybrid needs both on one camera"),
                      (["--video", objects, "--objects", objects], "must be a video model and object models"),
                      (["--video", str(TOP_VIDEO), "--objects", str(TOP_VIDEO)], "must be a video model and object"),
                      (["--video", str(TOP_VIDEO), "--objects", objects, "--radius", "0"], "radius must be positive"),
                      (["--video", str(tmp_path / "none.pt"), "--objects", objects], "none.pt: no such checkpoint")):
        assert main(["model", "hybrid", *bad, "--out", str(tmp_path / "bad.pt")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and says in err, err
        assert not (tmp_path / "bad.pt").exists()
    assert main(["model", "ensemble", str(out), str(out), "--out", str(tmp_path / "bad.pt")]) == 2
    assert "a hybrid; an ensemble holds video or object models" in capsys.readouterr().err
    assert main(["finetune", "--ckpt", str(out), "--data", str(tmp_path), "--out", str(tmp_path / "ft")]) == 2
    assert "a hybrid's file holds a video model and object models, trained apart" in capsys.readouterr().err
    assert main(["evaluate", "--ckpt", str(out)]) == 2
    assert "a hybrid model; evaluate scores video models" in capsys.readouterr().err
    with pytest.raises(ModelError, match="needs the tool's footprints"):
        model.predict(frames, still, actions, point_maps(obj, (48, 64))[None], tool[..., :3])
