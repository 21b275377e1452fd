"""Exact timings worked out by hand from DESIGN.md §2 (all in seconds)."""

from __future__ import annotations

import math

import pytest
from conftest import drive, make_config, scripted

from egcs.metrics import summary
from egcs.sim import Action, Status

T0 = 27103.0  # off the 10 s idle wake-up grid that starts at 27000
O_UP, O_DOWN, UP, DOWN, IDLE = (
    Action.OPEN_UP,
    Action.OPEN_DOWN,
    Action.UP,
    Action.DOWN,
    Action.IDLE,
)


def times(sim, pid):
    return (
        sim.board_s[pid] - sim.arrival_s[pid],
        sim.alight_s[pid] - sim.arrival_s[pid],
    )


def test_worked_example_up_trip(paper):
    # Car at rest on floor 1: 15 s door cycle + 7 floors x 5 s.
    sim = drive(paper, [(T0, 1, 8, 80.0)], scripted([(T0, O_UP)] + [(T0, UP)] * 7 + [(T0, O_DOWN)]))
    assert times(sim, 0) == (0.0, 50.0)
    assert sim.time == T0 + 50.0


def test_worked_example_down_trip(paper):
    # Empty car at floor 1 fetches a 5 -> 1 passenger: 4 floors to get there, 15 s, 4 back.
    plan = [(T0, UP)] * 4 + [(T0, O_DOWN)] + [(T0, DOWN)] * 4 + [(T0, O_UP)]
    sim = drive(paper, [(T0, 5, 1, 80.0)], scripted(plan))
    assert times(sim, 0) == (20.0, 55.0)


def test_several_passengers_one_stop_with_transfer_time():
    cfg = make_config(car__transfer_time_s=1.0)
    rows = [(T0, 1, 3, 70.0), (T0, 1, 3, 70.0), (T0, 1, 5, 70.0)]
    plan = [(T0, O_UP), (T0, UP), (T0, UP), (T0, O_UP), (T0, UP), (T0, UP), (T0, O_DOWN)]
    sim = drive(cfg, rows, scripted(plan))
    # Boarding 3 at T0: 15 + 3 = 18 s; 2 floors; 2 alight at floor 3: 15 + 2 = 17 s; 2 floors.
    assert [times(sim, p) for p in range(3)] == [(0.0, 28.0), (0.0, 28.0), (0.0, 55.0)]


def test_full_car_leaves_someone_behind_who_keeps_the_call_lit():
    cfg = make_config(car__capacity_persons=2)
    rows = [(T0, 1, 5, 80.0), (T0 + 1, 1, 5, 80.0), (T0 + 2, 1, 5, 80.0)]
    lit = []

    def choose(sim, car):
        lit.append((sim.time, sim.hall_call(1, 1)))
        return plan(sim, car)

    plan = scripted(
        [(T0, O_UP)]
        + [(T0, UP)] * 4
        + [(T0, O_UP)]
        + [(T0, DOWN)] * 4
        + [(T0, O_UP)]
        + [(T0, UP)] * 4
        + [(T0, O_DOWN)]
    )
    sim = drive(cfg, rows, choose)
    # #1 arrives during the door cycle and walks in (wait 0); #2 does not fit.
    assert times(sim, 0) == (0.0, 35.0)
    assert times(sim, 1) == (0.0, 34.0)
    # Car back at floor 1 at T0 + 15 + 20 + 15 + 20 = T0 + 70.
    assert times(sim, 2) == (68.0, 103.0)
    assert (T0 + 15.0, True) in lit  # the hall call stayed lit after the car left


def test_weight_capacity_blocks_boarding_in_arrival_order():
    cfg = make_config(car__capacity_kg=200.0)
    rows = [(T0, 1, 2, 110.0), (T0, 1, 2, 110.0)]
    plan = [(T0, O_UP), (T0, UP), (T0, O_DOWN), (T0, DOWN), (T0, O_UP), (T0, UP), (T0, O_DOWN)]
    sim = drive(cfg, rows, scripted(plan))
    assert times(sim, 0) == (0.0, 20.0)
    # 110 + 110 > 200 kg: the second waits until the car is back at T0 + 20 + 15 + 5.
    assert times(sim, 1) == (40.0, 60.0)


def test_trapezoid_run_over_one_full_speed_floor_and_many():
    # v = 2 m/s, a = 1 m/s^2, 4 m floors: v^2/a = 4 m, so one floor reaches full speed.
    cfg = make_config(
        car__kinematics="trapezoid",
        car__speed_mps=2.0,
        car__accel_mps2=1.0,
        building__floor_height_m=4.0,
        car__door_time_s=5.0,
    )
    one = drive(cfg, [(T0, 1, 2, 80.0)], scripted([(T0, O_UP), (T0, UP), (T0, O_DOWN)]))
    assert times(one, 0) == (0.0, 5.0 + 4.0 / 2.0 + 2.0 / 1.0)  # D/v + v/a = 4 s
    plan = [(T0, O_UP)] + [(T0, UP)] * 5 + [(T0, O_DOWN)]
    five = drive(cfg, [(T0, 1, 6, 80.0)], scripted(plan))
    assert times(five, 0) == (0.0, 5.0 + 20.0 / 2.0 + 2.0)  # one 20 m run: 12 s
    # Decision points where braking for each floor must start: D/v into the run.
    passes = [t - (T0 + 5.0) for t, car, floor, what, _ in five.trace if what == "pass"]
    assert passes == [2.0, 4.0, 6.0, 8.0, 10.0]


def test_trapezoid_short_runs_never_reach_full_speed():
    cfg = make_config(
        building__floors=10,
        car__kinematics="trapezoid",
        car__speed_mps=2.0,
        car__accel_mps2=1.0,
        building__floor_height_m=1.0,
        car__door_time_s=5.0,
    )
    three = drive(cfg, [(T0, 1, 4, 80.0)], scripted([(T0, O_UP)] + [(T0, UP)] * 3 + [(T0, O_DOWN)]))
    assert times(three, 0)[1] == pytest.approx(5.0 + 2.0 * math.sqrt(3.0), abs=1e-9)
    nine = drive(cfg, [(T0, 1, 10, 80.0)], scripted([(T0, O_UP)] + [(T0, UP)] * 9 + [(T0, O_DOWN)]))
    assert times(nine, 0)[1] == pytest.approx(5.0 + 9.0 / 2.0 + 2.0, abs=1e-9)


def test_turn_time_only_when_setting_off_against_the_last_run():
    cfg = make_config(car__turn_time_s=1.0)
    rows = [(T0, 1, 3, 80.0), (T0 + 100.0, 2, 1, 80.0)]
    plan = [(T0, O_UP), (T0, UP), (T0, UP), (T0, O_DOWN)]
    plan += [(T0 + 100.0, DOWN), (T0, O_DOWN), (T0, DOWN), (T0, O_UP)]
    sim = drive(cfg, rows, scripted(plan))
    assert times(sim, 0) == (0.0, 25.0)  # first run: no turn
    assert times(sim, 1) == (6.0, 26.0)  # reversing: 1 + 5 s; then down again: no turn


def test_patience_abandons_with_the_wait_so_far():
    cfg = make_config(traffic__patience_s=30.0)
    sim = drive(cfg, [(T0, 5, 1, 80.0)], lambda sim, car: IDLE)
    assert sim.status == [Status.ABANDONED]
    assert sim.time == T0 + 30.0
    assert sim.system_person_s == 30.0
    m = summary(sim, 0.0)
    assert (m["abandoned"], m["delivered"], m["undelivered"]) == (1, 0, 0)


def test_idle_car_wakes_every_idle_max_s_and_at_an_arrival(paper):
    seen = []

    def choose(sim, car):
        seen.append(sim.time)
        if sim.time < T0:
            return IDLE
        return O_UP if sim.time == T0 else (UP if sim.cars[0].floor == 1 else O_DOWN)

    drive(paper, [(T0, 1, 2, 80.0)], choose)
    assert seen[:12] == [27000.0 + 10 * k for k in range(11)] + [T0]
