"""How fast whole simulated days run with the naïve dispatcher.

Prints, as medians of several runs: wall seconds per day, passengers per wall second and
decisions per wall second, both through the PettingZoo API (``run_episode``) and
straight on the simulator (no observations, no env). The stream is drawn inside each
timed run in both paths.

    python benchmarks/bench_sim.py [--runs 5] [--configs paper,heavy_day]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

import egcs
from baselines import make_policy, run_episode
from baselines.naive import NaivePolicy
from egcs.sim import BuildingView, Simulator
from egcs.traffic import generate


def day_through_api(config: str, seed: int) -> dict:
    env = egcs.parallel_env(config)
    return run_episode(env, make_policy("naive", env, seed=seed), seed=seed)


def day_on_simulator(config: str, seed: int) -> dict:
    cfg = egcs.load_config(config)
    sim = Simulator(cfg, generate(cfg, np.random.default_rng(seed)))
    view, policy, end = BuildingView(sim), NaivePolicy(seed=seed), cfg.env.end_s
    sim.advance(end)
    while not sim.done and sim.time < end:
        for i in sim.deciding:
            sim.act(i, policy.decide(view, view.car(i)))
        sim.advance(end)
    return {"passengers": len(sim.status), "decisions": sim.decisions}


def measure(run, config: str, runs: int) -> tuple[float, dict]:
    times, result = [], {}
    for seed in range(runs):
        start = time.perf_counter()
        result = run(config, seed)
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--configs", default="paper,heavy_day")
    args = parser.parse_args()
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"median of {args.runs} runs (seeds 0..{args.runs - 1})")
    header = f"{'config':<12} {'path':<10} {'wall s':>8} {'passengers':>10} {'pass/s':>9}"
    print(header + f" {'decisions':>9} {'dec/s':>9}")
    for config in args.configs.split(","):
        for name, run in (("pettingzoo", day_through_api), ("simulator", day_on_simulator)):
            wall, result = measure(run, config, args.runs)
            p, d = result["passengers"], result["decisions"]
            rates = f"{p:10d} {p / wall:9.0f} {d:9d} {d / wall:9.0f}"
            print(f"{config:<12} {name:<10} {wall:8.3f} {rates}")


if __name__ == "__main__":
    main()
