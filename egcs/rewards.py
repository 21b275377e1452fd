"""Reward functions: one team reward, the same for every car (pluggable).

A reward function maps the simulator to a running *cost* (person-seconds or seconds²
accumulated since the start of the day); the reward of a step is minus the cost the
step added, times ``env.reward_scale``:

- ``system``: ∫ (waiting + riding) dt. Over an episode run to termination the rewards
  sum to exactly ``-reward_scale × Σ total_s`` (the paper's R = -people × added time).
- ``waiting``: ∫ waiting dt, hall waiting only.
- ``squared_waiting``: Crites & Barto's Σ (w_end² - w_start²) over waiting passengers.
"""

from __future__ import annotations

from collections.abc import Callable

from egcs.sim import Simulator

CostFunction = Callable[[Simulator], float]


def system_cost(sim: Simulator) -> float:
    return sim.system_person_s


def waiting_cost(sim: Simulator) -> float:
    return sim.waiting_person_s


def squared_waiting_cost(sim: Simulator) -> float:
    return sim.squared_wait_s2


REWARDS: dict[str, CostFunction] = {
    "system": system_cost,
    "waiting": waiting_cost,
    "squared_waiting": squared_waiting_cost,
}
