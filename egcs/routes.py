"""Where a car goes and when it gets there: the collective route through a set of stops,
and the estimated times along it (seconds), for the group dispatchers
(``baselines/group.py``) and destination control's assigners (:mod:`egcs.assign`).

Estimates use the config's kinematics rest to rest between stops and one door cycle per
stop floor (with :data:`MOVERS_PER_STOP` transfers); the simulator itself is exact.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from operator import itemgetter
from typing import NamedTuple

from egcs.sim import BuildingView, CarView, Direction, Phase

OPPOSITE = {Direction.UP: Direction.DOWN, Direction.DOWN: Direction.UP}
_FLOOR = itemgetter(0)  # a Stop's floor
#: Passengers assumed to board or alight at each planned stop, for dwell estimates.
MOVERS_PER_STOP = 1.0


class Stop(NamedTuple):
    """A floor a car has to visit; ``direction`` NONE for a rider's car call."""

    floor: int
    direction: Direction


def route(floor: int, heading: Direction, stops: list[Stop]) -> list[Stop]:
    """The order in which a car at ``floor`` heading ``heading`` visits ``stops``: first
    everything ahead it can serve on the way, then the opposite sweep, then the rest."""
    if heading == Direction.NONE:
        heading = Direction.UP if any(s.floor > floor for s in stops) else Direction.DOWN
    up = heading == Direction.UP
    back = OPPOSITE[heading]
    first, second, third = [], [], []  # stops are distinct: each lands in one list
    for s in stops:
        if (s.floor >= floor if up else s.floor <= floor) and s.direction != back:
            first.append(s)
        elif s.direction != heading:
            second.append(s)
        else:
            third.append(s)
    first.sort(key=_FLOOR, reverse=not up)  # stable: ties keep their order in ``stops``
    second.sort(key=_FLOOR, reverse=up)
    third.sort(key=_FLOOR, reverse=not up)
    return first + second + third


def origin(car: CarView) -> int:
    """The first floor where ``car`` can still stop: a moving car that is not at a
    decision point has already committed to pass its latest decision floor."""
    if car.phase == Phase.MOVING and not car.deciding:
        return car.floor + (1 if car.motion == Direction.UP else -1)
    return car.floor


def heading(car: CarView) -> Direction:
    """The way ``car`` is going: its run's sense while moving, else its indicator."""
    return car.motion if car.phase == Phase.MOVING else car.direction


def committed(car: CarView, extra: Iterable[Stop]) -> list[Stop]:
    """The car's committed stops: its riders' floors, then the hall stops ``extra``."""
    return [Stop(f, Direction.NONE) for f in car.calls] + sorted(extra)


def floors_along(car: CarView, stops: list[Stop], target: Stop) -> int:
    """Floors ``car`` travels along its collective route through ``stops`` (which hold
    ``target``) before it serves ``target``."""
    at = origin(car)
    travelled = 0
    for stop in route(at, heading(car), stops):
        travelled += abs(stop.floor - at)
        at = stop.floor
        if stop == target:
            break
    return travelled


def timeline(
    building: BuildingView, car: CarView, stops: list[Stop]
) -> Iterator[tuple[Stop, float]]:
    """Each of ``stops`` in route order with the seconds from now until ``car`` could open
    there, stopping first at every stop before it (rest-to-rest runs plus a dwell per stop
    floor; a stop on the floor of the one before shares its door cycle)."""
    cfg = building.config.car
    dwell_s = cfg.door_time_s + cfg.transfer_time_s * MOVERS_PER_STOP
    t = max(0.0, car.busy_until_s - building.time) if car.phase != Phase.MOVING else 0.0
    at, dwell = origin(car), 0.0
    for stop in route(at, heading(car), stops):
        if stop.floor != at:
            t += dwell + building.kinematics.stop_time(abs(stop.floor - at))
            at, dwell = stop.floor, 0.0
        yield stop, t
        dwell = dwell_s
