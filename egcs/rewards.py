"""Reward functions: one team reward, the same for every car (pluggable).

A reward function maps the simulator to a running *cost* (person-seconds or seconds²
accumulated since the start of the day); the reward of a step is minus the cost the
step added, times ``env.reward_scale``:

- ``system``: ∫ (waiting + riding) dt. Over an episode run to termination the rewards
  sum to exactly ``-reward_scale × Σ total_s`` (the paper's R = -people × added time),
  and at any end to ``-reward_scale × system_person_s``.
- ``waiting``: ∫ waiting dt, hall waiting only.
- both add ``env.energy_weight_s_per_kwh × kWh`` drawn so far (DESIGN.md §8), so a
  learner can trade waiting for energy.
- ``squared_waiting``: Crites & Barto's Σ (w_end² - w_start²) over waiting passengers.
- :func:`tail_weighted` (a :class:`Cost` to pass as ``reward``, not a config name):
  ``waiting`` plus ``squared_waiting`` / (2 × tail_s), between the two: a passenger who
  has waited w seconds costs 1 + w / tail_s person-seconds per second.
- :func:`with_riding` (also a :class:`Cost`): a waiting cost plus ``ride_weight`` × the
  riders' person-seconds, between ``waiting`` (0) and ``system`` (1).

The named rewards also know their cost discounted within a step
(:meth:`egcs.sim.Simulator.discount_from`), which the env reports as
``infos[agent]["discounted_reward"]`` when built with ``discount_per_s``. A custom cost
function is any ``Callable[[Simulator], float]``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from mypy_extensions import mypyc_attr

from egcs.config import ConfigError
from egcs.energy import J_PER_KWH
from egcs.sim import Simulator

CostFunction = Callable[[Simulator], float]


def fold_discounted(
    total: float, elapsed_s: float, step_reward: float, dt: float, gamma: float
) -> tuple[float, float]:
    """One more step in a discounted return begun ``elapsed_s`` seconds ago: ``total +
    γ^elapsed_s × step_reward`` (``step_reward`` discounted within its own step, as the
    env's ``discounted_reward``) and ``elapsed_s + dt``."""
    return total + gamma**elapsed_s * step_reward, elapsed_s + dt


class Cost(NamedTuple):
    """A reward's running cost, and the same cost discounted since the step began."""

    total: CostFunction
    discounted: CostFunction


@mypyc_attr(allow_interpreted_subclasses=True)
class RunningCost:
    """A cost the simulator keeps running as attribute ``attr``, plus
    ``env.energy_weight_s_per_kwh`` × kWh if ``with_energy`` (the discounted energy if
    ``discounted``)."""

    def __init__(self, attr: str, with_energy: bool, discounted: bool = False) -> None:
        self.attr = attr
        self.with_energy = with_energy
        self.discounted = discounted

    def __call__(self, sim: Simulator) -> float:
        value: float = getattr(sim, self.attr)
        weight = sim.config.env.energy_weight_s_per_kwh if self.with_energy else 0.0
        if weight:
            kwh = sim.discounted_energy_j / J_PER_KWH if self.discounted else sim.energy_kwh()
            value += weight * kwh
        return value


def _named(attr: str, with_energy: bool) -> Cost:
    """The running cost ``attr`` and its discounted twin ``discounted_<attr>``."""
    return Cost(
        RunningCost(attr, with_energy), RunningCost(f"discounted_{attr}", with_energy, True)
    )


REWARDS: dict[str, Cost] = {
    "system": _named("system_person_s", with_energy=True),
    "waiting": _named("waiting_person_s", with_energy=True),
    "squared_waiting": _named("squared_wait_s2", with_energy=False),
}


@mypyc_attr(allow_interpreted_subclasses=True)
class TailWeighted:
    """A waiting cost plus a squared-waiting cost / (2 × ``tail_s``), in person-seconds."""

    def __init__(self, waiting: CostFunction, squared: CostFunction, tail_s: float) -> None:
        self.waiting = waiting
        self.squared = squared
        self.tail_s = tail_s

    def __call__(self, sim: Simulator) -> float:
        return self.waiting(sim) + self.squared(sim) / (2.0 * self.tail_s)


def tail_weighted(tail_s: float) -> Cost:
    """``waiting`` with long waits weighed more: a passenger who has waited w seconds
    costs 1 + w / ``tail_s`` person-seconds per second (w² / 2 grows at w per second),
    and the same discounted within a step."""
    if not tail_s > 0:
        raise ConfigError(f"tail_s: must be > 0 (got {tail_s!r})")
    waiting, squared = REWARDS["waiting"], REWARDS["squared_waiting"]
    return Cost(
        TailWeighted(waiting.total, squared.total, tail_s),
        TailWeighted(waiting.discounted, squared.discounted, tail_s),
    )


@mypyc_attr(allow_interpreted_subclasses=True)
class WithRiding:
    """A cost plus ``ride_weight`` × the riders' person-seconds (``system`` less
    ``waiting``; those discounted within the step if ``discounted``)."""

    def __init__(self, cost: CostFunction, ride_weight: float, discounted: bool) -> None:
        self.cost = cost
        self.ride_weight = ride_weight
        self.discounted = discounted

    def __call__(self, sim: Simulator) -> float:
        if self.discounted:
            riding = sim.discounted_system_person_s - sim.discounted_waiting_person_s
        else:
            riding = sim.system_person_s - sim.waiting_person_s
        return self.cost(sim) + self.ride_weight * riding


def with_riding(cost: Cost, ride_weight: float) -> Cost:
    """A waiting cost (``waiting``, or :func:`tail_weighted`) with every second a rider
    spends in a car counted ``ride_weight`` person-seconds (0 < ride_weight <= 1; 1 on
    ``waiting`` is the ``system`` cost; on ``system`` itself riding would count twice),
    and the same discounted within a step. Energy is not counted again."""
    if not 0 < ride_weight <= 1:
        raise ConfigError(f"ride_weight: must be in (0, 1] (got {ride_weight!r})")
    return Cost(
        WithRiding(cost.total, ride_weight, False), WithRiding(cost.discounted, ride_weight, True)
    )
