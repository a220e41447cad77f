"""Sampling planners (CEM, MPPI), planning costs and visual MPC; models are reached only
through :class:`~robonet.planning.interface.Predictor`. Names load lazily: a planner's
config (``optimizer``) needs numpy only, the costs and MPC need torch."""

from __future__ import annotations

from robonet.lazy import lazy_exports

_EXPORTS = {
    "disagreement_cost": "costs", "expected_pixels": "costs", "goal_image_cost": "costs",
    "pixel_distance_cost": "costs", "point_maps": "costs", "push_point_cost": "costs",
    "push_point_distances": "costs",
    "Decision": "mpc", "PixelMPC": "mpc",
    "correlated_noise": "noise",
    "PlannerConfig": "optimizer", "PlanResult": "optimizer", "SamplingPlanner": "optimizer",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
