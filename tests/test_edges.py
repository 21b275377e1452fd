"""One test per defect found in review (issue 7), each against the contract's words."""

from __future__ import annotations

import gc
import math
import weakref
from pathlib import Path

import numpy as np
import pytest
from conftest import recount

import egcs
from baselines import make_policy, run_episode
from baselines.evaluate import beats_threshold, summarise
from egcs.config import CONFIG_DIR, ConfigError, bundled_configs
from egcs.metrics import METRIC_KEYS, records
from egcs.sim import Action, Direction, Simulator
from egcs.traffic import Passengers, generate


def test_bundled_configs_live_inside_the_package():
    # A wheel ships egcs/ and nothing beside it; `make wheel-check` installs a real one.
    package = Path(egcs.__file__).resolve().parent
    assert package / "configs" == CONFIG_DIR
    assert all(path.parent == CONFIG_DIR for path in bundled_configs().values())
    top = package.parent / "configs"
    if top.exists():  # in a checkout: the folder users look in is the same one
        assert top.resolve() == CONFIG_DIR


@pytest.mark.parametrize(
    "config, overrides",
    [
        ("paper", {"traffic.start_s": 32400}),
        ("paper", {"env.end_s": 36000}),
        ("crites_barto", {"traffic.start_s": 60000}),
        ("up_peak", {"env.end_s": 31000}),
        ("paper", {"traffic.profile": "uniform", "traffic.duration_s": 7200, "env.end_s": 30000}),
    ],
)
def test_generated_days_respect_their_window(config, overrides):
    cfg = egcs.load_config(config, overrides)
    day = generate(cfg, np.random.default_rng(0))
    assert len(day) > 0
    assert day.time_s.min() >= cfg.traffic.start_s and day.time_s.max() < cfg.env.end_s


def test_a_day_that_starts_late_keeps_the_reward_identity():
    env = egcs.parallel_env("paper", overrides={"traffic.start_s": 32400})
    m = run_episode(env, make_policy("naive", env, seed=0), seed=0)
    assert m["delivered"] == m["passengers"] > 0
    assert m["episode_return"] == pytest.approx(-m["sum_total_s"], rel=1e-12)
    assert m["system_person_s"] == pytest.approx(m["sum_total_s"], rel=1e-12)


def test_a_window_served_early_ends_by_truncation_not_termination():
    """Its one passenger is delivered 550 s before the window ends: more would come in
    the real day, so the cars idle on to the window's end, and the episode truncates."""
    env = egcs.parallel_env("paper")
    rider = Passengers.from_columns([27000.0], [1], [5], [75.0])
    window = {"passengers": rider, "start_s": 27000, "end_s": 27600}
    obs, infos = env.reset(seed=0, options=window)
    policy = make_policy("naive", env, seed=0)
    served_s, total_return = None, 0.0
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step(policy.act(obs, infos))
        total_return += rewards["car_0"]
        assert not terms["car_0"]
        if served_s is None and env.metrics()["delivered"] == 1:
            served_s = infos["car_0"]["time_s"]
    assert served_s == 27050.0
    assert truncs["car_0"] and infos["car_0"]["time_s"] == 27600.0
    m = env.metrics()
    assert (m["passengers"], m["delivered"], m["sum_total_s"]) == (1, 1, 35.0)
    assert total_return == -35.0


def test_the_same_day_cut_to_a_window_by_reset_options():
    env = egcs.parallel_env("paper")
    env.reset(seed=3)
    whole = env.passengers
    obs, infos = env.reset(seed=3, options={"start_s": 32400, "end_s": 36000})
    assert infos["car_0"]["time_s"] == 32400.0
    window = env.passengers
    keep = (whole.time_s >= 32400) & (whole.time_s < 36000)
    assert np.array_equal(window.time_s, whole.time_s[keep])
    assert np.array_equal(window.weight_kg, whole.weight_kg[keep])
    policy = make_policy("naive", env, seed=3)
    while env.agents:
        obs, _, terms, truncs, infos = env.step(policy.act(obs, infos))
        assert not any(terms.values())  # a window never terminates: more would come
    assert all(truncs.values()) and infos["car_0"]["time_s"] == 36000.0
    m = env.metrics()
    assert m["passengers"] == len(window)
    recount(env.unwrapped.sim, m)
    assert m["episode_return"] == pytest.approx(-m["system_person_s"], rel=1e-12)
    _, infos = env.reset(seed=3, options={"start_s": 50000})
    assert infos["car_0"]["time_s"] == 50000.0 and env.end_s == 86400.0
    assert env.passengers.time_s.min() >= 50000


@pytest.mark.parametrize(
    "options, message",
    [
        ({"start_s": -1}, "options.start_s: must be a number >= 0 (got -1)"),
        ({"start_s": 40000, "end_s": 30000}, "options.end_s: must be a finite time after"),
        ({"end_s": "noon"}, "options.end_s: must be a number >= 0 (got 'noon')"),
    ],
)
def test_bad_windows_are_one_line_errors(options, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        egcs.parallel_env("paper").reset(seed=0, options=options)


def test_capacity_below_the_heaviest_generated_passenger_is_refused():
    with pytest.raises(ConfigError, match=r"car.capacity_kg: must be at least 180"):
        egcs.load_config("paper", {"car.capacity_kg": 120})
    # a CSV day is checked row by row instead, so a light day may use a small car
    cfg = egcs.load_config("paper", {"car.capacity_kg": 120, "traffic.profile": "csv",
                                     "traffic.path": "day.csv"})  # fmt: skip
    assert cfg.car.capacity_kg == 120


def test_generated_streams_are_checked_like_csv_ones(monkeypatch):
    import egcs.traffic as traffic

    def too_heavy(config, rng):
        return Passengers.from_rows([(27000.0, 1, 2, 80.0), (27001.0, 1, 3, 1600.0)])

    monkeypatch.setattr(traffic, "three_peak", too_heavy)
    with pytest.raises(ConfigError, match="traffic.profile three_peak: row 2: weight_kg"):
        generate(egcs.load_config("paper"), np.random.default_rng(0))


def test_door_time_zero_is_refused_and_opening_for_ever_still_moves_the_clock():
    with pytest.raises(ConfigError, match=r"car.door_time_s: must be a number > 0 \(got 0\)"):
        egcs.load_config("paper", {"car.door_time_s": 0})
    # even a door cycle below the clock's resolution moves it
    env = egcs.parallel_env("paper", overrides={"car.door_time_s": 1e-15, "env.end_s": 86400})
    env.reset(options={"passengers": [(80000.0, 8, 1, 70.0)], "start_s": 79000.0})
    last = env.unwrapped.sim.time
    for _ in range(1000):
        _, _, _, _, infos = env.step({"car_0": Action.OPEN_UP})
        assert infos["car_0"]["dt"] > 0 and infos["car_0"]["time_s"] > last
        last = infos["car_0"]["time_s"]


def test_a_step_without_time_is_followed_by_one_with_time():
    # constant kinematics: a moving car told IDLE stops where it is at no cost (dt = 0)
    env = egcs.parallel_env("paper", overrides={"building.cars": 3})
    obs, infos = env.reset(options={"passengers": [(27000.0, 8, 1, 70.0)]})
    dts = []
    for k in range(200):
        action = Action.UP if k % 2 == 0 else Action.IDLE  # go, stop, go, stop ...
        _, _, _, _, infos = env.step(dict.fromkeys(env.possible_agents, int(action)))
        dts.append(infos["car_0"]["dt"])
    assert 0.0 in dts
    assert all(a > 0 or b > 0 for a, b in zip(dts, dts[1:], strict=False))


def _served_waits(policy: str, rows, **overrides):
    env = egcs.parallel_env("paper", overrides=overrides or None, trace=True)
    run_episode(env, make_policy(policy, env, seed=0), options={"passengers": rows})
    sim = env.unwrapped.sim
    return [b - a for a, b in zip(sim.arrival_s, sim.board_s, strict=True)], sim


@pytest.mark.parametrize("policy", ["naive", "collective", "eta"])
def test_a_call_at_the_cars_own_floor_is_served_first(policy):
    waits, _ = _served_waits(
        policy, [(27100.0, 5, 8, 80.0), (27100.0, 2, 1, 80.0)], **{"car.start_floors": 5}
    )
    assert waits[0] == 0.0  # the 5 -> 8 passenger boards at once


@pytest.mark.parametrize("policy", ["naive", "collective", "eta"])
def test_a_full_car_does_not_stop_for_a_call_it_cannot_take(policy):
    rows = [(27100.0, 1, 8, 80.0), (27101.0, 4, 6, 70.0)]
    _, sim = _served_waits(policy, rows, **{"car.capacity_persons": 1})
    stops = [
        floor for t, car, floor, what, _ in sim.trace if what == "stop" and t < sim.alight_s[0]
    ]
    assert 4 not in stops
    assert sim.alight_s[0] - sim.arrival_s[0] == 50.0  # 15 s doors + 7 floors, no stop


def test_simulator_act_validates_like_the_env(paper):
    sim = Simulator(paper, Passengers.from_rows([(27000.0, 1, 8, 80.0)]))
    sim.advance(paper.env.end_s)
    with pytest.raises(ValueError, match="DOWN is not allowed for car 0"):
        sim.act(0, Action.DOWN)  # at the bottom floor
    with pytest.raises(ValueError, match=r"car must be an index in 0..0 \(got 3\)"):
        sim.act(3, Action.IDLE)
    with pytest.raises(ValueError, match=r"action must be an integer in 0..4 \(got 7\)"):
        sim.act(0, 7)
    sim.act(0, Action.UP)
    with pytest.raises(ValueError, match="car 0 is not at a decision point"):
        sim.act(0, Action.UP)  # twice for one decision
    assert sim.n_deciding == 0
    for _ in range(6):
        sim.advance(paper.env.end_s)
        sim.act(0, Action.UP)
    sim.advance(paper.env.end_s)
    assert sim.cars[0].floor == 8
    with pytest.raises(ValueError, match="UP is not allowed"):
        sim.act(0, Action.UP)  # past the top floor


@pytest.mark.parametrize("good", [Action.UP, 3, np.int64(3), np.int8(3), np.array(3)])
def test_simulator_act_takes_any_integer(paper, good):
    """As ``step`` does, in the compiled build too (which checks the declared types)."""
    sim = Simulator(paper, Passengers.from_rows([(27000.0, 1, 8, 80.0)]))
    sim.advance(paper.env.end_s)
    sim.act(np.int64(0), good)
    assert sim.cars[0].motion == Direction.UP
    with pytest.raises(ValueError, match=r"act: car must be an index in 0..0 \(got '0'\)"):
        sim.act("0", good)
    with pytest.raises(ValueError, match=r"act: action must be an integer in 0..4 \(got 3.0\)"):
        sim.act(0, 3.0)


@pytest.mark.parametrize("bad", [3.0, True, np.float32(3), np.bool_(True), np.array([3]), "3"])
def test_actions_outside_the_space_raise(bad):
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\['car_0'\]: must be an integer in 0..4"):
        env.step({"car_0": bad})


@pytest.mark.parametrize("agent", [0, "car_9", None])
def test_an_unknown_agent_raises_in_one_line(agent):
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=rf"^actions: unknown agent {agent!r} \(got"):
        env.step({agent: 0})


@pytest.mark.parametrize("number", [np.int64, np.float32, int])
def test_a_custom_cost_may_return_any_real_number(number):
    """A step's reward is minus the cost's increase, whatever kind of number the cost
    function gives (the compiled episode declares a float)."""
    env = egcs.parallel_env("paper", reward=lambda sim: number(int(sim.time)))  # s, whole
    naive = make_policy("naive", env)
    obs, infos = env.reset(seed=0, options={"start_s": 28800.0, "end_s": 30600.0})
    returns = 0.0
    while env.agents:
        obs, rewards, _, _, infos = env.step(naive.act(obs, infos))
        returns += rewards["car_0"]
        assert type(rewards["car_0"]) is float
    assert returns == -(30600 - 28800) == env.metrics()["episode_return"]


@pytest.mark.parametrize("good", [3, np.int64(3), np.int8(3), np.array(3)])
def test_integer_actions_are_accepted(good):
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    _, _, _, _, infos = env.step({"car_0": good})
    assert infos["car_0"]["decision"] and not infos["car_0"]["illegal_action"]


def test_a_busy_cars_action_is_ignored_even_with_illegal_action_raise():
    env = egcs.parallel_env("paper", overrides={"building.cars": 2, "env.illegal_action": "raise"})
    obs, infos = env.reset(options={"passengers": [(27000.0, 1, 8, 80.0)]})
    _, _, _, _, infos = env.step({"car_0": Action.OPEN_UP, "car_1": Action.IDLE})
    # car_1 idles at floor 1 and is woken while car_0's doors are still open
    busy = [a for a in env.possible_agents if not infos[a]["deciding"]]
    assert busy == ["car_0"]
    _, _, _, _, infos = env.step({"car_0": Action.DOWN, "car_1": Action.IDLE})
    assert infos["car_0"]["illegal_action"] and not infos["car_0"]["decision"]
    with pytest.raises(ValueError, match="car_1.*DOWN is masked"):
        env.step({"car_0": Action.UP, "car_1": Action.DOWN})  # a deciding car still raises


def test_an_env_and_its_day_are_freed():
    env = egcs.parallel_env("office_4car")
    env.reset(seed=0)
    env.observation_space("car_0"), env.action_space("car_1")
    ref = weakref.ref(env)
    del env
    gc.collect()
    assert ref() is None


def test_with_patience_the_reward_sums_to_minus_system_person_seconds():
    env = egcs.parallel_env("office_4car", overrides={"traffic.patience_s": 60.0})
    m = run_episode(env, make_policy("naive", env, seed=0), seed=0)
    assert m["abandoned"] > 0
    assert m["episode_return"] == pytest.approx(-m["system_person_s"], rel=1e-12)
    # system_person_s recounted from the records: everyone's time inside, however it ended
    inside = 0.0
    for r in records(env.unwrapped.sim):
        end = {"delivered": r["alight_s"], "abandoned": r["time_s"] + r["wait_s"]}
        inside += end.get(r["status"], m["sim_end_s"]) - r["time_s"]
    assert m["system_person_s"] == pytest.approx(inside, rel=1e-12)
    assert m["system_person_s"] > m["sum_total_s"]  # the abandoned count too


def _metrics(mean_total_s: float, undelivered: int = 0) -> dict:
    m = dict.fromkeys(METRIC_KEYS, 1.0)
    m.update(mean_total_s=mean_total_s, undelivered=undelivered)
    return m


def test_a_policy_that_strands_people_beats_nothing_and_no_seed_is_dropped():
    assert beats_threshold([_metrics(10.0), _metrics(12.0)], threshold_s=20.0)
    assert not beats_threshold([_metrics(10.0), _metrics(12.0, undelivered=3)], threshold_s=20.0)
    assert not beats_threshold([_metrics(10.0), _metrics(math.nan)], threshold_s=20.0)
    summary = summarise([_metrics(10.0), _metrics(math.nan)])
    assert math.isnan(summary["mean"]["mean_total_s"])  # not 10.0: seed 2 counts too
    assert summary["mean"]["undelivered"] == 0.0


@pytest.mark.parametrize("policy", ["collective", "eta"])
def test_an_empty_car_keeps_its_sweep_before_a_call_behind_it(policy):
    # The rider 1 -> 3 alights at T0 + 25; at T0 + 20 calls came at 3 (down) and 6 (up).
    # The empty car, going up, carries on to 6 and takes the down call on its way back.
    t0 = 27100.0
    rows = [(t0, 1, 3, 80.0), (t0 + 20, 3, 1, 80.0), (t0 + 20, 6, 8, 80.0)]
    waits, sim = _served_waits(policy, rows)
    assert sim.board_s[2] == t0 + 40 + 15  # door cycle at 3 ends at T0 + 40, 3 floors up
    assert sim.board_s[1] > sim.board_s[2]
