"""Action masks (DESIGN.md §4): what the building allows, and Crites & Barto's constraints.

``legal`` masks only what the building forbids (:meth:`egcs.sim.Simulator.legal`).
``constrained`` adds Crites & Barto's (1996) hard constraints, so that any RL library
spends its learning on real choices:

- no passing a floor a rider wants: a moving car at a rider's floor stops and opens,
  serving its way (at the top floor down, at the bottom up);
- no reversing or idling with riders aboard: a loaded car at rest sets off towards its
  riders (on in its direction while a rider's floor lies ahead); a loaded moving car
  carries on or stops to pick up its way;
- no stopping where nobody boards or alights: a moving car stops only by opening, for a
  rider's floor or a lit hall call in that call's direction (a loaded car only while it
  has room for one more nominal passenger); a car at rest opens only for those too. An
  empty car therefore turns round or parks only where it serves a call or at the end of
  the shaft (where nothing else is allowed, the building's own mask applies).

Masks read only what a car and the group know: the car's own state and riders' floors,
and which hall buttons are lit (under destination control, the calls of the passengers
assigned to this car).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

from egcs.sim import MOVE, OPEN, Action, Direction, Phase, Simulator, served

Mask = tuple[bool, bool, bool, bool, bool]


def legal_mask(sim: Simulator, index: int) -> Mask:
    """The building's own rules (DESIGN.md §2)."""
    return sim.legal(index)


def constrained_mask(sim: Simulator, index: int) -> Mask:
    """The legal actions of car ``index`` that keep Crites & Barto's constraints (the
    legal ones if none would)."""
    legal = sim.legal(index)
    car = sim.cars[index]
    if not car.deciding:
        return legal
    here, calls, waiting = car.floor, car.calls, sim.waiting_for  # whom it may take here
    allowed = [False] * len(Action)
    if calls[here]:  # a rider wants off here: stop and open, serving our way
        allowed[OPEN[served(here, sim.floors, car.motion or car.direction)]] = True
    elif car.riders:
        if car.phase == Phase.MOVING:
            allowed[MOVE[car.motion]] = True
            take = waiting(index, here, car.motion) and sim.has_room(index)
            allowed[OPEN[car.motion]] = bool(take)
        else:
            allowed[MOVE[_towards_riders(car.floor, car.direction, calls)]] = True
    else:
        # an empty car takes anyone: every passenger fits in it (car.capacity_kg)
        allowed[Action.OPEN_UP] = bool(waiting(index, here, Direction.UP))
        allowed[Action.OPEN_DOWN] = bool(waiting(index, here, Direction.DOWN))
        if car.phase == Phase.MOVING:
            allowed[MOVE[car.motion]] = True
        else:
            allowed[Action.IDLE] = allowed[Action.UP] = allowed[Action.DOWN] = True
    mask = cast(Mask, tuple(a and b for a, b in zip(allowed, legal, strict=True)))
    return mask if any(mask) else legal


def _towards_riders(floor: int, direction: Direction, calls: list[int]) -> Direction:
    """Where a loaded car at rest heads: on in ``direction`` while a rider's floor lies
    ahead, else towards the nearest rider's floor."""
    above = any(calls[floor + 1 :])
    below = any(calls[1:floor])
    if direction == Direction.UP and above or direction == Direction.DOWN and below:
        return direction
    if above and below:
        nearest_up = next(f for f in range(floor + 1, len(calls)) if calls[f])
        nearest_down = next(f for f in range(floor - 1, 0, -1) if calls[f])
        return Direction.UP if nearest_up - floor <= floor - nearest_down else Direction.DOWN
    return Direction.UP if above else Direction.DOWN


MASKS = {"legal": legal_mask, "constrained": constrained_mask}


#: The allowed action a dispatcher takes when the mask refuses its choice, in order.
FALLBACK = (Action.UP, Action.DOWN, Action.OPEN_UP, Action.OPEN_DOWN, Action.IDLE)


def obey(action: int, mask: Sequence[Any] | None) -> int:
    """``action`` if ``mask`` allows it (or there is no mask), else the first allowed
    action of :data:`FALLBACK`: a rule-based dispatcher on a ``constrained`` env moves on
    where the constraints refuse its IDLE or its stop."""
    if mask is None or mask[action]:
        return int(action)
    return int(next(a for a in FALLBACK if mask[a]))
