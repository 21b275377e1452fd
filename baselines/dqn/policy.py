"""A trained DQN as a policy: greedy over each deciding car's allowed actions (or the
dispatcher's, beside the heuristic that played the cars in training).

It decides from observations, masks and infos alone (DESIGN.md §5), so it runs behind
wrappers, vector envs and remote workers. It needs the env configured as it was trained
(observation encoding and action mask: :func:`baselines.policy.config_for` does that).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from baselines.dqn.checkpoint import load_model
from baselines.dqn.config import recorded_hyperparameters
from baselines.dqn.network import MeanQ, masked_argmax, q_network
from baselines.dqn.parking import QuietParking
from baselines.fit import check_fits
from egcs.assign import DISPATCHER, car_agents
from egcs.sim import Action


def build_networks(payload: dict[str, Any], space, n_actions: int) -> list[nn.Module]:
    """The checkpoint's networks, one shared or one per car; an ensemble's (``members``,
    its networks stored member after member) as the :class:`MeanQ` of its members'."""
    hp = recorded_hyperparameters(payload)
    nets = []
    for state in payload["networks"]:
        net = q_network(space, n_actions, hp, payload["layout"])
        net.load_state_dict(state)
        net.eval()
        nets.append(net)
    k = len(payload.get("members", ()))  # 0: not an ensemble
    if k < 2:
        return nets
    per = len(nets) // k  # networks per run: one shared, or one per car
    return [MeanQ(nets[i::per]) for i in range(per)]


class DQNPolicy:
    """Acts with one network (shared) or one per car (independent); ``parking`` narrows
    the env's masks as in training. With ``cars`` (a policy of ``env``) the network plays
    the ``dispatcher`` and ``cars`` the cars."""

    def __init__(
        self,
        env: Any,
        networks: list[nn.Module],
        parking: QuietParking | None,
        cars: Any = None,
    ) -> None:
        self.agents = [DISPATCHER] if cars is not None else list(env.possible_agents)
        self.networks = networks
        self.parking = parking
        self.cars = cars

    @classmethod
    def load(cls, path: str | Path, env: Any, name: str | None = None) -> DQNPolicy:
        """The checkpoint at ``path`` on ``env``; ``name`` is what errors call it (the
        user's ``dqn:NAME``; ``dqn:PATH`` by default)."""
        payload = load_model(path)
        config = env.unwrapped.config
        check_fits(payload, config, name or f"dqn:{path}")
        torch.set_num_threads(1)
        cars = None
        if payload.get("cars"):  # a dispatcher learner (older files have no key)
            from baselines.policy import make_policy  # lazy: it imports this module

            cars = make_policy(payload["cars"], env)
        agent = DISPATCHER if cars is not None else env.possible_agents[0]
        space = env.observation_space(agent)["observation"]
        networks = build_networks(payload, space, env.action_space(agent).n)
        hp = recorded_hyperparameters(payload)
        parking = QuietParking.of(hp, payload["layout"], config.building.floors)
        return cls(env, networks, parking, cars)

    def reset(self, seed: int | None = None) -> None:
        if self.cars is not None:
            self.cars.reset(seed)

    def inputs(self, obs: dict, deciding: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """The observations of the agents ``deciding`` (indices into ``agents``) and their
        masks as the network chooses within them (narrowed by ``parking``), one row each."""
        x = np.stack([obs[self.agents[i]]["observation"] for i in deciding])
        masks = np.stack([obs[self.agents[i]]["action_mask"] for i in deciding]).astype(bool)
        if self.parking is not None:
            masks = self.parking(x, masks)
        return x, masks

    def act(self, obs: dict, infos: dict) -> dict[str, int]:
        if self.cars is None:
            actions = dict.fromkeys(self.agents, int(Action.IDLE))
        else:
            actions = dict(self.cars.act(car_agents(obs), infos))
        deciding = [i for i, agent in enumerate(self.agents) if infos[agent]["deciding"]]
        if not deciding:
            return actions
        x, masks = self.inputs(obs, deciding)
        x = torch.as_tensor(x)
        with torch.no_grad():
            if len(self.networks) == 1:
                q = self.networks[0](x)
            else:
                q = torch.cat([self.networks[i](x[k : k + 1]) for k, i in enumerate(deciding)])
            best = masked_argmax(q, torch.as_tensor(masks))
        for k, i in enumerate(deciding):
            actions[self.agents[i]] = int(best[k])
        return actions
