"""Several models trained alike (but for the seed), kept and loaded as one.

A planner that scores a plan by its models' mean cost stops rewarding the phantom pushes one
model alone reads into a sweep past the object (docs/models.md, round 30):
:class:`~robonet.control.learned.EnsemblePredictor` plans with the members. This module
only holds them, so that an ensemble ships and loads by one name like any model.
"""

from __future__ import annotations

from collections.abc import Sequence

from torch import nn

from robonet.models.exceptions import ModelError


class ModelEnsemble(nn.Module):
    """``members``: models of one kind and frame size; each predicts as it would alone."""

    def __init__(self, members: Sequence[nn.Module]):
        super().__init__()
        if not members:
            raise ModelError("an ensemble needs at least one model")
        kinds = {type(m).__name__ for m in members}
        if len(kinds) > 1:
            raise ModelError(f"an ensemble's models must be of one kind, got {', '.join(sorted(kinds))}")
        sizes = {tuple(m.config.image_size) for m in members}
        if len(sizes) > 1:
            raise ModelError(f"the models plan at different frame sizes: {sorted(sizes)}")
        self.members = nn.ModuleList(members)

    def __len__(self) -> int:
        return len(self.members)

