"""The maps' contact gate: a designated pixel moves only by the share its gate gives it, and
the gate learns from tracks which points a step moves."""

from __future__ import annotations

import pytest
import torch

from robonet.errors import ConfigError
from robonet.models import build
from robonet.models.configs import get_config
from robonet.models.loading import with_map_heads
from robonet.models.losses import gate_loss
from robonet.models.pixel_maps import expected_pixels, point_maps
from robonet.train.config import GATE_MOVED_PX, TrainConfig
from robonet.train.video_task import Tracked

SIZE = (24, 32)


def _clip(batch: int = 2, steps: int = 3, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    frames = torch.rand(batch, steps + 1, 3, *SIZE, generator=g)
    actions = torch.randn(batch, steps, 4, generator=g) * 0.03
    start = torch.tensor([[10.3, 12.6], [14.0, 20.0]]).expand(batch, 2, 2)
    return frames, actions, start


def _with_gate_logit(model, logit: float):
    torch.nn.init.zeros_(model.map_gate.head[-1].weight)
    torch.nn.init.constant_(model.map_gate.head[-1].bias, logit)
    return model


@torch.no_grad()
def test_a_closed_gate_leaves_the_maps_where_they_were_and_an_open_one_moves_them_as_without_it():
    torch.manual_seed(0)
    plain = build(get_config("tiny").replace(image_size=SIZE, map_masks=True))
    # A flow of about a pixel a step, and maps taken from the warped previous frame alone, so
    # that the maps visibly move when the gate lets them.
    for head in plain.flow_heads:
        torch.nn.init.zeros_(head.weight)
        head.bias.data[:2] = torch.tensor([0.5, 0.3])
    plain.map_mask_head.bias.data[0] = 12.0
    gated = with_map_heads(plain, gate=True).eval()
    plain.eval()
    frames, actions, start = _clip()
    maps = point_maps(start, SIZE)
    reference = plain(frames, actions, pixel_maps=maps)
    moved = (expected_pixels(reference.maps[:, -1]) - start).norm(dim=-1)
    assert moved.min() > 0.5  # the flows do move the points

    opened = _with_gate_logit(gated, 30.0)(frames, actions, pixel_maps=maps)
    assert torch.equal(opened.frames, reference.frames)  # the gate never touches the frames
    torch.testing.assert_close(opened.maps, reference.maps, atol=1e-5, rtol=0)
    assert torch.all(opened.map_gate > 0.999)

    closed = _with_gate_logit(gated, -30.0)(frames, actions, pixel_maps=maps)
    assert torch.equal(closed.frames, reference.frames)
    torch.testing.assert_close(expected_pixels(closed.maps), start[:, None].expand(-1, 2, -1, -1), atol=1e-4,
                               rtol=0)
    torch.testing.assert_close(closed.map_mass, torch.ones_like(closed.map_mass), atol=1e-4, rtol=0)

    half = _with_gate_logit(gated, 0.0)(frames, actions, pixel_maps=maps)
    # Half of each map moved: after one step its point lies halfway along the transported one.
    one_step = plain(frames[:, :3], actions[:, :2], pixel_maps=maps)
    torch.testing.assert_close(expected_pixels(half.maps[:, 0]),
                               (start + expected_pixels(one_step.maps[:, 0])) / 2, atol=1e-4, rtol=0)


def test_the_gate_learns_from_tracks_which_points_a_step_moves():
    """The tool's point moves every step; the object's only in steps that push along +x, as
    contact is one-sided. Trained on the gate's loss alone, the gate tells them apart on
    clips it never saw."""
    torch.manual_seed(0)
    model = with_map_heads(build(get_config("tiny").replace(image_size=SIZE)), gate=True)
    opt = torch.optim.Adam(model.map_gate.parameters(), lr=3e-3)

    def batch(seed: int) -> tuple[torch.Tensor, torch.Tensor, Tracked]:
        frames, actions, start = _clip(batch=16, steps=4, seed=seed)
        # The tool red, the object blue, as a gate tells them apart by what lies under them.
        for point, colour in zip(start[0].round().long(), ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]), strict=True):
            r, c = point.tolist()
            frames[:, :, :, r - 1 : r + 2, c - 1 : c + 2] = torch.tensor(colour).view(3, 1, 1)
        pushes = (actions[:, 1:, 0] > 0).float()  # (B, T): the actions after the two context frames
        step = torch.stack([torch.ones_like(pushes), pushes], dim=-1)[..., None] * torch.tensor([0.0, 1.0])
        future = start[:, None] + step.cumsum(dim=1)
        return frames, actions, Tracked(start=start, future=future, valid=torch.ones(16, 3, 2, dtype=torch.bool))

    for i in range(150):
        frames, actions, tracked = batch(100 + i)
        out = model(frames, actions, pixel_maps=tracked.start_maps(SIZE))
        loss = gate_loss(out.map_gate, *tracked.step_moved())
        opt.zero_grad()
        loss.backward()
        opt.step()
    frames, actions, tracked = batch(7)
    with torch.no_grad():
        gates = model.eval()(frames, actions, pixel_maps=tracked.start_maps(SIZE)).map_gate
    moved, _ = tracked.step_moved()
    assert moved[..., 1].any() and not moved[..., 1].all()
    still_right, _, still = tracked.gate_counts(gates)[0]
    moving_right, _, moving = tracked.gate_counts(gates)[1]
    assert still_right / still > 0.9 and moving_right / moving > 0.9, (still_right, still, moving_right, moving)
    assert gates[..., 0].min() > 0.5  # the tool's point moves in every step


def test_a_step_counts_as_moved_beyond_the_threshold_and_only_where_tracked_at_both_ends():
    start = torch.zeros(1, 1, 2)
    future = torch.tensor([[0.0, GATE_MOVED_PX / 2], [0.0, GATE_MOVED_PX * 3], [0.0, GATE_MOVED_PX * 3]])
    valid = torch.tensor([[True], [False], [True]])
    tracked = Tracked(start=start, future=future.view(1, 3, 1, 2), valid=valid.view(1, 3, 1))
    moved, counted = tracked.step_moved()
    assert moved.flatten().tolist() == [False, True, False]
    assert counted.flatten().tolist() == [True, False, False]  # the third step starts from an untracked point


def test_a_gate_without_tracks_is_refused():
    with pytest.raises(ConfigError, match="track_weight"):
        TrainConfig(gate_weight=1.0)
    with pytest.raises(ConfigError, match=">= 0"):
        TrainConfig(track_weight=0.05, gate_weight=-1.0)


def test_a_gate_added_to_a_trained_model_learns_at_its_own_rate():
    from robonet.train.video_task import VideoTask

    model = with_map_heads(build(get_config("tiny").replace(image_size=SIZE)), gate=True)
    cfg = TrainConfig(track_weight=0.05, gate_weight=0.1, lr=3e-4, gate_lr=3e-3)
    rest, gate = VideoTask(cfg).param_groups(model)
    assert (rest["lr"], gate["lr"]) == (3e-4, 3e-3)
    assert {id(p) for p in gate["params"]} == {id(p) for p in model.map_gate.parameters()}
    assert len(rest["params"]) + len(gate["params"]) == len(list(model.parameters()))
    (whole,) = VideoTask(TrainConfig(track_weight=0.05, gate_weight=0.1, lr=3e-4)).param_groups(model)
    assert whole["lr"] == 3e-4 and len(whole["params"]) == len(list(model.parameters()))
    with pytest.raises(ConfigError, match="gate_lr"):
        TrainConfig(track_weight=0.05, gate_weight=0.1, gate_lr=0.0)


def test_a_glimpse_is_the_patch_around_its_point_and_zero_beyond_the_frame():
    from robonet.models.warping import glimpses

    images = torch.rand(1, 3, 24, 32)
    # A 4x4 patch centred at (10.5, 20.5) covers rows 9-12 and columns 19-22 exactly.
    patches = glimpses(images, torch.tensor([[[10.5, 20.5], [0.5, 0.5]]]), 4)
    assert patches.shape == (1, 2, 3, 4, 4)
    torch.testing.assert_close(patches[0, 0], images[0, :, 9:13, 19:23])
    torch.testing.assert_close(patches[0, 1, :, 1:, 1:], images[0, :, :3, :3])  # its first row and column lie outside
    torch.testing.assert_close(patches[0, 1, :, 0], torch.zeros(3, 4), atol=1e-5, rtol=0)
    torch.testing.assert_close(patches[0, 1, :, :, 0], torch.zeros(3, 4), atol=1e-5, rtol=0)


@torch.no_grad()
def test_a_sharpened_gate_pushes_each_gate_towards_zero_or_one():
    model = with_map_heads(build(get_config("tiny").replace(image_size=SIZE)), gate=True).eval()
    torch.nn.init.normal_(model.map_gate.head[-1].weight, std=0.05)  # gates spread around the open start
    torch.nn.init.constant_(model.map_gate.head[-1].bias, 0.0)
    frames, actions, start = _clip(batch=4, steps=3)
    maps = point_maps(start, SIZE)
    plain = model(frames, actions, pixel_maps=maps).map_gate
    model.map_gate.sharpness = 4.0
    sharp = model(frames, actions, pixel_maps=maps).map_gate
    assert not torch.allclose(plain, torch.full_like(plain, 0.5), atol=1e-3)
    # The same side of one half, and further from it.
    assert torch.equal(plain > 0.5, sharp > 0.5)
    assert torch.all((sharp - 0.5).abs() >= (plain - 0.5).abs() - 1e-6)


def test_only_a_gated_model_can_be_sharpened(tmp_path):
    from robonet.control.learned import load_predictor
    from robonet.control.policies.push import PushPolicySpec
    from robonet.models.exceptions import ModelError
    from robonet.models.shipped import weights_dir

    with pytest.raises(ModelError, match="no contact gate"):
        load_predictor(weights_dir() / "push-base.pt", "fp32", gate_sharpness=4.0)
    with pytest.raises(ConfigError, match="positive"):
        PushPolicySpec("learned", ckpt="x.pt", gate_sharpness=0.0)
    with pytest.raises(ConfigError, match="no contact gate"):
        PushPolicySpec("oracle", gate_sharpness=4.0)
    from robonet.control.push_config import ControlBenchConfig

    with pytest.raises(ConfigError, match="--gate-sharpness: only a learned planner uses it"):
        ControlBenchConfig(policies=("random", "oracle"), gate_sharpness=4.0).specs()
