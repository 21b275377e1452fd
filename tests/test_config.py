"""Config loading and validation: every mistake gets one line naming the key and value."""

from __future__ import annotations

import pytest
import yaml

import egcs
from egcs.config import (
    Config,
    ConfigError,
    bundled_configs,
    config_from_dict,
    load_config,
    parse_assignment,
)


def test_paper_yaml_is_exactly_the_defaults():
    paper = load_config("paper")
    defaults = Config().to_dict()
    defaults["env"]["observation"] = "paper"  # the default for one car, spelled out
    assert paper.to_dict() == {**defaults, "name": "paper"}
    assert paper.building.floors == 8 and paper.car.floor_time_s == 5.0
    assert paper.car.door_time_s == 15.0 and paper.traffic.start_s == 27000
    assert paper.observation == "paper"


def test_bundled_configs_all_load_and_say_what_design_md_says():
    assert set(bundled_configs()) == {
        "paper",
        "office_4car",
        "crites_barto",
        "heavy_day",
        "up_peak",
        "up_peak_dcs",
    }
    office = load_config("office_4car")
    assert office.n_cars == 4 and office.observation == "group"
    cb = load_config("crites_barto")
    assert (cb.building.floors, cb.n_cars, cb.car.capacity_persons) == (10, 4, 20)
    assert (cb.car.floor_time_s, cb.car.door_time_s, cb.car.turn_time_s) == (1.45, 7.19, 1.0)
    assert cb.traffic.profile == "down_peak" and cb.env.reward == "squared_waiting"
    heavy = load_config("heavy_day")
    assert heavy.car.kinematics == "trapezoid" and heavy.car.speed_mps == 2.0
    # up_peak_dcs: the up_peak building and hour, under destination control with etd
    dcs, up = load_config("up_peak_dcs").to_dict(), load_config("up_peak").to_dict()
    assert dcs["building"].pop("hall_calls") == "destination" and dcs["env"]["assigner"] == "etd"
    up["building"].pop("hall_calls")
    assert {k: v for k, v in dcs.items() if k != "name"} == {
        k: v for k, v in up.items() if k != "name"
    }


def test_overrides_and_default_observation_by_car_count():
    cfg = load_config("office_4car", overrides={"building.cars": 2})
    assert cfg.n_cars == 2 and cfg.start_floors == (1, 1)
    plain = config_from_dict({"building": {"cars": 3}})
    assert plain.observation == "group"
    assert config_from_dict({}).observation == "paper"


def test_yaml_path_and_mapping(tmp_path):
    path = tmp_path / "tower.yaml"
    path.write_text(yaml.safe_dump({"name": "tower", "building": {"floors": 20, "cars": 6}}))
    cfg = load_config(path)
    assert cfg.name == "tower" and cfg.building.floors == 20 and cfg.start_floors == (1,) * 6
    assert load_config({"building": {"floors": 3}}).building.floors == 3
    assert load_config(cfg) is cfg


def test_exponents_without_a_dot_are_numbers(tmp_path):
    """YAML 1.1 reads ``5e-5`` as a string; a config file and ``--set``/``--hp`` read it
    as the number everyone means, and leave strings that only look alike alone."""
    path = tmp_path / "scaled.yaml"
    path.write_text("env:\n  reward_scale: 1e-3\n")
    assert load_config(path).env.reward_scale == 0.001
    assert parse_assignment("learning_rate=5e-5") == ("learning_rate", 5e-05)
    assert parse_assignment("x=[1E+2, -.5e1]") == ("x", [100.0, -5.0])
    assert parse_assignment("guide=e5") == ("guide", "e5")
    assert parse_assignment("steps=400_000") == ("steps", 400000)  # ints stay ints
    assert parse_assignment("guide=dqn:runs/1e5") == ("guide", "dqn:runs/1e5")
    assert parse_assignment("guide=.e5") == ("guide", ".e5")


@pytest.mark.parametrize(
    "data, message",
    [
        ({"building": {"floors": 1}}, "building.floors: must be an integer >= 2 (got 1)"),
        ({"building": {"floors": 2.5}}, "building.floors: must be an integer >= 2 (got 2.5)"),
        ({"building": {"cars": 0}}, "building.cars: must be an integer >= 1 (got 0)"),
        ({"building": {"lobby": 9}}, "building.lobby: must be a floor in 1..8 (got 9)"),
        ({"car": {"capacity_kg": -1}}, "car.capacity_kg: must be a number > 0 (got -1)"),
        ({"car": {"door_time_s": "slow"}}, "car.door_time_s: must be a number > 0 (got 'slow')"),
        ({"car": {"door_time_s": 0}}, "car.door_time_s: must be a number > 0 (got 0)"),
        (
            {"car": {"capacity_kg": 120}},
            "car.capacity_kg: must be at least 180, the heaviest passenger the three_peak "
            "profile can generate (got 120.0)",
        ),
        ({"env": {"hall_sensing": "cameras"}}, "env.hall_sensing: must be one of counts, buttons"),
        ({"env": {"action_mask": "all"}}, "env.action_mask: must be one of legal, constrained"),
        ({"car": {"kinematics": "warp"}}, "car.kinematics: must be one of constant, trapezoid"),
        ({"car": {"kinematics": "trapezoid"}}, "car.speed_mps: is required by trapezoid"),
        ({"car": {"start_floors": [1, 2]}}, "car.start_floors: must give one floor or 1 floors"),
        ({"car": {"start_floors": [9]}}, "car.start_floors: every floor must be in 1..8"),
        ({"traffic": {"profile": "csv"}}, "traffic.path: is required by the csv profile"),
        ({"traffic": {"patience_s": 0}}, "traffic.patience_s: must be a number > 0 (got 0)"),
        (
            {"traffic": {"interfloor_fraction": 2}},
            "traffic.interfloor_fraction: must be a fraction",
        ),
        ({"env": {"end_s": 1000}}, "env.end_s: must be greater than traffic.start_s = 27000"),
        ({"env": {"reward": "money"}}, "env.reward: must be one of system, waiting"),
        ({"env": {"illegal_action": "ignore"}}, "env.illegal_action: must be one of noop, raise"),
        ({"building": {"flors": 3}}, "building.flors: unknown key, did you mean 'floors'? (got 3)"),
        ({"buildng": {}}, "buildng: unknown key, did you mean 'building'?"),
        ({"car": 5}, "car: must be a mapping of keys to values (got 5)"),
    ],
)
def test_bad_values_give_one_clear_line(data, message):
    with pytest.raises(ConfigError) as err:
        config_from_dict(data)
    text = str(err.value)
    assert message in text and "\n" not in text and "(got " in text


def test_config_error_is_a_value_error_and_bad_files_are_named(tmp_path):
    assert issubclass(egcs.ConfigError, ValueError)
    with pytest.raises(ConfigError, match="no such bundled config or file"):
        load_config("no_such_config")
    broken = tmp_path / "broken.yaml"
    broken.write_text("building: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(broken)


def test_bad_override_keys():
    with pytest.raises(ConfigError, match="must be a dotted key"):
        load_config("paper", overrides={"floors": 3})
    with pytest.raises(ConfigError, match="building.flors: unknown key"):
        load_config("paper", overrides={"building.flors": 3})
