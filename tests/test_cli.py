"""The egcs command: output, JSON, records, CSV streams and one-line errors (exit 2)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from egcs.cli import main
from egcs.config import load_config
from egcs.metrics import RECORD_HEADER
from egcs.traffic import generate, read_csv


def egcs(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "egcs.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_simulate_prints_the_papers_log(capsys):
    assert main(["simulate", "--config", "paper", "--policy", "naive", "--seed", "0"]) == 0
    out = capsys.readouterr().out
    for field in (
        "Number of Events",
        "Number of People Moved",
        "Mean Total Time",
        "Median Total Time",
        "Max Total Time",
        "Sum Total Time",
        "Mean Wait Time",
    ):
        assert field in out


def test_simulate_json_records_and_replayed_passengers(tmp_path, capsys):
    day = tmp_path / "day.csv"
    assert main(["traffic", "--config", "paper", "--seed", "4", "--out", str(day)]) == 0
    capsys.readouterr()
    records = tmp_path / "records.csv"
    args = [
        "simulate",
        "--passengers",
        str(day),
        "--seed",
        "4",
        "--json",
        "--records",
        str(records),
    ]
    assert main(args) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert main(["simulate", "--seed", "4", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == metrics  # the same day, replayed
    with open(records) as f:
        rows = list(csv.DictReader(f))
    contract = "id time_s start_floor destination_floor weight_kg status car board_s alight_s"
    assert tuple(rows[0]) == RECORD_HEADER == (*contract.split(), "wait_s", "total_s")
    assert len(rows) == metrics["passengers"]
    assert sum(r["status"] == "delivered" for r in rows) == metrics["delivered"]
    total = sum(float(r["total_s"]) for r in rows if r["status"] == "delivered")
    assert total == pytest.approx(metrics["sum_total_s"])


def test_set_overrides_and_render(capsys):
    args = ["simulate", "--set", "building.cars=2", "--set", "env.end_s=27300", "--json"]
    assert main([*args, "--render", "ansi"]) == 0
    captured = capsys.readouterr()
    metrics = json.loads(captured.out)
    # the day is cut at env.end_s: exactly those who come before 07:35, all delivered
    day = generate(load_config("paper", {"building.cars": 2}), np.random.default_rng(0))
    assert metrics["passengers"] == int((day.time_s < 27300.0).sum()) == metrics["delivered"]
    assert "car_1" in captured.err  # frames go to stderr when stdout carries the JSON


def test_a_csv_day_is_cut_at_the_end_like_a_window(tmp_path, capsys):
    day = tmp_path / "day.csv"
    assert main(["traffic", "--config", "paper", "--seed", "4", "--out", str(day)]) == 0
    capsys.readouterr()
    assert main(["simulate", "--passengers", str(day), "--set", "env.end_s=36000", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    whole = read_csv(day, load_config("paper"))
    assert metrics["passengers"] == int((whole.time_s < 36000.0).sum()) < len(whole)


def test_configs_lists_every_bundled_config(capsys):
    assert main(["configs"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == [
        "crites_barto",
        "heavy_day",
        "office_4car",
        "paper",
        "up_peak",
        "up_peak_dcs",
    ]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "building.floors=1"], "error: building.floors: must be an integer >= 2 (got 1)"),
        (
            ["--set", "building.flors=3"],
            "error: building.flors: unknown key, did you mean 'floors'?",
        ),
        (["--set", "nonsense"], "error: --set: must look like key=value"),
        (["--config", "nope"], "error: config: no such bundled config or file"),
        (["--policy", "smart"], "error: policy: unknown policy"),
        (["--passengers", "/no/such.csv"], "error: traffic.path: cannot read file"),
    ],
)
def test_user_mistakes_exit_2_with_one_line(args, message):
    result = egcs("simulate", *args)
    assert result.returncode == 2
    assert result.stderr.strip() == result.stderr.strip().splitlines()[0]  # one line
    assert result.stderr.startswith(message)
    assert "Traceback" not in result.stderr


def test_bad_csv_row_exits_2_naming_the_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,start_floor,destination_floor,weight_kg\n27000,1,2,80\n27001,2,2,80\n")
    result = egcs("simulate", "--passengers", str(bad))
    assert result.returncode == 2
    assert "line 3: start_floor and destination_floor must differ (got 2)" in result.stderr


def test_simulate_does_not_import_torch_or_matplotlib():
    code = (
        "import sys; from egcs.cli import main; main(['simulate']); "
        "print('torch' in sys.modules, 'matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "False False"


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (["building.floors=10"], "trained for 8 floors, this building has 10 (got 10)"),
        (["env.hall_sensing=buttons"], "trained with env.hall_sensing counts, this env has"),
        (
            ["building.hall_calls=destination", "env.assigner=agent"],
            "error: env.assigner: rllib:",
        ),
    ],
)
def test_an_rllib_run_for_another_building_is_refused_before_any_day(
    sets, message, tmp_path, capsys
):
    """Ray is not needed to read a run's record: the check is the DQN's own."""
    from baselines.rllib import RUN_FILE, run_record

    trained = load_config("office_4car", {"env.action_mask": "constrained"})
    (tmp_path / RUN_FILE).write_text(json.dumps(run_record(trained, "shared", 1000)))
    args = ["evaluate", "--config", "office_4car", "--policies", f"rllib:{tmp_path}"]
    sets = [a for s in sets for a in ("--set", s)]
    assert main([*args, *sets, "--seeds", "0:1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "evaluate:" not in err
