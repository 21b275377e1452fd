"""The seed paper's naïve dispatcher, for one car or a group.

Phase 1 (car empty): head for the nearest floor with a hall call (idle if there is
none); there, open for one of its (at most two) requested directions, chosen at random.
Phase 2 (riders aboard): keep travelling in that direction, stopping where a rider wants
off or a hall call in the same direction waits while there is room, until the car is
empty; then phase 1 again. With several cars, each empty car claims the floor it heads
for, so two empty cars never chase the same call.

"Room" means one more nominal passenger (:data:`egcs.sim.NOMINAL_PASSENGER_KG`) still
fits: a dispatcher cannot weigh the people in the hall.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from mypy_extensions import mypyc_attr

from baselines.policy import assign_registering
from egcs.masks import obey
from egcs.sim import MOVE, OPEN, Action, BuildingView, CarView, Direction, Phase, served


@mypyc_attr(allow_interpreted_subclasses=True)
class NaivePolicy:
    """The paper's two-phase algorithm, reading the read-only building view."""

    needs_observations: ClassVar[bool] = False  # the building view and the masks are enough

    def __init__(self, env: Any = None, seed: int | None = 0) -> None:
        """``env`` is needed by :meth:`act`; :meth:`decide` works on any building view."""
        self.env: Any = env.unwrapped if env is not None else None
        self.seed = seed
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(self.seed if seed is None else seed)
        self.claims: dict[int, int] = {}  # empty car -> the floor it heads for

    def act(self, obs: dict, infos: dict) -> dict[str, int]:
        """Every car's action; with observations, kept within their masks (a trainer's
        guide may pass none)."""
        building, agents = self.env.building, self.env.cars
        actions = dict.fromkeys(agents, int(Action.IDLE))
        for i in building.deciding_cars():
            action = self.decide(building, building.car(i))
            actions[agents[i]] = obey(action, obs.get(agents[i], {}).get("action_mask"))
        return assign_registering(building, actions, obs)

    def decide(self, building: BuildingView, car: CarView) -> Action:
        if car.persons == 0:
            return self._phase1(building, car)
        self.claims.pop(car.index, None)
        return self._phase2(building, car)

    def _phase1(self, building: BuildingView, car: CarView) -> Action:
        target = self._nearest_call(building, car)
        if target is None:
            self.claims.pop(car.index, None)
            return Action.IDLE
        self.claims[car.index] = target
        if target == car.floor:
            lit = [
                d for d in (Direction.UP, Direction.DOWN) if building.call_for(car.index, target, d)
            ]
            return OPEN[lit[int(self.rng.integers(len(lit)))] if len(lit) > 1 else lit[0]]
        heading = Direction.UP if target > car.floor else Direction.DOWN
        if car.phase == Phase.MOVING and car.motion != heading:
            return Action.IDLE  # stop at the next floor, then turn round
        return MOVE[heading]

    def _nearest_call(self, building: BuildingView, car: CarView) -> int | None:
        """The nearest floor with a hall call for this car that no other empty car has claimed;
        ties go to the floor ahead of a moving car, then to the lower floor."""
        if building.destination_control:  # each call there is one car's
            claimed = set()
        else:
            claimed = {
                floor
                for other, floor in self.claims.items()
                if other != car.index and building.persons(other) == 0
            }
        best = None
        for floor, _ in building.calls_for(car.index):
            if floor in claimed:
                continue
            behind = (
                car.motion != Direction.NONE
                and (floor - car.floor) * (1 if car.motion == Direction.UP else -1) < 0
            )
            key = (abs(floor - car.floor), behind, floor)
            if best is None or key < best:
                best = key
        return None if best is None else best[2]

    def _phase2(self, building: BuildingView, car: CarView) -> Action:
        sense = car.direction  # the direction it opened for; riders board only that way
        floor = car.floor
        if car.phase == Phase.MOVING:
            wants_off = floor in car.calls
            pick_up = building.call_for(car.index, floor, sense) and building.has_room(car.index)
            if wants_off or pick_up:
                return OPEN[served(floor, building.floors, sense)]
        return MOVE[sense]
