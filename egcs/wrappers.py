"""PettingZoo wrappers for clients that need more than the parallel API promises.

- :class:`FullResetInfos`: reset infos that carry every key a step's infos carry, for
  clients that build their info spec from the reset (TorchRL's ``PettingZooWrapper``,
  and BenchMARL on it): ``PettingZooWrapper(FullResetInfos(ElevatorEnv("paper")))``.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.wrappers import BaseParallelWrapper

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
