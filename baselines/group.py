"""Classic group control: full collective control and estimated-time-of-arrival dispatch.

Both dispatchers share the same car logic and differ in how hall calls are assigned:

- ``collective``: full collective control. A car serves every car call and every hall
  call ahead of it in its travel direction (while it has room), reverses only when
  nothing is ahead, and parks where it is when idle. Each hall call is also assigned to
  the nearest suitable car, measured in floors along the car's route, so an idle car
  sets off for it.
- ``eta``: each hall call goes to the car whose estimated time of arrival is least,
  counting the stops that car has already committed to (door time, transfer time and the
  config's kinematics). Calls are assigned oldest first, each assignment adding a stop to
  its car's plan, and every assignment is revisited at every decision. A car stops only
  for its own riders and its own hall calls.

Under destination control (``building.hall_calls: destination``) the building has already
assigned every passenger a car: each car serves the calls of its own passengers, with the
same car logic.

A crowded call gets more than one car: while more people wait there than the chosen cars
have room for, the next cheapest car is added too. They see the halls as
``env.hall_sensing`` allows: with ``counts`` how many wait; with ``buttons`` only lit
buttons and their ages, so a call counts as one person unless a car has just left it
with people still waiting (it is registered anew as the car leaves), and then as many as
that car left with.
"""

from __future__ import annotations

from typing import Any, ClassVar

from mypy_extensions import mypyc_attr

from baselines.policy import assign_registering
from egcs.masks import obey
from egcs.routes import OPPOSITE, CarRoute, Stop, riders_route
from egcs.sim import (
    MOVE,
    NOMINAL_PASSENGER_KG,
    OPEN,
    Action,
    BuildingView,
    CarView,
    Direction,
    Phase,
    served,
)


def room(building: BuildingView, car: CarView) -> float:
    """How many more nominal passengers ``car`` can take now."""
    by_weight = (building.capacity_kg - car.load_kg) / NOMINAL_PASSENGER_KG
    return max(0.0, min(by_weight, building.capacity_persons - car.persons))


@mypyc_attr(allow_interpreted_subclasses=True)
class GroupDispatcher:
    """Shared car logic for the group dispatchers; subclasses assign the hall calls."""

    needs_observations: ClassVar[bool] = False  # the building view and the masks are enough

    #: Whether a car also stops for hall calls assigned to other cars on its way.
    serves_any_call_ahead: ClassVar[bool] = False
    #: Whether a car's cost counts the calls given it before in the same round (its
    #: route grows with each), or only its riders' stops.
    plans_calls: ClassVar[bool] = False

    def __init__(self, env: Any = None, seed: int | None = 0) -> None:
        self.env: Any = env.unwrapped if env is not None else None
        self.seed = seed
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self.assigned: dict[Stop, set[int]] = {}

    def act(self, obs: dict, infos: dict) -> dict[str, int]:
        """Every car's action; with observations, kept within their masks (a trainer's
        guide may pass none)."""
        building = self.env.building
        agents = self.env.cars
        if not any(building.deciding(i) for i in range(len(agents))):
            return assign_registering(building, dict.fromkeys(agents, int(Action.IDLE)), obs)
        cars = building.cars()
        if building.destination_control:  # the building assigned every passenger a car
            self.assigned = {}
            for car in cars:
                for call in building.calls_for(car.index):
                    self.assigned.setdefault(Stop(*call), set()).add(car.index)
        else:
            self.assigned = self.assign(building, cars)
        actions = {
            agent: obey(self.steer(building, car), obs.get(agent, {}).get("action_mask"))
            if car.deciding
            else int(Action.IDLE)
            for agent, car in zip(agents, cars, strict=True)
        }
        return assign_registering(building, actions, obs)

    def demand(self, building: BuildingView, call: Stop) -> float:
        """How many people the group believes wait at ``call``."""
        if building.hall_sensing == "counts":
            return building.waiting(call.floor, call.direction)
        left_with = building.left_with(call.floor, call.direction)
        return left_with if left_with >= 0 else 1

    def assign(self, building: BuildingView, cars: list[CarView]) -> dict[Stop, set[int]]:
        """Give each hall call, oldest first, to the cheapest car; while more people wait
        there than the chosen cars have room for, add the next cheapest car too."""
        calls = sorted(
            (Stop(*c) for c in building.hall_calls()),
            key=lambda s: -building.call_age_s(s.floor, s.direction),
        )
        out: dict[Stop, set[int]] = {}
        if not calls:
            return out
        routes = [riders_route(building, car) for car in cars]
        for call in calls:
            ranked = sorted(range(len(cars)), key=lambda i: (self.cost(routes[i], call), i))
            demand = self.demand(building, call)
            chosen = out[call] = set()
            for i in ranked:
                chosen.add(i)
                if self.plans_calls:
                    routes[i].add(call)
                demand -= room(building, cars[i])
                if demand <= 0:
                    break
        return out

    def cost(self, route: CarRoute, call: Stop) -> float:
        """How expensive it is for the car on ``route`` to serve ``call``."""
        raise NotImplementedError

    def own_calls(self, index: int) -> set[Stop]:
        return {stop for stop, cars in self.assigned.items() if index in cars}

    def _serves(self, building: BuildingView, car: CarView, mine: set[Stop], d: Direction) -> bool:
        """Whether ``car`` should open at its floor to serve hall calls going ``d``: its
        own call, or (collective) any call, and only while it has room."""
        if car.persons and not building.has_room(car.index):
            return False  # a full car does not stop for a call it cannot take
        if Stop(car.floor, d) in mine:
            return True
        return self.serves_any_call_ahead and building.call_for(car.index, car.floor, d)

    def steer(self, building: BuildingView, car: CarView) -> Action:
        """The car logic: serve what is ahead, reverse when nothing is, park when idle."""
        mine = self.own_calls(car.index)
        floors = set(car.calls) | {s.floor for s in mine}
        here = car.floor

        def ahead(d: Direction) -> bool:
            return (
                any(f > here for f in floors)
                if d == Direction.UP
                else any(f < here for f in floors)
            )

        def open_for(d: Direction) -> Action:
            return OPEN[served(here, building.floors, d)]

        if car.phase == Phase.MOVING:
            sense = car.motion
            if here in car.calls or self._serves(building, car, mine, sense):
                return open_for(sense)
            if ahead(sense):
                return MOVE[sense]
            if self._serves(building, car, mine, OPPOSITE[sense]):
                return open_for(OPPOSITE[sense])  # turn round here
            return Action.IDLE

        sense, empty = car.direction, not car.persons
        # An empty car at rest takes a call at its own floor before setting off: any, if
        # it had no direction, else one its way (the other waits for the sweep back).
        for d in (sense,) if sense else (Direction.UP, Direction.DOWN):
            if empty and Stop(here, d) in mine:
                return open_for(d)
        if sense == Direction.NONE:
            if not floors:
                return Action.IDLE
            nearest = min(floors, key=lambda f: (abs(f - here), f))
            sense = Direction.UP if nearest > here else Direction.DOWN
        back = OPPOSITE[sense]
        if ahead(sense):
            return MOVE[sense]
        if empty and Stop(here, back) in mine:
            return open_for(back)  # nothing left its way: turn round here
        if ahead(back):
            return MOVE[back]
        return Action.IDLE


@mypyc_attr(allow_interpreted_subclasses=True)
class CollectivePolicy(GroupDispatcher):
    """Full collective control with nearest-car assignment of hall calls."""

    serves_any_call_ahead: ClassVar[bool] = True

    def cost(self, route: CarRoute, call: Stop) -> float:
        """Floors the car travels before serving the call along its collective route."""
        return route.floors_to(call)


@mypyc_attr(allow_interpreted_subclasses=True)
class EtaPolicy(GroupDispatcher):
    """Estimated-time-of-arrival group control (assignments revisited at every decision)."""

    plans_calls: ClassVar[bool] = True

    def cost(self, route: CarRoute, call: Stop) -> float:
        """Seconds until the car could open for the call, stopping first at every stop on
        its route (its riders' and the calls already given it)."""
        return route.arrival_s(call)
