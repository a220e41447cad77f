"""The inverse model on real simulated data: it learns, resumes exactly, and runs from the CLI."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch

from robonet.cli import main
from robonet.control.reach_data import collect_training_data
from robonet.errors import RoboNetError
from robonet.models import InverseConfig
from robonet.models.inverse import InverseModel
from robonet.train import TrainConfig, checkpoint, train
from robonet.train.datasets import datasets
from robonet.train.evaluate import evaluate
from robonet.train.inverse_task import InverseTask, inverse_samples


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> Path:
    """Four short exploration trajectories of a simulated WidowX from one named camera."""
    root = tmp_path_factory.mktemp("reach-data")
    collect_training_data(root, ["widowx"], 4, cameras=["sim103"], steps=10, image_size=(32, 48), progress=False)
    return root


def _cfg(data: Path, out: Path, **changes) -> TrainConfig:
    values = dict(data=str(data), out=str(out), model="inverse", steps=4, batch_size=8, load_T=10, img_size=(32, 48),
                  val_every=2, val_batches=1, checkpoint_every=2, gif_every=4)
    return TrainConfig(**{**values, **changes})


def test_samples_pair_each_goal_with_the_displacement_to_it():
    images = torch.arange(6, dtype=torch.uint8).reshape(1, 6, 1, 1, 1, 1).expand(3, 6, 1, 3, 2, 2)
    actions = torch.arange(5, dtype=torch.float32)[None, :, None].expand(3, 5, 4)
    frames, context, current, goal, target = inverse_samples({"images": images, "actions": actions},
                                                             torch.device("cpu"), 2)
    t, k = (current[:, 0, 0, 0] * 255).round().long(), (goal[:, 0, 0, 0] * 255).round().long()
    assert torch.all(t >= 2) and torch.all(k > t) and torch.all(k <= 5)
    for i in range(3):  # the frames before t with their actions; the goal's target sums actions t..k-1
        assert (frames[i, :, 0, 0, 0] * 255).round().long().tolist() == [t[i] - 2, t[i] - 1]
        assert context[i, :, 0].tolist() == [t[i] - 2, t[i] - 1]
        assert target[i, 0] == sum(range(t[i], k[i]))


@pytest.mark.slow
def test_overfits_a_few_clips_far_below_the_mean_action(clips, tmp_path):
    cfg = _cfg(clips, tmp_path / "overfit", steps=600, batch_size=16, lr=1e-3, val_every=10**6, cache=True,
               checkpoint_every=10**6, gif_every=10**6)
    model, _ = checkpoint.load_model(train(cfg))
    # Every clip of the few, each with many fixed (t, goal) draws.
    metrics = InverseTask(cfg).validate(model, datasets(cfg, names=("train",))["train"], torch.device("cpu"), 8)
    assert metrics["l1"] < 0.4 * metrics["const_l1"], metrics


def test_resume_is_bit_exact_and_checkpoints_rebuild_the_model(clips, tmp_path):
    straight = checkpoint.load(train(_cfg(clips, tmp_path / "straight", steps=6, checkpoint_every=3)))
    out = tmp_path / "interrupted"
    train(_cfg(clips, out, steps=6, checkpoint_every=3), stop_at=3)
    resumed = checkpoint.load(train(_cfg(clips, out, steps=6, checkpoint_every=3)))
    assert resumed["step"] == 6 and resumed["model_kind"] == "inverse"
    for name, value in straight["model"].items():
        torch.testing.assert_close(resumed["model"][name], value, rtol=0, atol=0, msg=name)
    model, _ = checkpoint.load_model(out / "last.pt")
    assert isinstance(model, InverseModel) and model.config.image_size == (32, 48)
    assert torch.all(model.target_scale[:2] > model.action_scale[:2])  # several steps travel further (z hits bounds)
    with pytest.raises(RoboNetError, match="evaluate scores video models"):
        evaluate(out / "last.pt", split="train")


def test_video_only_settings_are_refused_not_ignored(clips, tmp_path):
    for change, named in (({"loss": "l2"}, "loss"), ({"track_weight": 0.1}, "track_weight"),
                          ({"precision": "bf16"}, "precision (the inverse model trains in float32")):
        with pytest.raises(RoboNetError, match=re.escape(named)):
            train(_cfg(clips, tmp_path / "refused", **change))
    assert not (tmp_path / "refused" / "last.pt").exists()


def test_finetuning_keeps_the_checkpoints_kind(clips, tmp_path):
    base = train(_cfg(clips, tmp_path / "base"))
    tuned = train(_cfg(clips, tmp_path / "tuned", model="base", steps=2), init_from=str(base))
    assert checkpoint.load(tuned)["model_kind"] == "inverse"
    # Named "base" (a video config) but fine-tuning an inverse model: the inverse model's rate.
    assert checkpoint.load(tuned)["train_config"]["lr"] == 3e-4


def test_forward_shapes_and_context_check():
    model = InverseModel(InverseConfig(image_size=(32, 48)))
    frames, current = torch.rand(2, 2, 3, 32, 48), torch.rand(2, 3, 32, 48)
    assert model.act(frames, torch.zeros(2, 2, 4), current, current).shape == (2, 4)
    with pytest.raises(Exception, match="2 context frames"):
        model(frames[:, :1], torch.zeros(2, 1, 4), current, current)


def test_cli_trains_an_inverse_model_and_benches_it(clips, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["train", "--model", "inverse", "--data", str(clips), "--out", str(out), "--steps", "2",
                 "--batch-size", "4", "--load-t", "8", "--img-size", "32x48", "--val-every", "2",
                 "--checkpoint-every", "2"]) == 0
    assert main(["bench", "reach", "--ckpt", str(out / "last.pt"), "--robots", "widowx", "--tasks", "1",
                 "--steps", "3", "--seen-cams", "sim103", "--gifs", str(tmp_path / "gifs")]) == 0
    printed = capsys.readouterr().out
    assert "inverse: precision fp32" in printed  # whatever the CPU: this model trains in float32
    assert ", lr 0.0003" in printed  # no --lr: the inverse model's own, not the video model's 1e-3
    for policy, view in (("random", "seen"), ("oracle", "seen"), ("model", "seen"), ("model", "heldout")):
        assert any(line.split()[:3] == [policy, view, "widowx"] for line in printed.splitlines()), printed
    assert list((tmp_path / "gifs").glob("model_heldout_widowx_*.gif"))
