"""Shared helpers: small configs and a driver that plays scripted decisions on the simulator."""

from __future__ import annotations

import ast
import importlib
import math
import os
import random
from collections.abc import Callable
from pathlib import Path

import pytest

from egcs.config import Config, load_config
from egcs.metrics import records
from egcs.sim import Direction, Phase, Simulator, Status
from egcs.traffic import Passengers


def pytest_configure(config: pytest.Config) -> None:
    """The suite runs on one build: with ``EGCS_EXPECT_COMPILED=1`` (``make
    test-compiled``) every module of setup.py's CORE compiled, else every one from its
    Python source (the reference). Refuse to run on a mix or on the other build."""
    setup = ast.parse(Path(__file__).parents[1].joinpath("setup.py").read_text())
    core = next(
        ast.literal_eval(node.value)
        for node in setup.body
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "CORE"
    )
    modules = [path.removesuffix(".py").replace("/", ".") for path in core]
    compiled = os.environ.get("EGCS_EXPECT_COMPILED") == "1"
    wrong = [m for m in modules if importlib.import_module(m).__file__.endswith(".py") == compiled]
    if wrong:
        expected = "compiled" if compiled else "the Python source"
        pytest.exit(f"the tests expect {expected}, but not in: {', '.join(wrong)}", 1)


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


def recount(sim, metrics: dict) -> dict[str, float]:
    """Check every passenger's record against the metrics; return the person-seconds of
    waiting, of being inside, and the squared waits, integrated from the records."""
    end, start = metrics["sim_end_s"], sim.config.traffic.start_s
    fates = {"delivered": 0, "abandoned": 0, "waiting": 0, "riding": 0, "not_arrived": 0}
    inside = waiting = squared = total = 0.0
    for r in records(sim):
        fates[r["status"]] += 1
        t = r["time_s"]
        assert t >= start
        if r["status"] == "not_arrived":
            assert t >= end and math.isnan(r["board_s"])
            continue
        assert t <= end
        left = {"delivered": r["alight_s"], "abandoned": t + r["wait_s"]}.get(r["status"], end)
        boarded = r["board_s"] if r["status"] in ("delivered", "riding") else left
        assert t <= boarded <= left <= end
        if r["status"] == "delivered":
            assert r["total_s"] == r["alight_s"] - t
            total += r["total_s"]
        if r["status"] == "abandoned":
            assert r["wait_s"] == sim.patience_s
            assert (r["car"] != "") == sim.destination_control  # the car they were given
        inside += left - t
        waiting += boarded - t
        squared += (boarded - t) ** 2
    assert fates["delivered"] == metrics["delivered"]
    assert fates["abandoned"] == metrics["abandoned"]
    assert sum(fates.values()) == metrics["passengers"] == len(sim.passengers)
    assert total == pytest.approx(metrics["sum_total_s"], rel=1e-9, abs=1e-9)
    return {"system": inside, "waiting": waiting, "squared_waiting": squared}


def drive_sampling(
    sim: Simulator, choose: Callable[[Simulator, int], int], times: list[float]
) -> list[dict]:
    """Run ``sim`` to ``env.end_s`` (or until everyone is done), asking ``choose(sim,
    car)`` at every decision point and stopping at each of ``times`` (sorted seconds of the
    day) for a :func:`snapshot` of the state after every event and decision at that
    instant."""
    states = []
    for t in times:
        while sim.time < t and not sim.done:
            for i in sim.deciding:
                sim.act(i, choose(sim, i))
            sim.advance(t)
        for i in sim.deciding:
            sim.act(i, choose(sim, i))
        states.append(snapshot(sim))
    end = sim.config.env.end_s
    while sim.time < end and not sim.done:
        for i in sim.deciding:
            sim.act(i, choose(sim, i))
        sim.advance(end)
    return states


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def random_choice(seed: int) -> Callable[[Simulator, int], int]:
    """A chooser for :func:`drive` that takes a random legal action, from ``seed``."""
    rng = random.Random(seed)

    def choose(sim: Simulator, car: int) -> int:
        return rng.choice([a for a, ok in enumerate(sim.legal(car)) if ok])

    return choose


_STATE = {Phase.STOPPED: "rest", Phase.MOVING: "moving", Phase.BRAKING: "moving"}


def snapshot(sim: Simulator) -> dict:
    """The building as a replay frame describes it (egcs/web/replay.js ``frameAt``)."""
    waits: dict[str, list[list[float]]] = {"up": [], "down": []}
    for side, d in (("up", Direction.UP), ("down", Direction.DOWN)):
        waits[side] = [[sim.time - sim.arrival_s[p] for p in q] for q in sim.queues[d]]
        waits[side][0] = []
    return {
        "t": sim.time,
        "cars": [
            {
                "position": sim.position(i),
                "state": _STATE.get(car.phase, "doors"),
                "riders": len(car.riders),
                "load_kg": car.load_kg,
            }
            for i, car in enumerate(sim.cars)
        ],
        "waits": waits,
        "delivered": sim.status.count(Status.DELIVERED),
        "mean_wait_s": _mean(
            [
                b - a
                for a, b, s in zip(sim.arrival_s, sim.board_s, sim.status, strict=True)
                if s == Status.DELIVERED
            ]
        ),
        "abandoned": sim.status.count(Status.ABANDONED),
        "energy_kwh": sim.energy_kwh(),
    }


def check_building(sim) -> None:
    """Where each passenger is, by status, agrees with the queues and the cars (and, under
    destination control, with each car's count of the passengers it was given)."""
    queued = {p for d in (Direction.UP, Direction.DOWN) for q in sim.queues[d] for p in q}
    if sim.registering is not None:  # arrived, waiting for the dispatcher's car
        assert sim.registering not in queued and sim.car_of[sim.registering] == -1
        queued.add(sim.registering)
    if sim.destination_control:
        for car in sim.cars:
            for d in (Direction.UP, Direction.DOWN):
                given = [sum(sim.car_of[p] == car.index for p in q) for q in sim.queues[d]]
                assert car.pickups[d] == given
    aboard = {p: car.index for car in sim.cars for p in car.riders}
    for p, status in enumerate(sim.status):
        assert (status == Status.WAITING) == (p in queued), p
        assert (status == Status.RIDING) == (p in aboard), p
        if p in aboard:
            assert sim.car_of[p] == aboard[p]
    for car in sim.cars:
        assert len(car.riders) <= sim.capacity_persons
        assert car.load_kg == pytest.approx(sum(sim.weight_kg[p] for p in car.riders), abs=1e-6)
        assert car.load_kg <= sim.capacity_kg + 1e-9
        assert 1 <= car.floor <= sim.floors
        if car.phase == Phase.DOORS:
            assert car.motion == Direction.NONE, "doors open while moving"
            assert all(sim.destination[p] != car.floor for p in car.riders)
    assert sim.n_deciding == sum(c.deciding for c in sim.cars)
