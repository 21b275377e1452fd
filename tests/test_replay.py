"""Replays: the trace (egcs/replay.py) and the page's frame logic (egcs/web/replay.js, run
in Node) show exactly the simulator's state at any time."""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
from importlib import resources

import pytest
from conftest import T0, drive_sampling, make_config, random_choice, scripted

import egcs
from baselines.plots import car_paths
from egcs.cli import main
from egcs.replay import TRACE_FORMAT, page, trace, traces_in
from egcs.sim import Action, Simulator
from egcs.traffic import Passengers

REPLAY_JS = resources.files("egcs").joinpath("web", "replay.js")
NODE = shutil.which("node")
needs_node = pytest.mark.skipif(
    NODE is None and not os.environ.get("EGCS_BROWSER_TESTS"),
    reason="Node.js runs the page's frame logic (CI sets EGCS_BROWSER_TESTS=1 to require it)",
)


def frames(day: dict, times: list[float], recent_s: float = 0.0) -> list[dict]:
    """``frameAt`` of egcs/web/replay.js at each of ``times``, computed by Node."""
    script = (
        "const r = require(process.argv[1]);"
        "const [trace, times, recent] = JSON.parse(require('fs').readFileSync(0, 'utf8'));"
        "const p = r.prepare(trace);"
        "console.log(JSON.stringify(times.map((t) => r.frameAt(p, t, recent))));"
    )
    data = json.dumps([day, times, recent_s], allow_nan=False)
    out = subprocess.run(
        [NODE or "node", "-e", script, str(REPLAY_JS)],
        input=data,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


def trapezoid_config():
    """2 m/s, 1 m/s², 4 m floors: one floor takes 4 s rest to rest, three floors 8 s."""
    return make_config(
        car__kinematics="trapezoid",
        car__speed_mps=2.0,
        car__accel_mps2=1.0,
        building__floor_height_m=4.0,
        car__turn_time_s=1.0,
    )


_, OU, OD, U, D = (int(a) for a in Action)
#: A up from 1 to 4 (boards at T0), B down from 2 to 1 (arrives T0 + 5, boards at T0 + 45,
#: after the car turns round at 4)
ROWS = [(T0, 1, 4, 80.0), (T0 + 5.0, 2, 1, 70.0)]
PLAN = [(T0, a) for a in (OU, U, U, U, OU, D, D, OD, D, OU)]


def scripted_day() -> tuple[Simulator, dict]:
    sim = Simulator(trapezoid_config(), Passengers.from_rows(ROWS), trace=True)
    drive_sampling(sim, scripted(PLAN), [])
    return sim, trace(sim, "scripted", None)


@needs_node
def test_the_page_shows_hand_computed_positions_doors_and_queues():
    sim, day = scripted_day()
    assert sim.time == T0 + 64.0 and sim.done  # B alights at the bottom
    # (seconds after T0, state, position, riders, waiting down at floor 2, delivered)
    expected = [
        (-50.0, "rest", 1.0, 0, 0, 0),
        (10.0, "doors", 1.0, 1, 1, 0),
        (16.0, "moving", 1.125, 1, 1, 0),  # 1 s at 1 m/s²: 0.5 m of a 4 m floor
        (19.0, "moving", 2.5, 1, 1, 0),  # 2 s speeding up (2 m), 2 s at 2 m/s (4 m)
        (22.0, "moving", 3.875, 1, 1, 0),  # 1 s before rest: 0.5 m short of 12 m
        (30.0, "doors", 4.0, 0, 1, 1),
        (38.5, "moving", 4.0, 0, 1, 1),  # turning round: leaves at T0 + 39
        (40.0, "moving", 3.875, 0, 1, 1),
        (44.0, "moving", 2.125, 0, 1, 1),  # 1 s before rest at 2 (8 m run)
        (50.0, "doors", 2.0, 1, 0, 1),
        (61.0, "moving", 1.875, 1, 0, 1),
        (64.0, "doors", 1.0, 0, 0, 2),
    ]
    got = frames(day, [T0 + dt for dt, *_ in expected])
    for (dt, state, position, riders, waiting, delivered), frame in zip(expected, got, strict=True):
        car = frame["cars"][0]
        assert (car["state"], car["riders"], frame["delivered"]) == (state, riders, delivered), dt
        assert car["position"] == pytest.approx(position, abs=1e-9), dt
        assert len(frame["waits"]["down"][2]) == waiting, dt
    assert got[1]["waits"]["down"][2] == [pytest.approx(5.0)]
    assert got[1]["cars"][0]["load_kg"] == 80.0
    assert got[6]["cars"][0]["sense"] == -1 and got[2]["cars"][0]["sense"] == 1
    assert got[9]["cars"][0]["served"] == 2  # doors at 2 serve down
    # mean wait of the delivered, as the metrics count it: A's 0 s, then A's and B's 40 s
    assert got[0]["mean_wait_s"] is None and got[9]["mean_wait_s"] == 0.0
    assert got[-1]["mean_wait_s"] == pytest.approx(20.0)
    assert got[-1]["energy_kwh"] == pytest.approx(sim.energy_kwh(), abs=1e-9)


@needs_node
def test_a_car_braking_when_the_day_ends_is_drawn_braking():
    """Told to stop at floor 3 at its decision point (T0 + 19), the car brakes until rest
    at T0 + 21; the window ends at T0 + 20.5, 0.5 s short of it (0.125 m)."""
    cfg = trapezoid_config().replace({"env.end_s": T0 + 20.5})
    sim = Simulator(cfg, Passengers.from_rows(ROWS[:1]), trace=True)
    states = drive_sampling(sim, scripted([(T0, a) for a in (OU, U, U, 0)]), [T0 + 20.0])
    assert sim.time == T0 + 20.5 and sim.cars[0].phase.name == "BRAKING"
    day = trace(sim, "scripted")
    got = frames(day, [T0 + 20.0, T0 + 20.5])
    assert got[0]["cars"][0]["position"] == pytest.approx(2.875, abs=1e-9)
    assert got[0]["cars"][0]["position"] == pytest.approx(states[0]["cars"][0]["position"])
    assert got[1]["cars"][0]["position"] == pytest.approx(2.96875, abs=1e-9)
    assert got[1]["cars"][0]["position"] == pytest.approx(sim.position(0), abs=1e-9)
    assert got[1]["energy_kwh"] == pytest.approx(sim.energy_kwh(), abs=1e-12)


@needs_node
def test_boardings_and_alightings_flash_for_the_recent_seconds():
    _, day = scripted_day()
    boarded, later, alighted = frames(day, [T0 + 1.0, T0 + 3.0, T0 + 24.5], recent_s=2.0)
    assert boarded["cars"][0]["boarded"] == 1 and later["cars"][0]["boarded"] == 0
    assert alighted["cars"][0]["alighted"] == 1 and later["cars"][0]["alighted"] == 0


@needs_node
def test_a_day_that_is_over_holds_its_last_state():
    sim, day = scripted_day()
    at_end, after = frames(day, [T0 + 64.0, T0 + 500.0])
    assert after == {**at_end, "ended": True} and at_end["ended"]
    assert after["t"] == T0 + 64.0 and after["cars"][0]["state"] == "doors"
    assert after["energy_kwh"] == pytest.approx(sim.energy_kwh(), abs=1e-12)


@needs_node
@pytest.mark.parametrize(
    ("config", "patience_s"),
    [("office_4car", None), ("office_4car", 60.0), ("heavy_day", None), ("crites_barto", None)],
)
def test_every_frame_equals_the_simulators_state_at_that_time(config, patience_s):
    """Random legal actions on a windowed hour (turns, reversals, door cycles extended by
    arrivals, runs under way at the end, passengers giving up): at 60 random instants, the
    page's frame is the simulator's state then."""
    cfg = egcs.load_config(config)
    start = cfg.traffic.start_s + 3600.0
    cfg = cfg.replace(
        {"traffic.start_s": start, "env.end_s": start + 3600.0, "traffic.patience_s": patience_s}
    )
    env = egcs.parallel_env(cfg)
    env.reset(seed=3)
    sim = Simulator(cfg, env.sim.passengers, trace=True)
    rng = random.Random(7)
    times = [*sorted(rng.uniform(start, start + 3600.0) for _ in range(60)), start + 3600.0]
    states = drive_sampling(sim, random_choice(11), times)
    if patience_s:
        assert states[-1]["abandoned"] > 0
    day = trace(sim, "random", 3)
    assert day["end_s"] == start + 3600.0
    for want, got in zip(states, frames(day, times), strict=True):
        for c_want, c_got in zip(want["cars"], got["cars"], strict=True):
            assert c_got["state"] == c_want["state"]
            assert c_got["riders"] == c_want["riders"]
            assert c_got["position"] == pytest.approx(c_want["position"], abs=1e-6)
            assert c_got["load_kg"] == pytest.approx(c_want["load_kg"], abs=0.01)  # grams
        for side in ("up", "down"):
            assert [len(w) for w in got["waits"][side]] == [len(w) for w in want["waits"][side]]
            for w_got, w_want in zip(got["waits"][side], want["waits"][side], strict=True):
                assert sorted(w_got) == pytest.approx(sorted(w_want), abs=1e-5)
        assert (got["delivered"], got["abandoned"]) == (want["delivered"], want["abandoned"])
        assert got["mean_wait_s"] == pytest.approx(want["mean_wait_s"], abs=1e-6)
        assert got["energy_kwh"] == pytest.approx(want["energy_kwh"], abs=1e-7)  # mJ rounding


def test_the_space_time_plot_draws_each_run_through_its_phase_changes():
    _, day = scripted_day()
    # up 1 -> 4 (2 s speeding up, 4 s cruising, 2 s braking); doors; down to 2 after a
    # 1 s turn; doors; down to 1 (speeding up to full speed, 0 s cruising, braking)
    expected = [(15, 1), (15, 1), (17, 1.5), (21, 3.5), (23, 4)]
    expected += [(38, 4), (39, 4), (41, 3.5), (43, 2.5), (45, 2)]
    expected += [(60, 2), (60, 2), (62, 1.5), (62, 1.5), (64, 1)]
    got = car_paths(day)
    assert len(got) == 1
    assert got[0] == [(T0 + dt, pytest.approx(f, abs=1e-9)) for dt, f in expected]


def test_the_trace_accounts_for_everyone_and_is_versioned():
    sim, day = scripted_day()
    assert day["format"] == TRACE_FORMAT == "egcs-replay/1"
    p = day["passengers"]
    assert len(p["arrival_s"]) == len(ROWS) and p["car"] == [0, 0]
    assert p["board_s"] == [T0, T0 + 45.0] and p["alight_s"] == [T0 + 23.0, T0 + 64.0]
    assert [r[1:6] for r in day["runs"]] == [
        [T0 + 15.0, T0 + 23.0, 1, 4, 1],
        [T0 + 38.0, T0 + 45.0, 4, 2, -1],
        [T0 + 60.0, T0 + 64.0, 2, 1, -1],
    ]
    # the reversed run leaves rest 1 s after it was told to (turn time)
    # and, empty going down, draws (−Δm·g + M·a)/η = (750 g + 2750) / 0.8 J per metre of
    # speeding up: 50537.5 J per 4 m floor
    assert day["runs"][1][6][0] == [T0 + 39.0, T0 + 41.0, 0.0, 0.0, 0.25, 50537.5]
    assert [d[1:] for d in day["doors"]] == [
        [T0, T0 + 15.0, 1, 1],
        [T0 + 23.0, T0 + 38.0, 4, 1],
        [T0 + 45.0, T0 + 60.0, 2, 2],
        [T0 + 64.0, None, 1, 1],  # open when the day ended
    ]
    title = "a {{data}} </script> title"
    assert traces_in(page([day], title)) == [day]  # nothing in the page breaks its data


def test_a_trace_needs_the_event_log():
    env = egcs.parallel_env("paper")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="trace=True"):
        trace(env.sim, "naive")


def test_a_heavy_days_replay_stays_a_few_megabytes(tmp_path, capsys):
    out = tmp_path / "heavy.html"
    assert main(["replay", "--config", "heavy_day", "--policy", "naive", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert out.stat().st_size < 4e6
    html = out.read_text()
    assert "http://" not in html and "https://" not in html  # nothing fetched


def test_replay_command_side_by_side_and_windowed(tmp_path):
    out = tmp_path / "day.html"
    args = ["replay", "--config", "office_4car", "--policy", "naive,eta", "--seed", "2"]
    assert main([*args, "--window", "08:30-09:00", "--out", str(out)]) == 0
    data = traces_in(out.read_text())
    assert [d["label"] for d in data] == ["naive", "eta"]
    assert all(d["start_s"] == 30600.0 and d["end_s"] == 32400.0 for d in data)
    assert data[0]["passengers"]["arrival_s"] == data[1]["passengers"]["arrival_s"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--policy", ","], "error: --policy: name at least one policy (got ',')"),
        (["--policy", "naive,nope"], "error: policy: unknown policy"),
        (["--policy", "eta,eta"], "error: --policy: a policy is named twice (got 'eta')"),
        (["--window", "9-10"], "error: --window: must look like 08:30-09:30 (got '9-10')"),
        (["--out", "/nonexistent/dir/x.html"], "error: --out: cannot write file"),
    ],
)
def test_replay_bad_input_is_one_line(extra, message, capsys):
    args = ["replay", "--config", "paper", "--out", "x.html"]
    assert main([*args, *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1
