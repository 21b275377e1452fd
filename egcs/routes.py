"""Where a car goes and when it gets there: the collective route through a set of stops,
and the estimated times along it (seconds), for the group dispatchers
(``baselines/group.py``) and destination control's assigners (:mod:`egcs.assign`).

Estimates use the config's kinematics rest to rest between stops and one door cycle per
stop floor (with :data:`MOVERS_PER_STOP` transfers); the simulator itself is exact.
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Callable, Iterable
from typing import NamedTuple

from mypy_extensions import mypyc_attr

from egcs.sim import BuildingView, CarView, Direction, Phase, first_stop

OPPOSITE = {Direction.UP: Direction.DOWN, Direction.DOWN: Direction.UP}
#: Passengers assumed to board or alight at each planned stop, for dwell estimates.
MOVERS_PER_STOP = 1.0


class Stop(NamedTuple):
    """A floor a car has to visit; ``direction`` NONE for a rider's car call."""

    floor: int
    direction: Direction


def _sweep_key(floor: int, heading: Direction) -> Callable[[Stop], tuple[int, int]]:
    """The sort key of the collective route for a car at ``floor`` heading ``heading`` (UP
    or DOWN): first everything ahead it can serve on the way, then the opposite sweep,
    then the rest; within each sweep, floors in the order it passes them (sorting is
    stable: stops on one floor of one sweep keep their order)."""
    up = heading == Direction.UP
    back = OPPOSITE[heading]
    sign = 1 if up else -1

    def key(s: Stop) -> tuple[int, int]:
        if (s.floor >= floor if up else s.floor <= floor) and s.direction != back:
            return 0, sign * s.floor  # ahead, served on the way
        if s.direction != heading:
            return 1, -sign * s.floor  # the opposite sweep
        return 2, sign * s.floor  # behind, going this way: the sweep after

    return key


def origin(car: CarView) -> int:
    """The first floor where ``car`` can still stop (:func:`egcs.sim.first_stop`)."""
    return first_stop(car.floor, car.phase, car.motion, car.deciding)


def heading(car: CarView) -> Direction:
    """The way ``car`` is going: its run's sense while moving, else its indicator."""
    return car.motion if car.phase == Phase.MOVING else car.direction


def committed(car: CarView, extra: Iterable[Stop]) -> list[Stop]:
    """The car's committed stops: its riders' floors, then the hall stops ``extra``."""
    return [Stop(f, Direction.NONE) for f in car.calls] + sorted(extra)


def riders_route(building: BuildingView, car: CarView) -> CarRoute:
    """The car's route through its riders' stops alone (no hall call given it yet)."""
    return CarRoute(building, car, committed(car, ()))


class _Sweep(NamedTuple):
    """A route's stops in visiting order for one sense of its first sweep, with the
    estimates at each stop."""

    key: Callable[[Stop], tuple[int, int]]  # the order: ``_sweep_key``
    stops: list[Stop]
    keys: list[tuple[int, int]]
    seconds: list[float]  # from now until the car could open there
    floors: list[int]  # travelled before getting there


@mypyc_attr(allow_interpreted_subclasses=True)
class CarRoute:
    """A car's collective route through a set of stops that can grow: first everything
    ahead it can serve on the way, then the opposite sweep, then the rest (a car with no
    heading sweeps first towards its stops above, if any); with
    the estimates along it: rest-to-rest runs between stop floors plus a dwell per stop
    floor (door time and :data:`MOVERS_PER_STOP` transfers); a stop on the floor of the
    one before shares its door cycle.

    For any stop, on the route or not, :meth:`arrival_s` and :meth:`floors_to` tell what
    the car would take to serve it were it added, without rebuilding the route: the
    figures are those of the route with it added, bit for bit (the same sums, in the same
    order). A change to the route costs a sort at the next question, a question then a
    binary search.
    """

    def __init__(self, building: BuildingView, car: CarView, stops: Iterable[Stop] = ()) -> None:
        cfg = building.config.car
        #: Seconds a planned stop is estimated to hold the car: one door cycle and
        #: MOVERS_PER_STOP transfers.
        self.dwell_s = cfg.door_time_s + cfg.transfer_time_s * MOVERS_PER_STOP
        self._stop_time = building.kinematics.stop_time
        moving = car.phase == Phase.MOVING
        self._start_s = 0.0 if moving else max(0.0, car.busy_until_s - building.time)
        self._origin, self._heading = origin(car), heading(car)
        self._stops = list(stops)
        self._above = any(s.floor > self._origin for s in self._stops)
        self._sweeps: dict[Direction, _Sweep] = {}  # by sense, built when asked

    def add(self, stop: Stop) -> None:
        """Commit the car to ``stop`` too."""
        self._stops.append(stop)
        self._above = self._above or stop.floor > self._origin
        self._sweeps.clear()

    def times(self) -> list[tuple[Stop, float]]:
        """Every stop in route order with the seconds from now until the car could open
        there, stopping first at every stop before it."""
        sweep = self._sweep(self._sense(None))
        return list(zip(sweep.stops, sweep.seconds, strict=True))

    def arrival_s(self, stop: Stop) -> float:
        """Seconds until the car could open for ``stop``, were it on the route."""
        sweep, p = self._place(stop)
        if p:  # after the stop before it, and its dwell
            t, at, dwell = sweep.seconds[p - 1], sweep.stops[p - 1].floor, self.dwell_s
        else:
            t, at, dwell = self._start_s, self._origin, 0.0
        return t if stop.floor == at else t + (dwell + self._stop_time(abs(stop.floor - at)))

    def floors_to(self, stop: Stop) -> int:
        """Floors the car travels along the route before it serves ``stop``, were it on
        the route."""
        sweep, p = self._place(stop)
        if p:
            return sweep.floors[p - 1] + abs(stop.floor - sweep.stops[p - 1].floor)
        return abs(stop.floor - self._origin)

    def _sense(self, stop: Stop | None) -> Direction:
        """The first sweep's sense with ``stop`` added (None: as the route stands)."""
        if self._heading != Direction.NONE:
            return self._heading
        above = self._above or (stop is not None and stop.floor > self._origin)
        return Direction.UP if above else Direction.DOWN

    def _place(self, stop: Stop) -> tuple[_Sweep, int]:
        """The sweep ``stop`` would join and how many of its stops come before it."""
        sweep = self._sweep(self._sense(stop))
        return sweep, bisect_left(sweep.keys, sweep.key(stop))

    def _sweep(self, sense: Direction) -> _Sweep:
        """The route in order for a first sweep going ``sense``, with its estimates."""
        sweep = self._sweeps.get(sense)
        if sweep is None:
            key = _sweep_key(self._origin, sense)
            ordered = sorted(self._stops, key=key)
            seconds, travelled = [], []
            t, at, dwell, floors = self._start_s, self._origin, 0.0, 0
            for stop in ordered:
                if stop.floor != at:
                    t += dwell + self._stop_time(abs(stop.floor - at))
                    floors += abs(stop.floor - at)
                    at, dwell = stop.floor, 0.0
                seconds.append(t)
                travelled.append(floors)
                dwell = self.dwell_s
            keys = [key(s) for s in ordered]
            sweep = self._sweeps[sense] = _Sweep(key, ordered, keys, seconds, travelled)
        return sweep
