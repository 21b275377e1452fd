"""The seed paper's naïve dispatcher on hand-checked streams, and its group claiming."""

from __future__ import annotations

import pytest

import egcs
from baselines import make_policy, run_episode
from egcs.sim import Action

T0 = 27103.0


def run(config, rows, seed=0, **overrides):
    env = egcs.parallel_env(config, overrides=overrides or None, trace=True)
    metrics = run_episode(env, make_policy("naive", env, seed=seed), options={"passengers": rows})
    return env.sim, metrics


def journey(sim, pid):
    return sim.board_s[pid] - sim.arrival_s[pid], sim.alight_s[pid] - sim.arrival_s[pid]


def test_design_md_worked_examples():
    sim, m = run("paper", [(T0, 1, 8, 80.0)])
    assert journey(sim, 0) == (0.0, 50.0) and m["delivered"] == 1
    sim, m = run("paper", [(T0, 5, 1, 80.0)])
    assert journey(sim, 0) == (20.0, 55.0)
    assert m["mean_total_s"] == 55.0 and m["episode_return"] == -55.0


def test_phase_two_picks_up_same_direction_calls_and_passes_the_others():
    rows = [(T0, 1, 8, 80.0), (T0 + 1, 4, 6, 70.0), (T0 + 1, 4, 2, 60.0)]
    sim, m = run("paper", rows)
    assert m["delivered"] == 3
    assert journey(sim, 1) == (29.0, 54.0)  # boards at floor 4 on the way up at T0 + 30
    assert journey(sim, 0) == (0.0, 80.0)  # stops at 4 and 6 on the way: 50 + 2 x 15
    assert sim.board_s[2] > sim.alight_s[0]  # the down call waits until the car is empty


def test_phase_one_goes_to_the_nearest_call():
    rows = [(T0, 6, 1, 80.0), (T0, 3, 1, 80.0)]
    sim, _ = run("paper", rows)
    assert journey(sim, 1)[0] == 10.0  # floor 3 is nearer: fetched first
    assert sim.board_s[0] > sim.board_s[1]


def test_two_empty_cars_do_not_chase_the_same_call():
    env = egcs.parallel_env("office_4car", overrides={"building.cars": 2})
    obs, infos = env.reset(options={"passengers": [(27000.0, 5, 1, 80.0)]})
    policy = make_policy("naive", env, seed=0)
    actions = policy.act(obs, infos)
    assert actions == {"car_0": Action.UP, "car_1": Action.IDLE}
    rows = [(27000.0, 5, 1, 80.0), (27000.0, 3, 1, 80.0)]
    obs, infos = env.reset(options={"passengers": rows})
    policy.reset(0)
    assert policy.act(obs, infos) == {"car_0": Action.UP, "car_1": Action.UP}
    run_episode(env, policy, options={"passengers": rows})
    assert env.sim.car_of == [1, 0]  # car 0 takes the nearer call, car 1 the other
    assert env.sim.board_s == [27020.0, 27010.0]


@pytest.mark.parametrize("config", ["office_4car", "crites_barto", "up_peak"])
def test_naive_delivers_everyone_and_never_takes_a_masked_action(config):
    env = egcs.parallel_env(config)
    obs, infos = env.reset(seed=5)
    policy = make_policy("naive", env, seed=5)
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
        assert not any(i["illegal_action"] for i in infos.values())
    m = env.metrics()
    assert m["delivered"] == m["passengers"] > 0


def test_same_seed_same_result():
    env = egcs.parallel_env("office_4car")
    a = run_episode(env, make_policy("naive", env, seed=2), seed=2)
    b = run_episode(env, make_policy("naive", env, seed=2), seed=2)
    assert a == b


def test_unknown_policy_is_a_config_error():
    with pytest.raises(egcs.ConfigError, match="policy: unknown policy"):
        make_policy("smart", egcs.parallel_env("paper"))
