"""Sampling planners (CEM, MPPI), planning costs and visual MPC; models are reached only
through :class:`~robonet.planning.interface.Predictor`."""

from robonet.planning.costs import expected_pixels, goal_image_cost, pixel_distance_cost, point_maps
from robonet.planning.mpc import Decision, PixelMPC
from robonet.planning.noise import correlated_noise
from robonet.planning.optimizer import PlannerConfig, PlanResult, SamplingPlanner

__all__ = ["Decision", "PixelMPC", "PlanResult", "PlannerConfig", "SamplingPlanner", "correlated_noise",
           "expected_pixels", "goal_image_cost", "pixel_distance_cost", "point_maps"]
