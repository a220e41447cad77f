"""Sampling-based optimisation of action sequences: CEM (elite refit) and MPPI (exp-weighted refit)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robonet.errors import ConfigError
from robonet.planning.noise import correlated_noise

CostFn = Callable[[np.ndarray], np.ndarray]

# The designated-pixel cost's weight of a plan's last step against 1 for each earlier one (the original's):
# torch-free here, beside the planner's config, for the light command-line configs.
LAST_WEIGHT = 10.0


@dataclass
class PlannerConfig:
    """The original visual-foresight budget by default: 600 samples, horizon 15, 3 iterations.

    ``std`` is the initial per-dimension standard deviation (x, y, z, theta: about
    0.05, 0.05, 0.2, pi/10); ``beta`` the noise correlation between consecutive steps;
    ``low``/``high`` the action bounds every sample is clipped to.
    """

    samples: int = 600
    horizon: int = 15
    iterations: int = 3
    method: str = "cem"
    elite_fraction: float = 0.1
    temperature: float = 1.0
    beta: float = 0.5
    std: tuple[float, ...] = (0.05, 0.05, 0.2, np.pi / 10)
    low: tuple[float, ...] | None = None
    high: tuple[float, ...] | None = None
    min_std: float = 1e-4
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in ("cem", "mppi"):
            raise ConfigError(f"method must be 'cem' or 'mppi', got {self.method!r}")
        if self.samples < 2 or self.horizon < 1 or self.iterations < 1:
            raise ConfigError("samples >= 2, horizon >= 1 and iterations >= 1 are required")


@dataclass
class PlanResult:
    actions: np.ndarray  # (horizon, dims): the best sequence found
    cost: float  # its cost
    mean: np.ndarray  # (horizon, dims): the final sampling distribution
    std: np.ndarray
    costs_per_iteration: list[float]


class SamplingPlanner:
    """Minimises ``cost_fn((N, H, A) sequences) -> (N,)`` by iterated sampling and refitting.

    CEM refits the Gaussian to the lowest-cost ``elite_fraction`` of the samples; MPPI to all
    samples weighted by ``exp(-(cost - min) / temperature)``. Noise is correlated in time.
    """

    def __init__(self, config: PlannerConfig | None = None):
        self.config = config or PlannerConfig()
        self.rng = np.random.default_rng(self.config.seed)

    def plan(self, cost_fn: CostFn, mean: np.ndarray | None = None, std: np.ndarray | None = None) -> PlanResult:
        cfg = self.config
        dims = len(cfg.std)
        mean = np.zeros((cfg.horizon, dims)) if mean is None else np.array(mean, dtype=np.float64)
        std = np.broadcast_to(np.asarray(cfg.std, np.float64), (cfg.horizon, dims)).copy() if std is None else std
        low = None if cfg.low is None else np.asarray(cfg.low, np.float64)
        high = None if cfg.high is None else np.asarray(cfg.high, np.float64)
        best, best_cost, history = mean.copy(), np.inf, []
        for _ in range(cfg.iterations):
            samples = mean + std * correlated_noise(self.rng, cfg.samples, cfg.horizon, dims, cfg.beta)
            if low is not None or high is not None:
                samples = np.clip(samples, low, high)
            costs = np.asarray(cost_fn(samples), np.float64)
            if costs.shape != (cfg.samples,):
                raise ValueError(f"cost_fn must return ({cfg.samples},) costs, got {costs.shape}")
            i = int(np.argmin(costs))
            if costs[i] < best_cost:
                best, best_cost = samples[i].copy(), float(costs[i])
            history.append(float(costs[i]))
            if cfg.method == "cem":
                elite = samples[np.argsort(costs)[: max(2, int(cfg.elite_fraction * cfg.samples))]]
                mean, std = elite.mean(axis=0), elite.std(axis=0)
            else:
                weights = np.exp(-(costs - costs.min()) / cfg.temperature)
                weights /= weights.sum()
                mean = np.einsum("n,nhd->hd", weights, samples)
                std = np.sqrt(np.einsum("n,nhd->hd", weights, (samples - mean) ** 2))
            std = np.maximum(std, cfg.min_std)
        return PlanResult(best, best_cost, mean, std, history)
