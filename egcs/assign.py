"""Destination control's assigners (DESIGN.md §9): the car a registering passenger is
given, at once and for good. Each is called as ``assigner(building, origin, destination)``
with the simulator's :class:`~egcs.sim.BuildingView` and the passenger's floors, and
returns a car index; ties go to the lower index. No PettingZoo here.

Both skip a car whose passengers already waiting at the same call fill it (a car load:
its person capacity, or its weight capacity in nominal passengers), unless every car's do,
as destination systems cap what they give one car per trip.

- ``nearest``: the car with the fewest floors to travel, along its collective route
  through the stops it has committed to, before it reaches the passenger's floor.
- ``etd`` (estimated time to destination, the usual destination-control benchmark): the
  car that minimises the passenger's estimated time to destination plus the delay the
  new stops add to everyone already in or assigned to that car (Smith & Peters' ETD),
  with the estimates of :mod:`egcs.routes`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

from egcs.routes import CarRoute, Stop, committed
from egcs.sim import NOMINAL_PASSENGER_KG, BuildingView, CarView, Direction, heading_to

Assigner = Callable[[BuildingView, int, int], int]
#: The agent that assigns passengers under ``env.assigner: agent`` (DESIGN.md §9).
DISPATCHER = "dispatcher"


def car_agents(by_agent: dict[str, Any]) -> dict[str, Any]:
    """``by_agent`` (observations, masks) without the ``dispatcher``'s entry: what a
    policy that plays only the cars is shown."""
    return {agent: value for agent, value in by_agent.items() if agent != DISPATCHER}


def _call(origin: int, destination: int) -> tuple[Stop, Stop]:
    """A passenger's pickup and drop-off as stops in their direction."""
    sense = heading_to(origin, destination)
    return Stop(origin, sense), Stop(destination, sense)


Assigned = list[tuple[int, int]]


def _open_cars(building: BuildingView, pickup: Stop, assigned: list[Assigned]) -> list[int]:
    """The cars whose passengers waiting at ``pickup`` (``assigned[i]``: car ``i``'s
    waiting passengers' floors) do not fill them yet (all cars if every one is full)."""
    load = min(building.capacity_persons, building.capacity_kg / NOMINAL_PASSENGER_KG)
    cars = [
        i
        for i, theirs in enumerate(assigned)
        if sum(_call(o, d)[0] == pickup for o, d in theirs) < load
    ]
    return cars or list(range(building.n_cars))


def _pickups(building: BuildingView, index: int) -> set[Stop]:
    return {Stop(*c) for c in building.calls_for(index)}


def nearest(building: BuildingView, origin: int, destination: int) -> int:
    """The car fewest floors away along its route."""
    pickup, _ = _call(origin, destination)

    def floors(car: CarView) -> int:
        route = CarRoute(building, car, committed(car, _pickups(building, car.index)))
        return route.floors_to(pickup)

    assigned = [building.assigned(i) for i in range(building.n_cars)]
    return min(_open_cars(building, pickup, assigned), key=lambda i: (floors(building.car(i)), i))


def etd_cost(
    building: BuildingView, car: CarView, pickup: Stop, drop: Stop, assigned: Assigned
) -> float:
    """Seconds: the new passenger's estimated time to destination in ``car`` plus the
    delay its two stops add to the drop-offs of the car's riders and of its waiting
    passengers ``assigned`` (their origin and destination floors), each delayed drop-off
    counted once per passenger bound there."""
    bound = Counter(
        {Stop(f, Direction.NONE): n for f, n in enumerate(building.riders_bound(car.index)) if n}
    )
    stops: set[Stop] = set()
    for origin, destination in assigned:
        their_pickup, their_drop = _call(origin, destination)
        stops.add(their_pickup)
        bound[their_drop] += 1
    stops |= {s for s in bound if s.direction != Direction.NONE}
    route = CarRoute(building, car, committed(car, stops))
    before = dict(route.times())
    for stop in (pickup, drop):
        if stop not in stops:
            route.add(stop)
    after = route.times()
    at = dict(after)
    order = [stop for stop, _ in after]
    if order.index(drop) > order.index(pickup):
        own = at[drop]
    else:  # the route passes the drop-off floor first: ride there straight after pickup
        ride_s = building.kinematics.stop_time(abs(drop.floor - pickup.floor))
        own = at[pickup] + route.dwell_s + ride_s
    delay = sum(n * (at[s] - before[s]) for s, n in bound.items())
    return own + delay


def etd_estimates(
    building: BuildingView, origin: int, destination: int
) -> tuple[list[float], list[int]]:
    """Each car's :func:`etd_cost` (seconds) for the passenger ``origin`` → ``destination``,
    and the cars that may take them (those a load at the call does not fill yet)."""
    pickup, drop = _call(origin, destination)
    assigned = [building.assigned(i) for i in range(building.n_cars)]
    costs = [
        etd_cost(building, building.car(i), pickup, drop, assigned[i])
        for i in range(building.n_cars)
    ]
    return costs, _open_cars(building, pickup, assigned)


def etd(building: BuildingView, origin: int, destination: int) -> int:
    """The car with the least :func:`etd_cost`."""
    costs, cars = etd_estimates(building, origin, destination)
    return min(cars, key=lambda i: (costs[i], i))


#: The heuristic assigners by ``env.assigner`` name.
ASSIGNERS: dict[str, Assigner] = {"etd": etd, "nearest": nearest}
