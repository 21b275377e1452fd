"""Crites & Barto's hard constraints on a learning car, for our five actions.

They removed the silly choices so that learning is spent on the real ones: a car never
passes a floor where a rider wants off, never reverses or idles with riders still to
deliver, and never stops where nobody gets on or off unless it is empty (to park or to
turn round). One more of ours: an empty car at rest parks only while no hall call is lit
(a greedy learner otherwise finds parking-while-people-wait loops). What is left to learn
is dispatching: where an empty car heads, which calls it answers, and whether a loaded
car picks up on its way.

These masks are the learner's, applied on top of the env's action mask when acting and
in the targets' max; the environment itself stays unconstrained.
"""

from __future__ import annotations

import numpy as np

from egcs.sim import Action, BuildingView, Direction, Phase

_OPEN = {Direction.UP: Action.OPEN_UP, Direction.DOWN: Action.OPEN_DOWN}
_MOVE = {Direction.UP: Action.UP, Direction.DOWN: Action.DOWN}


def sensible_actions(building: BuildingView, index: int, sweep: bool = False) -> np.ndarray:
    """The legal actions of car ``index`` that respect the constraints (bool, 5). With
    ``sweep``, an empty moving car may also turn round only when no call waits ahead."""
    legal = np.array(building.legal(index), dtype=bool)
    car = building.car(index)
    if not car.deciding:
        return legal
    here = car.floor
    allowed = np.zeros(len(Action), dtype=bool)
    calls = {d: building.hall_call(here, d) for d in (Direction.UP, Direction.DOWN)}
    if car.phase == Phase.MOVING:
        sense = car.motion
        if here in car.calls:  # a rider wants off: stop and open, serving our way
            if here == building.floors:
                sense = Direction.DOWN  # a stop at the top serves down, at the bottom up
            elif here == 1:
                sense = Direction.UP
            allowed[_OPEN[sense]] = True
        else:
            allowed[_MOVE[sense]] = True
            if car.persons:
                allowed[_OPEN[sense]] = calls[sense]
            else:
                ahead = sweep and any(
                    (f - here) * (1 if sense == Direction.UP else -1) > 0
                    for f, _ in building.hall_calls()
                )
                allowed[Action.IDLE] = not ahead
                allowed[Action.OPEN_UP] = calls[Direction.UP]
                allowed[Action.OPEN_DOWN] = calls[Direction.DOWN]
    elif car.persons:  # at rest with riders: carry on towards the nearest rider's floor
        nearest = min(car.calls, key=lambda f: abs(f - here))
        allowed[_MOVE[Direction.UP if nearest > here else Direction.DOWN]] = True
    else:  # empty at rest: park only while no one waits anywhere
        allowed[[Action.UP, Action.DOWN]] = True
        allowed[Action.IDLE] = not building.hall_calls()
        allowed[Action.OPEN_UP] = calls[Direction.UP]
        allowed[Action.OPEN_DOWN] = calls[Direction.DOWN]
    allowed &= legal
    return allowed if allowed.any() else legal
