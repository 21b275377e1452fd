"""Exactness is not for sale: the per-passenger records of each bundled config's day under
``naive`` and ``eta`` are pinned by a digest computed before any speed work. A faster
simulator, env or dispatcher must reproduce them bit for bit."""

from __future__ import annotations

import copy
import hashlib
import pickle

import pytest

import egcs
from baselines import make_policy, run_episode
from egcs.metrics import records
from egcs.sim import CAR_ATTRIBUTES

#: sha256 of the records (every field's repr, in passenger order), first 16 hex digits,
#: seed 0, keyed by (config, policy, override or ""): naive and eta computed on main at
#: 8bf0cc1, the rest (collective, ``buttons`` and destination control) at a6048ba.
DIGESTS = {
    ("paper", "naive", ""): "ff18de57c247b691",
    ("paper", "eta", ""): "4e02044254e55216",
    ("office_4car", "naive", ""): "ce2264cabc8754fb",
    ("office_4car", "eta", ""): "1350eb03bd597920",
    ("crites_barto", "naive", ""): "f799dca2580930a6",
    ("crites_barto", "eta", ""): "d868b61cece80c2e",
    ("heavy_day", "naive", ""): "19cc7e4b13364f57",
    ("heavy_day", "eta", ""): "92d38dccdcea5e15",
    ("up_peak", "naive", ""): "28e2c795bed67489",
    ("up_peak", "eta", ""): "96c1af017d27158b",
    ("paper", "collective", ""): "4e02044254e55216",
    ("office_4car", "collective", ""): "6e4a923e88ec4392",
    ("crites_barto", "collective", ""): "48a454f8e9fe924d",
    ("heavy_day", "collective", ""): "4420d16db14664f0",
    ("up_peak", "collective", ""): "fb070c12a0429cd0",
    ("office_4car", "eta", "env.hall_sensing=buttons"): "df1ad661174ad34c",
    ("office_4car", "collective", "env.hall_sensing=buttons"): "537ae814fd125a56",
    ("crites_barto", "eta", "env.hall_sensing=buttons"): "6f16c02b639018c0",
    ("crites_barto", "collective", "env.hall_sensing=buttons"): "8394de3456859895",
    ("up_peak_dcs", "eta", ""): "32b7f86748ff0b0b",
    ("up_peak_dcs", "eta", "env.assigner=nearest"): "7c10ca1f105f7a0e",
}


def play(env, policy, seed: int, path: str, options=None) -> dict:
    """One episode through the PettingZoo API (``step``) or the observation-free
    :meth:`~egcs.env.ElevatorEnv.dispatch` that ``run_episode`` takes for heuristics."""
    if path == "dispatch":
        return run_episode(env, policy, seed=seed, options=options)
    obs, infos = env.reset(seed=seed, options=options)
    policy.reset(seed)
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
    return env.metrics()


def digest(sim) -> str:
    h = hashlib.sha256()
    for row in records(sim):
        h.update(repr(tuple(row.values())).encode())
    return h.hexdigest()[:16]


@pytest.mark.parametrize("path", ["step", "dispatch"])
@pytest.mark.parametrize("config, policy, setting", sorted(DIGESTS))
def test_records_are_unchanged(config, policy, setting, path):
    overrides = dict([setting.split("=")]) if setting else None
    env = egcs.parallel_env(config, overrides=overrides)
    play(env, make_policy(policy, env, seed=0), 0, path)
    assert digest(env.sim) == DIGESTS[config, policy, setting]


@pytest.mark.parametrize("mask", ["legal", "constrained"])
@pytest.mark.parametrize("policy", ["random", "naive", "collective", "eta"])
def test_dispatch_plays_the_episode_step_plays(policy, mask):
    """Same records, metrics (the return included, bit for bit) and step count, on a
    windowed office morning and on a whole day cut short by ``max_cycles``."""
    overrides = {"env.action_mask": mask, "traffic.patience_s": 90.0}
    for options, max_cycles in (({"start_s": 28800.0, "end_s": 30600.0}, None), (None, 700)):
        runs = []
        for path in ("step", "dispatch"):
            env = egcs.parallel_env("office_4car", max_cycles=max_cycles, overrides=overrides)
            metrics = play(env, make_policy(policy, env, seed=3), 3, path, options)
            runs.append((metrics, env.episode.steps, digest(env.sim), env.agents))
        assert runs[0] == runs[1]
        assert runs[0][0]["passengers"] > 0


@pytest.mark.parametrize(
    "config, overrides, start",
    [("office_4car", None, 28800.0), ("up_peak_dcs", {"env.assigner": "agent"}, 31000.0)],
)
def test_dispatch_shows_the_policy_the_deciding_agents_masks_alone(config, overrides, start):
    """At every step of the observation-free path, the policy is asked with exactly the
    deciding cars' masks (the env's mask of that car) and, while someone registers, the
    dispatcher's, which lets it choose any car; and with no infos."""
    env = egcs.parallel_env(config, overrides=overrides)
    heuristic = make_policy("eta", env, seed=0)
    shown = []

    class Watching:
        needs_observations = False

        def reset(self, seed=None):
            heuristic.reset(seed)

        def act(self, obs, infos):
            sim = env.sim
            deciding = {car: env.mask(sim, i) for i, car in enumerate(env.cars)
                        if sim.cars[i].deciding}  # fmt: skip
            if sim.registering is not None:
                deciding["dispatcher"] = (True,) * len(env.cars)
            assert {agent: o["action_mask"] for agent, o in obs.items()} == deciding
            assert infos == {}
            shown.append("dispatcher" in obs)
            return heuristic.act(obs, infos)

    run_episode(env, Watching(), seed=0, options={"start_s": start, "end_s": start + 1800.0})
    assert len(shown) == env.episode.steps and env.metrics()["passengers"] > 0
    assert any(shown) == env.has_dispatcher


@pytest.mark.parametrize(
    "config, policy, start",
    [("office_4car", "eta", 28800.0), ("paper", "naive", 28800.0), ("up_peak_dcs", "eta", 31000.0)],
)
def test_a_day_copied_half_way_plays_on_as_the_original(config, policy, start):
    """The env (its simulator, kinematics, energy model and views) and the policy pickle
    and deep-copy mid-day, as the trainer's saved state needs, in Python and in the
    compiled build alike; each copy then plays on to the original's records."""
    env = egcs.parallel_env(config)
    dispatcher = make_policy(policy, env, seed=0)
    obs, infos = env.reset(seed=0, options={"start_s": start, "end_s": start + 1800.0})
    for _ in range(100):
        obs, _, _, _, infos = env.step(dispatcher.act(obs, infos))
    assert env.agents and env.sim.n_finished  # half way: some done, more to come
    day = (env, dispatcher, obs, infos)
    ends = []
    for env, dispatcher, obs, infos in (day, pickle.loads(pickle.dumps(day)), copy.deepcopy(day)):
        while env.agents:
            obs, _, _, _, infos = env.step(dispatcher.act(obs, infos))
        ends.append((digest(env.sim), repr(env.metrics()), env.episode.steps))
    assert ends[1] == ends[0] and ends[2] == ends[0]


def test_a_car_pickles_as_a_dict_of_its_slots():
    """A car's pickled state is the same in Python and in the compiled build, a dict of
    every slot, so that a training state saved by one build resumes in the other."""
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    car = env.sim.cars[0]
    state = car.__reduce_ex__(2)[2]
    assert isinstance(state, dict) and sorted(state) == sorted(CAR_ATTRIBUTES)
    assert pickle.loads(pickle.dumps(car)).__getstate__() == state


#: sha256 (first 16 hex digits) of every observation and action mask, agent by agent,
#: at every step of a half-hour window under ``eta`` (seed 1, ``constrained`` masks),
#: computed on main at 0fe40ed and the same on a6048ba, before any of this speed work: a
#: faster observation must build the same bytes. ``group_lean`` is the ``group`` of then,
#: bit for bit (the shipped models see what they were trained on); today's ``group``,
#: which adds what else the heuristics read, was digested at 3f1aba7, ``group_eta`` the
#: day it came (2026-12-23).
OBSERVATION_DIGESTS = {
    ("office_4car", ""): "d3ee9ffa50ab862d",
    ("office_4car", "env.hall_sensing=buttons"): "508076c209a9ac3a",
    ("up_peak_dcs", ""): "734e006d9eca1e47",
    ("up_peak_dcs", "env.assigner=agent"): "541c0611be7bc651",
    ("office_4car", "env.observation=group_lean"): "0cf13cf439747a5c",
    ("office_4car", "env.observation=group_lean,env.hall_sensing=buttons"): "d1af8b390b8f2002",
    ("office_4car", "env.observation=paper"): "57e7d660db8d948b",
    ("up_peak_dcs", "env.observation=group_lean"): "65ea01d8c029f769",
    ("up_peak_dcs", "env.observation=group_lean,env.assigner=agent"): "914336072d83991d",
    ("office_4car", "env.observation=group_eta"): "e12cc05332ad06e4",
    ("office_4car", "env.observation=group_eta,env.hall_sensing=buttons"): "5502e3eebdda7b7b",
}


@pytest.mark.parametrize("config, setting", sorted(OBSERVATION_DIGESTS))
def test_observations_are_unchanged(config, setting):
    overrides = dict(pair.split("=") for pair in setting.split(",")) if setting else {}
    env = egcs.parallel_env(config, overrides={**overrides, "env.action_mask": "constrained"})
    policy = make_policy("eta", env, seed=1)
    start = 31000.0 if config == "up_peak_dcs" else 28800.0
    obs, infos = env.reset(seed=1, options={"start_s": start, "end_s": start + 1800.0})
    h = hashlib.sha256()
    while env.agents:
        for agent in sorted(obs):
            h.update(obs[agent]["observation"].tobytes())
            h.update(obs[agent]["action_mask"].tobytes())
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
    assert h.hexdigest()[:16] == OBSERVATION_DIGESTS[config, setting]


@pytest.mark.parametrize(
    "config, start, overrides",
    [
        ("paper", 28800.0, None),
        ("office_4car", 28800.0, None),
        ("up_peak_dcs", 31000.0, None),
        (
            "office_4car",
            28800.0,
            {"env.hall_sensing": "buttons", "traffic.patience_s": 60.0, "car.capacity_persons": 4},
        ),
    ],
)
def test_a_simulator_copy_plays_on_as_a_deep_copy_and_leaves_the_original_alone(
    config, start, overrides
):
    """``Simulator.copy`` (what a planner steps) is a deep copy, faster: played on mid-day
    it ends with the records a deep copy ends with, and the original, untouched by
    either, then plays on to the same end."""
    env = egcs.parallel_env(config, overrides=overrides, trace=True)
    dispatcher = make_policy("eta", env, seed=0)
    obs, infos = env.reset(seed=0, options={"start_s": start, "end_s": start + 1800.0})
    for _ in range(100):
        obs, _, _, _, infos = env.step(dispatcher.act(obs, infos))
    sim = env.sim
    assert 0 < sim.n_finished < sim.n_passengers

    def state(s):
        cars = [car.__getstate__() for car in s.cars]
        logs = s.energy_log, s.trace, s.run_loads_kg
        halls = s.queues, s.call_s, s.left_with
        return digest(s), s.time, s.events, s.system_person_s, logs, cars, halls

    before = copy.deepcopy(state(sim))
    ends = []
    for twin in (sim.copy(), copy.deepcopy(sim)):
        plan_with_eta(twin, env)
        ends.append(state(twin))
    assert ends[0] == ends[1] and ends[0][0] != before[0]  # it played on
    assert state(sim) == before
    while env.agents:
        obs, _, _, _, infos = env.step(dispatcher.act(obs, infos))
    assert state(sim) == ends[0]


def plan_with_eta(twin, env):
    """Play ``eta`` on ``twin`` (a copy of ``env``'s building) to the env's end, as a
    planner plays a copy."""
    from baselines.dqn.lookahead import Planning
    from egcs.episode import Episode

    rule = make_policy("eta", Planning(twin, env.cars), seed=0)
    Episode(twin, env.cars, env.mask, env.cost, env.end_s, True, None, None).play(rule.act)


def office_morning():
    """``office_4car`` 100 ``eta`` steps into a half hour from 08:00, and what plays it to
    its end."""
    env = egcs.parallel_env("office_4car")
    dispatcher = make_policy("eta", env, seed=0)
    obs, infos = env.reset(seed=0, options={"start_s": 28800.0, "end_s": 30600.0})
    for _ in range(100):
        obs, _, _, _, infos = env.step(dispatcher.act(obs, infos))

    def play_on():
        nonlocal obs, infos
        while env.agents:
            obs, _, _, _, infos = env.step(dispatcher.act(obs, infos))

    return env, play_on


def test_a_simulator_copy_without_arrivals_has_no_one_else_come():
    """``copy(arrivals=False)``: those already in the building are served as before, and
    no one who has not arrived yet comes, in the copy alone."""
    env, play_on = office_morning()
    sim = env.sim

    def arrived(s):
        return s.n_waiting + s.n_riding + s.n_finished

    now = arrived(sim)
    twin = sim.copy(arrivals=False)
    plan_with_eta(twin, env)
    assert twin.time == env.end_s and arrived(twin) == twin.n_finished == now
    play_on()
    assert arrived(sim) > now + 100


def test_a_simulator_copy_with_an_imagined_future_has_those_come_instead():
    """``copy(arrivals=False, future=stream)``: of ``stream`` those arriving after now come
    (numbered after the day's own) and are served, in the copy alone; those before now
    and the day's own later arrivals do not."""
    from egcs.traffic import Passengers

    env, play_on = office_morning()
    sim = env.sim
    now, n = sim.n_waiting + sim.n_riding + sim.n_finished, sim.n_passengers
    future = Passengers.from_rows(
        [
            (sim.time - 1.0, 1, 5, 70.0),
            (sim.time, 1, 6, 70.0),
            (sim.time + 10.0, 1, 4, 80.0),
            (sim.time + 20.0, 7, 1, 90.0),
        ]
    )
    twin = sim.copy(arrivals=False, future=future)
    plan_with_eta(twin, env)
    assert twin.n_passengers == n + 2 and twin.n_finished == now + 2
    assert twin.arrival_s[n:] == [sim.time + 10.0, sim.time + 20.0]
    assert (twin.origin[n:], twin.destination[n:]) == ([1, 7], [4, 1])
    assert twin.weight_kg[n:] == [80.0, 90.0]
    assert all(twin.board_s[i] < twin.alight_s[i] for i in (n, n + 1))
    assert twin.time == env.end_s
    assert (sim.n_passengers, len(sim.arrival_s), len(sim.status)) == (n, n, n)
    with pytest.raises(ValueError, match=r"^copy: a future replaces .* \(got arrivals=True\)$"):
        sim.copy(future=future)
