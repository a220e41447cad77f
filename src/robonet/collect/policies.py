"""Random exploration policies in RoboNet's action space, each describing itself.

A policy maps an :class:`Observation` to a 5-D command ``[dx, dy, dz, dyaw, gripper]``.
``adim`` is how many of those columns are stored: primitives that decide the gripper
themselves (autograsp) store only the 4 Cartesian ones, as the original data does.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from robonet.collect.robot import GRIPPER_CLOSE, GRIPPER_OPEN
from robonet.flags import option


@dataclass
class Observation:
    """What a policy sees at one step."""

    state: np.ndarray  # RoboNet state: normalised xyz, yaw, gripper value
    finger_sensor: float
    gripper_command: float
    t: int


class Policy(ABC):
    """Base of every exploration policy."""

    adim: int = 5
    primitives: str = "none"

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new trajectory drawing randomness from ``rng``."""
        self.rng = rng

    @abstractmethod
    def act(self, obs: Observation) -> np.ndarray:
        """The command for this step."""

    @property
    @abstractmethod
    def policy_desc(self) -> str:
        """A one-line description with every parameter, stored as metadata."""

    @property
    def action_space(self) -> str:
        return "x,y,z,theta" if self.adim == 4 else "x,y,z,theta,gripper"


def _fmt(values: tuple[float, ...]) -> str:
    return "[" + ",".join(f"{v:.4g}" for v in values) + "]"


@dataclass
class GaussianPolicy(Policy):
    """Independent per-step diagonal Gaussian deltas, truncated at ``truncate`` std.

    The gripper command stays where it was (open) unless a wrapper changes it.
    """

    std: tuple[float, float, float, float] = (0.035, 0.035, 0.08, np.pi / 18)
    truncate: float = 2.0

    def _noise(self) -> np.ndarray:
        # Resampling (not clipping) keeps the bounded tails from piling up at the limit.
        z = self.rng.standard_normal(4)
        while np.any(outside := np.abs(z) > self.truncate):
            z[outside] = self.rng.standard_normal(int(outside.sum()))
        return z * np.asarray(self.std)

    def act(self, obs: Observation) -> np.ndarray:
        return np.concatenate([self._noise(), [obs.gripper_command]])

    @property
    def policy_desc(self) -> str:
        return f"gaussian(std={_fmt(self.std)},truncate={self.truncate:g})"


@dataclass
class CorrelatedPolicy(GaussianPolicy):
    """Low-pass filtered Gaussian noise (AR(1), unit stationary variance) plus a z bias.

    ``beta`` near 1 gives smooth sweeps; the negative ``z_bias`` (metres per step) makes the
    arm visit the table, where the objects are.
    """

    beta: float = 0.7
    z_bias: float = -0.02
    _state: np.ndarray = field(default_factory=lambda: np.zeros(4), repr=False)

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self._state = self._noise()

    def act(self, obs: Observation) -> np.ndarray:
        self._state = self.beta * self._state + np.sqrt(1 - self.beta**2) * self._noise()
        delta = self._state + np.array([0.0, 0.0, self.z_bias, 0.0])
        return np.concatenate([delta, [obs.gripper_command]])

    @property
    def policy_desc(self) -> str:
        return (f"correlated(std={_fmt(self.std)},truncate={self.truncate:g},"
                f"beta={self.beta:g},z_bias={self.z_bias:g})")


@dataclass
class Autograsp(Policy):
    """RoboNet's autograsp primitive around a Cartesian policy.

    Closes when the normalised z drops below ``close_z``; reopens once lifted above
    ``reopen_z`` with nothing between the fingers (finger sensor off).
    """

    base: Policy = field(default_factory=GaussianPolicy)
    close_z: float = 0.15
    reopen_z: float = 0.3
    adim = 4
    primitives = "autograsp"

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.base.reset(rng)

    def act(self, obs: Observation) -> np.ndarray:
        action = self.base.act(obs)
        action[4] = self.gripper(obs)
        return action

    def gripper(self, obs: Observation) -> float:
        """The primitive's gripper command alone, for callers that choose the Cartesian part
        themselves (a planner executing its actions the way the data was collected)."""
        z = obs.state[2]
        closed = obs.gripper_command == GRIPPER_CLOSE
        if z < self.close_z:
            closed = True
        elif closed and z > self.reopen_z and obs.finger_sensor <= 0:
            closed = False
        return GRIPPER_CLOSE if closed else GRIPPER_OPEN

    @property
    def policy_desc(self) -> str:
        return (f"{self.base.policy_desc}+autograsp(close_z={self.close_z:g},"
                f"reopen_z={self.reopen_z:g})")


@dataclass
class RandomGripperFlips(Policy):
    """Flips the wrapped policy's gripper command with probability ``p`` at each step.

    Stored with a gripper column, since the stored actions must say what was commanded.
    """

    base: Policy = field(default_factory=GaussianPolicy)
    p: float = 0.15

    @property
    def primitives(self) -> str:  # type: ignore[override]
        return self.base.primitives

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.base.reset(rng)

    def act(self, obs: Observation) -> np.ndarray:
        action = self.base.act(obs)
        if self.rng.random() < self.p:
            action[4] = GRIPPER_OPEN if action[4] == GRIPPER_CLOSE else GRIPPER_CLOSE
        return action

    @property
    def policy_desc(self) -> str:
        return f"{self.base.policy_desc}+gripper_flips(p={self.p:g})"


# Exploration noise by name: PolicyConfig's choices and what build() makes.
NOISES: dict[str, type[Policy]] = {"gaussian": GaussianPolicy, "correlated": CorrelatedPolicy}


@dataclass(frozen=True)
class PolicyConfig:
    """A recipe for an exploration policy: plain data, so worker processes can receive it.

    ``noise`` is "gaussian" or "correlated"; ``autograsp`` wraps it in the primitive;
    ``flip_p`` > 0 adds random gripper flips.
    """

    noise: str = field(default="gaussian", metadata=option(
        "exploration noise: per-step Gaussian or low-pass with a z bias", choices=NOISES))
    autograsp: bool = field(default=True, metadata=option(
        "the autograsp primitive (without it, a gripper column is stored)"))
    flip_p: float = field(default=0.0, metadata=option("probability of flipping the gripper command at each step"))

    def build(self) -> Policy:
        if self.noise not in NOISES:
            raise ValueError(f"noise must be one of {sorted(NOISES)}, got {self.noise!r}")
        policy: Policy = NOISES[self.noise]()
        if self.autograsp:
            policy = Autograsp(policy)
        if self.flip_p > 0:
            policy = RandomGripperFlips(policy, p=self.flip_p)
        return policy


def default_policy() -> Policy:
    """RoboNet's usual exploration: Gaussian deltas with autograsp."""
    return PolicyConfig().build()
