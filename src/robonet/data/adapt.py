"""Bring a file's actions and states to the training dimensions, by the original's rules."""

from __future__ import annotations

from typing import Any

import numpy as np

from robonet.data.config import LoaderConfig
from robonet.format.exceptions import FormatError


def _bounds(meta: dict[str, Any], path: str) -> tuple[float, float]:
    low, high = meta.get("low_bound"), meta.get("high_bound")
    if low is None or high is None or isinstance(low, float) or isinstance(high, float):
        raise FormatError(path, "autograsp imputation needs low_bound/high_bound, and the file has none")
    return float(np.asarray(low)[-1]), float(np.asarray(high)[-1])


def fit_actions(actions: np.ndarray, states: np.ndarray, meta: dict[str, Any], cfg: LoaderConfig,
                path: str) -> np.ndarray:
    """Actions with ``cfg.target_adim`` columns.

    When one column is missing and the file used the autograsp primitive, the gripper
    column is imputed: the upper gripper bound where the next state's gripper value is above
    the midpoint of the bounds, else the lower bound. Otherwise zero-pad or truncate, each
    only when its flag allows; anything else is an error naming the file.
    """
    adim, target = actions.shape[1], cfg.target_adim
    if adim == target:
        return actions
    if target == adim + 1 and cfg.impute_autograsp and meta.get("primitives") == "autograsp":
        low, high = _bounds(meta, path)
        next_grip = states[1:, -1]
        if len(next_grip) < len(actions):  # files with one action per state
            next_grip = np.concatenate([next_grip, states[-1:, -1]])
        column = np.where(next_grip[: len(actions)] > (low + high) / 2, high, low)
        return np.concatenate([actions, column[:, None].astype(actions.dtype)], axis=1)
    return _pad_or_truncate(actions, target, cfg.pad_actions, cfg.truncate_actions, "actions", path)


def fit_states(states: np.ndarray, cfg: LoaderConfig, path: str) -> np.ndarray:
    """States with ``cfg.target_sdim`` columns (zero-padded or truncated as the flags allow)."""
    return _pad_or_truncate(states, cfg.target_sdim, cfg.pad_states, cfg.truncate_states, "states", path)


def _pad_or_truncate(values: np.ndarray, target: int, pad: bool, truncate: bool, name: str,
                     path: str) -> np.ndarray:
    dim = values.shape[1]
    if dim == target:
        return values
    if dim < target and pad:
        return np.concatenate([values, np.zeros((len(values), target - dim), values.dtype)], axis=1)
    if dim > target and truncate:
        return values[:, :target]
    verb = "padding" if dim < target else "truncation"
    raise FormatError(path, f"{name} have {dim} columns, the target is {target}, and {verb} is not allowed")


def usable_length(row: dict[str, Any]) -> int:
    """Frames usable for clips: min(state_T, img_T, action_T + 1)."""
    return int(min(row["state_T"], row["img_T"], row["action_T"] + 1))
