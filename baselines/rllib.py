"""Ray RLlib: train the cars with PPO and action masking, act with what it learned, and
run evaluation days as Ray tasks (the optional extra ``pip install 'egcs[ray]'``).

The env goes to RLlib unchanged, as PettingZoo's parallel env behind RLlib's own
``ParallelPettingZooEnv``; :class:`RLlibObservations` only renames the observation's
``observation`` key to the ``observations`` that RLlib's masking module reads (the
``action_mask``, ``constrained`` or ``legal``, passes as it is). ``shared`` maps every car
to one module, ``independent`` each car to its own; under destination control with
``env.assigner: agent`` the ``dispatcher`` learns too, with a module of its own.

PPO with action masking (RLlib's ``ActionMaskingTorchRLModule``) is the algorithm: it is
the masked-discrete path RLlib supports on its new API stack, where DQN in multi-agent
mode needs a ``MultiAgentEpisodeReplayBuffer`` its default prioritized buffer cannot
replace. RLlib discounts per env step, not per simulated second: a step's reward is still
the exact cost of the simulated seconds it covers, but the SMDP discount γ^dt of the local
DQN (:mod:`baselines.dqn`) is not applied.

A run folder holds ``rllib.json`` (format, algo, config, the module of every car),
``checkpoint/`` (RLlib's), ``log.csv`` and ``learning_curve.png``; ``rllib:FOLDER``
loads it in ``make_policy``, ``egcs simulate`` and ``egcs evaluate``.
"""

from __future__ import annotations

import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from baselines.fit import check_fits
from baselines.policy import (
    HELD_OUT_SEEDS,
    REFERENCE_POLICIES,
    TRAIN_SEED_BASE,
    make_policy,
    play_days,
    with_passengers,
)
from egcs.assign import DISPATCHER
from egcs.config import Config, ConfigError, config_from_dict, fail
from egcs.env import ElevatorEnv

FORMAT = "egcs-rllib/1"
ENV_NAME = "egcs"
RUN_FILE = "rllib.json"
CHECKPOINT = "checkpoint"


def _ray() -> Any:
    try:
        import ray
    except ModuleNotFoundError as exc:
        raise ConfigError(
            f"rllib: needs the ray extra, pip install 'egcs[ray]' (got {exc})"
        ) from None
    return ray


class RLlibObservations(BaseParallelWrapper):
    """The env with each observation's ``observation`` key named ``observations``."""

    def __init__(self, env: ElevatorEnv) -> None:
        super().__init__(env)
        self._spaces = {
            agent: gym.spaces.Dict(
                {
                    "observations": env.observation_space(agent)["observation"],
                    "action_mask": env.observation_space(agent)["action_mask"],
                }
            )
            for agent in env.possible_agents
        }

    def observation_space(self, agent: str) -> Any:
        return self._spaces[agent]

    @staticmethod
    def rename(obs: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
        return {
            a: {"observations": o["observation"], "action_mask": o["action_mask"]}
            for a, o in obs.items()
        }

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return self.rename(obs), infos

    def step(self, actions: dict[str, Any]):
        obs, rewards, terminations, truncations, infos = self.env.step(actions)
        return self.rename(obs), rewards, terminations, truncations, infos


def make_env(env_config: dict[str, Any]) -> Any:
    """RLlib's env creator: ``env_config["config"]`` is the building as plain data and
    ``env_config["source"]`` the file it came from (a csv profile's path is relative to it)."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    source = env_config.get("source")
    config = config_from_dict(env_config["config"], Path(source) if source else None)
    return ParallelPettingZooEnv(RLlibObservations(ElevatorEnv(config)))


def modules_of(config: Config, algo: str) -> dict[str, str]:
    """The module each agent acts with: one for all cars (``shared``) or one each, and
    under ``env.assigner: agent`` one of its own for the ``dispatcher``."""
    if algo not in ("shared", "independent"):
        raise fail("--algo", "must be shared or independent", algo)
    cars = [f"car_{i}" for i in range(config.n_cars)]
    modules = {car: "shared" if algo == "shared" else car for car in cars}
    if config.dispatcher_agent:
        modules[DISPATCHER] = DISPATCHER
    return modules


def algorithm_config(config: Config, algo: str, num_env_runners: int, seed: int) -> Any:
    """PPO with action masking on the new API stack, every car mapped to its module."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.examples.rl_modules.classes.action_masking_rlm import (
        ActionMaskingTorchRLModule,
    )

    modules = modules_of(config, algo)
    source = str(config.source) if config.source else None
    return (
        PPOConfig()
        .environment(ENV_NAME, env_config={"config": config.to_dict(), "source": source})
        .env_runners(num_env_runners=num_env_runners, rollout_fragment_length=250)
        .training(train_batch_size_per_learner=1000, minibatch_size=250, num_epochs=4, gamma=0.99)
        .multi_agent(
            policies=set(modules.values()),
            policy_mapping_fn=lambda agent, *args, **kwargs: modules[agent],
        )
        .rl_module(
            rl_module_spec=MultiRLModuleSpec(
                rl_module_specs={
                    m: RLModuleSpec(module_class=ActionMaskingTorchRLModule)
                    for m in set(modules.values())
                }
            )
        )
        .debugging(seed=TRAIN_SEED_BASE + 1000 * seed)  # never an evaluation day
    )


class RLlibPolicy:
    """Greedy actions of RLlib modules, one per car (the same object for all when shared),
    from the observations and masks alone."""

    needs_observations = True

    def __init__(self, env: Any, modules: dict[str, Any]) -> None:
        self.agents = list(env.possible_agents)
        self.modules = modules

    @classmethod
    def load(cls, path: str | Path, env: Any, name: str | None = None) -> RLlibPolicy:
        """The run folder at ``path`` on ``env`` (``name`` is what errors call it)."""
        _ray()
        import torch
        from ray.rllib.core.rl_module.rl_module import RLModule

        where = name or f"rllib:{path}"
        run = read_run(Path(path), where)
        check_fits(run, env.unwrapped.config, where)
        torch.set_num_threads(1)  # one process per core when days run side by side
        root = Path(path) / CHECKPOINT / "learner_group" / "learner" / "rl_module"
        loaded = {m: RLModule.from_checkpoint(root / m) for m in set(run["modules"].values())}
        return cls(env, {agent: loaded[m] for agent, m in run["modules"].items()})

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: dict, infos: dict) -> dict[str, int]:
        import torch

        actions = dict.fromkeys(self.agents, 0)
        deciding = [a for a in self.agents if infos[a]["deciding"]]
        groups: dict[int, list[str]] = {}
        for agent in deciding:
            groups.setdefault(id(self.modules[agent]), []).append(agent)
        for agents in groups.values():
            batch = {
                "obs": {
                    "observations": torch.as_tensor(
                        np.stack([obs[a]["observation"] for a in agents])
                    ),
                    "action_mask": torch.as_tensor(
                        np.stack([obs[a]["action_mask"] for a in agents]).astype(np.float32)
                    ),
                }
            }
            with torch.no_grad():
                logits = self.modules[agents[0]].forward_inference(batch)["action_dist_inputs"]
            for agent, best in zip(agents, logits.argmax(dim=1).tolist(), strict=True):
                actions[agent] = int(best)
        return actions


def run_record(config: Config, algo: str, steps: int) -> dict[str, Any]:
    """What ``rllib.json`` says of a run: the building it learned, each agent's module,
    and the observation it learned from (what :func:`baselines.fit.check_fits` reads)."""
    return {
        "format": FORMAT,
        "algo": algo,
        "config": config.to_dict(),
        "modules": modules_of(config, algo),
        "observation": config.observation,
        "layout": list(ElevatorEnv(config).observe.layout),
        "steps": steps,
    }


def read_run(path: Path, where: str) -> dict[str, Any]:
    try:
        run = json.loads((path / RUN_FILE).read_text())
    except (OSError, ValueError):
        raise fail(where, f"no readable {RUN_FILE} in the run folder", str(path)) from None
    if run.get("format") != FORMAT:
        raise fail(where, f"not an {FORMAT} run", str(path))
    return run


def held_out(config: Config, make: Any, metric: str) -> float:
    """Mean ``metric`` of ``make(env)``'s policy over the held-out days that have
    passengers."""
    days = with_passengers(play_days(config, make, HELD_OUT_SEEDS))
    return float(np.mean([day[metric] for day in days])) if days else float("nan")


def train(
    config: Config,
    algo: str,
    steps: int,
    out: Path,
    num_env_runners: int = 0,
    address: str | None = None,
    seed: int = 0,
    metric: str = "mean_total_s",
    eval_every: int = 5,
) -> dict[str, Any]:
    """Train until ``steps`` env steps were sampled, with progress on stderr; every
    ``eval_every`` iterations and at the end, log the greedy policy's held-out
    ``metric``; save the run folder ``out``. Local Ray by default, the cluster at
    ``address`` if given. Torch runs one thread a process: a small network gains
    nothing from more, and spinning threads of several processes on few cores slowed
    sampling thirtyfold here."""
    ray = _ray()
    import torch
    from ray.tune.registry import register_env

    torch.set_num_threads(1)

    modules = modules_of(config, algo)
    if steps < 1:
        raise fail("--steps", "must be an integer >= 1", steps)
    if num_env_runners < 0:
        raise fail("--num-env-runners", "must be an integer >= 0", num_env_runners)
    out.mkdir(parents=True, exist_ok=True)
    started = start_ray(address, num_env_runners + 1)
    try:
        register_env(ENV_NAME, make_env)
        algorithm = algorithm_config(config, algo, num_env_runners, seed).build_algo()
        reference = {
            name: held_out(config, lambda env, n=name: make_policy(n, env, seed), metric)
            for name in REFERENCE_POLICIES
        }
        log: list[dict[str, Any]] = []
        sampled, iteration, clock_start = 0, 0, time.perf_counter()
        while sampled < steps:
            result = algorithm.train()
            iteration += 1
            sampled = int(result["env_runners"]["num_env_steps_sampled_lifetime"])
            wall = time.perf_counter() - clock_start
            print(
                f"rllib {algo}: iteration {iteration}, step {sampled}/{steps}, "
                f"{sampled / wall:.0f} steps/s",
                file=sys.stderr,
            )
            if iteration % eval_every and sampled < steps:
                continue
            learned = {a: algorithm.get_module(m) for a, m in modules.items()}
            score = held_out(config, lambda env, m=learned: RLlibPolicy(env, m), metric)
            log.append(
                {
                    "step": sampled,
                    "iteration": iteration,
                    f"eval_{metric}": score,
                    "best": False,
                    "wall_s": round(wall, 1),
                    "steps_per_s": round(sampled / wall, 1),
                }
            )
            print(f"rllib {algo}: held-out {metric} {score:.1f}", file=sys.stderr)
        log[-1]["best"] = True  # the checkpoint kept is the last
        algorithm.save(str((out / CHECKPOINT).resolve()))
    finally:
        if started:
            ray.shutdown()
    (out / RUN_FILE).write_text(json.dumps(run_record(config, algo, sampled), indent=2) + "\n")
    with open(out / "log.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(log[0]))
        writer.writeheader()
        writer.writerows(log)
    from baselines.plots import learning_curve  # lazy: matplotlib

    title = f"{config.name}: {algo} PPO (RLlib), held-out days {list(HELD_OUT_SEEDS)}"
    learning_curve(log, metric, reference, title, out / "learning_curve.png")
    return {"steps": sampled, "last_eval": log[-1][f"eval_{metric}"], "wall_s": log[-1]["wall_s"]}


def run_tasks_on_ray(run: Any, tasks: list[Any], address: str | None, cpus: int) -> list[Any]:
    """``[run(t) for t in tasks]``, each as a Ray task (local Ray with ``cpus`` CPUs, or
    the cluster at ``address``), in the order given. A task's own error (a bad
    checkpoint, say) comes back as it was raised."""
    ray = _ray()
    from ray.exceptions import RayTaskError

    started = start_ray(address, cpus)
    try:
        remote = ray.remote(run)
        return ray.get([remote.remote(task) for task in tasks])
    except RayTaskError as exc:
        if isinstance(exc.cause, ConfigError):
            raise exc.cause from None
        raise
    finally:
        if started:
            ray.shutdown()


def start_ray(address: str | None, cpus: int) -> bool:
    """Connect to the cluster at ``address``, else start local Ray with ``cpus`` CPUs,
    unless Ray is running in this process already; return whether this call started it."""
    ray = _ray()
    if ray.is_initialized():
        return False
    if not address:  # the workers' torch, one thread each, as this process's
        threads = {"env_vars": {"OMP_NUM_THREADS": "1"}}
        ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False, runtime_env=threads)
        return True
    try:
        ray.init(address=address, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise fail("--address", f"cannot connect to a Ray cluster there ({exc})", address) from None
    return True
