"""Destination control (DESIGN.md §9): assignment at registration, boarding only the
assigned car, the dispatcher agent, and the heuristics and vector envs in this mode."""

from __future__ import annotations

import numpy as np
import pytest
import supersuit as ss
from conftest import T0, check_building, make_config, recount
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import egcs
from baselines import make_policy, run_episode
from egcs.assign import DISPATCHER, etd, etd_cost, nearest
from egcs.cli import main
from egcs.config import ConfigError
from egcs.metrics import json_safe, records
from egcs.routes import Stop
from egcs.sim import Action, BuildingView, Direction, Simulator
from egcs.traffic import Passengers
from egcs.wrappers import DispatcherOnly

IDLE, OU, OD, U, D = (int(a) for a in Action)
DCS = {"building.hall_calls": "destination"}
SMALL_DAY = {"traffic.profile": "uniform", "traffic.rate_per_s": 0.05, "traffic.duration_s": 600}


def play(config, rows, plans: dict[int, list[int]], cars: list[int]) -> Simulator:
    """Run ``rows`` with ``assigner: agent``: the k-th registering passenger gets car
    ``cars[k]``; car i takes ``plans[i]`` in order at its decision points from T0 on
    (IDLE before T0 and once its plan is spent)."""
    sim = Simulator(config, Passengers.from_rows(rows), trace=True)
    plans = {i: list(p) for i, p in plans.items()}
    assignments = list(cars)
    end = config.env.end_s
    for _ in range(1000):
        if sim.registering is not None:
            sim.assign(assignments.pop(0))
        for i in sim.deciding:
            plan = plans.get(i, [])
            sim.act(i, plan.pop(0) if plan and sim.time >= T0 else IDLE)
        if sim.done or sim.time >= end:
            return sim
        sim.advance(end)
    raise AssertionError("scripted run did not finish")


def two_cars():
    return make_config(building__cars=2, **{"building.hall_calls": "destination"}).replace(
        {"env.assigner": "agent"}
    )


def test_a_passenger_boards_the_assigned_car_even_when_another_opens_first():
    """P (1 -> 5 at T0) is given car 1. Car 0 opens up at the lobby at T0 and leaves
    without them; car 1, idle, wakes at T0 + 10 (idle_max_s), opens and takes P: wait 10
    s, doors until T0 + 25, then 4 floors at 5 s: alights at T0 + 45. Q (1 -> 3 at T0 +
    12) is given car 0, whose doors are still open (T0 .. T0 + 15) with nobody of its own
    waiting ahead: Q boards car 0 at once."""
    rows = [(T0, 1, 5, 80.0), (T0 + 12.0, 1, 3, 70.0)]
    sim = play(two_cars(), rows, {0: [OU, U, U, OU], 1: [IDLE, OU, U, U, U, U, OU]}, cars=[1, 0])
    assert sim.car_of == [1, 0]
    assert sim.board_s == [T0 + 10.0, T0 + 12.0]
    assert sim.alight_s == [T0 + 45.0, T0 + 25.0]  # car 0: doors end T0 + 15, 2 floors up
    assert [r["car"] for r in records(sim)] == [1, 0]
    opened = [(t, c) for t, c, f, what, _ in sim.trace if what == "open" and f == 1]
    assert opened[:2] == [(T0, 0), (T0 + 10.0, 1)]


def test_a_full_assigned_car_leaves_its_passenger_waiting_for_its_next_trip():
    """Two passengers given car 0, which holds one person: the first boards, the second
    waits (car 1, open at the lobby too, never takes them) and boards on car 0's next
    visit."""
    cfg = two_cars().replace({"car.capacity_persons": 1})
    rows = [(T0, 1, 2, 100.0), (T0 + 1.0, 1, 2, 100.0)]
    plans = {0: [OU, U, OD, D, OU, U, OD], 1: [OU]}
    sim = play(cfg, rows, plans, cars=[0, 0])
    # car 0: doors T0..T0+15 (the second arrives and does not fit), up 5 s, doors at 2
    # until T0 + 35, down 5 s, opens at the lobby at T0 + 40; car 1's doors there were
    # open T0..T0+15 for nobody
    assert sim.board_s == [T0, T0 + 40.0] and sim.car_of == [0, 0]


def test_the_assigner_must_be_asked_before_time_moves_on():
    sim = Simulator(two_cars(), Passengers.from_rows([(T0, 1, 5, 80.0)]))
    while sim.registering is None:  # idle cars wake every idle_max_s until P registers
        for i in sim.deciding:
            sim.act(i, IDLE)
        sim.advance(T0 + 100.0)
    assert sim.registering == 0 and sim.time == T0 and not sim.deciding
    with pytest.raises(ValueError, match="assign passenger 0 to a car first"):
        sim.advance(T0 + 100.0)
    with pytest.raises(ValueError, match=r"car must be an index in 0..1 \(got 2\)"):
        sim.assign(2)
    sim.assign(1)
    with pytest.raises(ValueError, match="no passenger is registering"):
        sim.assign(1)


def test_etd_counts_the_delay_to_riders_and_nearest_counts_floors():
    """At T0 + 20 car 0 is at its decision point at 2, carrying R (1 -> 8); car 1 rests at
    8. For a passenger 4 -> 7, car 0 would stop at 4 (10 s away), dwell 15 s, reach 7 at
    40 s and delay R by two door cycles (30 s): 70 s. Car 1 would come down 4 floors
    (20 s), dwell, go up 3 (15 s): 50 s, delaying nobody. etd picks car 1, nearest the car
    2 floors away."""
    cfg = two_cars().replace({"car.start_floors": [1, 8]})
    sim = Simulator(cfg, Passengers.from_rows([(T0, 1, 8, 80.0)]))
    plan = [OU, U]
    while sim.time < T0 + 20.0:
        if sim.registering is not None:
            sim.assign(0)
        for i in sim.deciding:
            sim.act(i, plan.pop(0) if i == 0 and sim.time >= T0 else IDLE)
        sim.advance(T0 + 20.0)
    view = BuildingView(sim)
    car0, car1 = view.car(0), view.car(1)
    assert (car0.floor, car0.deciding, car0.persons, car1.floor) == (2, True, 1, 8)
    pickup, drop = Stop(4, Direction.UP), Stop(7, Direction.UP)
    assert etd_cost(view, car0, pickup, drop, view.assigned(0)) == 70.0
    assert etd_cost(view, car1, pickup, drop, view.assigned(1)) == 50.0
    assert etd(view, 4, 7) == 1 and nearest(view, 4, 7) == 0


def test_heuristic_cars_play_the_dispatcher_as_etd_would():
    """collective under ``assigner: agent`` (its dispatcher choosing by etd) lives the same
    day as under ``assigner: etd``."""
    cfg = egcs.load_config("office_4car", {**DCS, "env.end_s": 36000.0})
    days = []
    for assigner in ("etd", "agent"):
        env = egcs.parallel_env(cfg.replace({"env.assigner": assigner}))
        metrics = run_episode(env, make_policy("collective", env), seed=2)
        days.append((metrics, json_safe(records(env.sim))))  # NaN as None, to compare
    (m_etd, r_etd), (m_agent, r_agent) = days
    assert r_etd == r_agent and m_etd["delivered"] > 500


def make(assigner: str, **kwargs):
    overrides = {**SMALL_DAY, **DCS, "building.cars": 3, "env.assigner": assigner}
    return egcs.parallel_env("paper", overrides=overrides, **kwargs)


@pytest.mark.parametrize("assigner", ["etd", "agent"])
def test_pettingzoo_apis_in_destination_mode(assigner):
    parallel_api_test(make(assigner), num_cycles=400)
    overrides = {**SMALL_DAY, **DCS, "building.cars": 3, "env.assigner": assigner}
    api_test(egcs.env(config="paper", overrides=overrides), num_cycles=200)
    parallel_seed_test(lambda: make(assigner))


def test_the_dispatcher_agent_spaces_infos_and_errors():
    env = make("agent")
    assert env.possible_agents == ["car_0", "car_1", "car_2", DISPATCHER]
    assert env.action_space(DISPATCHER).n == 3
    assert env.observation_space(DISPATCHER) is env.observation_space(DISPATCHER)
    obs, infos = env.reset(seed=0)
    steps = 0
    while not infos[DISPATCHER]["deciding"]:
        obs, _, _, _, infos = env.step({})
        steps += 1
    pid = env.sim.registering
    info = infos[DISPATCHER]
    assert (info["origin"], info["destination"]) == (env.sim.origin[pid], env.sim.destination[pid])
    assert obs[DISPATCHER]["observation"][2] == 1.0
    assert obs[DISPATCHER]["action_mask"].tolist() == [1, 1, 1]
    assert env.observation_space(DISPATCHER).contains(obs[DISPATCHER])
    with pytest.raises(
        ValueError, match=r"actions\['dispatcher'\]: must be a car index in 0..2 \(got 7\)"
    ):
        env.step({DISPATCHER: 7})
    with pytest.raises(ValueError, match="needs a car"):
        env.step({})
    obs, _, _, _, infos = env.step({DISPATCHER: 2})
    assert env.sim.car_of[pid] == 2 and infos[DISPATCHER]["decision"]
    assert infos["car_0"]["dt"] == infos[DISPATCHER]["dt"]


def test_supersuit_vector_envs_on_etd():
    """Every car a sub-env: the vector env plays the same day as the env itself."""
    vec = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(make("etd")), 1, num_cpus=1, base_class="gymnasium"
    )
    env = make("etd")
    obs, _ = vec.reset(seed=3)
    direct, _ = env.reset(seed=3)
    assert obs["observation"].shape[0] == 3  # 3 cars
    for _ in range(200):
        actions = np.array([np.flatnonzero(m)[-1] for m in obs["action_mask"]])
        obs, rewards, terms, truncs, infos = vec.step(actions)
        direct, r, *_ = env.step({f"car_{i}": int(a) for i, a in enumerate(actions)})
        assert np.array_equal(
            obs["observation"], np.stack([direct[a]["observation"] for a in env.agents])
        )
        assert rewards.tolist() == pytest.approx([r["car_0"]] * 3)
    assert env.sim.car_of.count(-1) < len(env.sim.car_of)  # passengers were assigned


@pytest.mark.parametrize("assigner", ["etd", "nearest", "agent"])
@pytest.mark.parametrize("policy", ["random", "naive", "collective", "eta"])
def test_nobody_is_lost_and_the_reward_identity_holds(assigner, policy):
    cfg = egcs.load_config("office_4car", {**DCS, "env.assigner": assigner})
    cfg = cfg.replace(
        {"traffic.start_s": 30600.0, "env.end_s": 32400.0, "traffic.patience_s": 120.0}
    )
    env = egcs.parallel_env(cfg)
    m = run_episode(env, make_policy(policy, env, seed=1), seed=1)
    assert m["passengers"] > 100
    check_building(env.sim)  # every passenger where their status says, pickups agreeing
    waited = [r for r in records(env.sim) if r["status"] in ("waiting", "abandoned")]
    assert all(r["car"] != "" for r in waited)  # everyone has their car from arrival on
    assert m["episode_return"] == pytest.approx(-recount(env.sim, m)["system"], rel=1e-9)


def test_simulate_in_destination_mode_and_bad_assigner(capsys):
    args = ["simulate", "--config", "paper", "--set", "building.hall_calls=destination"]
    assert main([*args, "--json"]) == 0
    assert main([*args, "--set", "env.assigner=magic"]) == 2
    err = capsys.readouterr().err
    assert err == "error: env.assigner: must be one of etd, nearest, agent (got 'magic')\n"
    assert main([*args, "--set", "env.hall_sensing=buttons"]) == 2
    assert (
        "env.hall_sensing: destination control registers every passenger" in capsys.readouterr().err
    )


def test_each_car_sees_its_own_pickups_in_its_block():
    """Group observation: P (1 -> 5) waits for car 1; car 1's block shows a pickup up at
    floor 1 (one person, 1 / (1 + 20) of a 20-person car load), car 0's none; the hall button is lit
    for everyone. The paper encoding shows it as car 1's hall button only."""
    cfg = two_cars().replace({"env.observation": "group"})
    env = egcs.parallel_env(cfg)
    obs, infos = env.reset(options={"passengers": [(T0, 1, 5, 80.0)]})
    while not infos[DISPATCHER]["deciding"]:
        obs, *_, infos = env.step({})
    obs, *_ = env.step({DISPATCHER: 1})
    layout = env.observe.layout
    car0, car1 = (obs[a]["observation"] for a in ("car_0", "car_1"))
    at = layout.index
    assert car1[at("pickup_up_1")] == pytest.approx(1 / 21) and car0[at("pickup_up_1")] == 0
    assert car0[at("other_1_pickup_up_1")] == pytest.approx(1 / 21)  # car 1, seen by car 0
    assert car0[at("hall_up_1")] == car1[at("hall_up_1")] == 1.0
    paper = egcs.parallel_env(cfg.replace({"env.observation": "paper"}))
    obs, infos = paper.reset(options={"passengers": [(T0, 1, 5, 80.0)]})
    while not infos[DISPATCHER]["deciding"]:
        obs, *_, infos = paper.step({})
    obs, *_ = paper.step({DISPATCHER: 1})
    hall_up_1 = paper.observe.layout.index("hall_up_1")
    assert [obs[a]["observation"][hall_up_1] for a in ("car_0", "car_1")] == [0.0, 1.0]


def test_passengers_registering_together_give_the_cars_one_decision():
    """Four passengers arrive at T0 with both cars idle: four dispatcher steps, each taking
    no time, then one step where the woken cars decide, then the clock moves."""
    env = egcs.parallel_env(two_cars())
    rows = [(T0, 1, 5, 80.0), (T0, 2, 6, 80.0), (T0, 3, 7, 80.0), (T0, 4, 8, 80.0)]
    obs, infos = env.reset(options={"passengers": rows})
    while not infos[DISPATCHER]["deciding"]:
        obs, *_, infos = env.step({})
    assert env.sim.time == T0
    for k in range(4):
        assert infos[DISPATCHER]["deciding"] and not infos["car_0"]["deciding"], k
        obs, *_, infos = env.step({DISPATCHER: k % 2})
        assert infos[DISPATCHER]["dt"] == 0.0
    assert infos["car_0"]["deciding"] and infos["car_1"]["deciding"]
    assert not infos[DISPATCHER]["deciding"]
    obs, *_, infos = env.step({})  # both idle: the clock moves
    assert infos["car_0"]["dt"] > 0.0 and env.sim.car_of == [0, 1, 0, 1]


def test_a_refused_step_applies_nothing_and_dispatcher_actions_are_checked_always():
    env = make("agent")
    obs, infos = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\['dispatcher'\]: must be a car index"):
        env.step({DISPATCHER: 99})  # outside the space even while nobody registers
    with pytest.raises(ValueError, match=r"must be a car index in 0..2 \(got True\)"):
        env.step({DISPATCHER: True})
    assert obs[DISPATCHER]["action_mask"].tolist() == [1, 0, 0]  # nobody registers yet
    obs, _, _, _, infos = env.step({DISPATCHER: 1})  # ignored, and flagged as a busy car's
    assert infos[DISPATCHER]["illegal_action"] and not infos[DISPATCHER]["decision"]
    while not infos[DISPATCHER]["deciding"]:
        obs, *_, infos = env.step({})
    before = (env.sim.time, env.sim.decisions, [c.phase for c in env.sim.cars])
    with pytest.raises(ValueError, match="needs a car"):
        env.step({"car_0": OU})
    assert (env.sim.time, env.sim.decisions, [c.phase for c in env.sim.cars]) == before


def test_naive_cars_each_fetch_their_own_passengers_from_one_floor():
    """p and q (5 -> 1) arrive together and are given cars 0 and 1, both idle at the
    lobby: each car goes up 4 floors (20 s) for its own passenger (neither waits for the
    other car's claim on the floor)."""
    rows = [(T0, 5, 1, 80.0), (T0, 5, 1, 80.0)]
    env = egcs.parallel_env(two_cars())
    naive, cars = make_policy("naive", env), [0, 1]

    class Scripted:  # naive cars, the dispatcher giving the k-th passenger cars[k]
        needs_observations = False

        def reset(self, seed=None):
            naive.reset(seed)

        def act(self, obs, infos):
            actions = naive.act(obs, infos)
            return {**actions, DISPATCHER: cars.pop(0)} if DISPATCHER in actions else actions

    run_episode(env, Scripted(), options={"passengers": rows})
    sim = env.sim
    assert sim.car_of == [0, 1]
    assert [b - T0 for b in sim.board_s] == [20.0, 20.0]


def test_a_passenger_who_gives_up_keeps_their_car_and_leaves_its_pickups():
    cfg = two_cars().replace({"traffic.patience_s": 30.0})
    sim = play(cfg, [(T0, 3, 1, 80.0)], {}, cars=[1])
    assert sim.status[0].name == "ABANDONED" and sim.car_of == [1]
    assert sim.cars[1].pickups[Direction.DOWN][3] == 0
    assert records(sim)[0]["car"] == 1


def test_the_constrained_mask_opens_only_for_the_cars_own_passengers():
    """P waits at the lobby for car 1: car 0, empty and at rest there, may not open for
    them; car 1 may."""
    cfg = two_cars().replace({"env.action_mask": "constrained"})
    env = egcs.parallel_env(cfg)
    obs, infos = env.reset(options={"passengers": [(T0, 1, 5, 80.0)]})
    while not infos[DISPATCHER]["deciding"]:
        obs, *_, infos = env.step({})
    obs, *_, infos = env.step({DISPATCHER: 1})
    assert obs["car_0"]["action_mask"].tolist() == [1, 0, 0, 1, 0]  # idle or go up
    assert obs["car_1"]["action_mask"].tolist() == [1, 1, 0, 1, 0]


def test_heuristic_assigners_give_no_car_more_than_a_load_at_one_call():
    """Cars of two persons, both idle at the lobby; two passengers 1 -> 5 already given
    car 0. Another costs car 0 nothing more (the same stops) and ties with car 1, yet
    goes to car 1: car 0 is full at that call. Once both are full the rule is dropped."""
    cfg = two_cars().replace({"car.capacity_persons": 2})
    sim = Simulator(cfg, Passengers.from_rows([(T0, 1, 5, 80.0)] * 4))
    while sim.registering is None:
        for i in sim.deciding:
            sim.act(i, IDLE)
        sim.advance(T0)
    view = BuildingView(sim)
    for car in (0, 0, 1, 1):
        if car == 1 and sim.registering == 2:
            assert view.assigned(0) == [(1, 5), (1, 5)]
            assert etd(view, 1, 5) == 1 and nearest(view, 1, 5) == 1
        sim.assign(car)
        sim.advance(T0)
    assert etd(view, 1, 5) == 0 and nearest(view, 1, 5) == 0  # both full: the plain choice


def test_the_dispatcher_alone_steps_from_registration_to_registration():
    """:class:`DispatcherOnly` with etd's choices lives the ``assigner: etd`` day exactly;
    every step is a registration, and its rewards, seconds and discounted rewards add up
    to the env's own steps' from the first registration on."""
    gamma = 0.99
    env = make("agent", discount_per_s=gamma)
    alone = DispatcherOnly(env, make_policy("eta", env))
    assert alone.possible_agents == [DISPATCHER]
    assert alone.observation_space(DISPATCHER) is env.observation_space(DISPATCHER)
    reference = make("agent", discount_per_s=gamma)  # every agent stepped by the env
    policy = make_policy("eta", reference)
    obs, infos = reference.reset(seed=4)
    expected_reward = expected_discounted = tau = 0.0
    started = None  # the clock at the first registration
    while reference.agents:
        if started is None and infos[DISPATCHER]["deciding"]:
            started = reference.sim.time
        obs, rewards, _, _, infos = reference.step(policy.act(obs, infos))
        if started is not None:
            expected_reward += rewards[DISPATCHER]
            expected_discounted += gamma**tau * infos[DISPATCHER]["discounted_reward"]
            tau += infos[DISPATCHER]["dt"]

    obs, infos = alone.reset(seed=4)
    assert set(infos[DISPATCHER]) == {"time_s", "deciding", "origin", "destination"}
    assert infos[DISPATCHER]["time_s"] == started > env.config.traffic.start_s
    total = discounted = elapsed = 0.0
    steps = 0
    while alone.agents:
        assert infos[DISPATCHER]["deciding"]
        car = etd(env.building, *env.building.registering)
        obs, rewards, _, _, infos = alone.step({DISPATCHER: car})
        assert infos[DISPATCHER]["decision"] and not infos[DISPATCHER]["illegal_action"]
        total += rewards[DISPATCHER]
        discounted += gamma**elapsed * infos[DISPATCHER]["discounted_reward"]
        elapsed += infos[DISPATCHER]["dt"]
        steps += 1
    assert json_safe(records(env.sim)) == json_safe(records(reference.sim))
    assert steps == len(env.passengers) > 10
    assert total == pytest.approx(expected_reward) and total < 0
    assert elapsed == pytest.approx(env.sim.time - started)
    assert discounted == pytest.approx(expected_discounted) and discounted < 0


def test_the_dispatcher_alone_checks_actions_before_anything_moves():
    env = make("agent")
    alone = DispatcherOnly(env, make_policy("naive", env))
    alone.reset(seed=1)
    before = (env.sim.time, env.sim.registering)
    cases = [
        ({}, r"^actions\['dispatcher'\]: passenger \d+ is registering and needs a car"),
        ({DISPATCHER: 3}, r"^actions\['dispatcher'\]: must be a car index in 0..2 \(got 3\)$"),
        ({DISPATCHER: 0, "car_0": 1}, r"^actions: unknown agent 'car_0', the only agent is"),
    ]
    for actions, message in cases:
        with pytest.raises(ValueError, match=message):
            alone.step(actions)
        assert (env.sim.time, env.sim.registering) == before  # nothing was applied
    # an episode in which nobody registers: not deciding at reset, over at the first step
    obs, infos = alone.reset(seed=1, options={"passengers": []})
    assert not infos[DISPATCHER]["deciding"]
    _, rewards, terms, truncs, infos = alone.step({DISPATCHER: 1})
    assert alone.agents == [] and rewards[DISPATCHER] == 0.0
    assert infos[DISPATCHER]["illegal_action"] and (terms[DISPATCHER] or truncs[DISPATCHER])
    with pytest.raises(ValueError, match="the episode has ended"):
        alone.step({DISPATCHER: 0})


def test_the_dispatcher_alone_passes_the_pettingzoo_tests_and_refuses_etd():
    parallel_api_test(DispatcherOnly(env := make("agent"), make_policy("eta", env)), 300)
    parallel_seed_test(lambda: DispatcherOnly(env := make("agent"), make_policy("eta", env)))
    with pytest.raises(
        ConfigError,
        match=r"^env.assigner: DispatcherOnly needs the dispatcher agent .* \(got 'etd'\)$",
    ):
        DispatcherOnly(etd_env := make("etd"), make_policy("eta", etd_env))
