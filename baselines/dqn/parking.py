"""The learner's one rule on top of the env's constrained mask, read from observations.

An empty car at rest may park (IDLE) only while no hall button is lit: a greedy learner
otherwise finds parking-while-people-wait loops early in training. With ``covered`` the
rule is looser: such a car may also park while every lit call is on the way of another
car (one moving towards the call's floor that may open there for it: empty, or moving
the call's way), or is being served (another car open there with the call's
indicator); a call no other car is heading for still sends it off. The rule reads the
``group`` observation alone (positions, load, motion, doors, indicators and hall
buttons), so the trained policy keeps deciding from observations and masks only,
behind any wrapper.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from egcs.sim import Action

#: Positions within this (in shaft fractions) are the same floor.
SAME_FLOOR = 1e-4
#: What the covered rule reads of each other car.
OTHER_FEATURES = ("position", "load", "moving_up", "moving_down", "doors_open",
                  "indicator_up", "indicator_down")  # fmt: skip


class QuietParking:
    """Narrows a batch of action masks by the parking rule, from the observations laid out
    as ``layout`` (the ``group`` encoding's element names); ``covered`` lets a car park
    while every lit call is another car's way."""

    def __init__(self, layout: Sequence[str], floors: int, covered: bool = False) -> None:
        index = {name: i for i, name in enumerate(layout)}
        try:
            self.load = index["load"]
            self.moving = [index["moving_up"], index["moving_down"]]
            self.up = [index[f"hall_up_{k}"] for k in range(1, floors + 1)]
            self.down = [index[f"hall_down_{k}"] for k in range(1, floors + 1)]
        except KeyError as missing:
            raise ValueError(
                f"QuietParking: needs the group observation (got no {missing})"
            ) from None
        self.covered = covered
        self.floor_position = np.linspace(0.0, 1.0, floors)  # as the encoding puts floors
        others = sorted({name.split("_")[1] for name in layout if name.startswith("other_")})
        #: per other car, its columns by feature name
        self.others = [{x: index[f"other_{j}_{x}"] for x in OTHER_FEATURES} for j in others]

    @classmethod
    def of(
        cls, hyperparameters: Mapping[str, Any], layout: Sequence[str], floors: int
    ) -> QuietParking | None:
        """The rule a learner trained with ``hyperparameters`` (all of ``DQNConfig``'s
        fields: ``recorded_hyperparameters`` of a checkpoint) plays by, or None: off, or
        no car is learned."""
        hp = hyperparameters
        if not hp["idle_only_when_quiet"] or hp["cars"]:
            return None
        return cls(layout, floors, hp["park_when_covered"])

    def __call__(self, obs: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """``masks`` (bool, one row per observation) without IDLE for an empty car at rest
        while a hall button is lit (``covered``: a lit call no other car heads for); a row
        left with nothing allowed keeps its own mask."""
        up, down = obs[:, self.up] > 0, obs[:, self.down] > 0
        if self.covered:
            on_way_up, on_way_down = self.heading(obs)
            up &= ~on_way_up
            down &= ~on_way_down
        parked = (obs[:, self.load] == 0) & ~obs[:, self.moving].any(axis=1)
        parked &= up.any(axis=1) | down.any(axis=1)
        out = masks.astype(bool)  # a copy
        out[parked, Action.IDLE] = False
        empty = ~out.any(axis=1)
        out[empty] = masks[empty]
        return out

    def heading(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which up and down calls (one row per observation, one column per floor) another
        car is on its way to or serving."""
        floor = self.floor_position[None, :]
        shape = (len(obs), len(self.floor_position))
        up, down = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
        for car in self.others:
            x = {name: obs[:, column][:, None] for name, column in car.items()}
            below, above = x["position"] < floor - SAME_FLOOR, x["position"] > floor + SAME_FLOOR
            rising, falling, empty = x["moving_up"] > 0, x["moving_down"] > 0, x["load"] == 0
            there = (x["doors_open"] > 0) & ~below & ~above
            up |= rising & below | falling & above & empty | there & (x["indicator_up"] > 0)
            down |= falling & above | rising & below & empty | there & (x["indicator_down"] > 0)
        return up, down
