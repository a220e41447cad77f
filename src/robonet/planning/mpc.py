"""Visual MPC with designated pixels: plan, execute the first action, observe, replan.

Between steps the designated pixels are carried by the model's own predicted transport of
the executed action ("predictor propagation"), so no tracker is needed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from robonet.errors import ConfigError
from robonet.planning.costs import (
    PUSH_BEHIND,
    disagreement_cost,
    expected_pixels,
    pixel_distance_cost,
    push_point_distances,
)
from robonet.planning.interface import Predictor
from robonet.planning.optimizer import LAST_WEIGHT, PlannerConfig, PlanResult, SamplingPlanner


@dataclass
class Decision:
    action: np.ndarray  # (A,): the action to execute now
    plan: PlanResult  # the whole optimised sequence
    maps: Tensor  # (M, H, W): the designated pixels after the executed actions, as the model predicts
    predicted_track: np.ndarray  # (T, M, 2): expected (row, col) of each pixel along the plan


class PixelMPC:
    """Chooses actions that move designated pixels to goal pixels under a :class:`Predictor`.

    Under an ensemble with ``disagreement`` > 0 a plan costs its models' mean plus that many
    standard deviations of their costs (:func:`disagreement_cost`); otherwise the cost of
    the (averaged) maps. With ``push_weight`` > 0 a plan also costs that many times how far
    its tool ends from the point ``push_behind`` pixels behind each object, away from its goal
    (:func:`~robonet.planning.costs.push_point_cost`; it needs the tool's footprints). With
    ``push_path_weight`` > 0 it costs that many times the same distance's mean over the plan's
    steps (:func:`~robonet.planning.costs.push_point_distances`): the push point alone lets a
    plan reach it by pushing the object off-centre on the way, and the learned planner's
    failed pushes sent objects nearly as far across the line to their goals as along it.
    Charged at every step, the tool is kept on that line behind the object while it pushes."""

    def __init__(self, model: Predictor, goals: Tensor, config: PlannerConfig | None = None,
                 last_weight: float = LAST_WEIGHT, disagreement: float = 0.0, push_weight: float = 0.0,
                 push_behind: float = PUSH_BEHIND, push_path_weight: float = 0.0):
        if min(disagreement, push_weight, push_path_weight) < 0:
            raise ConfigError(f"disagreement, push_weight and push_path_weight must be >= 0, got {disagreement}, "
                              f"{push_weight} and {push_path_weight}")
        self.push_weight, self.push_behind, self.push_path_weight = push_weight, push_behind, push_path_weight
        self.model = model
        self.goals = goals.float()
        self.planner = SamplingPlanner(config)
        self.last_weight = last_weight
        self.disagreement = disagreement
        self._warm: np.ndarray | None = None

    def reset(self) -> None:
        self._warm = None

    def rollout(self, sequences: np.ndarray, context_frames: Tensor, context_actions: Tensor, maps: Tensor,
                context_states: Tensor | None = None,
                tool_points: Callable[[np.ndarray], Tensor] | None = None):
        """The predictor's prediction of action ``sequences`` (N, T, A) from a context (the
        arguments of :meth:`act`)."""
        return self._predict(sequences, context_frames, context_actions, maps, context_states,
                             None if tool_points is None else tool_points(sequences))

    def _score(self, sequences: np.ndarray, context_frames: Tensor, context_actions: Tensor, maps: Tensor,
               context_states: Tensor | None, tool_points: Callable[[np.ndarray], Tensor] | None) -> np.ndarray:
        """The cost of ``sequences``; their footprints are computed once, for the model and the cost alike."""
        points = None if tool_points is None else tool_points(sequences)
        return self.cost_of(self._predict(sequences, context_frames, context_actions, maps, context_states, points),
                            points)

    def _predict(self, sequences: np.ndarray, context_frames: Tensor, context_actions: Tensor, maps: Tensor,
                 context_states: Tensor | None, points: Tensor | None):
        # Only what is given is passed, so a predictor written without it still plans.
        extra = {} if context_states is None else {"context_states": context_states[None].float()}
        if points is not None:
            extra["tool_points"] = points
        with torch.no_grad():
            return self.model.predict(context_frames[None], context_actions[None].float(),
                                      torch.from_numpy(sequences).float(), pixel_maps=maps[None], **extra)

    def cost_of(self, prediction, footprints: Tensor | None = None) -> np.ndarray:
        """The planner's cost (N,) of a prediction: what the optimiser minimises. ``footprints``
        (N, S, >= 2): the commanded tool's along each sequence, which a push-point cost reads."""
        if not self.disagreement:
            cost = pixel_distance_cost(prediction.maps, self.goals, self.last_weight)
        else:
            members = getattr(prediction, "member_maps", None)
            if members is None:
                raise ConfigError("a disagreement cost needs an ensemble: several models, each with its own maps")
            cost = disagreement_cost(members, self.goals, self.disagreement, self.last_weight)
        if self.push_weight or self.push_path_weight:
            if footprints is None:
                raise ConfigError("a push-point cost needs the tool's footprints")
            # Without the path weight only the last step counts: the others are not computed.
            maps = prediction.maps if self.push_path_weight else prediction.maps[:, -1:]
            behind = push_point_distances(maps, self.goals, footprints, self.push_behind)  # (N, T or 1)
            cost = cost + self.push_weight * behind[:, -1] + self.push_path_weight * behind.mean(1)
        return cost.numpy()

    @torch.no_grad()
    def act(self, context_frames: Tensor, context_actions: Tensor, maps: Tensor,
            context_states: Tensor | None = None,
            tool_points: Callable[[np.ndarray], Tensor] | None = None, executed: int = 1) -> Decision:
        """``context_frames`` (n, C, H, W) in [0, 1], ``context_actions`` (n-1, A), ``maps`` (M, H, W),
        ``context_states`` (n, S): the robot's state at each context frame, for a model that reads it;
        ``tool_points`` maps sampled sequences (N, T, A) to the commanded tool's footprints
        (N, n + T, 3), for a model that reads those; ``executed``: how many of the plan's
        actions run before the next call (MPC executes one)."""
        if executed < 1:
            raise ConfigError(f"executed must be >= 1, got {executed}")
        context = (context_frames, context_actions, maps, context_states, tool_points)
        plan = self.planner.plan(lambda sequences: self._score(sequences, *context), mean=self._warm)
        # Warm start: the rest of this plan, shifted by the executed steps, seeds the next one.
        self._warm = np.concatenate([plan.mean[executed:], np.zeros_like(plan.mean[:executed])])
        best = self.rollout(plan.actions[None], *context)
        track = np.stack([expected_pixels(best.maps[0, t]).numpy() for t in range(best.maps.shape[1])])
        return Decision(plan.actions[0].copy(), plan, best.maps[0, min(executed, len(track)) - 1].clone(), track)
