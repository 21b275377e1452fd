"""How fast egcs runs: the speed issue's figures in one table (``make bench``).

Every figure is the median of ``--runs`` runs on this machine (the day's stream drawn
inside each timed run):

- whole processes, start to exit: ``egcs simulate`` of a ``heavy_day`` day and
  ``egcs evaluate`` of ``office_4car`` on seeds 0..9;
- one day through ``run_episode`` with ``naive`` (the PettingZoo env, which plays a
  dispatcher that needs no observations through ``ElevatorEnv.dispatch``), through the
  env's ``reset``/``step`` API with observations (what a learner pays), and on the bare
  simulator;
- a 60-floor, 12-car office day, and how the cost per passenger grows with floors and
  cars (events and decisions per passenger, observation size);
- the ``eta`` dispatcher, whose cost grows with the lit calls times the cars: an
  ``office_4car`` day, and the 60-floor, 12-car morning peak (08:00-10:00);
- ``egcs train`` building steps per second, with the gradient steps in a process of
  their own (the default) and in the trainer's, and with twice the building copies;
  and how a vector step splits between drawing the batch, acting, stepping the
  buildings and learning.

Every figure of the table is timed with this interpreter's egcs and, with ``--compiled``,
with the compiled build's too (``make compiled``; setup.py); the rest with this one's.

    python benchmarks/bench_sim.py [--runs 5] [--quick] [--only TEXT] [--compiled PYTHON]
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import egcs
from baselines import make_policy, run_episode
from baselines.naive import NaivePolicy
from egcs.sim import BuildingView, Simulator
from egcs.traffic import generate

EGCS = str(Path(sys.executable).with_name("egcs"))
TOWER = {"building.floors": 60, "building.cars": 12, "traffic.workers_per_car": 300}
MORNING_PEAK = {"start_s": 28800.0, "end_s": 36000.0}  # 08:00-10:00


def median_s(run: Callable[[int], object], runs: int) -> float:
    """Median wall seconds of ``run(seed)`` over seeds 0..runs-1."""
    times = []
    for seed in range(runs):
        start = time.perf_counter()
        run(seed)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def command(*args: str) -> Callable[[int], object]:
    def run(seed: int) -> None:
        subprocess.run([EGCS, *args], check=True, capture_output=True)

    return run


def through_run_episode(
    config: str,
    overrides: dict | None = None,
    policy: str = "naive",
    options: dict | None = None,
) -> Callable[[int], dict]:
    def run(seed: int) -> dict:
        env = egcs.parallel_env(config, overrides=overrides)
        return run_episode(env, make_policy(policy, env, seed=seed), seed=seed, options=options)

    return run


def through_step(config: str) -> Callable[[int], dict]:
    """The PettingZoo API with observations built at every step."""

    def run(seed: int) -> dict:
        env = egcs.parallel_env(config)
        policy = make_policy("naive", env, seed=seed)
        obs, infos = env.reset(seed=seed)
        while env.agents:
            obs, _, _, _, infos = env.step(policy.act(obs, infos))
        return env.metrics()

    return run


def on_simulator(config: str, overrides: dict | None = None) -> Callable[[int], dict]:
    def run(seed: int) -> dict:
        cfg = egcs.load_config(config, overrides)
        sim = Simulator(cfg, generate(cfg, np.random.default_rng(seed)))
        view, policy, end = BuildingView(sim), NaivePolicy(seed=seed), cfg.env.end_s
        sim.advance(end)
        while not sim.done and sim.time < end:
            for i in sim.deciding:
                sim.act(i, policy.decide(view, view.car(i)))
            sim.advance(end)
        return {"passengers": len(sim.status), "events": sim.events, "decisions": sim.decisions}

    return run


def train_run(config: str, steps: int, num_envs: int, *hp: str) -> dict[str, float]:
    """One ``egcs train`` run of ``steps`` building steps, over its second half (learning
    has started by then), from the loop's own clocks in ``log.csv`` (held-out evaluations
    and checkpoints excluded): building steps per second of the loop, and ms per vector
    step in each part."""
    from baselines.dqn.train import PARTS  # lazy: the simulator's figures never load torch

    with tempfile.TemporaryDirectory() as out:
        values = (f"eval_every={steps // 2}", f"num_envs={num_envs}", *hp)
        hps = [arg for value in values for arg in ("--hp", value)]
        args = ["train", "--config", config, "--steps", str(steps), "--out", out, *hps]
        subprocess.run([EGCS, *args], check=True, capture_output=True)
        with open(Path(out, "log.csv")) as f:
            half, last = list(csv.DictReader(f))[-2:]
    seconds = {p: float(last[f"{p}_s"]) - float(half[f"{p}_s"]) for p in PARTS}
    done = int(last["step"]) - int(half["step"])
    per_vector_step = {p: 1e3 * s * num_envs / done for p, s in seconds.items()}
    return {"steps/s": done / sum(seconds.values()), **per_vector_step}


def table_rows() -> list[tuple[str, Callable[[int], object]]]:
    """The table's rows: a name and what one timed run does."""
    return [
        ("egcs simulate heavy_day naive (process)", command("simulate", "--config", "heavy_day")),
        (
            "egcs evaluate office_4car 0:10 (process)",
            command("evaluate", "--config", "office_4car", "--seeds", "0:10"),
        ),
        ("heavy_day run_episode naive", through_run_episode("heavy_day")),
        ("heavy_day reset/step with observations", through_step("heavy_day")),
        ("heavy_day simulator alone", on_simulator("heavy_day")),
        ("paper run_episode naive", through_run_episode("paper")),
        ("paper reset/step with observations", through_step("paper")),
        ("paper simulator alone", on_simulator("paper")),
        ("60 floors 12 cars run_episode naive", through_run_episode("office_4car", TOWER)),
        ("office_4car run_episode eta", through_run_episode("office_4car", policy="eta")),
        (
            "60 floors 12 cars eta, 08:00-10:00",
            through_run_episode("office_4car", TOWER, "eta", MORNING_PEAK),
        ),
    ]


def compiled_s(python: str, name: str, runs: int) -> float:
    """The median of figure ``name`` measured by ``python``, an interpreter whose egcs is
    the compiled build (``make compiled``)."""
    args = [python, __file__, "--runs", str(runs), "--figure", name]
    return float(subprocess.run(args, check=True, capture_output=True, text=True).stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="skip the scaling grid and train")
    parser.add_argument("--train-steps", type=int, default=20_000)
    parser.add_argument(
        "--only", metavar="TEXT", help="only the figures whose name holds TEXT (no grid, no train)"
    )
    parser.add_argument(
        "--compiled",
        metavar="PYTHON",
        help="also time every figure with this interpreter's egcs, the compiled build",
    )
    parser.add_argument("--figure", help=argparse.SUPPRESS)  # one figure's median, alone
    args = parser.parse_args()
    runs = args.runs
    if args.figure is not None:
        if not egcs.compiled:
            parser.exit(2, f"error: --compiled: this egcs is not compiled ({sys.executable})\n")
        print(median_s(dict(table_rows())[args.figure], runs))
        return
    print(f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"medians of {runs} runs (seeds 0..{runs - 1})\n")
    build = "compiled" if egcs.compiled else "Python"
    header = f"{'figure':<44} {build + ' s':>10}"
    print(header + (f" {'compiled s':>10}" if args.compiled else ""))
    for name, run in table_rows():
        if args.only is None or args.only in name:
            line = f"{name:<44} {median_s(run, runs):10.3f}"
            if args.compiled:
                line += f" {compiled_s(args.compiled, name, runs):10.3f}"
            print(line, flush=True)
    if args.quick or args.only is not None:
        return

    print("\ncost per passenger of an office day (naive, simulator alone, median of 3 runs)")
    header = f"{'floors':>6} {'cars':>4} {'passengers':>10} {'us/pass':>8} {'events/pass':>11}"
    print(header + f" {'decisions/pass':>14} {'group obs floats':>16}")
    for floors in (10, 20, 40, 60):
        for cars in (1, 4, 8, 12):
            overrides = {**TOWER, "building.floors": floors, "building.cars": cars}
            run = on_simulator("office_4car", overrides)
            wall, day = median_s(run, 3), run(0)
            n = day["passengers"]
            obs = cars * (9 + floors) + 6 * floors + 2  # group, hall_sensing counts
            print(
                f"{floors:6d} {cars:4d} {n:10d} {1e6 * wall / n:8.1f} {day['events'] / n:11.2f}"
                f" {day['decisions'] / n:14.2f} {obs:16d}",
                flush=True,
            )

    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import PARTS

    print(f"\negcs train, {args.train_steps} building steps, one run each, its second half:")
    print("building steps per second of the loop, and ms per vector step (one step of")
    print("every building copy) in each part; learn is the wait for the learner's process")
    header = f"{'config':<12} {'copies':>6} {'learner':<13} {'steps/s':>7}"
    print(header + "".join(f"{p:>7}" for p in PARTS))
    default = DQNConfig.num_envs
    runs = [
        ("paper", default, "own process", ()),
        ("paper", default, "same process", ("overlap=false",)),
        ("paper", 2 * default, "own process", ()),
        ("office_4car", default, "own process", ()),
        ("office_4car", default, "same process", ("overlap=false",)),
    ]
    for config, copies, where, hp in runs:
        figures = train_run(config, args.train_steps, copies, *hp)
        row = f"{config:<12} {copies:6d} {where:<13} {figures.pop('steps/s'):7.0f}"
        print(row + "".join(f"{ms:7.2f}" for ms in figures.values()), flush=True)


if __name__ == "__main__":
    main()
