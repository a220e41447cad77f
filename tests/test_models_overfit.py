"""A real learning test: the tiny predictor overfits a few synthetic action-driven clips."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from robonet.models import build, l1_loss  # noqa: E402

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


@pytest.fixture
def one_thread():
    """Batches this small gain little from a second thread, and on shared cores a busy
    neighbour makes two OpenMP threads wait on each other (steps ran 50x slower)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.usefixtures("one_thread")
def test_tiny_model_overfits_far_below_copy_last_frame():
    torch.manual_seed(0)
    frames, actions, centres = moving_square_clips(n=6, t=8)
    future = frames[:, 2:]
    copy_last = l1_loss(frames[:, 1:2].expand_as(future), future).item()
    model = build("tiny")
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
