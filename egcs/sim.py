"""The event-driven building simulator (DESIGN.md §2). No PettingZoo here.

Time advances from one event of a time-ordered queue to the next: passenger arrivals,
cars reaching a decision point, coming to rest, ending a door cycle or waking from idle,
and passengers giving up. Between events nothing changes but the clock, so the
person-seconds spent waiting and riding are integrated exactly, event to event.

Protocol: after :meth:`Simulator.advance` returns, :attr:`Simulator.deciding` lists the
cars at a decision point; give each an action with :meth:`Simulator.act`, then call
:meth:`Simulator.advance` again. Floors are 1..F; times are seconds of the day.

The clock always moves (DESIGN.md §2): every stop, run and idle wait lasts a positive
time, so a step that covers no time (a constant-kinematics car told to stop where it is)
is followed by one that does.
"""

from __future__ import annotations

import heapq
import math
import operator
from copy import copy as shallow_copy
from enum import IntEnum
from typing import Any, SupportsIndex

from mypy_extensions import mypyc_attr

from egcs.config import Config
from egcs.energy import J_PER_KWH, EnergyModel
from egcs.kinematics import make_kinematics
from egcs.traffic import Passengers


class Action(IntEnum):
    """The paper's five actions (see DESIGN.md §2 for their meaning per car state)."""

    IDLE = 0
    OPEN_UP = 1
    OPEN_DOWN = 2
    UP = 3
    DOWN = 4


class Direction(IntEnum):
    """A car's direction indicator, motion sense or a hall call's direction."""

    NONE = 0
    UP = 1
    DOWN = 2


class Phase(IntEnum):
    """What a car is doing. Only a ``STOPPED`` or ``MOVING`` car can be at a decision point."""

    STOPPED = 0  # at rest at ``floor``, doors closed
    MOVING = 1  # on a run; ``floor`` is the floor of its latest decision point (or start)
    BRAKING = 2  # committed to stop at ``floor``
    DOORS = 3  # door cycle at ``floor``


class Status(IntEnum):
    """Where a passenger is. Every passenger is always exactly one of these."""

    NOT_ARRIVED = 0
    WAITING = 1
    RIDING = 2
    DELIVERED = 3
    ABANDONED = 4


# The members as module globals for the hot paths: in CPython 3.11 looking a member up on
# its Enum class is several times slower than reading a global (the Enum metaclass
# defeats the attribute cache), and the event loop compares phases and directions at
# every turn.
_IDLE, _OPEN_UP, _OPEN_DOWN, _GO_UP, _GO_DOWN = Action
_NONE, _UP, _DOWN = Direction
_STOPPED, _MOVING, _BRAKING, _DOORS = Phase
_NOT_ARRIVED, _WAITING, _RIDING, _DELIVERED, _ABANDONED = Status

#: The action that opens serving a direction, and the one that moves in it.
OPEN = {_UP: _OPEN_UP, _DOWN: _OPEN_DOWN}
MOVE = {_UP: _GO_UP, _DOWN: _GO_DOWN}


def heading_to(origin: int, destination: int) -> Direction:
    """The direction of a trip from floor ``origin`` to floor ``destination``."""
    return _UP if destination > origin else _DOWN


def served(floor: int, floors: int, sense: Direction) -> Direction:
    """The direction a stop at ``floor`` serves for a car going ``sense``: a stop at the top
    floor serves down, at the bottom up (DESIGN.md §2); elsewhere ``sense`` (up if none)."""
    if floor == floors:
        return _DOWN
    if floor == 1:
        return _UP
    return sense if sense != _NONE else _UP


_CAR, _PATIENCE = 1, 2  # kinds of heap events
#: The floor step of a run going each Direction (NONE, UP, DOWN).
SIGN = (0, 1, -1)

#: ISO 8100-1's design mass of one passenger (kg): what a dispatcher assumes of someone
#: it cannot weigh.
NOMINAL_PASSENGER_KG = 75.0


def first_stop(floor: int, phase: int, motion: int, deciding: bool) -> int:
    """The first floor where a car (at ``floor``, in ``phase``, running ``motion``) can
    still stop: a moving car that is not at a decision point has already committed to
    pass its latest decision floor."""
    if phase == Phase.MOVING and not deciding:
        return floor + SIGN[motion]
    return floor


#: A car's attributes: its ``__slots__``, and what it pickles.
CAR_ATTRIBUTES = (
    "index",
    "floor",
    "phase",
    "motion",
    "direction",
    "last_run",
    "deciding",
    "asleep",
    "riders",
    "calls",
    "load_kg",
    "run_start_s",
    "run_from",
    "run_floors",
    "open_on_arrival",
    "busy_until_s",
    "token",
    "energy_j",
    "doors_since_s",
    "pickups",
)


@mypyc_attr(allow_interpreted_subclasses=True)
class Car:
    """One car: position, motion, doors, indicator, riders, car-call buttons, load, and (in
    destination mode) the passengers assigned to it who still wait."""

    __slots__ = CAR_ATTRIBUTES

    def __init__(self, index: int, floor: int, floors: int) -> None:
        self.index = index
        self.floor = floor
        self.phase = _STOPPED
        self.motion = _NONE  # sense of the current run
        self.direction = _NONE  # the indicator shown to passengers
        self.last_run = _NONE  # sense of the previous run (for turn time)
        self.deciding = True
        self.asleep = False  # chose IDLE while stopped: waits to be woken
        self.riders: list[int] = []
        self.calls = [0] * (floors + 1)  # riders bound for each floor (index 1..F)
        self.load_kg = 0.0
        self.run_start_s = 0.0  # when the current run left rest (after any turn time)
        self.run_from = floor
        self.run_floors = 0  # floors from run_from to ``floor``
        self.open_on_arrival = _NONE  # braking to open serving this direction
        self.busy_until_s = 0.0  # end of the current door cycle or braking
        self.token = 0  # bumps invalidate this car's pending event
        self.energy_j = 0.0  # finished runs and door cycles (standby is by the clock)
        self.doors_since_s = 0.0  # when the current door cycle began
        #: destination control: pickups[direction][floor] = passengers assigned to this car
        #: waiting there (index 1..F)
        self.pickups: list[list[int]] = [[], [0] * (floors + 1), [0] * (floors + 1)]

    def __getstate__(self) -> dict[str, object]:
        """Pickled as a dict of its slots, as the compiled build pickles it, so that a
        saved simulator loads in either build."""
        return {name: getattr(self, name) for name in CAR_ATTRIBUTES}

    def __setstate__(self, state: dict[str, object]) -> None:
        for name, value in state.items():
            setattr(self, name, value)

    def copy(self) -> Car:
        """The car as it is now, sharing nothing that changes."""
        twin = shallow_copy(self)
        twin.riders = self.riders[:]
        twin.calls = self.calls[:]
        twin.pickups = [row[:] for row in self.pickups]
        return twin


@mypyc_attr(allow_interpreted_subclasses=True)
class Simulator:
    """A building of identical cars serving one passenger stream.

    Args:
        config: the validated building, car, traffic and env settings.
        passengers: the stream to serve, checked against the building (floors, weights)
            and the clock (no arrival before ``start_s``).
        start_s: the clock at the start (default ``traffic.start_s``).
        stop_when_done: :meth:`advance` stops for good once every passenger has been
            delivered or has abandoned (an episode that terminates). ``False`` keeps the
            building running until the clock reaches ``until`` (a window of the day,
            which ends by truncation).
        trace: keep a log of ``(time_s, car, floor, what, who)`` for plots, replays and
            debugging: ``what`` is ``depart`` (told to leave rest; ``who`` is the
            :class:`Direction`), ``pass`` (a decision point), ``stop`` (at rest),
            ``open`` (a door cycle begins; ``who`` is the direction it serves), ``close``
            (it ends), ``alight`` or ``board`` (``who`` is the passenger); ``who`` is 0
            otherwise. Beside it, :attr:`run_loads_kg` holds each departing car's load.
    """

    def __init__(
        self,
        config: Config,
        passengers: Passengers,
        *,
        start_s: float | None = None,
        stop_when_done: bool = True,
        trace: bool = False,
    ) -> None:
        b, c = config.building, config.car
        self.config = config
        self.floors = b.floors
        self.kinematics = make_kinematics(config)
        self.energy = EnergyModel(config, self.kinematics)
        #: ``(time_s, car, joules)`` of every finished run and door cycle, as it ends
        self.energy_log: list[tuple[float, int, float]] = []
        self._discount_energy = config.env.energy_weight_s_per_kwh > 0
        self.door_time_s = c.door_time_s
        self.transfer_time_s = c.transfer_time_s
        self.turn_time_s = c.turn_time_s
        self.capacity_kg = c.capacity_kg
        self.capacity_persons = c.capacity_persons if c.capacity_persons is not None else 1 << 30
        self.idle_max_s = config.env.idle_max_s
        # idle cars wake at every arrival, or (hall_sensing: buttons) at those they can see
        self._wake_on_every_arrival = config.env.hall_sensing == "counts"
        self.patience_s = config.traffic.patience_s
        #: destination control (DESIGN.md §9): each arrival is assigned a car at once, by
        #: the config's heuristic, or (``assigner: agent``) by :meth:`assign`
        self.destination_control = config.destination_control
        self._assigner = None
        if self.destination_control and not config.dispatcher_agent:
            from egcs.assign import ASSIGNERS  # lazy: the assigners read this module

            self._assigner = ASSIGNERS[config.env.assigner]
        #: ``assigner: agent``: the passenger who has just registered and awaits a car
        self.registering: int | None = None
        self._wake_when_time_moves = False
        self.time = float(config.traffic.start_s if start_s is None else start_s)
        self.start_s = self.time
        passengers.check(config, start_s=self.time)
        self.cars = [Car(i, f, self.floors) for i, f in enumerate(config.start_floors)]
        self.trace: list[tuple[float, int, int, str, int]] | None = [] if trace else None
        #: with ``trace``: the load (kg) of each run, in the order of its ``depart`` entries
        self.run_loads_kg: list[float] | None = [] if trace else None

        self.passengers = passengers
        self.arrival_s: list[float] = []
        self.origin: list[int] = []
        self.destination: list[int] = []
        self.weight_kg: list[float] = []
        self.status: list[int] = []
        self.car_of: list[int] = []
        self.board_s: list[float] = []
        self.alight_s: list[float] = []
        self.n_passengers = 0
        n = len(self._admit(passengers))
        # advance stops for good once this many have finished (n + 1: never)
        self._stop_after = n if stop_when_done else n + 1
        # queues[direction][floor]: waiting passengers in arrival order
        self.queues: list[list[list[int]]] = [
            [],
            [[] for _ in range(self.floors + 1)],
            [[] for _ in range(self.floors + 1)],
        ]
        #: call_s[direction][floor]: when that hall button was last registered: at the
        #: first arrival to an empty queue, and anew when a car leaves people waiting
        self.call_s: list[list[float]] = [
            [],
            [math.nan] * (self.floors + 1),
            [math.nan] * (self.floors + 1),
        ]
        #: left_with[direction][floor]: while that call is lit anew because a car left
        #: people waiting there, the riders that car left with; -1 otherwise
        self.left_with: list[list[int]] = [[], [-1] * (self.floors + 1), [-1] * (self.floors + 1)]
        self.n_waiting = 0
        self.n_riding = 0
        self.n_finished = 0  # delivered or abandoned
        self._waiting_arrival_sum = 0.0  # Σ arrival_s over waiting passengers
        #: ∫ (waiting + riding) dt, ∫ waiting dt, and Σ (w_end² - w_start²) so far
        self.system_person_s = 0.0
        self.waiting_person_s = 0.0
        self.squared_wait_s2 = 0.0
        #: after :meth:`discount_from`: the same three costs since then, each instant τ
        #: weighted by γ^(τ - then), integrated in closed form event to event
        self.discounted_system_person_s = 0.0
        self.discounted_waiting_person_s = 0.0
        self.discounted_squared_wait_s2 = 0.0
        self.discounted_energy_j = 0.0  # only with env.energy_weight_s_per_kwh > 0
        self._beta = 0.0  # -ln γ per second once discounting is asked for (0: not asked)
        self._discount_start = 0.0
        self.events = 0
        self.decisions = 0
        self.n_deciding = len(self.cars)  # every car starts at rest: a decision point
        self.n_asleep = 0

        # Arrivals are known in advance: a list in time order (ties by passenger index)
        # beside the heap of car and patience events, an arrival first at equal times.
        self._arrivals = sorted(range(n), key=self.arrival_s.__getitem__)
        self._arrivals.append(-1)  # sentinel
        self._next_arrival = 0
        self._queue: list[tuple[float, int, int, int, int]] = []
        self._seq = 0
        self._view = BuildingView(self)  # what assigners read

    def copy(self, arrivals: bool = True, future: Passengers | None = None) -> Simulator:
        """The building as it is now, to plan with: the copy runs on (:meth:`act`,
        :meth:`assign`, :meth:`advance`) and leaves this one as it was, the same day to
        come included, or with ``arrivals`` False no one arriving who has not arrived
        yet (what a planner without foresight knows; the copy is then never done, and
        runs to the ``until`` it is given). With ``future`` (and ``arrivals`` False, else
        a ValueError), those of that stream who arrive after now come instead, numbered
        after this day's: a day to come imagined from the traffic's statistics (another
        draw of its profile), not known. What a day never changes is shared (the settings, the
        models and the stream); a deep copy gives the same, only slower."""
        if future is not None and arrivals:
            raise ValueError(
                "copy: a future replaces the day's own arrivals, so arrivals must be False "
                "(got arrivals=True)"
            )
        twin = shallow_copy(self)
        if not arrivals:
            twin._arrivals, twin._next_arrival = [-1], 0  # -1: the end
        twin.cars = [car.copy() for car in self.cars]
        twin.energy_log = self.energy_log[:]
        twin.trace = None if self.trace is None else self.trace[:]
        twin.run_loads_kg = None if self.run_loads_kg is None else self.run_loads_kg[:]
        twin.status = self.status[:]
        twin.car_of = self.car_of[:]
        twin.board_s = self.board_s[:]
        twin.alight_s = self.alight_s[:]
        twin.queues = [[queue[:] for queue in row] for row in self.queues]
        twin.call_s = [row[:] for row in self.call_s]
        twin.left_with = [row[:] for row in self.left_with]
        twin._queue = self._queue[:]
        twin._view = BuildingView(twin)
        if future is not None:
            twin._imagine(future.window(math.nextafter(self.time, math.inf), math.inf))
        return twin

    def _admit(self, stream: Passengers) -> range:
        """Number ``stream``'s passengers after those already recorded, not arrived yet,
        and return their indices. The per-passenger records are new lists, so a copy that
        admits more shares none of them with its original."""
        n, k = self.n_passengers, len(stream)
        self.arrival_s = self.arrival_s + stream.time_s.tolist()
        self.origin = self.origin + stream.start_floor.tolist()
        self.destination = self.destination + stream.destination_floor.tolist()
        self.weight_kg = self.weight_kg + stream.weight_kg.tolist()
        self.status = self.status + [_NOT_ARRIVED] * k
        self.car_of = self.car_of + [-1] * k
        self.board_s = self.board_s + [math.nan] * k
        self.alight_s = self.alight_s + [math.nan] * k
        self.n_passengers = n + k
        return range(n, n + k)

    def _imagine(self, future: Passengers) -> None:
        """Let ``future``'s passengers (none before now, in time order as a
        :class:`Passengers` stream is) arrive instead of the day's own to come. The
        metrics of :mod:`egcs.metrics` read the day's own stream and leave them out; a
        planner reads the running costs."""
        imagined = self._admit(future)
        self._stop_after += len(imagined)  # still everyone (or never)
        self._arrivals = [*imagined, -1]

    # --- reading the state ----------------------------------------------------------

    @property
    def deciding(self) -> list[int]:
        """Indices of the cars at a decision point, waiting for :meth:`act`."""
        return [car.index for car in self.cars if car.deciding]

    @property
    def done(self) -> bool:
        """Every passenger of the stream has arrived and been delivered or has abandoned."""
        return self.n_finished == self.n_passengers

    def hall_call(self, floor: int, direction: int) -> bool:
        """Whether the hall button for ``direction`` is lit at ``floor``."""
        return bool(self.queues[direction][floor])

    def waiting_for(self, index: int, floor: int, direction: int) -> int:
        """How many car ``index`` could take at ``floor`` going ``direction``: everyone
        waiting there, or under destination control those assigned to it."""
        if self.destination_control:
            return self.cars[index].pickups[direction][floor]
        return len(self.queues[direction][floor])

    def has_room(self, index: int) -> bool:
        """Whether one more nominal passenger (:data:`NOMINAL_PASSENGER_KG`) fits in car
        ``index``: what a dispatcher, who cannot weigh the hall, can know."""
        car = self.cars[index]
        return (
            len(car.riders) < self.capacity_persons
            and car.load_kg + NOMINAL_PASSENGER_KG <= self.capacity_kg
        )

    def legal(self, index: int) -> tuple[bool, bool, bool, bool, bool]:
        """Which of the five actions car ``index`` may take now (DESIGN.md §2 masks)."""
        car = self.cars[index]
        if not car.deciding:
            return (True, False, False, False, False)
        top, bottom = car.floor == self.floors, car.floor == 1
        if car.phase == _MOVING:
            up = car.motion == _UP and not top
            down = car.motion == _DOWN and not bottom
            return (True, not top, not bottom, up, down)
        return (True, not top, not bottom, not top, not bottom)

    def position(self, index: int) -> float:
        """Car ``index``'s position as a fractional floor (1..F)."""
        car = self.cars[index]
        if car.phase not in (_MOVING, _BRAKING):
            return float(car.floor)
        elapsed = max(0.0, self.time - car.run_start_s)  # still turning round: not moved yet
        covered = self.kinematics.floors_covered(elapsed, car.run_floors)
        return car.run_from + SIGN[car.motion] * covered

    def energy_j(self, index: int) -> float:
        """Joules car ``index`` has drawn since the clock started (net of any energy its
        drive returned): finished runs and door cycles, the run or door cycle under way
        up to now, and standby."""
        car, model = self.cars[index], self.energy
        total = car.energy_j + model.standby_w * (self.time - self.start_s)
        if car.phase == _DOORS:
            total += model.door_w * (self.time - car.doors_since_s)
        elif car.phase in (_MOVING, _BRAKING):
            covered_m = abs(self.position(index) - car.run_from) * model.floor_m
            length_m = car.run_floors * model.floor_m if car.phase == _BRAKING else None
            total += model.run_j(car.load_kg, SIGN[car.motion], covered_m, length_m)
        return total

    def _charge(self, car: Car, joules: float) -> None:
        car.energy_j += joules
        self.energy_log.append((self.time, car.index, joules))

    def energy_kwh_by_car(self) -> list[float]:
        """Each car's :meth:`energy_j`, in kWh."""
        return [self.energy_j(i) / J_PER_KWH for i in range(len(self.cars))]

    def energy_kwh(self) -> float:
        """The whole group's :meth:`energy_j`, in kWh."""
        return sum(self.energy_kwh_by_car())

    # --- taking decisions -----------------------------------------------------------

    def act(self, index: SupportsIndex, action: SupportsIndex) -> None:
        """Apply ``action`` to car ``index`` (integers, Python or NumPy), which must be at a
        decision point and allowed it by :meth:`legal`; anything else raises ``ValueError``."""
        n, i, a = len(self.cars), integer(index), integer(action)
        if not 0 <= i < n:
            raise ValueError(f"act: car must be an index in 0..{n - 1} (got {index!r})")
        car = self.cars[i]
        if not 0 <= a < len(Action):
            raise ValueError(f"act: action must be an integer in 0..4 (got {action!r})")
        if not car.deciding:
            raise ValueError(f"act: car {i} is not at a decision point (got {action!r})")
        if not self.legal(i)[a]:
            name = Action(a).name
            raise ValueError(f"act: {name} is not allowed for car {i} now (got {action!r})")
        self.apply(i, a)

    def apply(self, index: int, action: int) -> None:
        """:meth:`act` without its checks, for a caller that has made them (the env checks
        every action against the car's mask, a subset of :meth:`legal`)."""
        car = self.cars[index]
        car.deciding = False
        self.n_deciding -= 1
        self.decisions += 1
        if car.phase == _MOVING:
            self._act_moving(car, action)
        else:
            self._act_stopped(car, action)

    def _act_stopped(self, car: Car, action: int) -> None:
        if action == _IDLE:
            self._sleep(car)
        elif action == _OPEN_UP:
            self._open(car, _UP)
        elif action == _OPEN_DOWN:
            self._open(car, _DOWN)
        else:
            sense = _UP if action == _GO_UP else _DOWN
            turn = self.turn_time_s if car.last_run not in (_NONE, sense) else 0.0
            car.phase = _MOVING
            car.motion = car.direction = sense
            car.run_start_s = self.time + turn
            car.run_from = car.floor
            car.run_floors = 0
            self._log(car, "depart", sense)
            if self.run_loads_kg is not None:
                self.run_loads_kg.append(car.load_kg)
            self._continue(car)

    def _act_moving(self, car: Car, action: int) -> None:
        if action in (_GO_UP, _GO_DOWN):
            self._continue(car)
            return
        if action == _OPEN_UP:
            car.open_on_arrival = _UP
        elif action == _OPEN_DOWN:
            car.open_on_arrival = _DOWN
        else:
            car.open_on_arrival = _NONE
        rest_at = car.run_start_s + self.kinematics.stop_time(car.run_floors)
        if rest_at <= self.time:  # constant kinematics: stopping here costs nothing
            self._come_to_rest(car)
        else:
            car.phase = _BRAKING
            car.busy_until_s = rest_at
            self._schedule(car, rest_at)

    def _continue(self, car: Car) -> None:
        """Head for the next floor of the run: its decision point is the next event."""
        car.run_floors += 1
        self._schedule(car, car.run_start_s + self.kinematics.decision_time(car.run_floors))

    def _sleep(self, car: Car) -> None:
        car.asleep = True
        self.n_asleep += 1
        if not car.riders:
            car.direction = _NONE
        self._schedule(car, self.time + self.idle_max_s)

    def _come_to_rest(self, car: Car) -> None:
        """Arrive at rest at ``floor``: open as committed, else a decision point (1)."""
        run_m = car.run_floors * self.energy.floor_m
        self._charge(car, self.energy.run_j(car.load_kg, SIGN[car.motion], run_m, run_m))
        car.phase = _STOPPED
        car.last_run = car.motion
        car.motion = _NONE
        self._log(car, "stop", 0)
        if car.open_on_arrival != _NONE:
            self._open(car, car.open_on_arrival)
            car.open_on_arrival = _NONE
        else:
            self._decide(car)

    def _open(self, car: Car, served: Direction) -> None:
        """Start a door cycle: riders for this floor alight, then waiting passengers going
        the ``served`` way board in arrival order while both capacities hold."""
        t, floor = self.time, car.floor
        car.phase = _DOORS
        car.doors_since_s = t
        car.direction = served
        self._log(car, "open", served)
        moved = 0
        if car.calls[floor]:
            staying = []
            for pid in car.riders:
                if self.destination[pid] == floor:
                    self.status[pid] = _DELIVERED
                    self.alight_s[pid] = t
                    car.load_kg -= self.weight_kg[pid]
                    moved += 1
                    self._log(car, "alight", pid)
                else:
                    staying.append(pid)
            car.riders = staying
            car.calls[floor] = 0
            self.n_riding -= moved
            self.n_finished += moved
            if not staying:
                car.load_kg = 0.0  # no float residue on an empty car
        queue = self.queues[served][floor]
        boarded = 0
        if not self.destination_control:
            while boarded < len(queue) and self._fits(car, queue[boarded]):
                self._board(car, queue[boarded])
                boarded += 1
            if boarded:
                del queue[:boarded]
        elif car.pickups[served][floor]:
            boarded = self._board_assigned(car, queue)
            car.pickups[served][floor] -= boarded
        car.busy_until_s = t + self.door_time_s + self.transfer_time_s * (moved + boarded)
        self._schedule(car, car.busy_until_s)

    def _board_assigned(self, car: Car, queue: list[int]) -> int:
        """Destination control: those in ``queue`` assigned to ``car`` board in arrival
        order while it has room; return how many did."""
        staying, boarded, full = [], 0, False
        for pid in queue:
            if not full and self.car_of[pid] == car.index:
                if self._fits(car, pid):
                    self._board(car, pid)
                    boarded += 1
                    continue
                full = True  # nobody assigned behind them jumps the queue
            staying.append(pid)
        queue[:] = staying
        return boarded

    def _fits(self, car: Car, pid: int) -> bool:
        return (
            len(car.riders) < self.capacity_persons
            and car.load_kg + self.weight_kg[pid] <= self.capacity_kg
        )

    def _board(self, car: Car, pid: int) -> None:
        self.status[pid] = _RIDING
        self.board_s[pid] = self.time
        self.car_of[pid] = car.index
        car.riders.append(pid)
        car.load_kg += self.weight_kg[pid]
        car.calls[self.destination[pid]] += 1
        self.n_waiting -= 1
        self.n_riding += 1
        self._waiting_arrival_sum -= self.arrival_s[pid]
        self._log(car, "board", pid)

    def discount_from(self, gamma_per_s: float) -> None:
        """Restart the discounted costs at the current instant, discounting by
        ``gamma_per_s`` (0 < γ < 1) per second: what a semi-Markov learner's reward for
        the time from now on is, exactly."""
        if not 0.0 < gamma_per_s < 1.0:
            raise ValueError(f"discount_from: gamma must be in (0, 1) (got {gamma_per_s!r})")
        self._beta = -math.log(gamma_per_s)
        self._discount_start = self.time
        self.discounted_system_person_s = 0.0
        self.discounted_waiting_person_s = 0.0
        self.discounted_squared_wait_s2 = 0.0
        self.discounted_energy_j = 0.0

    # --- the event loop -------------------------------------------------------------

    def advance(self, until: float) -> float:
        """Run events until a car is at a decision point, the clock reaches ``until``, or
        (with ``stop_when_done``) everyone is done. Returns the simulated seconds that
        passed."""
        if self.registering is not None:
            raise ValueError(
                f"advance: assign passenger {self.registering} to a car first (got until={until})"
            )
        start = self.time
        queue, arrivals, arrival_s = self._queue, self._arrivals, self.arrival_s
        while self.n_finished < self._stop_after:
            pid = arrivals[self._next_arrival]
            t_arrival = arrival_s[pid] if pid >= 0 else math.inf
            if queue and queue[0][0] < t_arrival:
                t = queue[0][0]
            elif pid >= 0:
                t = t_arrival
            else:
                break  # nothing left to happen
            if self._wake_when_time_moves and t > self.time:
                self._wake_when_time_moves = False
                self._wake_idle()
            if t > until or (t > self.time and self.n_deciding):
                break
            if t == t_arrival:
                self._next_arrival += 1
                self._clock(t)
                registering = self._arrive(pid)
                self.events += 1
                if registering:
                    return self.time - start  # the dispatcher decides now
                continue
            _, _, kind, a, token = heapq.heappop(queue)
            if kind == _CAR:
                car = self.cars[a]
                if token != car.token:
                    continue  # superseded
                self._clock(t)
                self._car_event(car)
            else:
                if self.status[a] != _WAITING:
                    continue
                self._clock(t)
                self._abandon(a)
            self.events += 1
        if self._wake_when_time_moves:
            self._wake_when_time_moves = False
            self._wake_idle()
        if self.n_finished < self._stop_after and not self.n_deciding:
            self._clock(until)  # nothing more happens before ``until``
        return self.time - start

    def _clock(self, t: float) -> None:
        """Move the clock to ``t``, integrating the person-seconds of the interval."""
        dt = t - self.time
        if dt > 0:
            w = self.n_waiting
            self.waiting_person_s += w * dt
            self.system_person_s += (w + self.n_riding) * dt
            if w:
                self.squared_wait_s2 += dt * (w * (t + self.time) - 2.0 * self._waiting_arrival_sum)
            if self._beta:
                self._discount(t, w)
            self.time = t

    def _discount(self, t: float, w: int) -> None:
        """Add the discounted costs of [time, t]: with x the seconds since the discount
        started, a constant rate n gives n ∫ e^(-βx) dx, and the squared waits' rate
        2(w·τ - Σ arrivals) is linear in x."""
        s = self._discount_start
        d, x = self._integrals(self.time - s, t - s)
        self.discounted_waiting_person_s += w * d
        self.discounted_system_person_s += (w + self.n_riding) * d
        if w:
            rate0 = w * s - self._waiting_arrival_sum  # half the rate at x = 0
            self.discounted_squared_wait_s2 += 2.0 * (rate0 * d + w * x)
        if self._discount_energy:
            self.discounted_energy_j += self._discounted_energy_j(t, d)

    def _integrals(self, u: float, v: float) -> tuple[float, float]:
        """∫_u^v e^(-βx) dx and ∫_u^v x e^(-βx) dx."""
        b = self._beta
        eu, ev = math.exp(-b * u), math.exp(-b * v)
        return (eu - ev) / b, ((u + 1.0 / b) * eu - (v + 1.0 / b) * ev) / b

    def _discounted_energy_j(self, t: float, d: float) -> float:
        """The energy of [time, t] discounted since the discount started: standby and
        doors draw constant power (``d`` is ∫ e^(-βx) dx over the interval); a moving
        car draws ``k · speed``, with ``k`` the phase's joules per metre and the speed
        linear in time within each phase."""
        model, s, t0 = self.energy, self._discount_start, self.time
        total = model.standby_w * len(self.cars) * d
        for car in self.cars:
            if car.phase == _DOORS:
                total += model.door_w * d
            elif car.phase in (_MOVING, _BRAKING):
                floors = car.run_floors if car.phase == _BRAKING else None
                for begin, finish, accel, speed in self.kinematics.phases(car.run_start_s, floors):
                    lo, hi = max(begin, t0), min(finish, t)
                    if hi <= lo:
                        continue
                    k = model.per_metre_j(car.load_kg, SIGN[car.motion], accel)
                    d_seg, x_seg = self._integrals(lo - s, hi - s)
                    # the speed is c0 + accel · x in x = τ - s
                    c0 = speed - accel * (begin - s)
                    total += k * (c0 * d_seg + accel * x_seg)
        return total

    def _car_event(self, car: Car) -> None:
        phase = car.phase
        if phase == _MOVING:  # reached the decision point for the next floor
            car.floor = car.run_from + SIGN[car.motion] * car.run_floors
            self._log(car, "pass", 0)
            self._decide(car)
        elif phase == _BRAKING:
            self._come_to_rest(car)
        else:  # a door cycle ended, or an idle car's wait ran out
            if phase == _DOORS:
                self._log(car, "close", 0)
                self._charge(car, self.energy.door_w * (self.time - car.doors_since_s))
                if self.queues[car.direction][car.floor]:  # left waiting: pressed anew
                    self.call_s[car.direction][car.floor] = self.time
                    self.left_with[car.direction][car.floor] = len(car.riders)
            car.phase = _STOPPED
            if car.asleep:
                car.asleep = False
                self.n_asleep -= 1
            self._decide(car)

    def _decide(self, car: Car) -> None:
        """Car reaches a decision point; every idle car wakes with it."""
        car.deciding = True
        car.token += 1
        self.n_deciding += 1
        self._wake_idle()

    def _wake_idle(self) -> None:
        if self.n_asleep:
            for car in self.cars:
                if car.asleep:
                    car.asleep = False
                    car.deciding = True
                    car.token += 1
            self.n_deciding += self.n_asleep
            self.n_asleep = 0

    def _arrive(self, pid: int) -> bool:
        """Passenger ``pid`` arrives; return whether they await the dispatcher agent."""
        self.status[pid] = _WAITING
        self.n_waiting += 1
        self._waiting_arrival_sum += self.arrival_s[pid]
        if not self.destination_control:
            self._register(pid, None)
        elif self._assigner is None:
            self.registering = pid  # advance returns: the dispatcher agent assigns
            return True
        else:
            car = self._assigner(self._view, self.origin[pid], self.destination[pid])
            self._register(pid, car)
        return False

    def assign(self, index: SupportsIndex) -> None:
        """``assigner: agent``: give the passenger who is registering (:attr:`registering`)
        car ``index`` (an integer, Python or NumPy), at once and for good."""
        pid, n, i = self.registering, len(self.cars), integer(index)
        if pid is None:
            raise ValueError(f"assign: no passenger is registering now (got car {index!r})")
        if not 0 <= i < n:
            raise ValueError(f"assign: car must be an index in 0..{n - 1} (got {index!r})")
        self.registering = None
        self._register(pid, i, wake=False)
        # idle cars wake once every registration of this instant is assigned, as they
        # would under a heuristic assigner (a decision step per instant, not per arrival)
        self._wake_when_time_moves = True

    def _register(self, pid: int, assigned: int | None, wake: bool = True) -> None:
        """Passenger ``pid`` joins the hall (for car ``assigned`` under destination control):
        they board at once a car whose doors are open here for their direction with room
        and nobody it takes waiting ahead of them; else they wait, lighting the call. Idle
        cars wake (if ``wake``) unless nothing the group sees has changed."""
        floor = self.origin[pid]
        sense = heading_to(floor, self.destination[pid])
        queue = self.queues[sense][floor]
        if assigned is not None:
            self.car_of[pid] = assigned
        for car in self.cars if assigned is None else (self.cars[assigned],):
            ahead = car.pickups[sense][floor] if assigned is not None else queue
            if (
                car.phase == _DOORS
                and car.floor == floor
                and car.direction == sense
                and self._fits(car, pid)
                and not ahead
            ):
                self._board(car, pid)
                if self.transfer_time_s:
                    car.busy_until_s += self.transfer_time_s
                    self._schedule(car, car.busy_until_s)
                break
        else:
            seen = self._wake_on_every_arrival or not queue  # counted, or a button lights
            if not queue:
                self.call_s[sense][floor] = self.time
                self.left_with[sense][floor] = -1
            queue.append(pid)
            if assigned is not None:
                self.cars[assigned].pickups[sense][floor] += 1
            if self.patience_s is not None:
                self._push(self.time + self.patience_s, _PATIENCE, pid, 0)
            if not seen:
                return  # joins a lit call: under buttons nothing the group sees changes
        if wake:
            self._wake_idle()

    def _abandon(self, pid: int) -> None:
        floor = self.origin[pid]
        sense = heading_to(floor, self.destination[pid])
        self.queues[sense][floor].remove(pid)
        if self.car_of[pid] >= 0:  # destination control: no longer the car's to pick up
            self.cars[self.car_of[pid]].pickups[sense][floor] -= 1
        self.status[pid] = _ABANDONED
        self.n_waiting -= 1
        self.n_finished += 1
        self._waiting_arrival_sum -= self.arrival_s[pid]

    def _schedule(self, car: Car, t: float) -> None:
        """Make ``t`` car's one pending event, superseding any earlier one. Every car event
        lies ahead; a duration below the clock's resolution still moves it one tick."""
        if t <= self.time:
            t = math.nextafter(self.time, math.inf)
        car.token += 1
        self._push(t, _CAR, car.index, car.token)

    def _push(self, t: float, kind: int, a: int, token: int) -> None:
        self._seq += 1
        heapq.heappush(self._queue, (t, self._seq, kind, a, token))

    def _log(self, car: Car, what: str, who: int) -> None:
        if self.trace is not None:
            self.trace.append((self.time, car.index, car.floor, what, who))


def call_age_s(sim: Simulator, floor: int, direction: int) -> float:
    """How long a hall call has waited, as ``env.hall_sensing`` lets the group know it: the
    oldest waiter's wait (``counts``) or the time since registration (``buttons``)."""
    queue = sim.queues[direction][floor]
    if not queue:
        return 0.0
    if sim.config.env.hall_sensing == "counts":
        return sim.time - sim.arrival_s[queue[0]]
    return sim.time - sim.call_s[direction][floor]


def integer(value: Any) -> int:
    """``value`` as an int if it is an integer (a Python or NumPy integer, or a 0-d integer
    array; not a bool), else -1: what ``Discrete(n).contains`` would take."""
    if type(value) is int:  # the common case, first
        return value
    if isinstance(value, bool):
        return -1
    try:
        return operator.index(value)
    except TypeError:
        return -1


@mypyc_attr(allow_interpreted_subclasses=True)
class CarView:
    """A picture of one car at one instant (floors 1..F, kg, seconds): changing it changes
    nothing in the building.

    Attributes:
        index: the car's index (0 for ``car_0``).
        floor: at rest, its floor; moving, the floor of its latest decision point.
        phase, motion, direction: as the car's (DESIGN.md §2).
        deciding: it is at a decision point.
        persons, load_kg: its riders, and their weight.
        calls: the floors its riders are bound for, ascending.
        busy_until_s: when its current door cycle or braking ends.
    """

    def __init__(
        self,
        index: int,
        floor: int,
        phase: Phase,
        motion: Direction,
        direction: Direction,
        deciding: bool,
        persons: int,
        load_kg: float,
        calls: tuple[int, ...],
        busy_until_s: float,
    ) -> None:
        self.index = index
        self.floor = floor
        self.phase = phase
        self.motion = motion
        self.direction = direction
        self.deciding = deciding
        self.persons = persons
        self.load_kg = load_kg
        self.calls = calls
        self.busy_until_s = busy_until_s


@mypyc_attr(allow_interpreted_subclasses=True)
class BuildingView:
    """A read-only view of a running simulator, for heuristic dispatchers.

    What it tells about the halls follows ``env.hall_sensing`` (DESIGN.md §4): with
    ``counts`` how many wait at each call and how long the oldest has waited; with
    ``buttons`` only which buttons are lit, how long since each was registered, and how
    many rode off in the car that last left people waiting at one (:meth:`left_with`).
    """

    def __init__(self, sim: Simulator) -> None:
        self._sim = sim
        self.hall_sensing = sim.config.env.hall_sensing
        self.destination_control = sim.destination_control
        self.floors = sim.floors
        self.n_cars = len(sim.cars)
        self.capacity_kg = sim.capacity_kg
        self.capacity_persons = sim.capacity_persons
        self.config = sim.config
        self.kinematics = sim.kinematics

    @property
    def time(self) -> float:
        return self._sim.time

    def car(self, index: int) -> CarView:
        car = self._sim.cars[index]
        calls = car.calls
        return CarView(
            index,
            car.floor,
            car.phase,
            car.motion,
            car.direction,
            car.deciding,
            len(car.riders),
            car.load_kg,
            tuple([floor for floor in range(len(calls)) if calls[floor]]),
            car.busy_until_s,
        )

    def cars(self) -> list[CarView]:
        return [self.car(i) for i in range(self.n_cars)]

    def deciding(self, index: int) -> bool:
        """Whether car ``index`` is at a decision point (cheaper than :meth:`car`)."""
        return self._sim.cars[index].deciding

    def deciding_cars(self) -> list[int]:
        """The indices of the cars at a decision point, ascending."""
        return self._sim.deciding

    def persons(self, index: int) -> int:
        """How many riders car ``index`` carries (cheaper than :meth:`car`)."""
        return len(self._sim.cars[index].riders)

    def hall_call(self, floor: int, direction: int) -> bool:
        return self._sim.hall_call(floor, direction)

    def hall_calls(self) -> list[tuple[int, Direction]]:
        """Every lit hall button as ``(floor, direction)``: up calls, then down calls."""
        queues = self._sim.queues
        return [(f, d) for d in (_UP, _DOWN) for f, q in enumerate(queues[d]) if q]

    @property
    def registering(self) -> tuple[int, int] | None:
        """``assigner: agent``: the registering passenger's ``(origin, destination)``."""
        pid = self._sim.registering
        return None if pid is None else (self._sim.origin[pid], self._sim.destination[pid])

    def calls_for(self, index: int) -> list[tuple[int, Direction]]:
        """The hall calls car ``index`` may serve, as ``(floor, direction)``: every lit
        button, or under destination control the calls of the passengers assigned to it."""
        if not self.destination_control:
            return self.hall_calls()
        pickups = self._sim.cars[index].pickups
        return [(f, d) for d in (_UP, _DOWN) for f, n in enumerate(pickups[d]) if n]

    def call_for(self, index: int, floor: int, direction: int) -> bool:
        """Whether car ``index`` may serve a call at ``floor`` going ``direction`` (one of
        :meth:`calls_for`)."""
        return self._sim.waiting_for(index, floor, direction) > 0

    def assigned(self, index: int) -> list[tuple[int, int]]:
        """Destination control: ``(origin, destination)`` of each passenger assigned to car
        ``index`` who still waits, in arrival order per call."""
        sim = self._sim
        return [
            (sim.origin[p], sim.destination[p])
            for d in (_UP, _DOWN)
            for queue in sim.queues[d]
            for p in queue
            if sim.car_of[p] == index
        ]

    def riders_bound(self, index: int) -> list[int]:
        """How many of car ``index``'s riders are bound for each floor (index 1..F)."""
        return list(self._sim.cars[index].calls)

    def waiting(self, floor: int, direction: int) -> int:
        """How many wait at this call (``hall_sensing: counts`` only)."""
        if self.hall_sensing != "counts":
            raise ValueError(
                f"waiting: hall_sensing {self.hall_sensing} does not count people (got a count "
                f"asked for floor {floor})"
            )
        return len(self._sim.queues[direction][floor])

    def call_age_s(self, floor: int, direction: int) -> float:
        """How long this call has waited (0 if the button is dark): with ``counts`` the
        oldest waiter's wait, with ``buttons`` the time since the button was registered."""
        return call_age_s(self._sim, floor, direction)

    def left_with(self, floor: int, direction: int) -> int:
        """While this call is lit anew because a car left people waiting there, how many
        riders that car left with (what the group saw go); -1 otherwise."""
        return self._sim.left_with[direction][floor]

    def has_room(self, index: int) -> bool:
        """Whether one more nominal passenger fits in car ``index``."""
        return self._sim.has_room(index)

    def legal(self, index: int) -> tuple[bool, bool, bool, bool, bool]:
        return self._sim.legal(index)
