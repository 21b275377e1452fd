"""The env's action masks: ``legal`` and Crites & Barto's ``constrained`` (DESIGN.md §4)."""

from __future__ import annotations

import numpy as np

import egcs
from egcs.sim import Action


def allowed(obs, agent="car_0") -> list[str]:
    return [Action(a).name for a in np.flatnonzero(obs[agent]["action_mask"])]


def test_constrained_mask_removes_the_silly_choices():
    env = egcs.parallel_env("paper", overrides={"env.action_mask": "constrained"})
    obs, _ = env.reset(options={"passengers": [(27000.0, 1, 3, 80.0), (27000.0, 5, 8, 70.0)]})
    assert allowed(obs) == ["IDLE", "OPEN_UP", "UP"]  # empty at rest: park, serve, or go
    obs, *_ = env.step({"car_0": Action.OPEN_UP})
    assert allowed(obs) == ["UP"]  # a rider bound up, at rest: no idling, no reversing
    obs, *_ = env.step({"car_0": Action.UP})
    assert allowed(obs) == ["UP"]  # floor 2: nobody gets on or off, so no stopping
    obs, *_ = env.step({"car_0": Action.UP})
    assert allowed(obs) == ["OPEN_UP"]  # floor 3: the rider wants off, no passing
    obs, *_ = env.step({"car_0": Action.OPEN_UP})
    obs, *_ = env.step({"car_0": Action.UP})
    assert allowed(obs) == ["UP"]  # floor 4, empty: a call waits ahead, so no stopping
    obs, *_ = env.step({"car_0": Action.UP})
    assert allowed(obs) == ["OPEN_UP", "UP"]  # floor 5: its call, or on; no stop for nothing
    obs, *_ = env.step({"car_0": Action.UP})
    assert allowed(obs) == ["UP"]  # floor 6, empty, nothing anywhere: it may not stop here
    obs, *_ = env.step({"car_0": Action.UP})
    obs, *_ = env.step({"car_0": Action.UP})
    # the top floor: nothing is allowed by the constraints, so the building's mask applies
    assert allowed(obs) == ["IDLE", "OPEN_DOWN"]
    legal = egcs.parallel_env("paper")
    obs, _ = legal.reset(options={"passengers": [(27000.0, 1, 3, 80.0)]})
    legal.step({"car_0": Action.OPEN_UP})
    obs, *_ = legal.step({"car_0": Action.UP})
    assert allowed(obs) == ["IDLE", "OPEN_UP", "OPEN_DOWN", "UP"]  # legal: the building only


def test_constrained_full_car_does_not_stop_for_a_call_it_cannot_take():
    overrides = {"env.action_mask": "constrained", "car.capacity_persons": 1}
    env = egcs.parallel_env("paper", overrides=overrides)
    obs, _ = env.reset(options={"passengers": [(27000.0, 1, 8, 80.0), (27000.0, 4, 6, 70.0)]})
    env.step({"car_0": Action.OPEN_UP})
    for _ in range(3):
        obs, *_ = env.step({"car_0": Action.UP})
    assert env.unwrapped.sim.cars[0].floor == 4
    assert allowed(obs) == ["UP"]  # full: the up call at 4 is not a reason to stop
