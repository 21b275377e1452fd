"""The learned dispatchers that ship with egcs (``dqn:NAME``): one for every bundled
building, each loads from the package, fits the building it names and dispatches a day."""

from __future__ import annotations

import dataclasses
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from baselines.dqn.checkpoint import halved, load_model, member, versions
from baselines.dqn.distill import Distillation
from baselines.policy import (
    REFERENCE_POLICIES,
    check_policy_name,
    config_for,
    make_policy,
    run_episode,
    shipped_models,
)
from egcs.cli import main
from egcs.config import ConfigError, bundled_configs, load_config, parse_assignment
from egcs.env import ElevatorEnv

SHIPPED = shipped_models()


def test_every_bundled_building_ships_a_model():
    assert set(bundled_configs()) <= set(SHIPPED)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_shipped_model_dispatches_the_busiest_hour_of_its_building(name):
    trained = load_config(load_model(SHIPPED[name])["config"])
    check_policy_name(f"dqn:{name}", trained)
    start = trained.traffic.start_s + 1800.0
    options = {"start_s": start, "end_s": start + 3600.0}

    def play(policy: str) -> dict:
        env = ElevatorEnv(config_for(policy, trained))
        return run_episode(env, make_policy(policy, env, seed=0), seed=0, options=options)

    learned, naive = play(f"dqn:{name}"), play("naive")
    assert learned["passengers"] == naive["passengers"] > 0
    assert (
        learned["delivered"] + learned["abandoned"] + learned["undelivered"]
        == learned["passengers"]
    )
    # a shipped model that waits longer than the paper's naive rule is a broken one
    assert learned["mean_wait_s"] < naive["mean_wait_s"]


def test_the_shipped_models_are_a_few_megabytes_in_all():
    """The learner issue's budget for the models inside the package: a few MB at most."""
    assert sum(path.stat().st_size for path in SHIPPED.values()) < 5_000_000


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_shipped_model_is_stored_compact(name):
    """As ``make models`` ships them: weights and biases in half precision, the input
    scaling in full (``checkpoint.compact``)."""
    for state in load_model(SHIPPED[name])["networks"]:
        for key, value in state.items():
            assert value.dtype == (torch.float16 if halved(key) else torch.float32), (name, key)


def test_a_shipped_model_runs_from_the_command_line(capsys):
    assert main(["simulate", "--config", "paper", "--policy", "dqn:paper", "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["delivered"] == metrics["passengers"] > 0


def test_a_shipped_model_is_evaluated_from_the_command_line(capsys):
    args = ["--config", "paper", "--policies", "naive,dqn:paper", "--seeds", "0:1"]
    assert main(["evaluate", *args, "--workers", "1", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    learned, naive = (results["policies"][n]["per_seed"][0] for n in ("dqn:paper", "naive"))
    assert learned["delivered"] == learned["passengers"] == naive["passengers"] > 0
    assert learned["mean_total_s"] < naive["mean_total_s"]


def test_commands_that_read_shipped_models_do_not_import_the_trainer(tmp_path):
    """``dqn:NAME``, ``egcs models`` and ``egcs ensemble`` (which compares the runs'
    ``recorded_hyperparameters``, here of two buildings) read checkpoints through
    ``baselines.dqn.config``, never the training loop and SuperSuit."""
    runs = [str(SHIPPED["paper"]), str(SHIPPED["heavy_day"])]
    code = (
        "import sys; from egcs.cli import main; "
        "main(['simulate', '--config', 'paper', '--policy', 'dqn:paper']); main(['models']); "
        f"assert main(['ensemble', *{runs!r}, '--out', {str(tmp_path / 'x.pt')!r}]) == 2; "
        "print('baselines.dqn.train' in sys.modules, 'supersuit' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False False"


def test_models_lists_every_shipped_model(capsys):
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines()] == [f"dqn:{n}" for n in SHIPPED]


def test_models_shows_an_ensembles_seeds_and_steps(capsys):
    """An ensemble, or one network distilled from one (``egcs distill``), is listed with
    its runs' seeds and the steps they were kept at."""
    assert main(["models"]) == 0
    lines = capsys.readouterr().out.splitlines()
    ensembles = 0
    for name, path in SHIPPED.items():
        payload = load_model(path)
        members = payload.get("members") or payload.get("distilled_from")
        if members:
            ensembles += 1
            seeds = ", ".join(str(m["seed"]) for m in members)
            steps = ", ".join(str(m["step"]) for m in members)
            what = f"ensemble of {len(members)} {payload['algo']} DQNs "
            if "distilled_from" in payload:
                what = f"one network distilled from an {what}"
            start = f"dqn:{name:<26} {what}"
            assert f"{start}(seeds {seeds}) kept at steps {steps} of " in "\n".join(lines)
    assert ensembles >= 1
    paper = next(line for line in lines if line.startswith("dqn:paper "))
    assert (
        " one network distilled from an ensemble of 5 shared DQNs (seeds 0, 1, 2, 3, 4) " in paper
    )


def test_an_unknown_model_name_is_one_line_naming_the_shipped_ones():
    with pytest.raises(ConfigError, match=r"shipped: .*paper.* \(got 'dqn:nope'\)"):
        check_policy_name("dqn:nope")


def learning_module():
    """``benchmarks/learning.py``, imported (it is a script, not a package module)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "learning.py"
    spec = importlib.util.spec_from_file_location("learning", path)
    learning = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = learning  # for its dataclasses
    try:
        spec.loader.exec_module(learning)
    finally:
        del sys.modules[spec.name]
    return learning


def test_a_target_of_several_seeds_trains_each_and_writes_their_ensemble(tmp_path, capsys):
    """What ``make models`` does for a target with ``seeds``: a run folder per seed, and
    their ensemble as the target's ``model.pt``, recording each run's seed and step; with
    ``distill``, that ensemble distilled into one network is the model it ships."""
    learning = learning_module()
    small = {"building.cars": 2, "traffic.profile": "uniform", "traffic.rate_per_s": 0.05,
             "traffic.duration_s": 400, "env.end_s": 28200}  # fmt: skip
    fast = {"learning_starts": 64, "batch_size": 32, "num_envs": 2, "buffer_size": 2000,
            "hidden": (32,), "eval_seeds": (900,), "epsilon_decay_steps": 300,
            "eval_every": 100}  # fmt: skip
    how = {"days": 1, "rounds": 0, "epochs": 1}
    target = learning.Target("paper", small, steps=200, hp=fast, seeds=(0, 3), distill=how)
    shipped = learning.train("tiny", target, tmp_path / "tiny")
    out = tmp_path / "tiny"
    assert shipped == out / learning.DISTILLED
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("tiny: trained 2 shared DQNs for 200 steps in ")
    assert printed[1].startswith("tiny: distilled the 2 into one network in ")
    runs = [load_model(out / f"seed_{seed}") for seed in (0, 3)]
    joined = load_model(out)
    assert [r["hyperparameters"]["seed"] for r in runs] == [0, 3]
    assert all(r["versions"] == versions() for r in runs)  # the processor's kernels too
    assert joined["members"] == [
        {"seed": r["hyperparameters"]["seed"], "step": r["step"], "versions": r["versions"]}
        for r in runs
    ]
    assert len(joined["networks"]) == 2
    # with distill, the ensemble its student learns from is in half precision, as shipped
    assert all(v.dtype == torch.float16 for k, v in joined["networks"][0].items() if halved(k))
    student = load_model(shipped)
    assert student["distilled_from"] == joined["members"] and len(student["networks"]) == 1
    assert student["distillation"] == dataclasses.asdict(Distillation(**how))


def test_a_checkpoint_records_the_processor_it_was_trained_on():
    """Training's float results depend on the kernels torch picks for the processor, so
    ``versions`` names both (``x86_64 AVX2, AMD EPYC``); the model name is
    ``/proc/cpuinfo``'s where Linux has one."""
    import platform

    from baselines.dqn.checkpoint import cpu_model

    recorded = versions()
    assert set(recorded) == {"egcs", "torch", "numpy", "python", "cpu"}
    machine, capability, model = recorded["cpu"].split(" ", 2)
    assert (machine, capability) == (
        platform.machine(),
        torch.backends.cpu.get_cpu_capability() + ",",
    )
    assert model == cpu_model() != ""
    info = Path("/proc/cpuinfo")
    lines = info.read_text().splitlines() if info.is_file() else []
    names = [line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")]
    if not names:
        pytest.skip("no model name in /proc/cpuinfo here")
    assert cpu_model() == names[0]


def test_shipping_a_run_stores_its_model_compact(tmp_path, monkeypatch):
    """``learning.py --ship`` (``ship``) saves a run's full-precision model into the
    package compacted."""
    from baselines.dqn.checkpoint import compact, save_atomic

    learning = learning_module()
    monkeypatch.setattr(learning, "SHIPPED_MODELS", tmp_path / "models")
    source = load_model(SHIPPED["paper"])
    full = [{k: v.float() for k, v in state.items()} for state in source["networks"]]
    save_atomic({**source, "networks": full}, tmp_path / "model.pt")  # a run folder
    learning.ship(tmp_path, "copy")
    shipped = load_model(tmp_path / "models" / "copy.pt")
    expected = compact({**source, "networks": full})
    for a, b in zip(shipped["networks"], expected["networks"], strict=True):
        assert all(torch.equal(a[k], b[k]) and a[k].dtype == b[k].dtype for k in b)
    assert any(v.dtype == torch.float16 for v in shipped["networks"][0].values())


def test_make_models_trains_each_shipped_model_with_its_recorded_settings():
    """``benchmarks/learning.py``'s ``TARGETS`` (what ``make models`` trains) name every
    shipped model, with the config, hyperparameters and training seeds (several: an
    ensemble) its checkpoint records (a hyperparameter an older checkpoint lacks counts
    as it was trained, ``recorded_hyperparameters``), and the distillation settings of
    one distilled from its ensemble."""
    from baselines.dqn.config import DQNConfig, recorded_hyperparameters
    from baselines.dqn.train import training_config

    learning = learning_module()
    assert set(learning.TARGETS) == set(SHIPPED)
    for name, target in learning.TARGETS.items():
        payload = load_model(SHIPPED[name])
        hp = DQNConfig(algo=target.algo, steps=target.steps)
        hp = hp.replace({**learning.AS_SHIPPED, **target.hp, "seed": target.seeds[0]})
        runs = payload.get("members") or payload.get("distilled_from") or [member(payload)]
        assert [m["seed"] for m in runs] == list(target.seeds), name  # each run from its seed
        how = None if target.distill is None else Distillation().replace(target.distill)
        assert payload.get("distillation") == (how and dataclasses.asdict(how)), name
        config = load_config(target.config, {**target.settings, **target.training})
        trained = load_config(payload["config"]).to_dict()  # older files: defaults filled in
        assert trained == training_config(config, hp).to_dict(), name
        expected = dataclasses.asdict(hp)
        assert recorded_hyperparameters(payload) == expected, name
        assert target.rival in REFERENCE_POLICIES, name  # what learning.py pairs it with


def test_make_run_trains_with_the_office_models_settings_but_overlapping():
    """``make run``'s ``RUN_ARGS`` are ``TARGETS["office_4car"]``'s training overrides and
    hyperparameters (what its README paragraph says), but for ``overlap`` (both cores)."""
    from baselines.dqn.config import DQNConfig

    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    assert "egcs train --config office_4car" in makefile
    text = re.search(r"^RUN_ARGS \?= ((?:.*\\\n)*.*)$", makefile, re.M).group(1)
    words = shlex.split(text.replace("\\\n", " "))
    pairs = [parse_assignment(value) for value in words[1::2]]
    assert set(words[::2]) == {"--set", "--hp"}
    sets = {k: v for flag, (k, v) in zip(words[::2], pairs, strict=True) if flag == "--set"}
    hps = {k: v for flag, (k, v) in zip(words[::2], pairs, strict=True) if flag == "--hp"}
    learning = learning_module()
    target = learning.TARGETS["office_4car"]
    assert sets == {**target.settings, **target.training}
    shipped = DQNConfig().replace({**learning.AS_SHIPPED, **target.hp})
    assert DQNConfig().replace(hps) == shipped.replace({"overlap": True})
