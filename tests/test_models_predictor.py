"""The video predictor: its API (shapes, batching, maps, scheduled sampling, precision,
configs) and a real learning test (the tiny model overfits a few action-driven clips)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from robonet.cli import main  # noqa: E402
from robonet.models import (  # noqa: E402
    ModelError,
    autocast,
    build,
    count_params,
    get_config,
    l1_loss,
    macs_per_frame,
    to_channels_last,
)

H, W = 16, 24


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """These batches gain little from a second thread, and on shared cores a busy neighbour
    makes two OpenMP threads wait on each other (the tests ran 5-50x slower)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return build("tiny").eval()


def _inputs(n_ctx_batch: int, batch: int, horizon: int = 4):
    g = torch.Generator().manual_seed(1)
    return (
        torch.rand(n_ctx_batch, 2, 3, H, W, generator=g),
        torch.rand(n_ctx_batch, 1, 4, generator=g),
        torch.rand(batch, horizon, 4, generator=g) - 0.5,
    )


def test_predict_batches_action_sequences_over_a_shared_context(model):
    frames, ctx_actions, future = _inputs(1, 50, horizon=5)
    maps = torch.zeros(1, 2, H, W)
    maps[0, 0, 5, 7] = 1.0
    maps[0, 1, 10, 3] = 1.0
    out = model.predict(frames, ctx_actions, future, pixel_maps=maps)
    assert out.frames.shape == (50, 5, 3, H, W)
    assert out.maps.shape == (50, 5, 2, H, W)
    assert out.states is None
    assert out.frames.min() >= 0.0 and out.frames.max() <= 1.0
    assert torch.allclose(out.maps.sum((-2, -1)), torch.ones(50, 5, 2), atol=1e-5)
    # Sharing the context is the same as repeating it for every sequence.
    repeated = model.predict(
        frames.expand(50, -1, -1, -1, -1), ctx_actions.expand(50, -1, -1), future,
        pixel_maps=maps.expand(50, -1, -1, -1),
    )
    assert torch.allclose(out.frames, repeated.frames, atol=1e-5)
    assert torch.allclose(out.maps, repeated.maps, atol=1e-5)
    # Chunking the sequences changes nothing but speed.
    chunked = model.predict(frames, ctx_actions, future, pixel_maps=maps, chunk_size=7)
    assert torch.allclose(out.frames, chunked.frames, atol=1e-5)
    assert torch.allclose(out.maps, chunked.maps, atol=1e-5)


def test_untrained_model_starts_near_copy_last_frame(model):
    frames, ctx_actions, future = _inputs(1, 3)
    out = model.predict(frames, ctx_actions, future)
    assert (out.frames - frames[:, -1:]).abs().mean() < 0.01


def test_map_mass_is_read_before_the_maps_are_renormalised(model):
    """An untrained model nearly copies the last frame, so its warps keep an interior map's
    mass: a map given with half its mass has half after the first step, then one."""
    frames, ctx_actions, future = _inputs(1, 2, horizon=3)
    maps = torch.zeros(1, 1, H, W)
    maps[0, 0, 8, 12] = 0.5
    out = model.predict(frames, ctx_actions, future, pixel_maps=maps)
    assert out.map_mass.shape == (2, 3, 1)
    assert torch.allclose(out.map_mass[:, 0], torch.full((2, 1), 0.5), atol=0.02)
    assert torch.allclose(out.map_mass[:, 1:], torch.ones(2, 2, 1), atol=0.04)
    assert torch.allclose(out.maps.sum((-2, -1)), torch.ones(2, 3, 1), atol=1e-5)
    assert model.predict(frames, ctx_actions, future).map_mass is None


def test_forward_closed_loop_equals_predict(model):
    frames, ctx_actions, future = _inputs(3, 3, horizon=4)
    clip = torch.cat([frames, torch.rand(3, 4, 3, H, W)], dim=1)
    actions = torch.cat([ctx_actions, future], dim=1)
    with torch.no_grad():
        rollout = model(clip, actions, ground_truth_prob=0.0)
    assert rollout.frames.shape == (3, 4, 3, H, W)
    assert torch.allclose(rollout.frames, model.predict(frames, ctx_actions, future).frames)


def test_teacher_forcing_feeds_the_ground_truth(model):
    frames, ctx_actions, future = _inputs(2, 2, horizon=3)
    clip = torch.cat([frames, torch.rand(2, 3, 3, H, W)], dim=1)
    actions = torch.cat([ctx_actions, future], dim=1)
    with torch.no_grad():
        forced = model(clip, actions, ground_truth_prob=1.0).frames
        changed = clip.clone()
        changed[:, 2] = 0.0  # the target of step 0 and the input of step 1
        forced_changed = model(changed, actions, ground_truth_prob=1.0).frames
        free_changed = model(changed, actions, ground_truth_prob=0.0).frames
    assert torch.equal(forced[:, 0], forced_changed[:, 0])
    assert not torch.allclose(forced[:, 1], forced_changed[:, 1])
    assert torch.allclose(forced[:, 0], free_changed[:, 0])


def test_states_and_cdna_variant_trains():
    torch.manual_seed(0)
    cfg = get_config("tiny").replace(name="tiny-state", use_state=True, num_cdna=2, action_dim=5)
    model = build(cfg)
    clip = torch.rand(2, 5, 3, H, W)
    actions = torch.rand(2, 4, 5)
    states = torch.rand(2, 5, 5)
    out = model(clip, actions, states, ground_truth_prob=0.5)
    assert out.frames.shape == (2, 3, 3, H, W)
    assert out.states.shape == (2, 3, 5)
    out.frames.mean().backward()
    assert model.cdna_head.weight.grad is not None
    pred = model.predict(
        clip[:1, :2], actions[:1, :1], actions[:, 1:], pixel_maps=torch.rand(1, 1, H, W),
        context_states=states[:1, :2],
    )
    assert pred.states.shape == (2, 3, 5) and pred.maps.shape == (2, 3, 1, H, W)
    with pytest.raises(ModelError, match="needs states"):
        model.predict(clip[:1, :2], actions[:1, :1], actions[:, 1:])


def test_single_context_frame_config():
    model = build(get_config("tiny").replace(name="tiny-1", context_frames=1))
    out = model.predict(torch.rand(1, 1, 3, H, W), torch.zeros(1, 0, 4), torch.rand(5, 3, 4))
    assert out.frames.shape == (5, 3, 3, H, W)


def test_bad_shapes_raise_model_errors(model):
    frames, ctx_actions, future = _inputs(1, 4)
    with pytest.raises(ModelError, match="future_actions"):
        model.predict(frames, ctx_actions, future[..., :3])
    with pytest.raises(ModelError, match="cannot be shared"):
        model.predict(frames.expand(3, -1, -1, -1, -1), ctx_actions, future)
    with pytest.raises(ModelError, match="more than 2 frames"):
        model(frames, ctx_actions)
    with pytest.raises(ModelError, match="unknown model config"):
        get_config("huge")


def test_bf16_channels_last_matches_fp32(model):
    frames, ctx_actions, future = _inputs(1, 8, horizon=5)
    maps = torch.zeros(1, 1, H, W)
    maps[0, 0, 8, 12] = 1.0
    reference = model.predict(frames, ctx_actions, future, pixel_maps=maps)
    fast = to_channels_last(build("tiny"))
    fast.load_state_dict(model.state_dict())
    with autocast("bf16"):
        out = fast.predict(frames, ctx_actions, future, pixel_maps=maps)
    assert out.frames.dtype == torch.float32
    assert (out.frames - reference.frames).abs().max() < 0.02
    assert (out.maps - reference.maps).abs().sum((-2, -1)).max() < 0.05


def test_bf16_training_step_has_gradients():
    model = to_channels_last(build("tiny"))
    clip = torch.rand(2, 5, 3, H, W)
    with autocast("bf16"):
        out = model(clip, torch.rand(2, 4, 4), ground_truth_prob=0.5)
    (out.frames - clip[:, 2:]).abs().mean().backward()
    # The maps' own mask head learns from designated-pixel tracks only; no maps, no gradient.
    assert all(p.grad is not None for name, p in model.named_parameters() if not name.startswith("map_mask_head."))


def test_cost_figures_are_counted():
    model = build("tiny")
    assert count_params(model) == sum(p.numel() for p in model.parameters())
    macs = macs_per_frame(model)
    assert 10e6 < macs < 40e6
    # Fully convolutional: a quarter of the pixels, about a quarter of the arithmetic.
    assert macs_per_frame(model, (24, 32)) == pytest.approx(macs / 4, rel=0.01)


def test_model_info_cli(capsys):
    assert main(["model", "info", "tiny"]) == 0
    out = capsys.readouterr().out
    # 77,458 + two coarse flow heads of 870 + a static-source mask (64) + flows per action sign (8 x 2178)
    assert "parameters:       96,686" in out
    assert "MACs/frame:" in out
    assert main(["model", "info", "huge"]) == 2
    assert "unknown model config" in capsys.readouterr().err


def test_one_registry_lists_and_builds_every_kind(capsys):
    from robonet.models import InverseConfig, get_config
    from robonet.models.inverse import InverseModel

    assert main(["model", "list"]) == 0
    listed = dict(line.split() for line in capsys.readouterr().out.splitlines())
    assert listed["base"] == "video" and listed["inverse"] == "inverse"
    assert isinstance(get_config("inverse"), InverseConfig) and isinstance(build("inverse"), InverseModel)
    assert main(["model", "info", "inverse"]) == 0
    out = capsys.readouterr().out
    assert "(inverse model)" in out and f"parameters:       {count_params(build('inverse')):,}" in out
    macs = int(out.split("MACs/action:")[1].split()[0].replace(",", ""))
    assert 5e6 < macs < 20e6  # the config's comment says about 10M


SIZE = 6  # side of the square, pixels
STEP = 2  # pixels moved per unit of action


def moving_square_clips(
    n: int, t: int, h: int = 32, w: int = 32, seed: int = 0
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Clips of a coloured square that the action moves by ``STEP * (dx, dy)`` pixels.

    Returns frames (n, t, 3, h, w), actions (n, t-1, 4) with dx, dy in {-1, 0, 1}, and the
    square's centre (n, t, 2) as (y, x).
    """
    g = torch.Generator().manual_seed(seed)
    actions = torch.randint(-1, 2, (n, t - 1, 4), generator=g).float()
    actions[..., 2:] = 0.0
    frames = torch.full((n, t, 3, h, w), 0.1)
    centres = torch.empty(n, t, 2)
    for i in range(n):
        colour = torch.rand(3, generator=g) * 0.7 + 0.3
        y, x = (int(v) for v in torch.randint(SIZE, h - 2 * SIZE, (2,), generator=g))
        for k in range(t):
            frames[i, k, :, y : y + SIZE, x : x + SIZE] = colour[:, None, None]
            centres[i, k] = torch.tensor([y + (SIZE - 1) / 2, x + (SIZE - 1) / 2])
            if k < t - 1:
                x = min(max(x + STEP * int(actions[i, k, 0]), 0), w - SIZE)
                y = min(max(y + STEP * int(actions[i, k, 1]), 0), h - SIZE)
    return frames, actions, centres


def test_tiny_model_overfits_far_below_copy_last_frame():
    torch.manual_seed(0)
    frames, actions, centres = moving_square_clips(n=6, t=8)
    future = frames[:, 2:]
    copy_last = l1_loss(frames[:, 1:2].expand_as(future), future).item()
    # These actions are unit steps, not metres: their scale is 1.
    model = build(get_config("tiny").replace(name="tiny-unit-actions", action_scale=(1.0,) * 4))
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(150):
        loss = l1_loss(model(frames, actions).frames, future)
        opt.zero_grad()
        loss.backward()
        opt.step()

    # A designated pixel at the square's centre in the last context frame.
    maps = torch.zeros(6, 1, 32, 32)
    for i, (y, x) in enumerate(centres[:, 1].round().long()):
        maps[i, 0, y, x] = 1.0
    out = model.predict(frames[:, :2], actions[:, :1], actions[:, 1:], pixel_maps=maps)
    predicted = l1_loss(out.frames, future).item()
    assert predicted < 0.35 * copy_last, (predicted, copy_last)
    ys = torch.arange(32.0).view(-1, 1)
    xs = torch.arange(32.0).view(1, -1)
    tracked = torch.stack(
        [(out.maps[:, :, 0] * ys).sum((-2, -1)), (out.maps[:, :, 0] * xs).sum((-2, -1))], -1
    )
    offset = centres[:, 1:2].round() - centres[:, 1:2]  # the one-hot sits on a pixel
    still = (centres[:, 2:] - centres[:, 1:2]).norm(dim=-1).mean()
    error = (tracked - offset - centres[:, 2:]).norm(dim=-1).mean()
    assert error < 0.3 * still, (error, still)


def test_flow_scales_must_be_levels_of_the_encoder():
    with pytest.raises(ModelError, match="flow_scales"):
        get_config("tiny").replace(name="bad", flow_scales=(16,))
    with pytest.raises(ModelError, match="flow_scales"):
        get_config("tiny").replace(name="bad", flow_scales=())
    coarse_only = build(get_config("tiny").replace(name="coarse", flow_scales=(8,)))
    assert len(coarse_only.flow_heads) == 1 and coarse_only.flow_heads[0].in_channels == 16
    full = build(get_config("tiny").replace(name="full", flow_scales=(1, 2)))
    assert [h.in_channels for h in full.flow_heads] == [8, 4 + 3]  # the pixel head's input at scale 1


def test_full_resolution_flow_moves_one_object_and_not_its_neighbour():
    """A full-resolution head reads the frame: a flow on the bright pixels alone moves a bright
    square and leaves a dark one 1 px beside it where it was, which no upsampled coarser flow
    can separate."""
    torch.manual_seed(0)
    model = build(get_config("tiny").replace(name="full", flow_scales=(1,))).eval()
    f = model.num_flows
    with torch.no_grad():
        head = model.flow_heads[0]
        head.weight.zero_()
        head.bias.zero_()
        # x flow of the offset term = -2 px per unit of the frame's red channel (input 4 of 7)
        head.weight[: 2 * f : 2, 4, 1, 1] = -2.0
        model.pixel_head.bias[3:].copy_(torch.tensor([30.0] + [0.0] * (model.config.num_sources - 1)))
    frames = torch.zeros(1, 2, 3, H, W)
    frames[..., 0, 6:10, 8:12] = 1.0  # red: moves
    frames[..., 2, 6:10, 13:17] = 0.5  # blue, 1 px to its right: stays
    out = model.predict(frames, torch.zeros(1, 1, 4), torch.zeros(1, 1, 4)).frames[0, 0]
    assert torch.allclose(out[2], frames[0, 1, 2], atol=1e-3)
    # backward warping: a red output pixel samples 2 px to its left, so the square's right half
    # is red again and its left half took the black beside it
    assert torch.allclose(out[0, 6:10, 10:12], torch.ones(4, 2), atol=1e-3)
    assert torch.allclose(out[0, 6:10, 8:10], torch.zeros(4, 2), atol=1e-3)


def test_coarse_flow_moves_content_coherently():
    """A flow emitted at 1/8 resolution alone, upsampled, translates the whole frame."""
    torch.manual_seed(0)
    model = build(get_config("tiny").replace(name="coarse8", flow_scales=(8,))).eval()
    with torch.no_grad():
        # -0.25 px at 1/8 resolution is 2 px to the right at full size
        model.flow_heads[0].bias.zero_()
        model.flow_heads[0].bias[: 2 * model.num_flows].copy_(torch.tensor([-0.25, 0.0] * model.num_flows))
        model.pixel_head.bias[3:].copy_(torch.tensor([30.0] + [0.0] * (model.config.num_sources - 1)))
    frames = torch.zeros(1, 2, 3, H, W)
    frames[..., 6:10, 8:12] = 1.0
    out = model.predict(frames, torch.zeros(1, 1, 4), torch.zeros(1, 1, 4)).frames[0, 0]
    expected = torch.zeros(3, H, W)
    expected[:, 6:10, 10:14] = 1.0
    assert torch.allclose(out, expected, atol=1e-3)


@pytest.mark.parametrize("dx_units", [1, 2])
def test_action_flow_is_linear_in_the_action(dx_units):
    """A head's per-action flows are weighted by the scaled action's positive part (and its
    negative part, here left at zero): with -1/8 px per unit of +dx at 1/8 resolution (1 px at
    full size), a push of k exploration stds moves content k px, and one the other way none."""
    torch.manual_seed(0)
    model = build(get_config("tiny").replace(name="coarse8", flow_scales=(8,))).eval()
    f = model.num_flows
    with torch.no_grad():
        model.flow_heads[0].bias.zero_()
        model.flow_heads[0].bias[2 * f : 4 * f : 2] = -0.125  # term 1 (+dx), x components
        model.pixel_head.bias[3:].copy_(torch.tensor([30.0] + [0.0] * (model.config.num_sources - 1)))
    frames = torch.zeros(1, 2, 3, H, W)
    frames[..., 6:10, 8:12] = 1.0
    action = torch.tensor([[[0.035 * dx_units, 0.0, 0.0, 0.0]]])
    out = model.predict(frames, torch.zeros(1, 1, 4), action).frames[0, 0]
    expected = torch.zeros(3, H, W)
    expected[:, 6:10, 8 + dx_units : 12 + dx_units] = 1.0
    assert torch.allclose(out, expected, atol=1e-3)
    back = model.predict(frames, torch.zeros(1, 1, 4), -action).frames[0, 0]
    assert torch.allclose(back, frames[0, 1], atol=1e-3)  # the negative part has flows of its own


def test_actions_reach_the_network_in_units_of_exploration_std():
    cfg = get_config("tiny")
    model = build(cfg)
    unit = model._condition(torch.tensor([[0.035, 0.035, 0.08, 0.1745]]), None)
    assert torch.allclose(unit, torch.ones(1, 4), atol=1e-3)
    legacy = build(cfg.replace(name="legacy-actions", action_scale=()))
    assert torch.equal(legacy._condition(torch.ones(1, 4), None), torch.ones(1, 4))


def test_maps_given_at_the_last_context_frame_only_claim_nothing_about_earlier_ones(model):
    """4-D maps are known at the last context frame: earlier frames carry none of their mass."""
    frames, ctx_actions, future = _inputs(1, 2, horizon=3)
    maps = torch.zeros(1, 1, H, W)
    maps[0, 0, 5, 7] = 1.0
    explicit = torch.stack([torch.zeros_like(maps), maps], dim=1)
    a = model.predict(frames, ctx_actions, future, pixel_maps=maps).maps
    b = model.predict(frames, ctx_actions, future, pixel_maps=explicit).maps
    assert torch.equal(a, b)


def test_precision_auto_follows_the_cpu():
    from robonet.models.precision import cpu_bf16_flags, describe, resolve

    assert resolve("fp32") == "fp32" and resolve("bf16") == "bf16"
    assert resolve("auto") == ("bf16" if cpu_bf16_flags() else "fp32")
    assert describe("auto").startswith(f"precision {resolve('auto')} (auto:")
    with pytest.raises(ValueError, match="precision"):
        resolve("fp16")


def test_checkpoint_from_before_coarse_flow_loads_as_it_was(tmp_path):
    from robonet.models.configs import LEGACY_DEFAULTS
    from robonet.train import TrainConfig, checkpoint

    old = build(get_config("tiny").replace(name="tiny", **LEGACY_DEFAULTS))
    path = checkpoint.save(tmp_path / "old.pt", old, TrainConfig(), step=1)
    state = torch.load(path, weights_only=False)
    for field in LEGACY_DEFAULTS:
        del state["model_config"][field]  # as written before the fields existed
    torch.save(state, path)
    loaded, _ = checkpoint.load_model(path)
    assert loaded.config.flow_scales == (2,) and loaded.config.action_scale == ()
    assert len(loaded.flow_heads) == 1


def test_missing_or_corrupt_checkpoint_is_a_model_error(tmp_path):
    from robonet.models import load_model

    with pytest.raises(ModelError, match="no such checkpoint"):
        load_model(tmp_path / "absent.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ModelError, match="junk.pt: not a readable checkpoint"):
        load_model(tmp_path / "junk.pt")


def test_tool_points_are_drawn_beside_the_frame_and_join_a_trained_model_at_zero_weight():
    """A footprint becomes a blob at its pixel and the blob times its lowness; a model given
    them by :func:`with_tool_points` predicts what it did, and then needs them; each sequence
    is conditioned on its own footprints only."""
    from robonet.models.exceptions import ModelError
    from robonet.models.inputs import tool_images
    from robonet.models.loading import with_tool_points

    images = tool_images(torch.tensor([[10.0, 20.0, 0.25]]), (24, 32), torch.float32)
    assert images.shape == (1, 2, 24, 32)
    assert divmod(int(images[0, 0].argmax()), 32) == (10, 20) and float(images[0, 0, 10, 20]) == 1.0
    torch.testing.assert_close(images[0, 1], 0.25 * images[0, 0])

    torch.manual_seed(0)
    old = build(get_config("tiny").replace(image_size=(24, 32))).eval()
    new = with_tool_points(old).eval()
    context, past, future = torch.rand(1, 2, 3, 24, 32), torch.randn(1, 1, 4) * 0.03, torch.randn(3, 4, 4) * 0.03
    points = torch.rand(3, 6, 3) * torch.tensor([24.0, 32.0, 1.0])
    torch.testing.assert_close(new.predict(context, past, future, tool_points=points).frames,
                               old.predict(context, past, future).frames, rtol=0, atol=1e-5)
    clip, actions = torch.rand(2, 6, 3, 24, 32), torch.randn(2, 5, 4) * 0.03
    torch.testing.assert_close(new(clip, actions, tool_points=points[:2]).frames, old(clip, actions).frames,
                               rtol=0, atol=1e-5)
    with pytest.raises(ModelError, match="needs tool_points"):
        new.predict(context, past, future)
    with pytest.raises(ModelError, match="does not read tool points"):
        old.predict(context, past, future, tool_points=points)

    with torch.no_grad():  # the untrained model nearly copies its last frame: masks opened, blobs made loud
        new.enc_convs[0].weight[:, 3:5].normal_(0, 5)
        new.pixel_head.bias.zero_()
    moved = points.clone()
    moved[1, 2:, :2] += 6.0  # the second sequence's command goes elsewhere
    a = new.predict(context, past, future, tool_points=points).frames
    b = new.predict(context, past, future, tool_points=moved).frames
    torch.testing.assert_close(a[[0, 2]], b[[0, 2]], rtol=0, atol=0)
    assert float((a[1] - b[1]).abs().max()) > 1e-5  # well above rounding (1e-7 here)
