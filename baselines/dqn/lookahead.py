"""A guide for training, that looks ahead on copies of the building.

At each decision of a car that has a choice, :class:`LookaheadGuide` plays every allowed
action, and then its base dispatcher, for ``horizon_s`` seconds on a copy of the building
(:meth:`egcs.sim.Simulator.copy`), and takes the action whose team cost (the env's
reward, undiscounted) grows least: one step of policy improvement by rollouts over the
base rule (Bertsekas's rollout algorithm). With ``foresight`` the copy holds the rest of
the day, so the guide knows who will come when: an oracle, a privileged teacher in the
sense of "learning by cheating" (Chen et al., 2019), never a dispatcher to evaluate.
Without, the copy holds only those who have arrived. Either way it reads the building,
and plays ``horizon_s`` of the day for every allowed action at each choice, so it guides
exploration and the margin loss and is never shipped; the learner decides from
observations alone. The ``dispatcher`` agent of destination control is not looked ahead
for: it takes the base's choice.
"""

from __future__ import annotations

import copy
from statistics import fmean
from typing import Any

import numpy as np

from baselines.policy import Infos, Observations, Policy, make_policy, needs_observations
from egcs.config import fail
from egcs.episode import Episode
from egcs.sim import BuildingView, Simulator
from egcs.traffic import Passengers, generate

#: Mixed into the seed of the imagined days, so that they are never the day's own draw.
FUTURES_STREAM = 0xF07


def imagining(seed: int | None) -> np.random.Generator:
    """The stream the imagined days of ``seed``'s day are drawn from (None: fresh entropy)."""
    return np.random.default_rng(None if seed is None else [FUTURES_STREAM, seed])


class Planning:
    """What a heuristic reads of an env (``building``, ``cars``), over a copied day."""

    def __init__(self, sim: Simulator, cars: list[str]) -> None:
        self.sim = sim
        self.building = BuildingView(sim)
        self.cars = cars
        self.unwrapped = self


class LookaheadGuide:
    """``base`` (a heuristic's name), with each choice checked ``horizon_s`` seconds
    ahead, on the day to come (``foresight``) or on those already there, joined with
    ``futures`` > 0 by the later arrivals of as many days drawn anew from the traffic
    profile (each option scored by its mean cost over them, the same draws for every
    option; new draws each day).

    Asked with observations, it chooses among the actions their masks allow (the
    learner's, which may be narrower than the env's); without, among the env's."""

    needs_observations = False

    def __init__(
        self,
        env: Any,
        base: str,
        horizon_s: float,
        foresight: bool = True,
        seed: int | None = 0,
        futures: int = 0,
    ) -> None:
        self.env = env.unwrapped
        self.base: Policy = make_policy(base, env, seed)
        if needs_observations(self.base):
            raise fail("LookaheadGuide base", "must be a heuristic that reads the building", base)
        if futures < 0:
            raise fail("LookaheadGuide futures", "must be 0 (none) or more", futures)
        if futures and foresight:
            raise fail("LookaheadGuide futures", "needs foresight off", futures)
        self.horizon_s = horizon_s
        self.foresight = foresight
        self.futures = futures
        self.rng = imagining(seed)
        self.imagined = self.imagine()

    def reset(self, seed: int | None = None) -> None:
        """Reset the base and, with ``futures``, draw the next day's: from ``seed``'s own
        stream (never the day's own draw) if given, else the next ones of the last."""
        self.base.reset(seed)
        if seed is not None:
            self.rng = imagining(seed)
        self.imagined = self.imagine()

    def imagine(self) -> list[Passengers]:
        """``futures`` days drawn anew from the traffic profile."""
        return [generate(self.env.config, self.rng) for _ in range(self.futures)]

    def act(self, obs: Observations, infos: Infos) -> dict[str, int]:
        env, sim = self.env, self.env.sim
        # the base's own choices; a base with state (naive's claims) keeps it as if it
        # had taken them, and each look ahead starts from that state
        chosen = dict(self.base.act(obs, infos))
        for i, agent in enumerate(env.cars):
            if not sim.cars[i].deciding:
                continue
            mask = obs[agent]["action_mask"] if agent in obs else env.mask(sim, i)
            options = [int(a) for a in np.flatnonzero(mask)]
            if len(options) < 2:
                continue
            cost = {a: self.cost_of({**chosen, agent: a}) for a in options}
            # the cheapest; at a tie the base's own action
            chosen[agent] = min(options, key=lambda a: (cost[a], a != chosen[agent]))
        return chosen

    def cost_of(self, actions: dict[str, int]) -> float:
        """The team's cost over the next ``horizon_s`` seconds (or to the episode's end)
        if the cars take ``actions`` now and then follow the base dispatcher: the increase
        of the env's running cost (person-seconds under ``system`` and ``waiting``, s²
        under ``squared_waiting``, plus any energy weight; under ``--hp tail_s`` and
        ``ride_weight`` the learner's training reward), undiscounted, before
        ``reward_scale``; with ``futures``, its mean over them."""
        sim = self.env.sim
        if not self.imagined:
            return self.rollout(actions, sim.copy(arrivals=self.foresight))
        copies = (sim.copy(arrivals=False, future=day) for day in self.imagined)
        return fmean(self.rollout(actions, twin) for twin in copies)

    def rollout(self, actions: dict[str, int], sim: Simulator) -> float:
        """The cost on ``sim`` (a copy of the building) of ``actions``, then the base."""
        env = self.env
        planning = Planning(sim, env.cars)
        base = copy.deepcopy(self.base, {id(env): planning})  # its state, on the copy
        end_s = min(env.end_s, sim.time + self.horizon_s)
        episode = Episode(
            sim, env.cars, env.mask, env.cost, end_s, env.episode.windowed, None, None
        )
        first = [actions]
        before = float(env.cost(sim))
        episode.play(lambda shown, _: first.pop() if first else base.act(shown, {}))
        return float(env.cost(sim)) - before
