"""The planner's candidates: every action sequence the oracle planner's CEM samples at a
pushing task's first decision, with where each really leaves the designated pixels.

A learned planner fails on the sequences its model ranks first wrongly (docs/models.md,
round 18), and those are drawn from this distribution: sweeps, near misses and pushes
around the object. The ranking screen (``benchmarks/bench_ranking.py``) scores a model on
them; :func:`robonet.control.push_data.collect_candidate_data` records them as training data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robonet.control.policies.base import Observation
from robonet.control.policies.push import PushPolicySpec
from robonet.control.tasks.push import PushScene
from robonet.planning import PlannerConfig


@dataclass
class Candidates:
    """``sequences`` (N, T, A) in the order CEM sampled them (iteration by iteration),
    ``batches`` how many each iteration gave, ``pixels`` (N, T, M, 2) the designated pixels'
    true positions after each step, and ``costs`` (N,) the planner's cost of that truth."""

    sequences: np.ndarray
    batches: list[int]
    pixels: np.ndarray
    costs: np.ndarray


class Recording:
    """The oracle's predictor, keeping every batch of sequences it is asked about and what it foresaw."""

    def __init__(self, predictor):
        self.predictor, self.sequences, self.outputs = predictor, [], []

    def predict(self, context_frames, context_actions, future_actions, **kwargs):
        out = self.predictor.predict(context_frames, context_actions, future_actions, **kwargs)
        self.sequences.append(future_actions.numpy())
        self.outputs.append(out)
        return out


def first_decision(scene: PushScene, planner: PlannerConfig) -> tuple[Observation, Candidates]:
    """Start ``scene``'s task (its still step) and run the oracle planner's first decision;
    the observation a planner sees then, and every sequence that decision sampled. The
    simulator is left at the start: the oracle restores it after each rollout."""
    frames, actions, states = scene.start()
    obs = Observation(frames, actions, 1, scene, scene.rng, states)
    oracle = PushPolicySpec("oracle", planner).build(scene)
    recording = Recording(oracle.mpc.model)
    oracle.mpc.model = recording
    oracle.act(obs)
    outputs = recording.outputs[:-1]  # one per CEM iteration; the last call rolls out the chosen plan
    return obs, Candidates(np.concatenate(recording.sequences[:-1]), [len(o.pixels) for o in outputs],
                           np.concatenate([o.pixels for o in outputs]),
                           np.concatenate([oracle.mpc.cost_of(o) for o in outputs]))
