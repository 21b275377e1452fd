"""A Gymnasium single-agent view of the one-car building (the seed paper's case).

import gymnasium, egcs
env = gymnasium.make("egcs/Elevator-v0", config="paper")
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium

from egcs.config import Config, ConfigError
from egcs.env import ElevatorEnv


class ElevatorGymEnv(gymnasium.Env):
    """:class:`~egcs.env.ElevatorEnv` with its single car as the agent; same spaces,
    rewards, infos and episode end. Requires ``building.cars == 1``."""

    metadata = ElevatorEnv.metadata

    def __init__(
        self,
        config: str | Path | Config | Mapping[str, Any] = "paper",
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.env = ElevatorEnv(config, render_mode=render_mode, **kwargs)
        if self.env.config.n_cars != 1:
            raise ConfigError(
                f"building.cars: the Gymnasium view needs one car (got {self.env.config.n_cars})"
            )
        if self.env.has_dispatcher:
            raise ConfigError(
                "env.assigner: the Gymnasium view has one agent, the car; give destination "
                "control a heuristic assigner, etd or nearest (got 'agent')"
            )
        self.agent = self.env.possible_agents[0]
        self.observation_space = self.env.observation_space(self.agent)
        self.action_space = self.env.action_space(self.agent)
        self.render_mode = render_mode

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, infos = self.env.reset(seed=seed, options=options)
        return obs[self.agent], infos[self.agent]

    def step(self, action: Any):
        obs, rewards, terms, truncs, infos = self.env.step({self.agent: action})
        a = self.agent
        return obs[a], rewards[a], terms[a], truncs[a], infos[a]

    def render(self):
        return self.env.render()

    def metrics(self) -> dict[str, Any]:
        return self.env.metrics()
