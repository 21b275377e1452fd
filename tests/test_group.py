"""Collective and ETA group control on hand-checked situations and random days."""

from __future__ import annotations

import pytest
from conftest import recount
from hypothesis import given, settings
from hypothesis import strategies as st
from test_regression import digest

import egcs
from baselines import make_policy, run_episode
from baselines.group import CollectivePolicy, EtaPolicy, GroupDispatcher
from egcs.routes import MOVERS_PER_STOP, CarRoute, Stop, committed, heading, origin
from egcs.sim import Action, CarView, Direction, Phase

UP, DOWN, NONE = Direction.UP, Direction.DOWN, Direction.NONE


def car_view(building, floor: int, phase=Phase.STOPPED, direction=NONE, **state) -> CarView:
    """Car 0 of ``building`` as a dispatcher would see it, empty unless told otherwise."""
    fields = {"motion": NONE, "direction": direction, "deciding": False} | state
    fields.setdefault("busy_until_s", building.time)
    return CarView(0, floor, phase, persons=0, load_kg=0.0, calls=(), **fields)


def test_route_serves_ahead_then_sweeps_back():
    env = egcs.parallel_env("paper", overrides={"building.floors": 10})
    env.reset(seed=0)
    stops = [Stop(7, NONE), Stop(3, UP), Stop(9, DOWN), Stop(2, DOWN), Stop(6, UP)]
    for direction, floors in ((UP, [6, 7, 9, 2, 3]), (DOWN, [2, 3, 6, 7, 9])):
        car = car_view(env.building, 5, direction=direction)
        assert [s.floor for s, _ in CarRoute(env.building, car, stops).times()] == floors


def reference_times(building, car: CarView, stops: list[Stop]) -> list[tuple[Stop, float, int]]:
    """The route and its estimates as first written (three sweeps, sorted one by one; a
    dwell per stop floor): the specification :class:`CarRoute` must meet bit for bit.
    Each stop comes with its seconds and the floors travelled to it."""
    at, sense = origin(car), heading(car)
    if sense == NONE:
        sense = UP if any(s.floor > at for s in stops) else DOWN
    up, back = sense == UP, (DOWN if sense == UP else UP)
    first, second, third = [], [], []
    for s in stops:
        if (s.floor >= at if up else s.floor <= at) and s.direction != back:
            first.append(s)
        elif s.direction != sense:
            second.append(s)
        else:
            third.append(s)
    first.sort(key=lambda s: s.floor, reverse=not up)
    second.sort(key=lambda s: s.floor, reverse=up)
    third.sort(key=lambda s: s.floor, reverse=not up)
    cfg = building.config.car
    dwell_s = cfg.door_time_s + cfg.transfer_time_s * MOVERS_PER_STOP
    t = max(0.0, car.busy_until_s - building.time) if car.phase != Phase.MOVING else 0.0
    dwell, travelled, out = 0.0, 0, []
    for stop in first + second + third:
        if stop.floor != at:
            t += dwell + building.kinematics.stop_time(abs(stop.floor - at))
            travelled += abs(stop.floor - at)
            at, dwell = stop.floor, 0.0
        out.append((stop, t, travelled))
        dwell = dwell_s
    return out


FLOORS = 12
stops_strategy = st.lists(
    st.builds(Stop, st.integers(1, FLOORS), st.sampled_from([NONE, UP, DOWN])),
    unique=True,
    max_size=14,
)


@settings(max_examples=300, deadline=None)
@given(
    floor=st.integers(1, FLOORS),
    phase=st.sampled_from([Phase.STOPPED, Phase.MOVING, Phase.BRAKING, Phase.DOORS]),
    motion=st.sampled_from([UP, DOWN]),
    direction=st.sampled_from([NONE, UP, DOWN]),
    deciding=st.booleans(),
    busy_s=st.floats(-20.0, 40.0),
    stops=stops_strategy,
    query=st.builds(Stop, st.integers(1, FLOORS), st.sampled_from([UP, DOWN])),
    kinematics=st.sampled_from(["constant", "trapezoid"]),
)
def test_car_route_estimates_equal_the_first_written_route(
    floor, phase, motion, direction, deciding, busy_s, stops, query, kinematics
):
    """Built at once or stop by stop, a CarRoute orders its stops as the three-sweep route
    does and gives the same seconds and floors, bit for bit, for stops on it and off it."""
    moving = phase == Phase.MOVING
    if moving and not deciding and not 1 < floor < FLOORS:
        floor = 2 if motion == DOWN else FLOORS - 1  # a committed car has a floor ahead
    overrides = {
        "building.floors": FLOORS,
        "car.kinematics": kinematics,
        "car.transfer_time_s": 1.5,
    }
    if kinematics == "trapezoid":
        overrides |= {"car.speed_mps": 2.5, "car.accel_mps2": 1.0}
    env = egcs.parallel_env("paper", overrides=overrides)
    env.reset(seed=0)
    building = env.building
    car = car_view(
        building,
        floor,
        phase,
        direction,
        motion=motion if phase in (Phase.MOVING, Phase.BRAKING) else NONE,
        deciding=deciding and phase in (Phase.STOPPED, Phase.MOVING),
        busy_until_s=building.time + busy_s,
    )

    def agrees(made: CarRoute, stops: list[Stop]) -> None:
        expected = reference_times(building, car, stops)
        assert made.times() == [(s, t) for s, t, _ in expected]  # the order, and the seconds
        for asked in (query, Stop(FLOORS + 1 - query.floor, query.direction)):  # above, below
            with_asked = stops if asked in stops else [*stops, asked]
            reference = reference_times(building, car, with_asked)
            _, t, floors = next(e for e in reference if e[0] == asked)
            assert made.arrival_s(asked) == t
            assert made.floors_to(asked) == floors

    agrees(CarRoute(building, car, stops), stops)
    grown = CarRoute(building, car)  # asked between additions, as eta asks
    for k, stop in enumerate(stops):
        agrees(grown, stops[:k])
        grown.add(stop)
    agrees(grown, stops)


def situation(policy: str):
    """Car 0 at floor 1 loads three riders for floors 2, 3 and 4; car 1 idles at floor 10.
    At 27010 a passenger at floor 5 calls for up."""
    env = egcs.parallel_env(
        "paper", overrides={"building.floors": 10, "building.cars": 2, "car.start_floors": [1, 10]}
    )
    rows = [(27000.0, 1, f, 80.0) for f in (2, 3, 4)] + [(27010.0, 5, 7, 80.0)]
    obs, infos = env.reset(options={"passengers": rows})
    obs, _, _, _, infos = env.step({"car_0": Action.OPEN_UP, "car_1": Action.IDLE})
    assert infos["car_1"]["time_s"] == 27010.0 and infos["car_1"]["deciding"]
    dispatcher = make_policy(policy, env, seed=0)
    return dispatcher, dispatcher.act(obs, infos)


def finish(dispatcher, actions):
    """Play the situation to its end; return which car carried each passenger."""
    env = dispatcher.env
    while env.agents:
        obs, _, _, _, infos = env.step(actions)
        actions = dispatcher.act(obs, infos)
    return env.sim.car_of


def test_eta_counts_committed_stops():
    # Car 0: 5 s of doors left, then 3 stops of 15 s and 4 floors of 5 s: 70 s.
    # Car 1: 5 floors of 5 s: 25 s. ETA sends car 1 although car 0 is a floor nearer.
    eta, actions = situation("eta")
    assert actions["car_1"] == Action.DOWN
    building = eta.env.building
    car0, car1 = building.cars()
    assert CarRoute(building, car0, committed(car0, ())).arrival_s(Stop(5, UP)) == 70.0
    assert CarRoute(building, car1, committed(car1, ())).arrival_s(Stop(5, UP)) == 25.0
    assert finish(eta, actions)[3] == 1


def test_collective_sends_the_nearest_car_in_floors():
    collective, actions = situation("collective")
    assert actions["car_1"] == Action.IDLE
    assert finish(collective, actions)[3] == 0


@pytest.mark.parametrize("policy", ["collective", "eta"])
def test_crowded_call_gets_more_than_one_car(policy):
    # 6 wait at the lobby, 4 fit in a car; car 0 is there, car 1 at the top floor.
    overrides = {"building.cars": 2, "car.capacity_persons": 4, "car.start_floors": [1, 8]}
    rows = [(27000.0, 1, 8, 70.0)] * 6
    env = egcs.parallel_env("paper", overrides=overrides)
    run_episode(env, make_policy(policy, env), options={"passengers": rows})
    assert env.sim.car_of == [0, 0, 0, 0, 1, 1]
    assert env.sim.board_s == [27000.0] * 4 + [27035.0] * 2  # counted: car 1 sets off at once
    # Seeing buttons only, car 0 answers alone; at car 1's next decision (woken after
    # idle_max_s = 10 s) car 0 stands full at the lit call, so car 1 sets off: 7 floors.
    env = egcs.parallel_env("paper", overrides={**overrides, "env.hall_sensing": "buttons"})
    run_episode(env, make_policy(policy, env), options={"passengers": rows})
    assert env.sim.car_of == [0, 0, 0, 0, 1, 1]
    assert env.sim.board_s == [27000.0] * 4 + [27045.0] * 2


@pytest.mark.parametrize("policy", ["collective", "eta"])
def test_worked_examples(policy):
    env = egcs.parallel_env("paper")
    m = run_episode(env, make_policy(policy, env), options={"passengers": [(27103.0, 1, 8, 80.0)]})
    assert (m["mean_wait_s"], m["mean_total_s"]) == (0.0, 50.0)
    m = run_episode(env, make_policy(policy, env), options={"passengers": [(27103.0, 5, 1, 80.0)]})
    assert (m["mean_wait_s"], m["mean_total_s"]) == (20.0, 55.0)


@pytest.mark.parametrize("policy", ["collective", "eta"])
def test_buttons_only_a_call_left_behind_counts_as_the_load_that_left(policy):
    # Cars at 1, 5 and 8 (4 persons each); 10 wait at the lobby, 2 at floor 5 going down.
    # Car 0 loads 4 at once; car 1 takes floor 5 and is sent on to the lobby (room for 2).
    # As car 0 leaves at 27015 the lobby call lights anew: it counts as the 4 car 0 left
    # with, more than car 1 has room for, so car 2 sets off from floor 8 then (35 s).
    overrides = {
        "building.cars": 3,
        "car.capacity_persons": 4,
        "car.start_floors": [1, 5, 8],
        "env.hall_sensing": "buttons",
    }
    rows = [(27000.0, 1, 8, 70.0)] * 10 + [(27000.0, 5, 1, 70.0)] * 2
    env = egcs.parallel_env("paper", overrides=overrides)
    run_episode(env, make_policy(policy, env), options={"passengers": rows})
    assert env.sim.car_of == [0] * 4 + [1] * 4 + [2] * 2 + [1] * 2
    assert env.sim.board_s == [27000.0] * 4 + [27035.0] * 4 + [27050.0] * 2 + [27000.0] * 2


@pytest.mark.parametrize("policy", ["collective", "eta"])
@pytest.mark.parametrize(
    "config, overrides",
    [
        ("crites_barto", {}),
        ("up_peak", {"traffic.duration_s": 900}),
        ("paper", {"building.cars": 3, "building.floors": 2, "traffic.profile": "uniform"}),
        ("heavy_day", {"traffic.profile": "uniform", "traffic.rate_per_s": 0.3}),
        ("paper", {"building.cars": 2, "traffic.profile": "uniform", "traffic.patience_s": 60}),
        ("crites_barto", {"env.hall_sensing": "buttons"}),
        ("up_peak", {"traffic.duration_s": 900, "env.hall_sensing": "buttons"}),
    ],
)
def test_everyone_accounted_for_and_no_masked_action(policy, config, overrides):
    env = egcs.parallel_env(config, overrides=overrides)
    for seed in (1, 2):
        obs, infos = env.reset(seed=seed)
        dispatcher = make_policy(policy, env, seed=seed)
        while env.agents:
            obs, _, _, _, infos = env.step(dispatcher.act(obs, infos))
            assert not any(i["illegal_action"] for i in infos.values())
        m = env.metrics()
        assert m["undelivered"] == 0 and m["passengers"] > 0
        recount(env.sim, m)


def test_eta_waits_less_than_naive_on_office_4car():
    from baselines.evaluate import evaluate

    results, _ = evaluate(
        egcs.load_config("office_4car"), ["naive", "eta"], [0, 1, 2, 3, 4], progress=False
    )
    naive = results["policies"]["naive"]["mean"]["mean_wait_s"]
    eta = results["policies"]["eta"]["mean"]["mean_wait_s"]
    assert eta < naive


def test_a_dispatcher_of_ones_own_can_subclass_a_heuristic():
    """A Python subclass of ``collective`` (compiled or not) has its override called at
    every car decision, and playing its parent's logic it plays its parent's day."""

    class Counted(CollectivePolicy):
        steered = 0

        def steer(self, building, car):
            self.steered += 1
            return super().steer(building, car)

    days = []
    for policy in (CollectivePolicy, Counted):
        env = egcs.parallel_env("paper")
        dispatcher = policy(env)
        metrics = run_episode(env, dispatcher, seed=0)
        days.append(digest(env.sim))
    assert days[0] == days[1]
    assert dispatcher.steered == metrics["decisions"] > 1000


def test_a_subclass_sets_the_car_logic_by_its_class_attributes():
    """``GroupDispatcher``'s switches are class attributes that a Python subclass sets (in
    the compiled build too): planned calls and estimated arrivals make it ``eta``."""

    class MyEta(GroupDispatcher):
        plans_calls = True

        def cost(self, route, call):
            return route.arrival_s(call)

    days = []
    for policy in (EtaPolicy, MyEta, CollectivePolicy):
        env = egcs.parallel_env("office_4car")
        run_episode(env, policy(env), seed=0, options={"start_s": 43200.0, "end_s": 45000.0})
        days.append(digest(env.sim))
    assert days[0] == days[1] != days[2]
