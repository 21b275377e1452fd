"""Observation functions: what each car sees (pluggable, as in sumo-rl).

An observation function is built from a :class:`~egcs.config.Config`; it has a ``space``
(a float32 ``Box``), a ``layout`` (one name per element, saved with checkpoints) and is
called with the simulator to return one vector per car.

``paper`` (the seed paper's encoding, exactly; 3 + 3F floats):
    ``[capacity_kg, load_kg, floor]`` + car buttons (F) + up hall buttons (F) + down hall
    buttons (F). ``floor`` is the car's fractional position 1..F; buttons are 0/1 for
    floors 1..F. Under destination control a car's hall buttons are its own passengers'
    calls.

``group`` (normalised to [0, 1] except the clock's [-1, 1]; n(12 + F) + 6F + 2 floats,
and 2nF more under destination control). The car's own block (12 + F, or 12 + 3F with
pickups), what the group knows of the halls, every other car's block, the clock. It
holds all that the heuristics read (``baselines.group``), under either
``env.hall_sensing``, and nothing more:
    ======================  =====  ========================================================
    ``position``            1      (position - 1) / (F - 1)
    ``indicator_up/down``   2      the car's direction indicator
    ``moving_up/down``      2      the sense of its current run (both 0 at rest)
    ``doors_open``          1      1 during a door cycle
    ``doors_left``          1      seconds left of that door cycle / door_time_s (≤ 1)
    ``load``                1      load_kg / capacity_kg
    ``deciding``            1      1 at a decision point
    ``persons``             1      r / (r + L), r its riders and L a car load (the persons
                                   a car holds, 75 kg each by weight)
    ``busy_left``           1      s / (s + door_time_s), s the seconds until the car's
                                   door cycle or braking ends (0 while it runs or rests)
    ``first_stop``          1      (f - 1) / (F - 1), f the first floor where it can still
                                   stop (a moving car past its decision point is committed
                                   to the next floor)
    ``car_call_k``          F      a rider is bound for floor k (its committed stops)
    ``pickup_up/down_k``    2F     destination control only: the passengers assigned to
                                   this car waiting at floor k going up / down, as
                                   ``hall_up_count_k`` counts; their destinations become
                                   car calls as they board
    ``hall_up_k``           F      the up button at floor k is lit
    ``hall_down_k``         F      the down button at floor k is lit
    ``hall_up_age_k``       F      a / (a + 300 s), a how long floor k's up call has
                                   waited: the oldest waiter's wait (``counts``) or the
                                   time since the button was registered (``buttons``)
    ``hall_down_age_k``     F      the same for down
    ``hall_up_count_k``     F      ``counts``: p / (p + L), p how many wait
    ``hall_up_left_k``      F      ``buttons``: while the call is lit anew because a car
                                   left people waiting, (r + 1) / (r + 1 + L), r the riders
                                   that car left with (0 otherwise)
    ``hall_down_count_k``,  F      the same for down
    ``hall_down_left_k``
    ``other_j_*``     (n-1)(12+F)  the other cars' own blocks (12 + 3F each with pickups),
                                   in index order after this one (``other_1_position`` …
                                   ``other_1_car_call_F``)
    ``clock_sin/cos``       2      time of day on the 24-hour circle
    ======================  =====  ========================================================

``group_lean`` (n(9 + F) + 4F + 2 floats, 2F more under ``counts``; what the models
shipped before the ``group`` encoding held all the heuristics read were trained on): the
same without ``persons``, ``busy_left``, ``first_stop`` and ``hall_*_left_k``, ages as a / 300 s and
counts and pickups as p / L, each capped at 1.

``group_eta`` (conventional hall calls only; n(9 + 3F) + 4F + 2 floats, 2F more under
``counts``): ``group_lean`` with each car's estimated arrival at every lit hall call added
to its block (so every other car's too, in its ``other_j_*`` block), after its car calls:
    ======================  =====  ========================================================
    ``eta_up_k``            F      100 s / (t + 100 s), t the seconds until the car could
                                   open for floor k's up call along its collective route
                                   through its riders' stops (as ``eta`` estimates before
                                   it gives the car any hall call,
                                   :func:`egcs.routes.riders_route`); 0 while the button
                                   is unlit
    ``eta_down_k``          F      the same for down
    ======================  =====  ========================================================
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import ClassVar

import numpy as np
from gymnasium import spaces
from mypy_extensions import mypyc_attr

from egcs.assign import etd_estimates
from egcs.config import Config, require_conventional_hall_calls
from egcs.routes import Stop, riders_route
from egcs.sim import (
    NOMINAL_PASSENGER_KG,
    BuildingView,
    Car,
    Direction,
    Phase,
    Simulator,
    first_stop,
)

#: The scale of hall-call ages (seconds): a / (a + it), or with ``group_lean`` a / it capped at 1.
AGE_SCALE_S = 300.0
#: An estimate this many seconds away (the dispatcher's ETD, ``group_eta``'s arrivals)
#: reads 0.5.
ESTIMATE_SCALE_S = 100.0
DAY_S = 86400.0


def hall_queues(sim: Simulator) -> list[list[int]]:
    """The hall queues, up then down, floors 1..F (2F lists of passengers)."""
    return sim.queues[Direction.UP][1:] + sim.queues[Direction.DOWN][1:]


def hall_ages_s(sim: Simulator, queues: list[list[int]]) -> list[float]:
    """How long each hall call (``queues``: :func:`hall_queues`) has waited, seconds (0
    where dark), as ``env.hall_sensing`` lets the group know it: the oldest waiter's
    wait with ``counts``, the time since the button was registered with ``buttons`` (the
    :func:`egcs.sim.call_age_s` of every call)."""
    t = sim.time
    if sim.config.env.hall_sensing == "counts":
        arrival = sim.arrival_s
        since = [arrival[q[0]] if q else t for q in queues]
    else:
        since = sim.call_s[Direction.UP][1:] + sim.call_s[Direction.DOWN][1:]
    return [t - s if q else 0.0 for q, s in zip(queues, since, strict=True)]


def squash(x: float, scale: float) -> float:
    """x / (x + scale): 0 at 0, 0.5 at ``scale``, below 1 for any x >= 0 (one to one)."""
    return x / (x + scale)


def car_load_persons(config: Config) -> float:
    """The persons one car holds: its person capacity, or its weight capacity in nominal
    passengers."""
    by_weight = config.car.capacity_kg / NOMINAL_PASSENGER_KG
    persons = config.car.capacity_persons
    return max(1.0, by_weight if persons is None else min(persons, by_weight))


def lit(counts: Iterable[int]) -> list[int]:
    """0/1 for each count: whether anyone is counted there (a button is lit)."""
    return [1 if n else 0 for n in counts]


def car_buttons(car: Car) -> list[int]:
    """A car's buttons, 0/1 for floors 1..F."""
    return lit(car.calls[1:])


def car_pickups(car: Car) -> list[int]:
    """Destination control: how many of the car's passengers wait at each call, up then
    down, floors 1..F (2F counts)."""
    return car.pickups[Direction.UP][1:] + car.pickups[Direction.DOWN][1:]


def clock(sim: Simulator) -> list[float]:
    angle = 2.0 * math.pi * (sim.time % DAY_S) / DAY_S
    return [math.sin(angle), math.cos(angle)]


@mypyc_attr(allow_interpreted_subclasses=True)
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
        self.own = 3 + floors
        self.destination_control = config.destination_control

    def __call__(self, sim: Simulator) -> list[np.ndarray]:
        cap = self.capacity_kg
        out = np.empty((len(sim.cars), len(self.layout)), dtype=np.float32)
        out[:, :3] = [
            [cap, min(car.load_kg, cap), sim.position(i)] for i, car in enumerate(sim.cars)
        ]
        out[:, 3 : self.own] = [car_buttons(car) for car in sim.cars]
        # a car's hall buttons: every lit one, or under destination control its own calls
        if self.destination_control:
            out[:, self.own :] = [lit(car_pickups(car)) for car in sim.cars]
        else:
            out[:, self.own :] = lit(map(len, hall_queues(sim)))
        return list(out)


@mypyc_attr(allow_interpreted_subclasses=True)
class GroupObservation:
    """Normalised per-car features plus what a car needs to cooperate (see module doc)."""

    #: True for ``group_lean``: without ``FULL`` and who was left behind; ages, counts capped
    lean: ClassVar[bool] = False
    OWN: ClassVar[tuple[str, ...]] = (
        "position",
        "indicator_up",
        "indicator_down",
        "moving_up",
        "moving_down",
        "doors_open",
        "doors_left",
        "load",
        "deciding",
    )
    #: the own features ``group`` adds to ``group_lean``'s
    FULL: ClassVar[tuple[str, ...]] = ("persons", "busy_left", "first_stop")
    #: True for ``group_eta``: each car's estimated arrival at every lit hall call
    arrivals: ClassVar[bool] = False

    def __init__(self, config: Config) -> None:
        floors, n = config.building.floors, config.building.cars
        halls: tuple[str, ...] = ("hall_up", "hall_down", "hall_up_age", "hall_down_age")
        self.counts = config.env.hall_sensing == "counts"
        if self.counts:
            halls += ("hall_up_count", "hall_down_count")
        elif not self.lean:
            halls += ("hall_up_left", "hall_down_left")
        self.car_load = car_load_persons(config)
        self.destination_control = config.destination_control
        own = self.OWN if self.lean else self.OWN + self.FULL
        block = [*own, *(f"car_call_{k}" for k in range(1, floors + 1))]
        if self.arrivals:
            block += [f"eta_{d}_{k}" for d in ("up", "down") for k in range(1, floors + 1)]
        if self.destination_control:
            block += [f"pickup_{d}_{k}" for d in ("up", "down") for k in range(1, floors + 1)]
        self.layout = (
            block
            + [f"{name}_{k}" for name in halls for k in range(1, floors + 1)]
            + [f"other_{j}_{x}" for j in range(1, n) for x in block]
            + ["clock_sin", "clock_cos"]
        )
        low = np.zeros(len(self.layout), dtype=np.float32)
        low[-2:] = -1.0
        self.space = spaces.Box(low, np.ones(len(self.layout), dtype=np.float32))
        self.capacity_kg = config.car.capacity_kg
        self.door_time_s = config.car.door_time_s
        self.span = floors - 1
        self.own = len(block)  # own features, car buttons, arrivals or pickups if any
        self.hall = self.own + len(halls) * floors
        # others[i] lists the other cars in index order after car i
        self.others = (np.arange(n)[:, None] + np.arange(1, n)[None, :]) % n

    def cars(self, sim: Simulator) -> np.ndarray:
        """Each car's own features followed by its car buttons, then (``group_eta``) its
        estimated arrivals or (destination control) its pickups; one row per car."""
        t, span, door, cap = sim.time, self.span, self.door_time_s, self.capacity_kg
        up, down, doors, load = Direction.UP, Direction.DOWN, Phase.DOORS, self.car_load
        rows = []
        arrivals = self.arrival_rows(sim) if self.arrivals else []
        for i, car in enumerate(sim.cars):
            open_ = car.phase == doors
            row = [
                (sim.position(i) - 1.0) / span,
                car.direction == up,
                car.direction == down,
                car.motion == up,
                car.motion == down,
                open_,
                min((car.busy_until_s - t) / door, 1.0) if open_ else 0.0,
                min(car.load_kg / cap, 1.0),
                car.deciding,
            ]
            if not self.lean:
                stop = first_stop(car.floor, car.phase, car.motion, car.deciding)
                row += [
                    squash(len(car.riders), load),
                    squash(max(0.0, car.busy_until_s - t), door),
                    (stop - 1.0) / span,
                ]
            row += car_buttons(car)
            if self.arrivals:
                row += arrivals[i]
            if self.destination_control:
                row += self.loads(car_pickups(car))
            rows.append(row)
        return np.array(rows, dtype=np.float64)

    def arrival_rows(self, sim: Simulator) -> list[list[float]]:
        """Per car, ``eta_up_k`` then ``eta_down_k`` for floors 1..F (see module doc)."""
        view = BuildingView(sim)
        floors, scale = view.floors, ESTIMATE_SCALE_S
        # the lit calls by their place in the row, which is their queue's in hall_queues
        calls = [
            (at, Stop(at % floors + 1, Direction.UP if at < floors else Direction.DOWN))
            for at, queue in enumerate(hall_queues(sim))
            if queue
        ]
        rows = []
        for car in view.cars():
            route = riders_route(view, car)
            row = [0.0] * (2 * floors)
            for at, call in calls:
                row[at] = scale / (route.arrival_s(call) + scale)
            rows.append(row)
        return rows

    def halls(self, sim: Simulator) -> list[float]:
        """The hall features shared by every car: buttons and ages, then counts (if
        sensed) or who was left behind."""
        queues = hall_queues(sim)
        ages = hall_ages_s(sim, queues)
        if self.lean:
            scaled = [min(a / AGE_SCALE_S, 1.0) for a in ages]
        else:
            scaled = [squash(a, AGE_SCALE_S) for a in ages]
        features = lit(map(len, queues)) + scaled
        if self.counts:
            features += self.loads(map(len, queues))
        elif not self.lean:
            left = sim.left_with[Direction.UP][1:] + sim.left_with[Direction.DOWN][1:]
            load = self.car_load
            pairs = zip(queues, left, strict=True)
            features += [squash(r + 1, load) if q and r >= 0 else 0.0 for q, r in pairs]
        return features

    def loads(self, persons: Iterable[int]) -> list[float]:
        """Head counts in car loads: p / (p + L), or with ``lean`` p / L capped at 1."""
        load = self.car_load
        if self.lean:
            return [min(n / load, 1.0) for n in persons]
        return [squash(n, load) for n in persons]

    def __call__(self, sim: Simulator) -> list[np.ndarray]:
        out = np.empty((len(sim.cars), len(self.layout)), dtype=np.float32)
        out[:, : self.own] = self.cars(sim)
        out[:, self.own : self.hall] = self.halls(sim)
        if self.others.shape[1]:
            out[:, self.hall : -2] = out[self.others, : self.own].reshape(len(out), -1)
        out[:, -2:] = clock(sim)
        return list(out)


@mypyc_attr(allow_interpreted_subclasses=True)
class LeanGroupObservation(GroupObservation):
    """``group_lean``: the ``group`` encoding the earlier shipped models were trained on."""

    lean: ClassVar[bool] = True


@mypyc_attr(allow_interpreted_subclasses=True)
class EtaGroupObservation(LeanGroupObservation):
    """``group_eta``: ``group_lean`` with every car's estimated arrival at each lit call."""

    arrivals: ClassVar[bool] = True

    def __init__(self, config: Config) -> None:
        require_conventional_hall_calls(config.building)  # also when given as a class, not by name
        super().__init__(config)


@mypyc_attr(allow_interpreted_subclasses=True)
class GlobalState:
    """The whole building for centralised learners: every car's own features and car
    buttons (as the encoding has them, ``group``'s under ``paper``), then the hall
    features (as ``env.hall_sensing`` reveals them) and the clock."""

    def __init__(self, config: Config) -> None:
        self.group = GROUP_OBSERVATIONS.get(config.observation, GroupObservation)(config)
        self.cars_size = config.building.cars * self.group.own
        size = self.cars_size + self.group.hall - self.group.own + 2
        low = np.zeros(size, dtype=np.float32)
        low[-2:] = -1.0
        self.space = spaces.Box(low, np.ones(size, dtype=np.float32))

    def __call__(self, sim: Simulator) -> np.ndarray:
        state = np.empty(self.space.shape, dtype=np.float32)
        state[: self.cars_size] = self.group.cars(sim).ravel()
        state[self.cars_size : -2] = self.group.halls(sim)
        state[-2:] = clock(sim)
        return state


@mypyc_attr(allow_interpreted_subclasses=True)
class DispatcherObservation:
    """What the ``dispatcher`` agent sees (destination control, ``assigner: agent``): the
    registering passenger, ``(origin - 1) / (F - 1)``, ``(destination - 1) / (F - 1)`` and
    1 while one registers; then per car the estimate ``etd`` decides on, its
    :func:`~egcs.assign.etd_cost` ``t`` seconds as ``t / (t + ESTIMATE_SCALE_S)``, and 1 if
    ``etd`` would consider the car (its passengers waiting at the call do not fill it, or
    every car's do); all 0 while nobody registers. Then the :class:`GlobalState`."""

    def __init__(self, config: Config) -> None:
        self.state = GlobalState(config)
        self.span = config.building.floors - 1
        self.head = 3 + 2 * config.building.cars
        low = np.concatenate([np.zeros(self.head, dtype=np.float32), self.state.space.low])
        high = np.concatenate([np.ones(self.head, dtype=np.float32), self.state.space.high])
        self.space = spaces.Box(low, high)

    def __call__(self, sim: Simulator) -> np.ndarray:
        x = np.zeros(self.space.shape, dtype=np.float32)
        pid = sim.registering
        if pid is not None:
            origin, destination = sim.origin[pid], sim.destination[pid]
            x[:3] = (origin - 1) / self.span, (destination - 1) / self.span, 1.0
            costs, cars = etd_estimates(BuildingView(sim), origin, destination)
            n = len(costs)
            x[3 : 3 + n] = [t / (t + ESTIMATE_SCALE_S) for t in costs]
            x[3 + n + np.array(cars)] = 1.0
        x[self.head :] = self.state(sim)
        return x


#: The ``group`` family, whose car blocks :class:`GlobalState` takes.
GROUP_OBSERVATIONS: dict[str, type[GroupObservation]] = {
    "group": GroupObservation,
    "group_lean": LeanGroupObservation,
    "group_eta": EtaGroupObservation,
}
OBSERVATIONS = {"paper": PaperObservation, **GROUP_OBSERVATIONS}
