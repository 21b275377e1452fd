"""A replay buffer of SMDP transitions (numpy ring buffer), drawn uniformly or, with
``alpha`` > 0, by priority (Schaul et al. 2016, proportional variant)."""

from __future__ import annotations

import numpy as np

from baselines.dqn.smdp import Transition

#: Added to every absolute TD error, so that no transition's priority is ever zero.
PRIORITY_FLOOR = 1e-6


class ReplayBuffer:
    """``capacity`` transitions of ``obs_size`` float32 observations and their masks.

    With ``alpha`` > 0 a transition is drawn with chance proportional to its priority
    ``(|TD error| + PRIORITY_FLOOR) ** alpha`` (``prioritize`` sets them after each
    gradient step; a new transition gets the largest so far), and a batch carries each
    row's importance weight ``(size · P) ** -beta``, over the largest in the buffer."""

    def __init__(self, capacity: int, obs_size: int, n_actions: int, alpha: float = 0.0) -> None:
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_size), dtype=np.float32)
        self.mask = np.zeros((capacity, n_actions), dtype=bool)
        self.next_obs = np.zeros((capacity, obs_size), dtype=np.float32)
        self.next_mask = np.zeros((capacity, n_actions), dtype=bool)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.guided = np.zeros(capacity, dtype=bool)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.discount = np.zeros(capacity, dtype=np.float32)
        self.added = 0  # transitions added so far; the next goes to row added % capacity
        self.alpha = alpha
        self.priority = np.zeros(capacity if alpha else 0)
        self.max_priority = 1.0
        self.written = np.zeros(capacity if alpha else 0, dtype=np.int64)  # `added` then
        self.drawn = np.zeros(0, dtype=np.int64)  # the last batch, by `added` at its writes

    @property
    def size(self) -> int:
        """Transitions stored."""
        return min(self.added, self.capacity)

    def add(self, t: Transition) -> None:
        i = self.added % self.capacity
        self.obs[i], self.mask[i], self.action[i], self.guided[i] = (
            t.obs,
            t.mask,
            t.action,
            t.guided,
        )
        self.reward[i], self.discount[i] = t.reward, t.discount
        self.next_obs[i], self.next_mask[i] = t.next_obs, t.next_mask
        if self.alpha:
            self.priority[i] = self.max_priority
            self.written[i] = self.added
        self.added += 1

    def sample(
        self, batch_size: int, rng: np.random.Generator, beta: float = 1.0
    ) -> dict[str, np.ndarray]:
        """``batch_size`` stored transitions drawn with replacement: uniformly, or by
        priority, one from each of ``batch_size`` equal slices of the total priority, with
        their importance ``weight`` at ``beta`` (``prioritize`` then takes their errors)."""
        if not self.alpha:
            return self.rows(rng.integers(0, self.size, batch_size))
        priority = self.priority[: self.size]
        cdf = np.cumsum(priority)
        points = (np.arange(batch_size) + rng.random(batch_size)) * (cdf[-1] / batch_size)
        idx = np.minimum(np.searchsorted(cdf, points, side="right"), self.size - 1)
        self.drawn = self.written[idx]
        weight = (priority[idx] / priority.min()) ** -beta  # (size·P)^-β over its largest
        return self.rows(idx, weight.astype(np.float32))

    def prioritize(self, td_error: np.ndarray) -> None:
        """Set the priorities of the last batch drawn from its absolute TD errors (a row
        written over since it was drawn keeps its new transition's)."""
        row = self.drawn % self.capacity
        kept = self.written[row] == self.drawn
        priority = (np.abs(td_error[kept]) + PRIORITY_FLOOR) ** self.alpha
        self.priority[row[kept]] = priority
        self.max_priority = max(self.max_priority, float(priority.max(initial=0.0)))

    def rows(self, idx: np.ndarray, weight: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The transitions in rows ``idx``, by field; with priorities also their importance
        ``weight`` (ones if not given), so that every batch of this buffer has the same
        fields."""
        keys = ("obs", "mask", "action", "guided", "reward", "discount", "next_obs", "next_mask")
        batch = {key: getattr(self, key)[idx] for key in keys}
        if self.alpha:
            batch["weight"] = np.ones(len(idx), dtype=np.float32) if weight is None else weight
        return batch
