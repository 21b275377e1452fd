"""PettingZoo wrappers for clients that need more than the parallel API promises.

- :class:`FullResetInfos`: reset infos that carry every key a step's infos carry, for
  clients that build their info spec from the reset (TorchRL's ``PettingZooWrapper``,
  and BenchMARL on it): ``PettingZooWrapper(FullResetInfos(ElevatorEnv("paper")))``.
- :class:`DispatcherOnly`: destination control's ``dispatcher`` as the only agent, the
  cars played by a given policy, every step one registration: for learning the
  dispatcher beside cars that already dispatch well.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from egcs.assign import DISPATCHER, car_agents
from egcs.env import ElevatorEnv
from egcs.rewards import fold_discounted

#: What the step-only info keys read before any step has been taken.
STEP_ONLY_INFOS: dict[str, Any] = {"dt": 0.0, "decision": False, "illegal_action": False}


class FullResetInfos(BaseParallelWrapper):
    """The env with ``dt`` (0.0), ``decision`` and ``illegal_action`` (False), and
    ``discounted_reward`` (0.0, when built with ``discount_per_s``) in every reset info.

    The env's own reset infos hold only ``time_s`` and ``deciding`` (DESIGN.md §4) because
    SuperSuit's vector envs merge reset infos over the infos of an episode's last step,
    which would then lose that step's ``dt``: use this wrapper for TorchRL, not SuperSuit.
    """

    def __init__(self, env: ElevatorEnv) -> None:
        super().__init__(env)
        self._defaults = dict(STEP_ONLY_INFOS)
        if env.unwrapped.discount_per_s is not None:
            self._defaults["discounted_reward"] = 0.0

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        return obs, {agent: {**self._defaults, **info} for agent, info in infos.items()}


class DispatcherOnly(BaseParallelWrapper):
    """Destination control with ``env.assigner: agent``, seen by the ``dispatcher`` alone:
    the car agents are played by ``car_policy`` (a policy of the wrapped env), and every
    step runs from one registration to the next (or to the episode's end).

    The dispatcher's spaces are the env's. ``reset`` runs the cars to the first
    registration, so every step is a decision: it gives the registering passenger the
    chosen car, then steps the env, the cars acting by ``car_policy``, until someone
    registers or the episode ends. The cost before the first registration is nobody's
    choice and in no step's reward. A step's reward is the sum of its env steps' team
    rewards and its ``dt`` their seconds; with ``discount_per_s`` = γ its
    ``discounted_reward`` is ``Σ_i γ^{τ_i} r_i`` (``τ_i`` the seconds before env step
    ``i``, ``r_i`` that step's own discounted reward), the step's exact discounted return.
    ``decision`` and ``illegal_action`` are the first env step's (the one the dispatcher
    acted in), the other infos the last's. An episode in which nobody registers starts
    with ``deciding`` False and ends at its first step. ``max_cycles`` of the wrapped env
    counts env steps. The car policy is reseeded at every reset, from ``seed`` when one
    is given (a fresh stream per episode otherwise).
    """

    def __init__(self, env: ElevatorEnv, car_policy: Any) -> None:
        """``car_policy``: a policy of ``env`` (``baselines.policy.Policy``: ``reset(seed)``
        and ``act(obs, infos)``); its ``dispatcher`` action, if any, is replaced."""
        super().__init__(env)
        env.unwrapped.config.require_dispatcher_agent("DispatcherOnly")
        self.car_policy = car_policy
        self.possible_agents = [DISPATCHER]
        self.agents: list[str] = []
        self.discount_per_s = env.unwrapped.discount_per_s
        self._car_seeds = np.random.default_rng()
        self._ended: tuple[bool, bool] | None = None  # the episode ended before a decision

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        state_keys = infos[DISPATCHER].keys()  # the env's reset infos (DESIGN.md §4)
        if seed is not None:
            self._car_seeds = np.random.default_rng(seed)
        self.car_policy.reset(int(self._car_seeds.integers(2**31)))
        self.agents = [DISPATCHER]
        self._last = obs, infos
        self._ended = None
        if not infos[DISPATCHER]["deciding"]:
            _, _, _, _, (terminated, truncated) = self._run_cars({})
            if terminated or truncated:
                self._ended = terminated, truncated
        obs, infos = self._last
        info = {k: infos[DISPATCHER][k] for k in state_keys}
        return {DISPATCHER: obs[DISPATCHER]}, {DISPATCHER: info}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise ValueError("step: the episode has ended; call reset() first (got a step)")
        unknown = [agent for agent in actions if agent != DISPATCHER]
        if unknown:
            raise ValueError(
                f"actions: unknown agent {unknown[0]!r}, the only agent is {DISPATCHER!r} "
                f"(got {unknown[0]!r})"
            )
        a = DISPATCHER
        self.env.unwrapped.episode.validate(actions)  # before the car policy is consulted
        if self._ended is None:
            reward, discounted, elapsed, first, (terminated, truncated) = self._run_cars(actions)
        else:  # nobody registered in the whole episode: a step of no time ends it
            first = {"decision": False, "illegal_action": actions.get(a, 0) != 0}
            reward, discounted, elapsed, (terminated, truncated) = 0.0, 0.0, 0.0, self._ended
        obs, infos = self._last
        info = {**infos[a], "dt": elapsed, "decision": first["decision"]}
        info["illegal_action"] = first["illegal_action"]
        if self.discount_per_s is not None:
            info["discounted_reward"] = discounted
        if terminated or truncated:
            self.agents = []
        return {a: obs[a]}, {a: reward}, {a: terminated}, {a: truncated}, {a: info}

    def _run_cars(self, actions: dict[str, Any]):
        """Step the env from the last observation, the dispatcher's ``actions`` in the first
        step, until someone registers or the episode ends; return the summed reward, the
        discounted return, the seconds, the first step's dispatcher infos and (terminated,
        truncated)."""
        gamma = self.discount_per_s
        reward = discounted = elapsed = 0.0
        first = None
        obs, infos = self._last
        while True:
            moves = dict(self.car_policy.act(car_agents(obs), infos))
            if first is None:
                moves.update(actions)
            obs, rewards, terms, truncs, infos = self.env.step(moves)
            info = infos[DISPATCHER]
            if first is None:
                first = info
            reward += rewards[DISPATCHER]
            if gamma is not None:
                discounted, elapsed = fold_discounted(
                    discounted, elapsed, info["discounted_reward"], info["dt"], gamma
                )
            else:
                elapsed += info["dt"]
            ended = terms[DISPATCHER], truncs[DISPATCHER]
            if any(ended) or info["deciding"]:
                self._last = obs, infos
                return reward, discounted, elapsed, first, ended
