"""Shared helpers: small configs and a driver that plays scripted decisions on the simulator."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from egcs.config import Config, load_config
from egcs.sim import Simulator
from egcs.traffic import Passengers

T0 = 27100.0  # a passenger arrival instant away from the idle wake-up grid


def make_config(**overrides) -> Config:
    """The paper config with dotted overrides given as keyword-safe names: floors=..."""
    return load_config("paper", {k.replace("__", "."): v for k, v in overrides.items()})


def drive(
    config: Config,
    rows: list[tuple[float, int, int, float]],
    choose: Callable[[Simulator, int], int],
    max_steps: int = 10_000,
) -> Simulator:
    """Run ``rows`` to the end, asking ``choose(sim, car)`` at every decision point."""
    sim = Simulator(config, Passengers.from_rows(rows), trace=True)
    sim.advance(config.env.end_s)
    for _ in range(max_steps):
        if sim.done:
            return sim
        for i in sim.deciding:
            sim.act(i, choose(sim, i))
        sim.advance(config.env.end_s)
    raise AssertionError("scripted run did not finish")


def scripted(plan: list[tuple[float, int]]) -> Callable[[Simulator, int], int]:
    """Car 0 takes ``plan[k][1]`` at its k-th decision at or after ``plan[k][0]``; it idles
    at decision points before that instant."""
    queue = list(plan)

    def choose(sim: Simulator, car: int) -> int:
        if car == 0 and queue and sim.time >= queue[0][0]:
            return queue.pop(0)[1]
        return 0

    return choose


@pytest.fixture
def paper() -> Config:
    return load_config("paper")
