"""Energy (DESIGN.md §8), checked against values computed by hand.

Defaults: car 1000 kg, counterweight 1000 + 0.5 × 1500 = 1750 kg, η = 0.8, g = 9.81.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import egcs
from egcs.config import ConfigError, load_config
from egcs.energy import J_PER_KWH, EnergyModel
from egcs.kinematics import make_kinematics
from egcs.sim import Action

G = 9.81


def model(kinematics: str = "constant", **energy) -> EnergyModel:
    overrides = {f"energy.{k}": v for k, v in energy.items()}
    if kinematics == "trapezoid":
        overrides.update(
            {
                "car.kinematics": "trapezoid",
                "car.speed_mps": 1.6,
                "car.accel_mps2": 1.0,
                "building.floor_height_m": 3.3,
            }
        )
    config = load_config("paper", overrides)
    return EnergyModel(config, make_kinematics(config))


def test_constant_kinematics_a_loaded_car_up_and_down():
    # 1000 kg aboard, 7 floors of 4.5 m: Δm = 1000 + 1000 - 1750 = 250 kg, d = 31.5 m
    work = 250 * G * 31.5  # 77,253.75 J
    assert model().run_j(1000.0, +1, 31.5, 31.5) == pytest.approx(work / 0.8)  # drawn
    assert model().run_j(1000.0, -1, 31.5, 31.5) == 0.0  # returned, but no regeneration
    regen = model(regen_efficiency=0.6).run_j(1000.0, -1, 31.5, 31.5)
    assert regen == pytest.approx(-0.6 * 0.8 * work)  # handed back to the mains


def test_an_empty_car_going_down_draws_energy_against_its_counterweight():
    # Δm = 1000 - 1750 = -750 kg; down, σ = -1: W = (-1)(-750) g d > 0
    assert model().run_j(0.0, -1, 31.5, 31.5) == pytest.approx(750 * G * 31.5 / 0.8)
    assert model().run_j(0.0, +1, 31.5, 31.5) == 0.0  # empty up: the counterweight lifts it


def test_trapezoid_phases_by_hand():
    # 3 floors of 3.3 m = 9.9 m at v = 1.6, a = 1.0: speeding up and braking 1.28 m each,
    # 7.34 m at speed. 1000 kg aboard: Δm = 250, M = 1000 + 1000 + 1750 = 3750 kg.
    up = (250 * G + 3750 * 1.0) * 1.28  # 7,939.2 J drawn
    cruise = 250 * G * 7.34  # 18,001.35 J drawn
    brake = (250 * G - 3750 * 1.0) * 1.28  # -1,660.8 J: the drive holds the car back
    m = model("trapezoid")
    assert m.run_j(1000.0, +1, 9.9, 9.9) == pytest.approx((up + cruise) / 0.8)
    regen = model("trapezoid", regen_efficiency=0.5).run_j(1000.0, +1, 9.9, 9.9)
    assert regen == pytest.approx((up + cruise) / 0.8 + 0.5 * 0.8 * brake)
    # under way, 5 m covered: 1.28 m speeding up, 3.72 m at speed so far
    assert m.run_j(1000.0, +1, 5.0, None) == pytest.approx(
        ((250 * G + 3750) * 1.28 + 250 * G * 3.72) / 0.8
    )
    # braking with 9.5 m of 9.9 covered: 0.88 m of the 1.28 m braking done
    assert m.run_j(1000.0, +1, 9.5, 9.9) == pytest.approx(
        (up + 250 * G * 7.34) / 0.8  # braking with W < 0 and no regeneration adds 0
    )


def test_a_run_too_short_for_full_speed_has_no_cruise():
    # one floor of 3.3 m at a = 1.0: v² / a = 2.56 m < 3.3 m, so it does reach 1.6 m/s;
    # at a = 0.5, v²/a = 5.12 m > 3.3 m: up 1.65 m, down 1.65 m, no cruise
    m = model("trapezoid", car_mass_kg=1000.0)
    m.accel = 0.5
    up = (250 * G + 3750 * 0.5) * 1.65
    brake = (250 * G - 3750 * 0.5) * 1.65  # > 0 here: Δm g > M a
    assert m.run_j(1000.0, +1, 3.3, 3.3) == pytest.approx((up + brake) / 0.8)


def test_a_whole_episode_charged_by_hand():
    # paper: one 80 kg passenger 1 -> 8. Doors at the lobby 15 s (350 W), 7 floors up in
    # 35 s, doors open at 8 as the episode ends (27050 s); standby 100 W for 50 s.
    # The run: Δm = 1000 + 80 - 1750 = -670 kg going up: W < 0, nothing drawn.
    rows = [(27000.0, 1, 8, 80.0)]
    for regen, run_j in ((0.0, 0.0), (0.5, -0.5 * 0.8 * 670 * G * 31.5)):
        env = egcs.parallel_env("paper", overrides={"energy.regen_efficiency": regen})
        env.reset(options={"passengers": rows})
        actions = [Action.OPEN_UP] + [Action.UP] * 7 + [Action.OPEN_DOWN]
        for action in actions:
            env.step({"car_0": action})
        assert env.sim.time == 27050.0 and not env.agents
        expected = 100.0 * 50 + 350.0 * 15 + run_j
        assert env.sim.energy_j(0) == pytest.approx(expected)
        metrics = env.metrics()
        assert metrics["energy_kwh"] == pytest.approx(expected / J_PER_KWH)
        assert metrics["energy_wh_per_passenger"] == pytest.approx(expected / 3600.0)


def test_the_energy_term_enters_the_reward_identity():
    weight = 2000.0  # person-seconds per kWh
    env = egcs.parallel_env(
        "office_4car", overrides={"env.energy_weight_s_per_kwh": weight, "env.end_s": 30600}
    )
    obs, infos = env.reset(seed=1)
    rng = np.random.default_rng(0)
    total = 0.0
    while env.agents:
        actions = {a: int(rng.choice(np.flatnonzero(o["action_mask"]))) for a, o in obs.items()}
        obs, rewards, _, _, infos = env.step(actions)
        total += rewards["car_0"]
    metrics = env.metrics()
    assert metrics["energy_kwh"] > 0
    expected = -(metrics["system_person_s"] + weight * metrics["energy_kwh"])
    assert total == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("energy.drive_efficiency", 0, "must be a number in (0, 1]"),
        ("energy.regen_efficiency", 1.5, "must be a fraction in 0..1"),
        ("energy.car_mass_kg", -5, "must be a number > 0"),
        ("env.energy_weight_s_per_kwh", -1, "must be a number >= 0"),
    ],
)
def test_bad_energy_settings_are_one_line(key, value, message):
    with pytest.raises(ConfigError, match="^" + re.escape(f"{key}: {message}")):
        load_config("paper", {key: value})


def test_discounted_energy_within_a_step_by_hand():
    # Ten riders of 100 kg board at the lobby (15 s of doors: 350 W + 100 W standby), then
    # the car cruises up at 4.5 m / 5 s = 0.9 m/s with Δm = 250 kg: 250 g / 0.8 J per
    # metre, 2,759.0625 W, plus standby. The weight 3600 s/kWh makes 1 kJ one
    # person-second, so each step's discounted reward is -(10 + kW) (1 - γ^dt) / β.
    g = 0.99
    beta = -np.log(g)
    rows = [(27000.0, 1, 8, 100.0)] * 10
    env = egcs.parallel_env(
        "paper", discount_per_s=g, overrides={"env.energy_weight_s_per_kwh": 3600.0}
    )
    env.reset(options={"passengers": rows})
    _, _, _, _, infos = env.step({"car_0": Action.OPEN_UP})
    doors = -(10 + 0.45) * (1 - g**15) / beta
    assert infos["car_0"]["discounted_reward"] == pytest.approx(doors, rel=1e-12)
    _, _, _, _, infos = env.step({"car_0": Action.UP})
    cruise_kw = (250 * G / 0.8 * 0.9 + 100.0) / 1000.0
    assert infos["car_0"]["dt"] == 5.0
    expected = -(10 + cruise_kw) * (1 - g**5) / beta
    assert infos["car_0"]["discounted_reward"] == pytest.approx(expected, rel=1e-12)


def test_discounted_energy_of_a_trapezoid_start_matches_a_fine_quadrature():
    # v = 1.6 m/s, a = 1 m/s², 3.3 m floors: the first decision comes 3.3 / 1.6 = 2.0625 s
    # after leaving rest: 1.6 s speeding up, then at speed. Empty car up (the
    # counterweight pulls it, W < 0) with regeneration, so both phases return energy.
    g = 0.9
    overrides = {
        "car.kinematics": "trapezoid",
        "car.speed_mps": 1.6,
        "car.accel_mps2": 1.0,
        "building.floor_height_m": 3.3,
        "energy.regen_efficiency": 0.7,
        "env.energy_weight_s_per_kwh": 3600.0,
    }
    env = egcs.parallel_env("paper", discount_per_s=g, overrides=overrides)
    env.reset(options={"passengers": [(27000.0, 5, 1, 70.0)]})
    _, _, _, _, infos = env.step({"car_0": Action.UP})
    assert infos["car_0"]["dt"] == pytest.approx(2.0625)
    m = EnergyModel(env.config, env.sim.kinematics)
    joules = 0.0
    for lo, hi, accel in ((0.0, 1.6, 1.0), (1.6, 2.0625, 0.0)):  # each phase on its own
        tau = np.linspace(lo, hi, 1_000_001)
        speed = np.minimum(tau, 1.6)  # a = 1
        power = m.per_metre_j(0.0, 1, accel) * speed + 100.0  # W, with standby
        joules += np.trapezoid(power * g**tau, tau)
    person_s = (1 - g**2.0625) / -np.log(g)  # the one waiting at floor 5
    expected = -(person_s + joules / 1000.0)
    assert infos["car_0"]["discounted_reward"] == pytest.approx(expected, rel=1e-7)


@pytest.mark.parametrize("options", [None, {"start_s": 30000.0, "end_s": 33333.3}])
def test_energy_by_hour_adds_up_to_the_episodes_energy(options):
    from baselines import make_policy, run_episode
    from egcs.energy import energy_by_hour

    env = egcs.parallel_env("office_4car")
    metrics = run_episode(env, make_policy("eta", env, seed=0), seed=0, options=options)
    kwh = energy_by_hour(env.sim)
    assert kwh.sum() == pytest.approx(metrics["energy_kwh"], rel=1e-12)
    first = 7 if options is None else 8  # the day starts at 07:30, the window at 08:20
    assert not kwh[:first].any() and (kwh[first : first + 2] > 0).all()


def test_full_load_cruise_power_is_ashrae_90_1_peak_motor_power():
    """ASHRAE 90.1 Appendix G, Table G3.1-16 (the baseline elevator): brake horsepower =
    (car + rated load - counterweight, lb) x speed (ft/min) / 33,000 / mechanical
    efficiency, and peak motor power = bhp x 746 W / motor efficiency. With our one drive
    efficiency as the product of the two, a full car at rated speed going up draws the
    same: on paper, 750 kg out of balance at 0.9 m/s, 8,277 W."""
    m = model()  # paper: car 1000 kg, counterweight 1750 kg, capacity 1500 kg, η 0.8
    speed_mps = 4.5 / 5.0
    ours_w = m.per_metre_j(1500.0, +1, 0.0) * speed_mps
    lb, fpm = 750.0 / 0.45359237, speed_mps / 0.3048 * 60.0
    ashrae_w = lb * fpm / 33000.0 * 746.0 / 0.8  # mechanical x motor efficiency = 0.8
    assert ours_w == pytest.approx(ashrae_w, rel=1e-3)  # 746 W is the rounded horsepower
    assert ours_w == pytest.approx(8277.2, abs=0.1)
