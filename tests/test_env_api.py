"""The PettingZoo API: PettingZoo's own tests on several buildings, and ours."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from conftest import recount
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import egcs
from baselines import RandomPolicy
from egcs.observations import EtaGroupObservation, GroupObservation
from egcs.sim import Action

SMALL_DAY = {"traffic.profile": "uniform", "traffic.rate_per_s": 0.05, "traffic.duration_s": 600}
BUILDINGS = {
    "one_car": {},
    "two_cars_two_floors": {"building.cars": 2, "building.floors": 2},
    "four_cars_twenty_floors_trapezoid": {
        "building.cars": 4,
        "building.floors": 20,
        "car.kinematics": "trapezoid",
        "car.speed_mps": 2.5,
        "car.accel_mps2": 1.0,
    },
    "two_cars_group_persons": {
        "building.cars": 2,
        "env.observation": "group",
        "car.capacity_persons": 4,
        "car.transfer_time_s": 1.0,
    },
    "three_cars_group_eta": {"building.cars": 3, "env.observation": "group_eta"},
}


def make(name: str, **kwargs):
    return egcs.parallel_env("paper", overrides={**SMALL_DAY, **BUILDINGS[name]}, **kwargs)


@pytest.mark.parametrize("name", sorted(BUILDINGS))
def test_pettingzoo_parallel_api(name):
    parallel_api_test(make(name), num_cycles=400)


@pytest.mark.parametrize("name", sorted(BUILDINGS))
def test_pettingzoo_aec_api(name):
    api_test(egcs.env(config="paper", overrides={**SMALL_DAY, **BUILDINGS[name]}), num_cycles=200)


def test_pettingzoo_seed_test():
    parallel_seed_test(lambda: make("four_cars_twenty_floors_trapezoid"))


@pytest.mark.parametrize("config", ["paper", "office_4car", "crites_barto", "heavy_day", "up_peak"])
def test_bundled_configs_step_within_their_spaces(config):
    env = egcs.parallel_env(config, max_cycles=300)
    obs, _ = env.reset(seed=1)
    policy = RandomPolicy(env, seed=1)
    while env.agents:
        for agent, o in obs.items():
            assert env.observation_space(agent).contains(o), agent
        obs, *_ = env.step(policy.act(obs, {}))
    assert env.state_space.contains(env.state())


def play(env, seed: int) -> list:
    """Every observation, reward, flag and info of one whole episode."""
    obs, infos = env.reset(seed=seed)
    policy = RandomPolicy(env, seed=seed)
    log = [(obs, infos)]
    while env.agents:
        out = env.step(policy.act(obs, infos))
        obs, infos = out[0], out[4]
        log.append(out)
    return log


def same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


@pytest.mark.parametrize("name", ["two_cars_group_persons", "four_cars_twenty_floors_trapezoid"])
def test_same_seed_same_episode_step_for_step(name):
    first, second = play(make(name), seed=7), play(make(name), seed=7)
    assert len(first) > 50
    assert same(first, second)
    third = play(make(name), seed=8)
    assert not same(first, third)


def test_spaces_are_cached_and_shared():
    env = make("two_cars_group_persons")
    assert env.observation_space("car_0") is env.observation_space("car_0")
    assert env.action_space("car_1") is env.action_space("car_1")
    assert env.action_space("car_0") == gymnasium.spaces.Discrete(5)
    mask = env.observation_space("car_0")["action_mask"]
    assert mask.shape == (5,) and mask.dtype == np.int8


def test_an_observation_of_ones_own_can_subclass_a_bundled_one():
    """``observation=`` takes a class. A Python subclass of ``GroupObservation`` (in the
    compiled build too) is asked at the reset and at every step, and overriding one part
    it changes that part alone."""

    class HallsOnly(GroupObservation):
        asked = 0

        def cars(self, sim):
            self.asked += 1
            return np.zeros_like(super().cars(sim))

    runs = []
    for observation in ("group", HallsOnly):
        env = egcs.parallel_env("office_4car", observation=observation)
        obs, _ = env.reset(seed=0, options={"start_s": 28800.0, "end_s": 29100.0})
        policy, seen = RandomPolicy(env, seed=0), []
        while env.agents:
            seen.append(np.stack([o["observation"] for o in obs.values()]))
            obs, *_ = env.step(policy.act(obs, {}))
        runs.append(np.stack(seen))
    own, hall = env.observe.own, env.observe.hall  # [own:hall] the halls, [-2:] the clock
    assert env.observe.asked == len(seen) + 1 > 50  # at the reset and after every step
    cars = np.r_[:own, hall : runs[0].shape[-1] - 2]  # each car's own block, then the others'
    assert (runs[1][..., cars] == 0).all() and runs[0][..., cars].any()
    shared = np.r_[own:hall, -2, -1]
    assert (runs[1][..., shared] == runs[0][..., shared]).all()


def test_paper_observation_is_the_papers_encoding():
    env = egcs.parallel_env("paper")
    env.reset(seed=0, options={"passengers": [(27000.0, 3, 1, 80.0), (27000.0, 5, 7, 70.0)]})
    obs, *_ = env.step({"car_0": Action.UP})  # to floor 2
    vec = obs["car_0"]["observation"]
    assert vec.shape == (3 + 3 * 8,) and vec.dtype == np.float32
    assert list(vec[:3]) == [1500.0, 0.0, 2.0]
    assert list(vec[3:11]) == [0.0] * 8  # car buttons
    assert list(vec[11:19]) == [0, 0, 0, 0, 1, 0, 0, 0]  # up hall buttons
    assert list(vec[19:27]) == [0, 0, 1, 0, 0, 0, 0, 0]  # down hall buttons


def test_masks_follow_the_contract():
    env = egcs.parallel_env("paper")
    obs, _ = env.reset(seed=0, options={"passengers": [(27000.0, 1, 8, 80.0)]})
    assert list(obs["car_0"]["action_mask"]) == [1, 1, 0, 1, 0]  # bottom floor, at rest
    obs, _, _, _, infos = env.step({"car_0": Action.OPEN_UP})
    assert list(obs["car_0"]["action_mask"]) == [1, 1, 0, 1, 0]  # door cycle ended
    assert infos["car_0"]["dt"] == 15.0 and infos["car_0"]["decision"]
    obs, _, _, _, infos = env.step({"car_0": Action.UP})
    assert list(obs["car_0"]["action_mask"]) == [1, 1, 1, 1, 0]  # moving up, at floor 2
    assert infos["car_0"]["dt"] == 5.0


def test_moving_car_masks_and_busy_cars():
    env = make("two_cars_two_floors")
    obs, _ = env.reset(seed=0, options={"passengers": [(27000.0, 1, 2, 80.0)]})
    obs, _, _, _, infos = env.step({"car_0": Action.UP, "car_1": Action.IDLE})
    # car_0 reached the top floor moving up: it may only stop (IDLE) or open serving down.
    assert list(obs["car_0"]["action_mask"]) == [1, 0, 1, 0, 0]
    assert infos["car_0"]["deciding"]


def test_illegal_action_is_a_flagged_noop_or_raises():
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    _, _, _, _, infos = env.step({"car_0": Action.DOWN})  # at the bottom floor
    assert infos["car_0"]["illegal_action"] is True
    strict = egcs.parallel_env("paper", overrides={"env.illegal_action": "raise"})
    strict.reset(seed=0)
    with pytest.raises(ValueError, match="car_0"):
        strict.step({"car_0": Action.DOWN})


@pytest.mark.parametrize("bad", [5, -1, 2.5, "up", None])
def test_action_outside_the_space_raises(bad):
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"car_0.*got"):
        env.step({"car_0": bad})


def test_unknown_agent_raises():
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="car_7"):
        env.step({"car_7": 0})


def test_a_passenger_at_an_idle_cars_floor_gets_a_decision_at_once():
    env = egcs.parallel_env("paper")
    env.reset(seed=0, options={"passengers": [(27003.5, 1, 4, 80.0)]})
    _, _, _, _, infos = env.step({"car_0": Action.IDLE})
    assert infos["car_0"]["time_s"] == 27003.5 and infos["car_0"]["deciding"]


def test_truncation_at_end_s_and_max_cycles_keep_all_cars_to_the_end():
    env = egcs.parallel_env("office_4car", overrides={"env.end_s": 33000})
    obs, _ = env.reset(seed=0)
    policy = RandomPolicy(env, seed=0)
    while env.agents:
        obs, _, terms, truncs, infos = env.step(policy.act(obs, {}))
        assert len(terms) == 4
    assert all(truncs.values()) and not any(terms.values())
    assert infos["car_0"]["time_s"] == 33000.0
    m = env.metrics()
    recount(env.sim, m)
    assert m["undelivered"] > 0

    short = egcs.parallel_env("paper", max_cycles=5)
    short.reset(seed=0)
    steps = 0
    while short.agents:
        short.step({"car_0": 0})
        steps += 1
    assert steps == 5


def test_discount_per_s_and_max_cycles_take_numpy_numbers():
    """In both builds (the compiled episode declares a float and an int)."""
    env = egcs.parallel_env("paper", discount_per_s=np.float32(0.99), max_cycles=np.int64(3))
    env.reset(seed=0)
    _, _, _, _, infos = env.step({"car_0": 3})
    assert infos["car_0"]["discounted_reward"] <= 0.0 and env.episode.max_cycles == 3


@pytest.mark.parametrize("gamma", [0.0, 1.0, "0.99", True])
def test_discount_per_s_must_be_a_number_in_the_open_unit_interval(gamma):
    with pytest.raises(ValueError, match=r"^discount_per_s: must be in \(0, 1\) \(got"):
        egcs.parallel_env("paper", discount_per_s=gamma)


@pytest.mark.parametrize("cycles", [0, 5.5, True, "5"])
def test_max_cycles_must_be_an_integer_of_at_least_one(cycles):
    with pytest.raises(ValueError, match=r"^max_cycles: must be an integer >= 1 or None \(got"):
        egcs.parallel_env("paper", max_cycles=cycles)


def test_render_ansi_and_rgb_array():
    env = make("two_cars_group_persons", render_mode="ansi")
    env.reset(seed=0)
    env.step({"car_0": 3, "car_1": 0})
    text = env.render()
    assert "car_0" in text and "car_1" in text and text.count("\n") == 8 + 1
    img = make("two_cars_group_persons", render_mode="rgb_array")
    img.reset(seed=0)
    frame = img.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


def test_gymnasium_single_agent_view():
    env = gymnasium.make("egcs/Elevator-v0", config="paper", max_cycles=200)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert "action_mask" in obs and info["deciding"] and "time_s" in info
    with pytest.raises(egcs.ConfigError, match="building.cars"):
        gymnasium.make("egcs/Elevator-v0", config="office_4car")


def idle_day(rows, sensing: str) -> list:
    """Every step's (time, observation) of a building whose cars only ever idle."""
    env = egcs.parallel_env(
        "paper",
        overrides={"building.cars": 2, "env.observation": "group", "env.hall_sensing": sensing},
    )
    obs, infos = env.reset(options={"passengers": rows, "end_s": 27100.0})
    seen = [(infos["car_0"]["time_s"], obs["car_0"]["observation"])]
    while env.agents:
        obs, _, _, _, infos = env.step({})
        seen.append((infos["car_0"]["time_s"], obs["car_0"]["observation"]))
    return seen


def test_buttons_reveal_neither_counts_nor_arrivals_at_a_lit_call():
    one = [(27003.0, 5, 1, 80.0)]
    two = one + [(27004.0, 5, 1, 70.0)]  # a second waiter joins the lit call
    a, b = idle_day(one, "buttons"), idle_day(two, "buttons")
    assert [t for t, _ in a] == [t for t, _ in b]  # no wake-up at 27004 under buttons
    assert all(np.array_equal(x, y) for (_, x), (_, y) in zip(a, b, strict=True))
    counted = [t for t, _ in idle_day(two, "counts")]
    assert 27004.0 in counted  # with counts every arrival wakes the idle cars
    layout = egcs.parallel_env("office_4car", overrides={"env.hall_sensing": "buttons"})
    assert not [n for n in layout.observe.layout if "count" in n]


def test_buttons_call_age_restarts_when_a_car_leaves_people_waiting():
    rows = [(27000.0, 1, 8, 80.0), (27000.0, 1, 8, 80.0)]  # two wait, one fits
    ages = {}
    for sensing in ("counts", "buttons"):
        env = egcs.parallel_env(
            "paper",
            overrides={
                "car.capacity_persons": 1,
                "env.observation": "group",
                "env.hall_sensing": sensing,
            },
        )
        env.reset(options={"passengers": rows})
        obs, *_ = env.step({"car_0": Action.OPEN_UP})  # boards one; doors close at 27015
        x = dict(zip(env.observe.layout, obs["car_0"]["observation"], strict=True))
        ages[sensing] = x["hall_up_age_1"]
        # a car load is one person: one rider is 1 / (1 + 1); free, at rest at floor 1
        assert (x["persons"], x["busy_left"], x["first_stop"]) == (0.5, 0.0, 0.0)
        if sensing == "counts":  # one waits: 1 / (1 + 1)
            assert x["hall_up_count_1"] == 0.5 and "hall_up_left_1" not in x
        else:  # the car left with its one rider: (1 + 1) / (1 + 1 + 1)
            assert x["hall_up_left_1"] == np.float32(2 / 3) and x["hall_down_left_1"] == 0.0
    assert ages["counts"] == np.float32(15.0 / (15.0 + 300.0))  # the oldest waiter's wait
    assert ages["buttons"] == 0.0  # pressed anew as the car left


def test_buttons_forget_who_was_left_behind_once_the_call_lights_by_an_arrival():
    # One fits: A rides at once, B is left behind (the call lights anew, left with 1),
    # and rides next. C lights the dark call at 27400 by arriving: nobody was left.
    from baselines import make_policy

    rows = [(27000.0, 1, 8, 80.0), (27000.0, 1, 8, 80.0), (27400.0, 1, 8, 80.0)]
    overrides = {
        "car.capacity_persons": 1,
        "env.observation": "group",
        "env.hall_sensing": "buttons",
    }
    env = egcs.parallel_env("paper", overrides=overrides)
    obs, infos = env.reset(options={"passengers": rows})
    policy = make_policy("collective", env)
    seen = {}
    while env.agents:
        x = dict(zip(env.observe.layout, obs["car_0"]["observation"], strict=True))
        seen[infos["car_0"]["time_s"]] = (x["hall_up_1"], x["hall_up_left_1"])
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
    assert seen[27015.0] == (1.0, np.float32(2 / 3))  # B left behind by a car of one
    dark = [t for t in seen if 27015.0 < t < 27400.0 and not seen[t][0]]
    assert dark and all(seen[t] == (0.0, 0.0) for t in dark)  # B rode: the call is dark
    assert seen[27400.0] == (1.0, 0.0)  # C lit it


def test_group_holds_the_lean_encoding_and_what_else_the_heuristics_read():
    for sensing, halls in (("counts", set()), ("buttons", {"hall_up_left", "hall_down_left"})):
        overrides = {"env.hall_sensing": sensing}
        lean = egcs.parallel_env(
            "office_4car", overrides={**overrides, "env.observation": "group_lean"}
        )
        full = egcs.parallel_env("office_4car", overrides=overrides)
        added = set(full.observe.layout) - set(lean.observe.layout)
        own = ("persons", "busy_left", "first_stop")
        expected = {f"{p}{x}" for p in ("", "other_1_", "other_2_", "other_3_") for x in own}
        expected |= {f"{h}_{k}" for h in halls for k in range(1, 9)}
        assert set(lean.observe.layout) <= set(full.observe.layout) and added == expected
        counts = 2 * 8 if sensing == "counts" else 0
        assert len(lean.observe.layout) == 4 * (9 + 8) + 4 * 8 + 2 + counts  # as before


def test_group_shows_how_long_each_other_car_is_held_and_where_it_can_stop():
    # Car 0 opens at the lobby (15 s doors); car 1 idles 10 s and decides with 5 s of car
    # 0's door cycle left: 5 / (5 + 15) for busy_left, doors_left 5 / 15; its rider is
    # 1 / (1 + 20) of a 20-person car load (1500 kg). Car 0 sets off up at 27015; an
    # arrival at 27017 wakes car 1 while car 0 is between floors 1 and 2, past its
    # decision point: the first floor it can still stop at is 2, (2 - 1) / (8 - 1).
    overrides = {"building.cars": 2, "env.observation": "group"}
    env = egcs.parallel_env("paper", overrides=overrides)
    env.reset(options={"passengers": [(27000.0, 1, 8, 80.0), (27017.0, 3, 1, 80.0)]})
    obs, _, _, _, infos = env.step({"car_0": Action.OPEN_UP, "car_1": Action.IDLE})
    assert infos["car_1"]["time_s"] == 27010.0 and infos["car_1"]["deciding"]
    x = dict(zip(env.observe.layout, obs["car_1"]["observation"], strict=True))
    assert x["other_1_busy_left"] == np.float32(0.25)
    assert x["other_1_doors_left"] == np.float32(5 / 15)
    assert x["other_1_persons"] == np.float32(1 / 21)
    assert (x["busy_left"], x["persons"], x["other_1_first_stop"]) == (0.0, 0.0, 0.0)
    obs, _, _, _, infos = env.step({"car_1": Action.IDLE})
    assert infos["car_0"]["time_s"] == 27015.0 and infos["car_0"]["deciding"]
    obs, _, _, _, infos = env.step({"car_0": Action.UP, "car_1": Action.IDLE})
    assert infos["car_1"]["time_s"] == 27017.0 and not infos["car_0"]["deciding"]
    x = dict(zip(env.observe.layout, obs["car_1"]["observation"], strict=True))
    assert x["other_1_moving_up"] == 1.0 and x["other_1_position"] == np.float32(0.4 / 7)
    assert x["other_1_first_stop"] == np.float32(1 / 7) and x["other_1_busy_left"] == 0.0


def test_group_eta_gives_each_car_its_estimated_arrival_at_every_lit_call():
    # A boards car 0 at the lobby for floor 8 (15 s doors); B calls down at floor 5, C up
    # at floor 3 at 27005, which wakes car 1 (idle at the lobby) with 10 s of car 0's door
    # cycle left. Car 0's collective route runs up through floor 3 (10 s + 2 floors × 5 s)
    # to its rider's floor 8, then, after a 15 s stop, back down to 5: 10 + 35 + 15 + 15
    # = 75 s; car 1 needs 2 and 4 floors × 5 s. Each reads 100 s / (t + 100 s); every
    # unlit call reads 0.
    overrides = {"building.cars": 2, "env.observation": "group_eta"}
    env = egcs.parallel_env("paper", overrides=overrides)
    rows = [(27000.0, 1, 8, 80.0), (27000.0, 5, 1, 70.0), (27005.0, 3, 6, 70.0)]
    env.reset(options={"passengers": rows})
    obs, _, _, _, infos = env.step({"car_0": Action.OPEN_UP, "car_1": Action.IDLE})
    assert infos["car_1"]["time_s"] == 27005.0 and infos["car_1"]["deciding"]
    x = dict(zip(env.observe.layout, obs["car_1"]["observation"], strict=True))
    etas = {name: v for name, v in x.items() if "eta_" in name and v}
    assert etas == {
        "eta_up_3": np.float32(100 / 110),
        "eta_down_5": np.float32(100 / 120),
        "other_1_eta_up_3": np.float32(100 / 120),
        "other_1_eta_down_5": np.float32(100 / 175),
    }
    assert sum(1 for name in x if name.startswith("eta_")) == 2 * 8
    lean = egcs.parallel_env("paper", overrides={**overrides, "env.observation": "group_lean"})
    assert [n for n in env.observe.layout if "eta_" not in n] == lean.observe.layout
    # the state holds every car's block as its own observation has it, arrivals included
    own, halls = env.observe.own, env.observe.hall - env.observe.own
    assert env.state_space.shape == (2 * own + halls + 2,)
    state = env.state()
    for i, agent in enumerate(("car_0", "car_1")):
        assert np.array_equal(state[i * own : (i + 1) * own], obs[agent]["observation"][:own])
    with pytest.raises(ValueError, match=r"env\.observation: group_eta .*\(got 'group_eta'\)"):
        egcs.load_config("up_peak_dcs", overrides={"env.observation": "group_eta"})
    with pytest.raises(ValueError, match=r"env\.observation: group_eta .*\(got 'group_eta'\)"):
        egcs.parallel_env(egcs.load_config("up_peak_dcs"), observation=EtaGroupObservation)


def test_discounted_reward_is_the_exact_integral_within_the_step():
    # A door cycle of 15 s at the lobby with one rider inside and one waiting at floor 5:
    # 2 persons for 15 s; discounted, ∫_0^15 2·γ^x dx = 2(1 - γ^15)/(-ln γ).
    g = 0.99
    rows = [(27000.0, 1, 8, 80.0), (27000.0, 5, 1, 70.0)]
    env = egcs.parallel_env("paper", discount_per_s=g)
    env.reset(options={"passengers": rows})
    _, rewards, _, _, infos = env.step({"car_0": Action.OPEN_UP})
    assert rewards["car_0"] == -30.0
    beta = -np.log(g)
    exact = -2 * (1 - g**15) / beta
    assert infos["car_0"]["discounted_reward"] == pytest.approx(exact, rel=1e-12)
    # squared waits grow as x²: ∫_0^15 2x·γ^x dx for the one waiting
    env = egcs.parallel_env("paper", discount_per_s=g, overrides={"env.reward": "squared_waiting"})
    env.reset(options={"passengers": rows})
    _, rewards, _, _, infos = env.step({"car_0": Action.OPEN_UP})
    assert rewards["car_0"] == -225.0
    exact = -2 * ((1 - g**15) / beta**2 - 15 * g**15 / beta)
    assert infos["car_0"]["discounted_reward"] == pytest.approx(exact, rel=1e-12)
    with pytest.raises(ValueError, match="discount_per_s"):
        egcs.parallel_env("paper", discount_per_s=1.0)


def test_a_tail_weighted_reward_adds_squared_waits_over_twice_the_tail():
    # the same door cycle: the one waiting costs 15 s + 15² / (2 × 30 s) = 18.75 s, and
    # discounted the waiting integral plus the squared one over 60 s
    from egcs.rewards import tail_weighted

    g, beta = 0.99, -np.log(0.99)
    rows = [(27000.0, 1, 8, 80.0), (27000.0, 5, 1, 70.0)]
    env = egcs.parallel_env("paper", reward=tail_weighted(30.0), discount_per_s=g)
    env.reset(options={"passengers": rows})
    _, rewards, _, _, infos = env.step({"car_0": Action.OPEN_UP})
    assert rewards["car_0"] == -18.75
    waiting = (1 - g**15) / beta
    squared = 2 * ((1 - g**15) / beta**2 - 15 * g**15 / beta)
    exact = -(waiting + squared / 60.0)
    assert infos["car_0"]["discounted_reward"] == pytest.approx(exact, rel=1e-12)
    with pytest.raises(egcs.ConfigError, match=r"^tail_s: must be > 0 \(got 0\.0\)$"):
        tail_weighted(0.0)
    # with an energy weight the kWh are counted once, with the waiting
    energy = {"env.energy_weight_s_per_kwh": 500.0}
    env = egcs.parallel_env("paper", reward=tail_weighted(30.0), overrides=energy)
    env.reset(options={"passengers": rows})
    env.step({"car_0": Action.OPEN_UP})
    env.step({"car_0": Action.UP})
    sim = env.unwrapped.sim
    waiting = sim.waiting_person_s + 500.0 * sim.energy_kwh()
    assert sim.energy_kwh() > 0
    assert env.unwrapped.cost(sim) == pytest.approx(waiting + sim.squared_wait_s2 / 60.0, rel=1e-12)


def test_riding_weighs_the_riders_seconds_on_top_of_a_waiting_cost():
    # the same door cycle, one rider and one waiting for 15 s: riding at half weight adds
    # 7.5 s to the 15 s of waiting (18.75 s tail-weighted), and the same discounted
    from egcs.rewards import REWARDS, tail_weighted, with_riding

    g, beta = 0.99, -np.log(0.99)
    rows = [(27000.0, 1, 8, 80.0), (27000.0, 5, 1, 70.0)]
    integral = (1 - g**15) / beta  # one person for 15 s, discounted
    squared = 2 * ((1 - g**15) / beta**2 - 15 * g**15 / beta)
    for cost, reward, exact in [
        (REWARDS["waiting"], -22.5, -1.5 * integral),
        (tail_weighted(30.0), -26.25, -(1.5 * integral + squared / 60.0)),
    ]:
        env = egcs.parallel_env("paper", reward=with_riding(cost, 0.5), discount_per_s=g)
        env.reset(options={"passengers": rows})
        _, rewards, _, _, infos = env.step({"car_0": Action.OPEN_UP})
        assert rewards["car_0"] == reward
        assert infos["car_0"]["discounted_reward"] == pytest.approx(exact, rel=1e-12)
    # at weight 1 on waiting it is the system cost, energy counted once, discounted too
    energy = {"env.energy_weight_s_per_kwh": 500.0}
    reward = with_riding(REWARDS["waiting"], 1.0)
    env = egcs.parallel_env("paper", reward=reward, discount_per_s=g, overrides=energy)
    env.reset(options={"passengers": rows})
    _, rewards, _, _, infos = env.step({"car_0": Action.OPEN_UP})
    system = egcs.parallel_env("paper", discount_per_s=g, overrides=energy)
    system.reset(options={"passengers": rows})
    _, expected, _, _, expected_infos = system.step({"car_0": Action.OPEN_UP})
    for e in (env, system):
        e.step({"car_0": Action.UP})
    assert env.unwrapped.sim.energy_kwh() > 0
    assert rewards["car_0"] == pytest.approx(expected["car_0"], rel=1e-12)
    discounted = infos["car_0"]["discounted_reward"]
    assert discounted == pytest.approx(expected_infos["car_0"]["discounted_reward"], rel=1e-12)
    sim = env.unwrapped.sim
    for cost in ("cost", "discounted_cost"):
        value = getattr(env.unwrapped, cost)(sim)
        assert value == pytest.approx(getattr(system.unwrapped, cost)(system.unwrapped.sim))
    for weight in (0.0, 1.5):
        message = rf"^ride_weight: must be in \(0, 1\] \(got {weight}\)$"
        with pytest.raises(egcs.ConfigError, match=message):
            with_riding(REWARDS["waiting"], weight)
