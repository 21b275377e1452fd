"""Observation functions: what each car sees (pluggable, as in sumo-rl).

An observation function is built from a :class:`~egcs.config.Config`; it has a ``space``
(a float32 ``Box``), a ``layout`` (one name per element, saved with checkpoints) and is
called with the simulator to return one vector per car.

``paper`` (the seed paper's encoding, exactly; 3 + 3F floats):
    ``[capacity_kg, load_kg, floor]`` + car buttons (F) + up hall buttons (F) + down hall
    buttons (F). ``floor`` is the car's fractional position 1..F; buttons are 0/1 for
    floors 1..F.

``group`` (normalised to [0, 1] except the clock's [-1, 1]; 10 + 5F + 3(n-1) floats):
    ======================  =====  ========================================================
    ``position``            1      (position - 1) / (F - 1)
    ``indicator_up/down``   2      the car's direction indicator
    ``moving_up/down``      2      the sense of its current run (both 0 at rest)
    ``doors_open``          1      1 during a door cycle
    ``load``                1      load_kg / capacity_kg
    ``deciding``            1      1 at a decision point
    ``car_call_k``          F      a rider is bound for floor k
    ``hall_up_k``           F      the up button at floor k is lit
    ``hall_down_k``         F      the down button at floor k is lit
    ``hall_up_age_k``       F      how long floor k's oldest up waiter has waited / 300 s (≤ 1)
    ``hall_down_age_k``     F      the same for down
    ``other_j_*``           3(n-1) for the other cars, in index order after this one:
                                   position, indicator up, indicator down
    ``clock_sin/cos``       2      time of day on the 24-hour circle
    ======================  =====  ========================================================
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from egcs.config import Config
from egcs.sim import Direction, Phase, Simulator

#: Hall-call ages are divided by this and capped at 1 (seconds).
AGE_SCALE_S = 300.0
DAY_S = 86400.0


def hall_buttons(sim: Simulator) -> tuple[list[float], list[float]]:
    """The up and down hall buttons, 0/1 for floors 1..F."""
    up, down = sim.queues[Direction.UP], sim.queues[Direction.DOWN]
    return (
        [1.0 if q else 0.0 for q in up[1:]],
        [1.0 if q else 0.0 for q in down[1:]],
    )


def hall_ages(sim: Simulator) -> tuple[list[float], list[float]]:
    """Age of the oldest waiter per floor and direction, / AGE_SCALE_S and capped at 1."""
    t, arrival = sim.time, sim.arrival_s

    def ages(queues: list[list[int]]) -> list[float]:
        return [min((t - arrival[q[0]]) / AGE_SCALE_S, 1.0) if q else 0.0 for q in queues[1:]]

    return ages(sim.queues[Direction.UP]), ages(sim.queues[Direction.DOWN])


def car_buttons(sim: Simulator, index: int) -> list[float]:
    return [1.0 if c else 0.0 for c in sim.cars[index].calls[1:]]


def clock(sim: Simulator) -> list[float]:
    angle = 2.0 * math.pi * (sim.time % DAY_S) / DAY_S
    return [math.sin(angle), math.cos(angle)]


class PaperObservation:
    """The seed paper's ``[capacity, load, floor] + car buttons + up + down`` encoding."""

    def __init__(self, config: Config) -> None:
        floors, cap = config.building.floors, config.car.capacity_kg
        self.layout = (
            ["capacity_kg", "load_kg", "floor"]
            + [f"car_call_{k}" for k in range(1, floors + 1)]
            + [f"hall_up_{k}" for k in range(1, floors + 1)]
            + [f"hall_down_{k}" for k in range(1, floors + 1)]
        )
        low = np.zeros(len(self.layout), dtype=np.float32)
        low[2] = 1.0
        high = np.ones(len(self.layout), dtype=np.float32)
        high[:3] = (cap, cap, floors)
        self.space = spaces.Box(low, high, dtype=np.float32)
        self.capacity_kg = cap

    def __call__(self, sim: Simulator) -> list[np.ndarray]:
        up, down = hall_buttons(sim)
        return [
            np.array(
                [self.capacity_kg, min(car.load_kg, self.capacity_kg), sim.position(i)]
                + car_buttons(sim, i)
                + up
                + down,
                dtype=np.float32,
            )
            for i, car in enumerate(sim.cars)
        ]


class GroupObservation:
    """Normalised per-car features plus what a car needs to cooperate (see module doc)."""

    def __init__(self, config: Config) -> None:
        floors, n = config.building.floors, config.building.cars
        own = ["position", "indicator_up", "indicator_down", "moving_up", "moving_down"]
        own += ["doors_open", "load", "deciding"]
        per_floor = ("car_call", "hall_up", "hall_down", "hall_up_age", "hall_down_age")
        self.layout = (
            own
            + [f"{name}_{k}" for name in per_floor for k in range(1, floors + 1)]
            + [f"other_{j}_{x}" for j in range(1, n) for x in ("position", "up", "down")]
            + ["clock_sin", "clock_cos"]
        )
        low = np.zeros(len(self.layout), dtype=np.float32)
        low[-2:] = -1.0
        self.space = spaces.Box(low, np.ones(len(self.layout), dtype=np.float32))
        self.capacity_kg = config.car.capacity_kg
        self.span = floors - 1

    def _car(self, sim: Simulator, i: int) -> list[float]:
        car = sim.cars[i]
        return [
            (sim.position(i) - 1.0) / self.span,
            1.0 if car.direction == Direction.UP else 0.0,
            1.0 if car.direction == Direction.DOWN else 0.0,
        ]

    def __call__(self, sim: Simulator) -> list[np.ndarray]:
        up, down = hall_buttons(sim)
        up_age, down_age = hall_ages(sim)
        shared = up + down + up_age + down_age
        cars = [self._car(sim, i) for i in range(len(sim.cars))]
        tail = clock(sim)
        out = []
        for i, car in enumerate(sim.cars):
            others = [x for j in range(i + 1, i + len(cars)) for x in cars[j % len(cars)]]
            features = cars[i] + [
                1.0 if car.motion == Direction.UP else 0.0,
                1.0 if car.motion == Direction.DOWN else 0.0,
                1.0 if car.phase == Phase.DOORS else 0.0,
                min(car.load_kg / self.capacity_kg, 1.0),
                1.0 if car.deciding else 0.0,
            ]
            out.append(
                np.array(features + car_buttons(sim, i) + shared + others + tail, dtype=np.float32)
            )
        return out


class GlobalState:
    """The whole building for centralised learners: every car's group features, then the
    hall buttons, their ages and the clock."""

    def __init__(self, config: Config) -> None:
        self.group = GroupObservation(config)
        floors, n = config.building.floors, config.building.cars
        per_car = 8 + floors
        size = n * per_car + 4 * floors + 2
        low = np.zeros(size, dtype=np.float32)
        low[-2:] = -1.0
        self.space = spaces.Box(low, np.ones(size, dtype=np.float32))
        self.per_car, self.floors = per_car, floors

    def __call__(self, sim: Simulator) -> np.ndarray:
        views = self.group(sim)
        parts = [v[: self.per_car] for v in views]
        shared = views[0][self.per_car : self.per_car + 4 * self.floors]
        return np.concatenate(parts + [shared, views[0][-2:]]).astype(np.float32)


OBSERVATIONS = {"paper": PaperObservation, "group": GroupObservation}
