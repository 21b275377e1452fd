"""Passenger streams: the profiles, seeding, and the Table 1 CSV format."""

from __future__ import annotations

import numpy as np
import pytest

from egcs.config import ConfigError, load_config
from egcs.traffic import Passengers, generate, read_csv


def draw(name, seed=0, **overrides):
    return generate(load_config(name, overrides), np.random.default_rng(seed))


def test_three_peak_day_shape():
    cfg = load_config("paper")
    day = draw("paper")
    assert len(day) >= 4 * 200  # four trips a worker, plus visits
    assert np.all(np.diff(day.time_s) >= 0)
    assert day.time_s.min() >= cfg.traffic.start_s
    lobby_in = (day.start_floor == 1) & (day.time_s < 11 * 3600)
    assert lobby_in.sum() == 200  # every worker arrives once in the morning
    assert np.all(day.start_floor != day.destination_floor)
    assert np.all((day.weight_kg >= 40) & (day.weight_kg <= 180))
    # The three peaks: in at 09:00, lunch 13:00-13:30, home at 17:00 (30 min spreads).
    home = day.time_s[(day.destination_floor == 1) & (day.time_s > 15.5 * 3600)]
    assert len(home) == 200
    assert abs(day.time_s[lobby_in].mean() - 9 * 3600) < 300
    assert abs(home.mean() - 17 * 3600) < 300
    midday = day.time_s[(day.time_s > 11.5 * 3600) & (day.time_s < 15.25 * 3600)]
    assert abs(np.median(midday) - 13.25 * 3600) < 900


def test_same_seed_same_stream_and_different_seeds_differ():
    a, b, c = draw("office_4car", 3), draw("office_4car", 3), draw("office_4car", 4)
    assert np.array_equal(a.time_s, b.time_s) and np.array_equal(a.weight_kg, b.weight_kg)
    assert not np.array_equal(a.time_s[:50], c.time_s[:50])


def test_down_peak_goes_to_the_lobby_at_crites_barto_rates():
    days = [draw("crites_barto", s) for s in range(5)]
    assert all(np.all(d.destination_floor == 1) for d in days)
    expected = 9 * sum([1, 2, 4, 4, 18, 12, 8, 7, 18, 5, 3, 2])  # 9 floors, per hour
    assert np.mean([len(d) for d in days]) == pytest.approx(expected, rel=0.1)


def test_up_peak_and_uniform():
    up = draw("up_peak")
    assert np.all(up.start_floor == 1)
    assert len(up) == pytest.approx(1000 * 0.12 * 12, rel=0.15)  # 12 % of 1000 per 5 min
    uni = draw("paper", **{"traffic.profile": "uniform", "traffic.rate_per_s": 0.5})
    assert len(uni) == pytest.approx(0.5 * 3600, rel=0.1)
    assert np.all(uni.start_floor != uni.destination_floor)
    assert set(uni.start_floor) == set(range(1, 9)) == set(uni.destination_floor)


def test_csv_round_trip_and_csv_profile(tmp_path):
    day = draw("paper")
    path = tmp_path / "day.csv"
    day.to_csv(path)
    assert path.read_text().splitlines()[0] == "time_s,start_floor,destination_floor,weight_kg"
    back = read_csv(path, load_config("paper"))
    assert np.array_equal(back.time_s, day.time_s)
    assert np.array_equal(back.destination_floor, day.destination_floor)
    replay = draw("paper", **{"traffic.profile": "csv", "traffic.path": str(path)})
    assert np.array_equal(replay.weight_kg, day.weight_kg)


@pytest.mark.parametrize(
    "row, message",
    [
        ("27000,1,9,80", "line 2: destination_floor must be in 1..8 (got 9)"),
        ("27000,3,3,80", "line 2: start_floor and destination_floor must differ (got 3)"),
        ("27000,1,2,2000", "line 2: weight_kg must be > 0 and <= car.capacity_kg = 1500"),
        ("nan,1,2,80", "line 2: time_s must be finite"),
        ("inf,1,2,80", "line 2: time_s must be finite"),
        ("100,1,2,80", "line 2: time_s must be finite and >= traffic.start_s = 27000 (got 100.0)"),
        ("27000,1,two,80", "line 2: fields must be numbers"),
        ("27000,1,2", "line 2: must have 4 fields"),
        ("27000,1.5,2,80", "line 2: fields must be numbers"),
    ],
)
def test_bad_csv_rows_are_rejected_with_their_line_number(tmp_path, row, message):
    path = tmp_path / "bad.csv"
    path.write_text("time_s,start_floor,destination_floor,weight_kg\n" + row + "\n")
    with pytest.raises(ConfigError) as err:
        read_csv(path, load_config("paper"))
    assert message in str(err.value) and str(path) in str(err.value)


def test_bad_header_and_missing_file(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,from,to,kg\n27000,1,2,80\n")
    with pytest.raises(ConfigError, match="line 1: header must be"):
        read_csv(path, load_config("paper"))
    with pytest.raises(ConfigError, match="cannot read file"):
        read_csv(tmp_path / "missing.csv", load_config("paper"))


def test_tables_given_to_reset_are_checked():
    import egcs

    env = egcs.parallel_env("paper")
    with pytest.raises(ConfigError, match="row 2: start_floor and destination_floor must differ"):
        env.reset(options={"passengers": [(27000.0, 1, 2, 80.0), (27001.0, 4, 4, 80.0)]})
    rows = Passengers.from_rows([(27005.0, 2, 1, 70.0), (27000.0, 1, 2, 80.0)])
    assert list(rows.time_s) == [27000.0, 27005.0]  # sorted by time
