"""Ray: PPO with action masking on RLlib, its checkpoints as policies, and evaluation days
as Ray tasks. Needs the ``ray`` extra (``make test-ray`` builds ``.venv-ray``); skipped
without it unless ``EGCS_RAY_TESTS=1``, which makes its absence a failure."""

from __future__ import annotations

import csv
import json
import os

import pytest

from baselines.evaluate import parse_seeds
from egcs.cli import main
from egcs.config import ConfigError
from egcs.metrics import json_safe

ray = pytest.importorskip("ray") if not os.environ.get("EGCS_RAY_TESTS") else __import__("ray")


@pytest.mark.parametrize(
    ("config", "sets", "algo"),
    [
        ("paper", [], "shared"),
        ("office_4car", ["--set", "building.cars=2"], "shared"),
        ("office_4car", ["--set", "building.cars=2"], "independent"),
    ],
)
def test_two_rllib_iterations_then_evaluate_the_checkpoint(config, sets, algo, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--backend", "rllib", "--algo", algo, "--config", config, *sets]
    mask = ["--set", "env.action_mask=constrained"]
    assert main([*args, *mask, "--steps", "2000", "--out", str(out)]) == 0
    assert "policy rllib:" in capsys.readouterr().out
    assert (out / "rllib.json").is_file() and (out / "learning_curve.png").is_file()
    modules = json.loads((out / "rllib.json").read_text())["modules"]
    assert len(set(modules.values())) == (1 if algo == "shared" else len(modules))
    with open(out / "log.csv") as f:
        log = list(csv.DictReader(f))
    assert len(log) == 1 and int(log[0]["iteration"]) == 2
    # the checkpoint plays the held-out days exactly as the trained modules did, on the
    # building as given (the run's mask comes with it, as for dqn:PATH)
    evaluate = ["evaluate", "--config", config, *sets, "--policies", f"naive,rllib:{out}"]
    assert main([*evaluate, "--seeds", "900:903", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    learned = results["policies"][f"rllib:{out}"]["mean"]["mean_total_s"]
    # as the JSON writes it: a barely trained car may deliver no one on some day, and the
    # metric is then undefined, NaN in log.csv and null in JSON
    assert learned == json_safe(float(log[0]["eval_mean_total_s"]))
    simulate = ["simulate", "--config", config, *sets, "--policy", f"rllib:{out}", "--json"]
    assert main([*simulate, "--seed", "900"]) == 0
    day, first = json.loads(capsys.readouterr().out), results["policies"][f"rllib:{out}"]
    assert {key: day[key] for key in first["per_seed"][0]} == first["per_seed"][0]


def test_a_tasks_own_error_comes_back_as_raised():
    from baselines.rllib import run_tasks_on_ray

    with pytest.raises(ConfigError, match="^--seeds: must look like"):
        run_tasks_on_ray(parse_seeds, ["0:x"], None, 1)


def test_the_dispatcher_learns_beside_the_cars_on_a_running_ray(tmp_path, capsys):
    """``env.assigner: agent``: the dispatcher gets a module of its own and its checkpoint
    plays an evaluation day (a registration left without a car would raise). Training
    on a Ray this process started leaves it running."""
    out = tmp_path / "run"
    dcs = ["--config", "up_peak_dcs", "--set", "env.assigner=agent", "--set", "building.cars=2"]
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        args = ["train", "--backend", "rllib", *dcs, "--steps", "1000", "--out", str(out)]
        assert main(args) == 0
        assert ray.is_initialized()
    finally:
        ray.shutdown()
    assert json.loads((out / "rllib.json").read_text())["modules"] == {
        "car_0": "shared",
        "car_1": "shared",
        "dispatcher": "dispatcher",
    }
    capsys.readouterr()
    assert main(["evaluate", *dcs, "--policies", f"rllib:{out}", "--seeds", "0:1", "--json"]) == 0
    day = json.loads(capsys.readouterr().out)["policies"][f"rllib:{out}"]["per_seed"][0]
    assert day["passengers"] > 0


def test_evaluate_on_ray_tasks_equals_the_local_pool(capsys):
    args = ["evaluate", "--config", "office_4car", "--policies", "naive,eta", "--seeds", "0:2"]
    assert main([*args, "--json"]) == 0
    local = json.loads(capsys.readouterr().out)
    assert main([*args, "--json", "--backend", "ray", "--workers", "2"]) == 0
    assert json.loads(capsys.readouterr().out) == local


def test_rllib_errors_are_one_line(tmp_path, capsys):
    assert main(["evaluate", "--policies", f"rllib:{tmp_path}", "--seeds", "0:1"]) == 2
    assert capsys.readouterr().err.startswith(f"error: rllib:{tmp_path}: no readable rllib.json")
    assert main(["train", "--backend", "rllib", "--algo", "mixed", "--out", str(tmp_path)]) == 2
    assert "error: --algo: must be shared or independent (got 'mixed')" in capsys.readouterr().err
