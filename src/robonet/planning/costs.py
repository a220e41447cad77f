"""Planning costs on predicted futures: designated pixels and goal images."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from robonet.models.pixel_maps import expected_pixels, point_maps
from robonet.planning.optimizer import LAST_WEIGHT

__all__ = ["disagreement_cost", "expected_pixels", "goal_image_cost", "pixel_distance_cost", "point_maps",
           "push_point_cost", "push_point_distances"]

PUSH_BEHIND = 3.0  # pixels at 48x64, about 3 cm: an object's radius (1.5-3.5 cm) and a finger's beside it


def pixel_distance_cost(maps: Tensor, goals: Tensor, last_weight: float = LAST_WEIGHT) -> Tensor:
    """Expected Euclidean distance (pixels) of each designated-pixel map to its goal, summed over time.

    ``maps`` (N, T, M, H, W), each map a distribution over pixels; ``goals`` (M, 2) as
    (row, col). The last step weighs ``last_weight`` times the others, as in the original.
    A map whose mass has left the frame costs the image diagonal: otherwise pushing the
    pixel out of view would look like reaching the goal. Returns (N,).
    """
    n, t, m, h, w = maps.shape
    if goals.shape != (m, 2):
        raise ValueError(f"goals must be ({m}, 2) (row, col), got {tuple(goals.shape)}")
    rows = torch.arange(h, dtype=maps.dtype, device=maps.device).view(h, 1)
    cols = torch.arange(w, dtype=maps.dtype, device=maps.device).view(1, w)
    goal = goals.to(maps.dtype)
    distance = torch.sqrt((rows - goal[:, 0].view(m, 1, 1)) ** 2 + (cols - goal[:, 1].view(m, 1, 1)) ** 2)
    mass = maps.sum(dim=(-2, -1))
    expected = (maps * distance).sum(dim=(-2, -1)) / mass.clamp_min(1e-6)  # (N, T, M)
    expected = torch.where(mass > 1e-3, expected, torch.full_like(expected, float(np.hypot(h, w))))
    weights = torch.ones(t, dtype=maps.dtype, device=maps.device)
    weights[-1] = last_weight
    return (expected * weights.view(1, t, 1)).sum(dim=(1, 2))


def disagreement_cost(member_maps: Tensor, goals: Tensor, weight: float, last_weight: float = LAST_WEIGHT) -> Tensor:
    """Several models' designated-pixel costs: their mean plus ``weight`` times their spread.

    ``member_maps`` (K, N, T, M, H, W), one prediction per model. A planner minimising the
    mean alone still gains from a push that one model imagines and the others do not; the
    spread (standard deviation over the K models) charges for exactly that disagreement.
    Returns (N,).
    """
    costs = torch.stack([pixel_distance_cost(maps, goals, last_weight) for maps in member_maps])
    return costs.mean(0) + weight * costs.std(0, correction=0)


def push_point_distances(maps: Tensor, goals: Tensor, footprints: Tensor, behind: float = PUSH_BEHIND) -> Tensor:
    """How far (pixels) the tool is, after each step of a plan, from where it could push each
    designated pixel on: the point ``behind`` pixels beyond the pixel's predicted position at
    that step, on the side away from its goal. ``maps`` (N, T, M, H, W), ``goals`` (M, 2),
    ``footprints`` (N, S >= T, >= 2) the commanded tool's (row, col, ...), whose last T rows
    are where each step leaves it. Returns (N, T), summed over the M pixels."""
    t = maps.shape[1]
    track = expected_pixels(maps)  # (N, T, M, 2)
    away = track - goals.to(track.dtype)
    target = track + behind * away / away.norm(dim=-1, keepdim=True).clamp_min(1e-6)
    return (footprints[:, -t:, None, :2].to(track.dtype) - target).norm(dim=-1).sum(-1)


def push_point_cost(maps: Tensor, goals: Tensor, footprints: Tensor, behind: float = PUSH_BEHIND) -> Tensor:
    """How far (pixels) the tool ends from where it could push each designated pixel on: the
    :func:`push_point_distances` of a plan's last step. Returns (N,).

    The distance cost cannot tell apart plans that leave the object where it is: a tool on the
    goal's side of the object, or one whose plan ends before contact, sees every sample cost
    the same. This term prefers those that end ready to push, and it keeps the tool behind an
    object it has pushed. It reads only what the planner has: the designated and goal pixels
    and the commanded footprints."""
    return push_point_distances(maps[:, -1:], goals, footprints, behind)[:, 0]


def goal_image_cost(frames: Tensor, goal: Tensor, last_weight: float = LAST_WEIGHT) -> Tensor:
    """Mean squared distance of predicted frames (N, T, C, H, W) to a goal image (C, H, W), per sequence."""
    t = frames.shape[1]
    per_step = (frames.float() - goal.float().unsqueeze(0).unsqueeze(0)).pow(2).mean(dim=(2, 3, 4))
    weights = torch.ones(t, device=frames.device)
    weights[-1] = last_weight
    return (per_step * weights).sum(dim=1)
