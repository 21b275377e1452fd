"""A uniform replay buffer of SMDP transitions (numpy ring buffer)."""

from __future__ import annotations

import numpy as np

from baselines.dqn.smdp import Transition


class ReplayBuffer:
    """``capacity`` transitions of ``obs_size`` float32 observations and their masks."""

    def __init__(self, capacity: int, obs_size: int, n_actions: int) -> None:
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_size), dtype=np.float32)
        self.mask = np.zeros((capacity, n_actions), dtype=bool)
        self.next_obs = np.zeros((capacity, obs_size), dtype=np.float32)
        self.next_mask = np.zeros((capacity, n_actions), dtype=bool)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.guided = np.zeros(capacity, dtype=bool)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.discount = np.zeros(capacity, dtype=np.float32)
        self.size = 0
        self.cursor = 0

    def add(self, t: Transition) -> None:
        i = self.cursor
        self.obs[i], self.mask[i], self.action[i], self.guided[i] = (
            t.obs,
            t.mask,
            t.action,
            t.guided,
        )
        self.reward[i], self.discount[i] = t.reward, t.discount
        self.next_obs[i], self.next_mask[i] = t.next_obs, t.next_mask
        self.cursor = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``batch_size`` stored transitions drawn uniformly with replacement."""
        return self.rows(rng.integers(0, self.size, batch_size))

    def rows(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        """The transitions in rows ``idx``, by field."""
        keys = ("obs", "mask", "action", "guided", "reward", "discount", "next_obs", "next_mask")
        return {key: getattr(self, key)[idx] for key in keys}
