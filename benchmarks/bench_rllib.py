"""Env steps per second: the local DQN trainer against PPO on Ray RLlib with 0, 1 and 2
env runners, on the same building (run in the ray extra's venv, ``.venv-ray``).

    .venv-ray/bin/python benchmarks/bench_rllib.py [--config office_4car] [--steps 20000]

Each figure is building steps sampled per wall second over a whole training run of
``--steps`` steps (sampling and learning together, held-out evaluation excluded), the
median of ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from pathlib import Path

import egcs


def dqn_steps_per_s(config: egcs.Config, steps: int) -> float:
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import train

    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        run = train(
            config, DQNConfig(steps=steps, eval_every=10 * steps), Path(out), progress=False
        )
        return run.step / (time.perf_counter() - start - run.eval_wall_s)


def rllib_steps_per_s(config: egcs.Config, steps: int, runners: int) -> float:
    import ray
    import torch
    from ray.tune.registry import register_env

    from baselines.rllib import ENV_NAME, algorithm_config, make_env, start_ray

    torch.set_num_threads(1)  # as egcs train --backend rllib runs it
    start_ray(None, runners + 1)
    try:
        register_env(ENV_NAME, make_env)
        algorithm = algorithm_config(config, "shared", runners, seed=0).build_algo()
        start, sampled = time.perf_counter(), 0
        while sampled < steps:
            result = algorithm.train()
            sampled = int(result["env_runners"]["num_env_steps_sampled_lifetime"])
        return sampled / (time.perf_counter() - start)
    finally:
        ray.shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="office_4car")
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cfg = egcs.load_config(args.config, {"env.action_mask": "constrained"})
    print(
        f"{platform.machine()}, Python {platform.python_version()}, {args.config}, "
        f"{args.steps} steps, median of {args.repeats}"
    )
    rows = [("local DQN (baselines.dqn)", lambda: dqn_steps_per_s(cfg, args.steps))]
    for runners in (0, 1, 2):
        rows.append(
            (
                f"RLlib PPO, {runners} env runners",
                lambda r=runners: rllib_steps_per_s(cfg, args.steps, r),
            )
        )
    for label, measure in rows:
        rates = [measure() for _ in range(args.repeats)]
        print(f"{label:<30} {statistics.median(rates):8.0f} steps/s")


if __name__ == "__main__":
    main()
