"""Training runs end to end: checkpoints, resume, fine-tuning, evaluation, torchrun."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from robonet.catalog.catalog import Catalog
from robonet.errors import RoboNetError
from robonet.synthetic import SyntheticConfig, write_dataset
from robonet.train import TrainConfig, checkpoint, train
from robonet.train.evaluate import evaluate
from robonet.train.metrics import psnr, ssim


@pytest.fixture(scope="module")
def collection(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("collection")
    write_dataset(root, 24, robots=("sawyer", "franka", "widowx"), config=SyntheticConfig(T=8, height=48, width=64),
                  progress=False)
    return root


def _cfg(collection: Path, out: Path, **changes) -> TrainConfig:
    values = dict(data=str(collection), out=str(out), model="tiny", steps=4, batch_size=4, load_T=6,
                  img_size=(24, 32), val_every=2, val_batches=1, checkpoint_every=2, gif_every=4)
    return TrainConfig(**{**values, **changes})


def test_train_writes_checkpoint_gif_and_tensorboard(collection, tmp_path):
    path = train(_cfg(collection, tmp_path / "run"))
    state = checkpoint.load(path)
    assert state["step"] == 4
    assert state["train_config"]["model"] == "tiny" and state["model_config"]["action_dim"] == 4
    model, _ = checkpoint.load_model(path)
    assert model.config.channels == (8, 16, 16)
    assert (tmp_path / "run" / "predictions_step000004.gif").exists()
    assert list((tmp_path / "run" / "tensorboard").glob("events.out.tfevents.*"))


def test_resume_continues_to_the_same_state(collection, tmp_path):
    straight = checkpoint.load(train(_cfg(collection, tmp_path / "straight", steps=6, checkpoint_every=3)))
    out = tmp_path / "interrupted"
    train(_cfg(collection, out, steps=6, checkpoint_every=3), stop_at=3)
    assert checkpoint.load(out / "last.pt")["step"] == 3
    resumed = checkpoint.load(train(_cfg(collection, out, steps=6, checkpoint_every=3)))
    assert resumed["step"] == 6
    for name, value in straight["model"].items():
        torch.testing.assert_close(resumed["model"][name], value, rtol=0, atol=0, msg=name)
    assert {int(s["step"]) for s in resumed["optimizer"]["state"].values()} == {6}
    done = train(_cfg(collection, out, steps=6))  # finished: nothing more to do
    assert checkpoint.load(done)["step"] == 6


def test_resuming_with_other_settings_is_refused_with_the_differences(collection, tmp_path):
    out = tmp_path / "run"
    train(_cfg(collection, out, steps=4), stop_at=2)
    with pytest.raises(RoboNetError, match=r"img_size=\(24, 32\) \(now \(48, 64\)\), loss='l1' \(now 'l2'\)"):
        train(_cfg(collection, out, steps=4, img_size=(48, 64), loss="l2"))
    assert checkpoint.load(train(_cfg(collection, out, steps=6)))["step"] == 6  # more steps may be asked for


def test_finetune_starts_from_the_checkpoint(collection, tmp_path):
    base = train(_cfg(collection, tmp_path / "base", where="robot != 'widowx'"))
    tuned = train(_cfg(collection, tmp_path / "tuned", where="robot == 'widowx'", steps=2), init_from=str(base))
    a, b = checkpoint.load(base)["model"], checkpoint.load(tuned)["model"]
    assert a.keys() == b.keys() and any(not torch.equal(a[k], b[k]) for k in a)
    assert checkpoint.load(tuned)["train_config"]["where"] == "robot == 'widowx'"
    with pytest.raises(RoboNetError, match="model takes 4-D actions"):
        train(_cfg(collection, tmp_path / "bad", target_adim=5), init_from=str(base))


def test_a_model_trained_without_states_learns_to_read_and_predict_them(collection, tmp_path):
    """Fine-tuned with ``use_state``, a model starts as it was (the state's weights at zero)
    and learns to predict the states it will read open loop: better than holding the last."""
    from robonet.data import LoaderConfig, RoboNetDataset
    from robonet.models.loading import with_state

    base = train(_cfg(collection, tmp_path / "base"))
    old, _ = checkpoint.load_model(base)
    new = with_state(old, 5)
    frames, actions = torch.rand(2, 4, 3, 24, 32), torch.randn(2, 3, 4)
    torch.testing.assert_close(new(frames, actions, torch.rand(2, 4, 5)).frames, old(frames, actions).frames,
                               rtol=0, atol=0)

    tuned = train(_cfg(collection, tmp_path / "tuned", use_state=True, steps=100, val_every=1000,
                       checkpoint_every=1000, gif_every=1000), init_from=str(base))
    model, state = checkpoint.load_model(tuned)
    assert model.config.use_state and state["train_config"]["use_state"]
    cat = Catalog.build(collection)
    clips = RoboNetDataset(cat, LoaderConfig(load_T=6, img_size=(24, 32)))
    batch = {k: torch.stack([clips[i][k] for i in range(len(clips))]) for k in ("images", "actions", "states")}
    frames, actions, states = batch["images"][:, :, 0].float() / 255, batch["actions"], batch["states"]
    with torch.no_grad():
        predicted = model(frames, actions, states, ground_truth_prob=0.0).states
    # x and y follow the actions; z stops at the workspace's floor and the gripper is autograsp's.
    held = (states[:, 1:2, :2] - states[:, 2:, :2]).abs().mean()
    assert float((predicted[..., :2] - states[:, 2:, :2]).abs().mean()) < 0.3 * float(held)
    with pytest.raises(RoboNetError, match="5-D states; the run asks for 4-D actions and no states"):
        train(_cfg(collection, tmp_path / "back", steps=1), init_from=str(tuned))
    with pytest.raises(RoboNetError, match="state_weight=-1"):
        TrainConfig(use_state=True, state_weight=-1.0)


def test_evaluate_reports_per_step_metrics_against_copy_last(collection, tmp_path):
    path = train(_cfg(collection, tmp_path / "run"))
    result = evaluate(path, split="train", max_batches=2, batch_size=4)
    assert result["predicted_steps"] == 4 and result["clips"] == 8
    for key in ("psnr", "ssim", "copy_last_psnr", "copy_last_ssim"):
        assert len(result["per_step"][key]) == 4
    saved = json.loads((tmp_path / "run" / "eval_train.json").read_text())
    assert saved["mean"] == result["mean"]
    assert (tmp_path / "run" / "eval_train.gif").exists()
    assert "not computed" in result["lpips"]
    # A split with nothing in it is an error, never the train split relabelled as test.
    from robonet.data.splits import split_of

    cat = Catalog.build(collection, progress=False)
    sha = next(s for s in cat["sha256"] if split_of(s) == "train")
    with pytest.raises(RoboNetError, match=r"the test split is empty \(1 trajectories, 1 train, 0 val, 0 test\)"):
        evaluate(path, split="test", where=f"sha256 == '{sha}'")


def test_metrics_on_known_images():
    a = torch.rand(2, 3, 3, 16, 16)
    assert torch.all(ssim(a, a) > 0.999)
    noisy = (a + 0.1).clamp(0, 1)
    assert torch.all(psnr(a, a) > 90)
    assert torch.all(psnr(noisy, a) < psnr(a + 0.01, a))


@pytest.mark.slow
def test_torchrun_two_processes_share_one_frame_cache_of_a_url(collection, tmp_path):
    """Two processes on data named by an fsspec URL: the frame cache (in the user's cache
    folder, as for any URL) is built once by the main process and read by both."""
    shutil.copytree(collection, tmp_path / "data")  # its own index folder: no catalog built yet
    env = {**os.environ, "OMP_NUM_THREADS": "1", "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", "29517",
           "-m", "robonet.cli", "train", "--data", f"file://{tmp_path / 'data'}", "--out", str(tmp_path / "ddp"),
           "--model", "tiny", "--cache", "--steps", "3", "--batch-size", "2", "--load-t", "6", "--img-size", "24x32",
           "--val-every", "3", "--checkpoint-every", "3", "--gif-every", "3"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert checkpoint.load(tmp_path / "ddp" / "last.pt")["step"] == 3
    assert "parameters across 2 processes differ by at most 0" in out.stdout  # gradients in sync
    caches = [p.parent for p in (tmp_path / "xdg").rglob("info.json")]
    assert len(caches) == 1 and caches[0].name == "cache-24x32"
    assert sorted(p.name for p in caches[0].parent.iterdir()) == ["cache-24x32"]  # no half-built copy


def test_budgeted_run_stops_when_the_budget_is_spent(collection, tmp_path):
    cfg = _cfg(collection, tmp_path / "budget", steps=10_000, budget_minutes=0.05, val_every=10_000,
               checkpoint_every=10_000, gif_every=10_000)
    state = checkpoint.load(train(cfg))
    assert 1 <= state["step"] < 10_000
    assert state["extra"]["seconds"] >= 3.0
    assert cfg.lr is None and state["train_config"]["lr"] == 1e-3  # a video model's own default
    assert state["optimizer"]["param_groups"][0]["lr"] < 0.2 * 1e-3  # annealed over the budget


def test_the_command_takes_a_budget_in_minutes(collection, tmp_path, capfd):
    from robonet.cli import main

    out = tmp_path / "cli-budget"
    assert main(["train", "--data", str(collection), "--out", str(out), "--model", "tiny", "--img-size", "24x32",
                 "--load-t", "6", "--batch-size", "4", "--steps", "100000", "--minutes", "0.05",
                 "--val-every", "100000", "--checkpoint-every", "100000", "--gif-every", "100000"]) == 0
    state = checkpoint.load(out / "last.pt")
    assert 1 <= state["step"] < 100_000 and state["train_config"]["budget_minutes"] == 0.05
    assert "left=0.0min" in capfd.readouterr().err  # the bar's ETA: what is left of the budget
    tuned = tmp_path / "cli-tuned"
    assert main(["finetune", "--ckpt", str(out / "last.pt"), "--data", str(collection), "--out", str(tuned),
                 "--img-size", "24x32", "--load-t", "6", "--batch-size", "4", "--steps", "2", "--val-every", "2",
                 "--checkpoint-every", "2", "--gif-every", "100"]) == 0
    assert checkpoint.load(tuned / "last.pt")["step"] == 2
