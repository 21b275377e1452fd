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

from pettingzoo.utils.wrappers import BaseParallelWrapper

from egcs.assign import DISPATCHER
from egcs.config import fail
from egcs.env import ElevatorEnv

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
    the car agents are played by ``cars`` (a policy of the wrapped env), and every step
    runs from one registration to the next (or to the episode's end).

    The dispatcher's spaces are the env's. A step gives the registering passenger the
    chosen car, then steps the env, the cars acting by ``cars``, until someone registers
    or the episode ends. Its reward is the sum of those steps' team rewards and its
    ``dt`` their seconds; with ``discount_per_s`` = γ its ``discounted_reward`` is
    ``Σ_i γ^{τ_i} r_i`` (``τ_i`` the seconds before step ``i``, ``r_i`` its own
    discounted reward), so it stays the step's exact discounted return. ``decision`` and
    ``illegal_action`` are the first of those steps' (the one the dispatcher acted in);
    the other infos are the last's. At reset the clock has not moved: if nobody registers
    at the first instant, the first step's action is ignored (send 0).
    """

    def __init__(self, env: ElevatorEnv, cars: Any) -> None:
        """``cars``: a policy of ``env`` (``baselines.policy.Policy``: ``reset(seed)`` and
        ``act(obs, infos)``); its ``dispatcher`` action, if any, is replaced."""
        super().__init__(env)
        if not env.unwrapped.has_dispatcher:
            what = "DispatcherOnly needs the dispatcher agent (destination control)"
            raise fail("env.assigner", what, env.unwrapped.config.env.assigner)
        self.cars = cars
        self.possible_agents = [DISPATCHER]
        self.agents: list[str] = []
        self.discount_per_s = env.unwrapped.discount_per_s

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        self.last_obs, self.last_infos = self.env.reset(seed=seed, options=options)
        self.cars.reset(seed)
        self.agents = [DISPATCHER]
        return {DISPATCHER: self.last_obs[DISPATCHER]}, {DISPATCHER: self.last_infos[DISPATCHER]}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise ValueError("step: the episode has ended; call reset() first (got a step)")
        env, gamma = self.env, self.discount_per_s
        moves = dict(self.cars.act(self.last_obs, self.last_infos))
        if self.last_infos[DISPATCHER]["deciding"]:
            moves[DISPATCHER] = actions[DISPATCHER]
        else:
            moves.pop(DISPATCHER, None)
        reward = discounted = elapsed = 0.0
        first = None
        while True:
            obs, rewards, terms, truncs, infos = env.step(moves)
            info = infos[DISPATCHER]
            if first is None:
                first = info
            reward += rewards[DISPATCHER]
            if gamma is not None:
                discounted += gamma**elapsed * info["discounted_reward"]
            elapsed += info["dt"]
            ended = terms[DISPATCHER] or truncs[DISPATCHER]
            if ended or info["deciding"]:
                break
            moves = self.cars.act(obs, infos)
        self.last_obs, self.last_infos = obs, infos
        info = {**info, "dt": elapsed, "decision": first["decision"]}
        info["illegal_action"] = first["illegal_action"]
        if gamma is not None:
            info["discounted_reward"] = discounted
        if ended:
            self.agents = []
        a = DISPATCHER
        return {a: obs[a]}, {a: reward}, {a: terms[a]}, {a: truncs[a]}, {a: info}
