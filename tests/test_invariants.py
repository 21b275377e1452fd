"""Invariants over the config space that matters, under adversarial policies.

Each property is checked against an independent account: every passenger's fate is
recounted from the per-passenger records, and the person-seconds the reward must sum to
are integrated from those records, not read from the simulator's own counters.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import check_building, recount
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import egcs
from baselines import make_policy, run_episode
from egcs.metrics import records

buildings = st.fixed_dictionaries(
    {
        "building.floors": st.integers(2, 12),
        "building.cars": st.integers(1, 6),
        "car.capacity_persons": st.sampled_from([None, 1, 3, 8]),
        "car.capacity_kg": st.sampled_from([180.0, 200.0, 630.0, 1500.0]),  # 180: the heaviest
        "car.transfer_time_s": st.sampled_from([0.0, 1e-3, 1.0]),
        "car.door_time_s": st.sampled_from([1e-3, 0.05, 1.0, 7.5]),
        "car.turn_time_s": st.sampled_from([0.0, 2.0]),
        "car.kinematics": st.sampled_from(["constant", "trapezoid"]),
        "car.floor_time_s": st.sampled_from([0.5, 5.0]),
        "car.speed_mps": st.just(1.75),
        "car.accel_mps2": st.just(0.9),
        "traffic.profile": st.sampled_from(["uniform", "uniform", "down_peak"]),
        "traffic.rate_per_s": st.sampled_from([0.02, 0.1, 0.3]),
        "traffic.duration_s": st.just(300.0),
        "traffic.patience_s": st.sampled_from([None, None, 45.0, 0.5]),
        "env.idle_max_s": st.sampled_from([0.5, 3.0, 10.0]),
        "env.reward": st.sampled_from(["system", "waiting", "squared_waiting"]),
        "env.reward_scale": st.sampled_from([1.0, 0.01]),
        "env.action_mask": st.sampled_from(["legal", "constrained"]),
        "env.hall_sensing": st.sampled_from(["counts", "buttons"]),
        "building.hall_calls": st.sampled_from(["conventional", "conventional", "destination"]),
        "env.assigner": st.sampled_from(["etd", "nearest", "agent"]),
    }
)


@st.composite
def configs(draw) -> tuple[dict, dict | None]:
    """A building and a day of a few minutes starting at a drawn ``traffic.start_s``, and
    None or a window of it as reset options (either key alone, or both)."""
    overrides = draw(buildings)
    if overrides["building.hall_calls"] == "destination":
        overrides["env.hall_sensing"] = "counts"  # destination panels count everyone
    else:
        overrides["env.assigner"] = "etd"  # the default: only destination control assigns
    start = draw(st.sampled_from([27000.0, 43210.5, 0.0]))
    length = 60.0 if overrides["car.door_time_s"] < 0.01 else 420.0  # tiny doors: short
    overrides.update({"traffic.start_s": start, "env.end_s": start + length})
    a = draw(st.floats(start, start + length / 2))
    b = draw(st.floats(a + 10.0, a + length / 2))
    window = draw(st.sampled_from([None, {"start_s": a, "end_s": b}, {"start_s": a}, {"end_s": b}]))
    return overrides, window


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(drawn=configs(), seed=st.integers(0, 2**16))
def test_adversarial_policies_never_break_the_building(drawn, seed):
    """Random actions over all five for every car, masked or not, busy or not."""
    overrides, window = drawn
    env = egcs.parallel_env("paper", overrides=overrides)
    obs, infos = env.reset(seed=seed, options=window)
    sim = env.unwrapped.sim
    rng = np.random.default_rng(seed)
    end_s = env.unwrapped.end_s
    zero_dt_before = False
    for _ in range(200_000):  # the episode must end by itself long before this
        if not env.agents:
            break
        actions = {a: int(rng.integers(5)) for a in env.unwrapped.cars}
        if infos.get("dispatcher", {}).get("deciding"):
            actions["dispatcher"] = int(rng.integers(len(sim.cars)))
        before = sim.time
        obs_before, infos_before = obs, infos
        obs, rewards, terms, truncs, infos = env.step(actions)
        for a, action in actions.items():
            if a == "dispatcher":
                assert infos[a]["decision"] and not infos[a]["illegal_action"]
                continue
            deciding = infos_before[a]["deciding"]
            allowed = bool(obs_before[a]["action_mask"][action]) if deciding else action == 0
            assert infos[a]["illegal_action"] == (not allowed)
            assert infos[a]["decision"] == deciding
        dt = infos["car_0"]["dt"]
        assert dt == sim.time - before >= 0.0
        if env.agents:  # a step that ends the episode may take no time
            assert not (zero_dt_before and dt == 0.0), "the clock stood still for two steps"
        zero_dt_before = dt == 0.0
        check_building(sim)
    else:
        pytest.fail("the episode did not end")
    assert all(terms.values()) or (all(truncs.values()) and sim.time == end_s)
    if window is not None:
        assert not any(terms.values())  # a window ends by truncation
    m = env.metrics()
    cost = recount(sim, m)[overrides["env.reward"]]
    assert m["episode_return"] == pytest.approx(
        -overrides["env.reward_scale"] * cost, rel=1e-9, abs=1e-6
    )
    assert m["system_person_s"] == pytest.approx(recount(sim, m)["system"], rel=1e-9, abs=1e-6)


@settings(max_examples=25, deadline=None)
@given(
    cars=st.integers(1, 3),
    floors=st.integers(2, 10),
    scale=st.sampled_from([1.0, 0.01]),
    kinematics=st.sampled_from(["constant", "trapezoid"]),
    sensing=st.sampled_from(["counts", "buttons"]),
    seed=st.integers(0, 2**16),
)
def test_system_return_is_minus_the_sum_of_total_times(
    cars, floors, scale, kinematics, sensing, seed
):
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
        "env.hall_sensing": sensing,
    }
    for policy in ("naive", "eta"):
        env = egcs.parallel_env("paper", overrides=overrides)
        m = run_episode(env, make_policy(policy, env, seed=seed), seed=seed)
        assert m["delivered"] == m["passengers"]  # ran to termination
        assert m["episode_return"] == pytest.approx(-scale * m["sum_total_s"], rel=1e-9, abs=1e-6)


def test_waiting_and_squared_rewards_match_the_records():
    env = egcs.parallel_env(
        "crites_barto", overrides={"env.reward": "squared_waiting", "env.reward_scale": 1.0}
    )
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


@pytest.mark.parametrize("config", ["paper", "crites_barto"])
def test_discounted_rewards_add_up_to_the_discounted_time_of_every_passenger(config):
    """Σ_i γ^(T_i - T_0) · discounted_reward_i over the steps equals, passenger by
    passenger, ∫ γ^(τ - T_0) dτ over the time each spent inside (system reward)."""
    g = 0.995
    env = egcs.parallel_env(config, discount_per_s=g, overrides={"env.reward": "system"})
    obs, infos = env.reset(seed=1)
    policy = make_policy("eta", env, seed=1)
    t0 = step_start = infos["car_0"]["time_s"]
    total = 0.0
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
        total += g ** (step_start - t0) * infos["car_0"]["discounted_reward"]
        step_start = infos["car_0"]["time_s"]
    beta = -np.log(g)
    scale = env.config.env.reward_scale
    expected = 0.0
    for r in records(env.unwrapped.sim):
        assert r["status"] == "delivered"
        expected += (g ** (r["time_s"] - t0) - g ** (r["alight_s"] - t0)) / beta
    assert total == pytest.approx(-scale * expected, rel=1e-9)
