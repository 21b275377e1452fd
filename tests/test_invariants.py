"""Invariants under random masked policies on many random buildings and days."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import egcs
from baselines import RandomPolicy
from egcs.sim import Direction, Phase, Status

buildings = st.fixed_dictionaries(
    {
        "building.floors": st.integers(2, 12),
        "building.cars": st.integers(1, 4),
        "car.capacity_persons": st.sampled_from([None, 1, 3, 8]),
        "car.capacity_kg": st.sampled_from([200.0, 630.0, 1500.0]),
        "car.transfer_time_s": st.sampled_from([0.0, 1.0]),
        "car.door_time_s": st.sampled_from([1.0, 7.5, 15.0]),
        "car.turn_time_s": st.sampled_from([0.0, 2.0]),
        "car.kinematics": st.sampled_from(["constant", "trapezoid"]),
        "car.speed_mps": st.just(1.75),
        "car.accel_mps2": st.just(0.9),
        "traffic.profile": st.just("uniform"),
        "traffic.rate_per_s": st.sampled_from([0.02, 0.1, 0.3]),
        "traffic.duration_s": st.just(400.0),
        "traffic.patience_s": st.sampled_from([None, None, 45.0]),
        "env.idle_max_s": st.sampled_from([3.0, 10.0]),
    }
)


def check_building(sim, last_time: float) -> None:
    assert sim.time >= last_time, "time went backwards"
    counts = np.bincount(np.asarray(sim.status, dtype=int), minlength=5)
    assert (
        counts[Status.WAITING]
        == sim.n_waiting
        == sum(len(q) for d in (Direction.UP, Direction.DOWN) for q in sim.queues[d])
    )
    assert counts[Status.RIDING] == sim.n_riding == sum(len(c.riders) for c in sim.cars)
    assert counts.sum() == len(sim.status)  # nobody lost
    assert sim.n_deciding == sum(c.deciding for c in sim.cars) == len(sim.deciding)
    assert sim.n_asleep == sum(c.asleep for c in sim.cars)
    assert not any(c.asleep and c.deciding for c in sim.cars)
    for car in sim.cars:
        assert len(car.riders) <= sim.capacity_persons
        assert car.load_kg <= sim.capacity_kg + 1e-9
        assert 1 <= car.floor <= sim.floors
        if car.phase == Phase.DOORS:
            assert car.motion == Direction.NONE, "doors open while moving"
            # everyone for this floor got off when the doors opened
            assert all(sim.destination[p] != car.floor for p in car.riders)
        for p in car.riders:
            assert sim.status[p] == Status.RIDING and sim.car_of[p] == car.index


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides=buildings, seed=st.integers(0, 2**16))
def test_random_policies_never_break_the_building(overrides, seed):
    env = egcs.parallel_env("paper", overrides=overrides, max_cycles=3000, trace=True)
    obs, infos = env.reset(seed=seed)
    policy = RandomPolicy(env, seed=seed)
    sim = env.unwrapped.sim
    last = sim.time
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
        check_building(sim, last)
        last = sim.time
    alighted = {who: floor for _, _, floor, what, who in sim.trace if what == "alight"}
    delivered = [p for p, s in enumerate(sim.status) if s == Status.DELIVERED]
    assert sorted(alighted) == delivered
    assert all(alighted[p] == sim.destination[p] for p in delivered)
    m = env.metrics()
    assert m["passengers"] == m["delivered"] + m["abandoned"] + m["undelivered"]
    assert all(i["illegal_action"] is False for i in infos.values())


@settings(max_examples=25, deadline=None)
@given(
    cars=st.integers(1, 3),
    floors=st.integers(2, 10),
    scale=st.sampled_from([1.0, 0.01]),
    kinematics=st.sampled_from(["constant", "trapezoid"]),
    seed=st.integers(0, 2**16),
)
def test_system_return_is_minus_the_sum_of_total_times(cars, floors, scale, kinematics, seed):
    overrides = {
        "building.cars": cars,
        "building.floors": floors,
        "car.kinematics": kinematics,
        "car.speed_mps": 2.0,
        "car.accel_mps2": 1.0,
        "traffic.profile": "uniform",
        "traffic.rate_per_s": 0.05,
        "traffic.duration_s": 300.0,
        "env.reward_scale": scale,
    }
    env = egcs.parallel_env("paper", overrides=overrides)
    from baselines import make_policy, run_episode

    m = run_episode(env, make_policy("naive", env, seed=seed), seed=seed)
    assert m["delivered"] == m["passengers"]  # ran to termination
    assert m["episode_return"] == pytest.approx(-scale * m["sum_total_s"], rel=1e-9, abs=1e-6)


def test_waiting_and_squared_rewards_match_the_records():
    env = egcs.parallel_env(
        "crites_barto", overrides={"env.reward": "squared_waiting", "env.reward_scale": 1.0}
    )
    from baselines import make_policy, run_episode

    m = run_episode(env, make_policy("naive", env, seed=3), seed=3)
    assert m["delivered"] == m["passengers"]
    assert m["episode_return"] == pytest.approx(
        -m["mean_squared_wait_s2"] * m["delivered"], rel=1e-9
    )
    env = egcs.parallel_env("crites_barto", overrides={"env.reward": "waiting"})
    m = run_episode(env, make_policy("naive", env, seed=3), seed=3)
    assert m["episode_return"] == pytest.approx(
        -env.config.env.reward_scale * m["mean_wait_s"] * m["delivered"], rel=1e-9
    )
