"""egcs evaluate end to end: the table, JSON, CSV and plots agree; base-line/n is right."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import egcs
from baselines import make_policy, run_episode
from baselines.evaluate import (
    PAIRED,
    evaluate,
    format_paired,
    paired,
    parse_seeds,
    parse_window,
)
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


def test_paired_differences_by_hand():
    def day(value: float) -> dict[str, float]:  # metric k of PAIRED: (k + 1) × value
        return {key: value * k for k, (key, _) in enumerate(PAIRED, 1)}

    results = {
        "policies": {
            "eta": {"per_seed": [day(10), day(20), day(30), day(40)]},
            "dqn": {"per_seed": [day(9), day(22), day(27), day(40)]},  # -1, +2, -3, 0
        }
    }
    comparison = paired(results, "eta")
    assert (comparison["against"], comparison["days"]) == ("eta", 4)
    assert list(comparison["policies"]) == ["dqn"]
    for k, (key, _) in enumerate(PAIRED, 1):
        m = comparison["policies"]["dqn"][key]
        # mean -0.5 k; standard deviation (ddof 1) k·sqrt(13/3); over sqrt(4) days
        se = pytest.approx(k * (13 / 12) ** 0.5)
        assert m == {"mean": -0.5 * k, "se": se, "lower": 2, "higher": 1}, key
    lines = format_paired(comparison).splitlines()
    assert lines[0].startswith("against eta, day by day: the mean of (policy - eta)")
    assert lines[0].endswith("over 4 days (days lower/higher)")
    assert lines[2].split()[:9] == [
        "dqn",
        "-0.50",
        "±",
        "1.04",
        "(2/1)",
        "-1.00",
        "±",
        "2.08",
        "(2/1)",
    ]
    assert lines[2].rstrip().endswith("-2 ± 5 (2/1)")  # squared waits (× 5): whole s²
    refused = r"--against: must be one of --policies \(eta, dqn\)"
    with pytest.raises(egcs.ConfigError, match=refused):
        paired(results, "collective")

    # one day: no standard error; a metric undefined on a day: n/a, no counts
    one = {
        "policies": {
            name: {"per_seed": r["per_seed"][:1]} for name, r in results["policies"].items()
        }
    }
    one["policies"]["dqn"]["per_seed"][0] = {**day(9), "max_wait_s": float("nan")}
    comparison = paired(one, "eta")
    undefined = comparison["policies"]["dqn"]["max_wait_s"]
    assert math.isnan(undefined["mean"]) and math.isnan(undefined["se"])
    assert (undefined["lower"], undefined["higher"]) == (None, None)
    assert math.isnan(comparison["policies"]["dqn"]["mean_total_s"]["se"])
    lines = format_paired(comparison).splitlines()
    assert lines[0].endswith("over 1 day (days lower/higher)")
    assert lines[2].split() == [
        "dqn",
        "-1.00",
        "(1/0)",
        "-2.00",
        "(1/0)",
        "-3.00",
        "(1/0)",
        "n/a",
        "-5",
        "(1/0)",
    ]
    assert lines[3] == "n/a: undefined on at least one seed (nobody delivered that day)"


def test_against_prints_and_records_the_paired_differences(tmp_path, capsys, monkeypatch):
    args = ["evaluate", *TINY, "--policies", "naive,eta", "--seeds", "0:3", "--workers", "1"]
    out = tmp_path / "eval"
    assert main([*args, "--against", "eta", "--json", "--out", str(out)]) == 0
    results = json.loads(capsys.readouterr().out)
    assert json.loads((out / "results.json").read_text())["paired"] == results["paired"]
    naive, eta = (results["policies"][p]["per_seed"] for p in ("naive", "eta"))
    for key, _ in PAIRED:
        diffs = np.array([n[key] - e[key] for n, e in zip(naive, eta, strict=True)])
        got = results["paired"]["policies"]["naive"][key]
        assert got["mean"] == pytest.approx(diffs.mean())
        assert got["se"] == pytest.approx(diffs.std(ddof=1) / 3**0.5)
        assert (got["lower"], got["higher"]) == ((diffs < 0).sum(), (diffs > 0).sum())
    assert main([*args, "--against", "eta"]) == 0
    printed = capsys.readouterr().out.splitlines()
    at = next(i for i, line in enumerate(printed) if line.startswith("against eta, day by day"))
    row = printed[at + 2]  # after the title and the header
    got = results["paired"]["policies"]["naive"]["mean_total_s"]
    assert row.split()[:4] == ["naive", f"{got['mean']:+.2f}", "±", f"{got['se']:.2f}"]

    def no_days(*_args, **_kwargs):
        raise AssertionError("a bad --against is refused before any day is played")

    monkeypatch.setattr("baselines.evaluate.evaluate", no_days)
    assert main([*args, "--against", "smart"]) == 2
    assert capsys.readouterr().err == (
        "error: --against: must be one of --policies (naive, eta) (got 'smart')\n"
    )


def test_evaluate_refuses_a_policy_named_twice():
    config = egcs.load_config("paper")
    refused = r"^policies: a policy is named twice \(got 'eta'\)$"
    with pytest.raises(egcs.ConfigError, match=refused):
        evaluate(config, ["eta", "naive", "eta"], [0], workers=1, progress=False)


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
        (["--policies", "eta,naive,eta"], "error: --policies: a policy is named twice (got 'eta')"),
        (["--seeds", "4:2"], "error: --seeds: the range holds no seed"),
        (["--seeds", "a:b"], "error: --seeds: must look like 0:10"),
        (["--seeds=-1:2"], "error: --seeds: seeds must be at least 0 (got '-1:2')"),
        (["--workers", "0"], "error: --workers: must be at least 1 (got 0)"),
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
