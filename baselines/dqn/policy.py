"""A trained DQN as a policy: greedy over each deciding car's legal actions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from baselines.dqn.checkpoint import check_fits, load_model
from baselines.dqn.constraints import sensible_actions
from baselines.dqn.network import QNetwork, masked_argmax
from egcs.observations import OBSERVATIONS
from egcs.sim import Action


def build_networks(payload: dict[str, Any], space) -> list[QNetwork]:
    hp = payload["hyperparameters"]
    nets = []
    for state in payload["networks"]:
        net = QNetwork(space.low, space.high, len(Action), tuple(hp["hidden"]), hp["dueling"])
        net.load_state_dict(state)
        net.eval()
        nets.append(net)
    return nets


class DQNPolicy:
    """Acts with one network (shared) or one per car (independent). It computes the
    observation encoding it was trained on from the building, so it also runs on a config
    whose own encoding differs; masks come from the env's observations."""

    def __init__(
        self,
        env: Any,
        networks: list[QNetwork],
        observation: str,
        constrained: bool,
        sweep: bool = False,
    ) -> None:
        self.env = env.unwrapped
        self.networks = networks
        self.observe = OBSERVATIONS[observation](self.env.config)
        # the env's own observations serve when they are the encoding trained on
        self.recompute = list(self.env.observe.layout) != list(self.observe.layout)
        self.constrained, self.sweep = constrained, sweep

    @classmethod
    def load(cls, path: str | Path, env: Any) -> DQNPolicy:
        payload = load_model(path)
        check_fits(payload, env.unwrapped.config, f"dqn:{path}")
        torch.set_num_threads(1)
        observe = OBSERVATIONS[payload["observation"]](env.unwrapped.config)
        nets = build_networks(payload, observe.space)
        hp = payload["hyperparameters"]
        return cls(env, nets, payload["observation"], hp["constrained"], hp.get("sweep", False))

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: dict, infos: dict) -> dict[str, int]:
        agents = self.env.possible_agents
        sim = self.env.sim
        deciding = [i for i in range(len(agents)) if sim.cars[i].deciding]
        actions = dict.fromkeys(agents, int(Action.IDLE))
        if not deciding:
            return actions
        if self.recompute:
            vectors = self.observe(sim)
        else:
            vectors = [obs[agent]["observation"] for agent in agents]
        if self.constrained:
            building = self.env.building
            masks = np.array([sensible_actions(building, i, self.sweep) for i in deciding])
        else:
            masks = np.array([obs[agents[i]]["action_mask"] for i in deciding], dtype=bool)
        x = torch.as_tensor(np.stack([vectors[i] for i in deciding]))
        with torch.no_grad():
            if len(self.networks) == 1:
                q = self.networks[0](x)
            else:
                q = torch.cat([self.networks[i](x[k : k + 1]) for k, i in enumerate(deciding)])
            best = masked_argmax(q, torch.as_tensor(masks))
        for k, i in enumerate(deciding):
            actions[agents[i]] = int(best[k])
        return actions
