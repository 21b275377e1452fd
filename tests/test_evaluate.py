"""egcs evaluate end to end: the table, JSON, CSV and plots agree; base-line/n is right."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import egcs
from baselines import make_policy, run_episode
from baselines.evaluate import parse_seeds, parse_window
from egcs.cli import main
from egcs.config import parse_assignment
from egcs.replay import traces_in
from egcs.traffic import generate

TINY = [
    "--config", "paper",
    "--set", "building.cars=2",
    "--set", "traffic.profile=uniform",
    "--set", "traffic.rate_per_s=0.05",
    "--set", "traffic.duration_s=900",
]  # fmt: skip


def test_end_to_end_outputs_agree(tmp_path, capsys):
    out = tmp_path / "eval"
    args = ["evaluate", *TINY, "--policies", "naive,eta", "--seeds", "0:2", "--out", str(out)]
    assert main([*args, "--window", "07:30-07:50", "--workers", "2"]) == 0
    table = capsys.readouterr().out
    assert "base-line/2" in table and "naive" in table and "eta" in table

    results = json.loads((out / "results.json").read_text())
    assert results["seeds"] == [0, 1]
    assert set(results["policies"]) == {"naive", "eta"}
    for name in (
        "wait_total_distribution",
        "wait_by_time_of_day",
        "energy_by_time_of_day",
        "space_time",
    ):
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # the first seed's day as replays: side by side, and one per policy
    def replayed(name: str) -> list[dict]:
        days = traces_in((out / name).read_text())
        assert all(d["seed"] == 0 for d in days)
        return days

    assert [d["label"] for d in replayed("replay.html")] == ["naive", "eta"]
    assert [d["label"] for d in replayed("replay_eta.html")] == ["eta"]
    alight_s = replayed("replay_naive.html")[0]["passengers"]["alight_s"]
    delivered = sum(a is not None for a in alight_s)
    assert delivered == results["policies"]["naive"]["per_seed"][0]["delivered"]

    # the JSON printed by --json is the same object (runs are deterministic)
    assert main([*args[:-2], "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == results

    # the CSV holds the same per-seed metrics
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    eta_seed1 = next(r for r in rows if r["policy"] == "eta" and r["seed"] == "1")
    expected = results["policies"]["eta"]["per_seed"][1]["mean_total_s"]
    assert float(eta_seed1["mean_total_s"]) == pytest.approx(expected)
    mean_row = next(r for r in rows if r["policy"] == "naive" and r["seed"] == "mean")
    per_seed = [m["mean_wait_s"] for m in results["policies"]["naive"]["per_seed"]]
    assert float(mean_row["mean_wait_s"]) == pytest.approx(np.mean(per_seed))

    # base-line/n: the naive dispatcher on one car, replaying the 2-car streams, / 2
    cfg = egcs.load_config("paper", dict(parse_assignment(a) for a in TINY[3::2]))
    one = cfg.replace({"building.cars": 1})
    b = []
    for seed in (0, 1):
        env = egcs.parallel_env(one)
        stream = generate(cfg, np.random.default_rng(seed))
        m = run_episode(env, make_policy("naive", env, seed=seed), seed, {"passengers": stream})
        b.append(m["mean_total_s"])
    base = results["baseline_n"]
    assert base["cars"] == 2
    assert base["mean_total_s"] == pytest.approx(np.mean(b))
    assert base["threshold_mean_total_s"] == pytest.approx(np.mean(b) / 2)
    for name in ("naive", "eta"):
        mean = results["policies"][name]["mean"]["mean_total_s"]
        assert base["beats"][name] == (mean < np.mean(b) / 2)


def test_seed_and_window_parsing():
    assert parse_seeds("0:10") == list(range(10))
    assert parse_seeds("3,5,8") == [3, 5, 8]
    assert parse_window("08:30-09:30") == (30600.0, 34200.0)
    with pytest.raises(egcs.ConfigError, match="--seeds: the range holds no seed"):
        parse_seeds("5:5")
    with pytest.raises(egcs.ConfigError, match="--window"):
        parse_window("late")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--policies", "naive,smart"], "error: policy: unknown policy"),
        (["--seeds", "4:2"], "error: --seeds: the range holds no seed"),
        (["--seeds", "a:b"], "error: --seeds: must look like 0:10"),
        (["--config", "missing.yaml"], "error: config: no such bundled config or file"),
        (["--set", "car.door_time_s=0"], "error: car.door_time_s: must be a number > 0 (got 0)"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, message):
    result = subprocess.run(
        [sys.executable, "-m", "egcs.cli", "evaluate", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.startswith(message) and len(result.stderr.strip().splitlines()) == 1
