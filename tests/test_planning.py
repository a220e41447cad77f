"""Planner, costs and pixel MPC."""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
import pytest
import torch

from robonet.errors import ConfigError
from robonet.models import build, warp
from robonet.planning import (
    PixelMPC,
    PlannerConfig,
    SamplingPlanner,
    correlated_noise,
    expected_pixels,
    pixel_distance_cost,
    point_maps,
    push_point_cost,
    push_point_distances,
)


@pytest.mark.parametrize("method", ["cem", "mppi"])
def test_optimizer_finds_the_minimum_of_a_quadratic(method):
    target = np.random.default_rng(1).uniform(-0.3, 0.3, (5, 3))
    config = PlannerConfig(samples=400, horizon=5, iterations=12, method=method, std=(0.3, 0.3, 0.3),
                           temperature=0.1, low=(-1, -1, -1), high=(1, 1, 1), seed=2)
    result = SamplingPlanner(config).plan(lambda a: ((a - target) ** 2).sum(axis=(1, 2)))
    # MPPI averages over all samples, so it closes in more slowly than CEM's elite refit.
    np.testing.assert_allclose(result.actions, target, atol=0.05 if method == "cem" else 0.1)
    assert result.costs_per_iteration[-1] < result.costs_per_iteration[0]


def test_samples_respect_bounds():
    seen = []
    config = PlannerConfig(samples=50, horizon=4, iterations=2, std=(1.0, 1.0), low=(-0.1, 0.0), high=(0.1, 0.2))
    SamplingPlanner(config).plan(lambda a: seen.append(a) or a.sum(axis=(1, 2)))
    stacked = np.concatenate(seen)
    assert stacked[..., 0].min() >= -0.1 and stacked[..., 0].max() <= 0.1
    assert stacked[..., 1].min() >= 0.0 and stacked[..., 1].max() <= 0.2


def test_correlated_noise_has_the_intended_autocorrelation():
    beta = 0.7
    noise = correlated_noise(np.random.default_rng(0), 20000, 12, 1, beta)[..., 0]
    np.testing.assert_allclose(noise.var(axis=0), 1.0, atol=0.05)  # stationary from the first step
    for lag in (1, 2, 4):
        corr = np.mean(noise[:, 5] * noise[:, 5 + lag])
        assert abs(corr - beta**lag) < 0.03
    white = correlated_noise(np.random.default_rng(0), 20000, 4, 1, 0.0)[..., 0]
    assert abs(np.mean(white[:, 1] * white[:, 2])) < 0.03


def test_pixel_cost_is_the_weighted_distance():
    maps = torch.zeros(2, 3, 1, 10, 10)
    maps[0, :, 0, 2, 3] = 1.0  # 5 pixels from the goal (row 6, col 6)... distance sqrt(16+9)
    maps[1, :, 0, 6, 6] = 1.0  # on the goal
    cost = pixel_distance_cost(maps, torch.tensor([[6.0, 6.0]]), last_weight=10.0)
    torch.testing.assert_close(cost, torch.tensor([5.0 * (1 + 1 + 10), 0.0]))
    gone = torch.zeros(1, 3, 1, 10, 10)  # mass left the frame: the worst cost, not zero
    torch.testing.assert_close(pixel_distance_cost(gone, torch.tensor([[6.0, 6.0]]), 10.0),
                               torch.tensor([12 * float(np.hypot(10, 10))]))
    with pytest.raises(ValueError, match="goals must be"):
        pixel_distance_cost(maps, torch.zeros(2, 2))


def test_transport_through_a_planning_rollout_keeps_mass():
    torch.manual_seed(0)
    model = build("tiny").eval()
    frames = torch.rand(1, 2, 3, 48, 64)
    maps = point_maps(torch.tensor([[20.0, 30.0], [10.0, 50.0]]), (48, 64))[None]
    future = torch.randn(32, 6, 4) * 0.1
    rollout = model.predict(frames, torch.zeros(1, 1, 4), future, pixel_maps=maps)
    mass = rollout.maps.sum(dim=(-2, -1))
    torch.testing.assert_close(mass, torch.ones_like(mass), atol=1e-4, rtol=0)


@dataclass
class _Shifted:
    frames: torch.Tensor
    maps: torch.Tensor


class TranslationModel:
    """Exact dynamics of a world where action (dx, dy) moves everything by 4*(dx, dy) pixels."""

    scale = 4.0

    def predict(self, context_frames, context_actions, future_actions, pixel_maps=None):
        n, t, _ = future_actions.shape
        frames = context_frames[:, -1].expand(n, -1, -1, -1)
        maps = pixel_maps.expand(n, -1, -1, -1)
        out_frames, out_maps, offset = [], [], torch.zeros(n, 2)
        for step in range(t):
            offset = offset + self.scale * future_actions[:, step, :2]
            flow = -offset.view(n, 2, 1, 1).expand(n, 2, *maps.shape[-2:])  # content moves by -flow
            out_frames.append(warp(frames, flow))
            moved = warp(maps, flow, padding_mode="zeros")
            out_maps.append(moved / moved.sum(dim=(-2, -1), keepdim=True).clamp_min(1e-12))
        return _Shifted(torch.stack(out_frames, 1), torch.stack(out_maps, 1))


def test_pixel_mpc_drives_the_designated_pixel_to_its_goal():
    size, start, goal = (32, 32), torch.tensor([[8.0, 8.0]]), torch.tensor([[22.0, 20.0]])
    model = TranslationModel()
    config = PlannerConfig(samples=200, horizon=4, iterations=3, std=(0.5, 0.5), low=(-1, -1), high=(1, 1), seed=0)
    controller = PixelMPC(model, goal, config)
    true_pixel = start[0].clone()
    maps = point_maps(start, size)
    frames = torch.zeros(2, 3, *size)
    for _ in range(6):
        decision = controller.act(frames, torch.zeros(1, 2), maps)
        true_pixel += model.scale * torch.from_numpy(decision.action[:2]).float().flip(0)  # (dx, dy) -> (row, col)
        maps = decision.maps  # predictor propagation
        tracked = expected_pixels(maps[None])[0] if maps.dim() == 2 else expected_pixels(maps)[0]
        torch.testing.assert_close(tracked, true_pixel, atol=0.6, rtol=0)
    final = float(torch.linalg.norm(true_pixel - goal[0]))
    rng = np.random.default_rng(0)
    random_pixel = start[0] + model.scale * torch.from_numpy(rng.uniform(-1, 1, (6, 2)).sum(0)).float().flip(0)
    assert final < 1.5 < float(torch.linalg.norm(random_pixel - goal[0]))


def test_push_point_cost_is_the_tools_distance_from_behind_each_object():
    maps = point_maps(torch.tensor([[[[10.0, 10.0], [30.0, 40.0]]]]), (48, 64))  # (N=1, T=1, M=2, H, W)
    goals = torch.tensor([[10.0, 20.0], [30.0, 30.0]])  # the first object's goal to its right, the second's left
    behind_first = torch.tensor([[[0.0, 0.0], [10.0, 7.0]]])  # 3 px left of the first: pushing it right
    first = maps[:, :, :1]
    torch.testing.assert_close(push_point_cost(first, goals[:1], behind_first), torch.tensor([0.0]))
    goal_side = torch.tensor([[[0.0, 0.0], [10.0, 13.0]]])  # between the object and its goal
    torch.testing.assert_close(push_point_cost(first, goals[:1], goal_side), torch.tensor([6.0]))
    # Summed over the objects: from (10, 7) the second's push point (30, 43) is 20 rows and 36 columns away.
    torch.testing.assert_close(push_point_cost(maps, goals, behind_first), torch.tensor([float(np.hypot(20, 36))]))


def test_push_point_distances_follow_the_object_step_by_step():
    # The object goes right towards its goal at (10, 30): (10, 10), then (10, 14).
    maps = point_maps(torch.tensor([[[[10.0, 10.0]], [[10.0, 14.0]]]]), (48, 64))  # (N=1, T=2, M=1, H, W)
    goals = torch.tensor([[10.0, 30.0]])
    # A context row, then the tool 3 px behind the object after the first step and 4 px above its second push point.
    tool = torch.tensor([[[0.0, 0.0], [10.0, 7.0], [6.0, 11.0]]])
    torch.testing.assert_close(push_point_distances(maps, goals, tool), torch.tensor([[0.0, 4.0]]))
    torch.testing.assert_close(push_point_cost(maps, goals, tool), torch.tensor([4.0]))


class StillObject:
    """A world where the object never moves: every plan costs the same distance to its goal."""

    def predict(self, context_frames, context_actions, future_actions, pixel_maps=None, tool_points=None):
        n, t, _ = future_actions.shape
        return _Shifted(None, pixel_maps[:, None].expand(n, t, -1, -1, -1))


def footprints(now: torch.Tensor, sequences: np.ndarray) -> torch.Tensor:
    """The tool's (row, col) now and after each step, moving 2 px per unit of action (drow, dcol)."""
    steps = torch.from_numpy(sequences).float() * 2
    return torch.cat([now.expand(len(steps), 1, 2), now + steps.cumsum(1)], 1)


def test_a_push_point_cost_brings_the_tool_behind_an_object_no_plan_moves():
    """Where no sampled plan reaches the object, the distance cost is flat and the planner
    drifts; with a push-point weight it brings the tool to the object's far side from its goal."""
    size, goal = (48, 64), torch.tensor([[24.0, 50.0]])
    maps = point_maps(torch.tensor([[24.0, 30.0]]), size)
    target = torch.tensor([24.0, 27.0])  # 3 px behind the object, away from the goal

    def run(push_weight: float) -> float:
        config = PlannerConfig(samples=60, horizon=3, iterations=3, std=(0.5, 0.5), low=(-1, -1), high=(1, 1),
                               seed=0)
        controller = PixelMPC(StillObject(), goal, config, push_weight=push_weight)
        tool = torch.tensor([24.0, 40.0])  # on the goal's side of the object
        for _ in range(10):
            decision = controller.act(torch.zeros(1, 3, *size), torch.zeros(0, 2), maps,
                                      tool_points=partial(footprints, tool.clone()))
            tool += 2 * torch.from_numpy(decision.action[:2]).float()
        return float((tool - target).norm())

    assert run(1.0) < 2.0 < run(0.0)
    with pytest.raises(ConfigError, match="footprints"):
        PixelMPC(StillObject(), goal, PlannerConfig(samples=4, horizon=2, iterations=1, std=(0.5, 0.5)),
                 push_weight=1.0).act(torch.zeros(1, 3, *size), torch.zeros(0, 2), maps)
