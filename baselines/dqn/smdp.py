"""Semi-Markov transitions per car, from the step-by-step stream of a vector env.

A car's transition runs from one of its real decisions to its next one (or to the end of
the episode). Steps in between, where the car was busy, are folded into it: the reward is
``R = Σ_i γ^{τ_i} r_i``, ``τ_i`` the seconds from the decision to the start of step ``i``
and ``r_i`` that step's team reward discounted within the step (the env's
``infos[agent]["discounted_reward"]``), so that ``R = ∫ γ^τ r(τ) dτ`` exactly; the
transition's discount is ``γ^τ`` over all the seconds it spans. A termination ends a
transition with no bootstrap. A truncation bootstraps from the final observation if the
car is at a decision point there; a busy car's open transition is dropped, since no
target is ever learned for a state where the car cannot choose.

With ``n_step`` = k > 1 a stored transition joins k consecutive ones of a car (Rainbow's
and DQfD's n-step returns, over decisions): ``R = R_1 + γ^{dt_1} R_2 + …``, the discount
``γ^{dt_1 + … + dt_k}`` and the k-th one's next state. The episode's end closes every
chain a car still has open with what it has (so the last transitions of an episode span
fewer decisions).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from egcs.rewards import fold_discounted


@dataclass
class Transition:
    """One SMDP transition of sub-env ``index`` (a car of one building copy)."""

    index: int
    obs: np.ndarray
    mask: np.ndarray  # the actions allowed at ``obs``
    action: int
    guided: bool  # the action was the exploration guide's
    reward: float  # discounted sum of the rewards it spans
    dt: float  # simulated seconds it spans
    discount: float  # γ^dt, or 0 after a termination
    next_obs: np.ndarray
    next_mask: np.ndarray


class TransitionBuilder:
    """Open transitions for ``n`` sub-envs; ``gamma`` is the discount per simulated second,
    ``n_step`` the decisions a stored transition spans."""

    def __init__(self, n: int, gamma: float, n_step: int = 1) -> None:
        self.gamma = gamma
        self.n_step = n_step
        self.open: list[list | None] = [None] * n  # [start, reward, elapsed]
        #: by sub-env, its last one-decision transitions not yet joined into an n-step one
        self.chains: list[list[Transition]] = [[] for _ in range(n)]

    def start(
        self, index: int, obs: np.ndarray, mask: np.ndarray, action: int, guided: bool = False
    ) -> None:
        """Car ``index`` takes a real decision ``action`` at ``obs`` (allowed: ``mask``);
        ``guided`` if the exploration guide chose it."""
        self.open[index] = [(obs.copy(), mask.copy(), int(action), guided), 0.0, 0.0]

    def step(
        self,
        rewards: np.ndarray,  # each step's reward, discounted within the step
        dts: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        deciding: np.ndarray,
        next_obs: np.ndarray,
        next_masks: np.ndarray,
        final_obs: dict[int, tuple[np.ndarray, np.ndarray]],
    ) -> list[Transition]:
        """Fold one step into the open transitions; return those that closed.

        ``next_obs``/``next_masks`` are what the step returned (after an automatic reset,
        the new episode's first observation); ``final_obs[index]`` holds the last
        observation and mask of a sub-env whose episode just ended (a car at a decision
        point there has an action besides IDLE in its mask).
        """
        for i, pending in enumerate(self.open):
            if pending is None:
                continue
            begun, reward, elapsed = pending
            reward, elapsed = fold_discounted(
                reward, elapsed, float(rewards[i]), float(dts[i]), self.gamma
            )
            if terminated[i] or truncated[i] or deciding[i]:
                self.open[i] = None
                if terminated[i]:
                    discount, s2, m2 = 0.0, *final_obs[i]
                elif truncated[i]:
                    discount, s2, m2 = self.gamma**elapsed, *final_obs[i]
                    if not m2[1:].any():
                        continue  # busy (a dispatcher: nobody registering) at the cut
                else:
                    discount, s2, m2 = self.gamma**elapsed, next_obs[i], next_masks[i]
                obs, mask, action, guided = begun
                self.chains[i].append(
                    Transition(
                        i,
                        obs,
                        mask,
                        action,
                        guided,
                        reward,
                        elapsed,
                        discount,
                        s2.copy(),
                        m2.copy(),
                    )
                )
            else:
                pending[1], pending[2] = reward, elapsed
        closed = []
        for i, chain in enumerate(self.chains):
            if terminated[i] or truncated[i]:  # no chain outlives its episode
                closed += [self._join(chain[k:]) for k in range(len(chain))]
                chain.clear()
            elif len(chain) == self.n_step:
                closed.append(self._join(chain))
                del chain[0]
        return closed

    def _join(self, chain: list[Transition]) -> Transition:
        """Consecutive transitions of one car as one: their rewards discounted from the
        first decision, the discount over all their seconds (0 if the last terminated)."""
        if len(chain) == 1:
            return chain[0]
        reward = elapsed = 0.0
        for t in chain:
            reward, elapsed = fold_discounted(reward, elapsed, t.reward, t.dt, self.gamma)
        last = chain[-1]
        discount = 0.0 if last.discount == 0.0 else self.gamma**elapsed
        return replace(
            chain[0],
            reward=reward,
            dt=elapsed,
            discount=discount,
            next_obs=last.next_obs,
            next_mask=last.next_mask,
        )
