"""Policy distillation: an ensemble's decisions in one network of a member's shape.

An ensemble of k runs (:func:`baselines.dqn.checkpoint.ensemble`) plays as the mean of k
networks' Q-values: k times the bytes and the work of one. Policy distillation (Rusu et
al. 2016) with DAgger (Ross et al. 2011) puts its decisions into one network. A copy of
the ensemble's first member learns the ensemble's Q-values at every decision with a
choice of actions (after the learner's parking rule) on whole training days. It learns
first on days the ensemble plays. Then, in each round, on more days the student plays
itself, labelled by the ensemble, so that it learns the states its own mistakes lead to.
The loss is the squared error of the allowed actions' Q-values plus a weight times the
KL divergence of their softmaxes. Their temperature is the ensemble's 10th-percentile gap
between its best two actions, so the closest choices weigh most.

The student plays as ``dqn:FILE`` like any single run. Its file records the ensemble's
``members`` as ``distilled_from`` and the settings as ``distillation``. The same
ensemble and settings give the same student bit for bit on the same processor's kernels.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

import egcs
from baselines.dqn.checkpoint import load_model, versions
from baselines.dqn.config import INF, check_ranges, replaced
from baselines.dqn.network import MeanQ, masked_argmax
from baselines.dqn.policy import DQNPolicy
from baselines.evaluate import pool_context, pool_size
from baselines.policy import config_for, run_episode
from egcs.config import fail, load_config

#: The days whose choices the agreement is reported on (training days the rounds do not play).
AGREE_SEEDS = (30_000, 30_001)


#: The settings' ranges, as :data:`baselines.dqn.config.RANGES` gives the hyperparameters'
#: (a round's days start 1000 after the last's, so a stage plays at most 1000).
DISTILLATION_RANGES = {
    "days": (1, 1000, (True, True)),
    "rounds": (0, INF, (True, False)),
    "round_days": (1, 1000, (True, True)),
    "epochs": (1, INF, (True, False)),
    "round_epochs": (1, INF, (True, False)),
    "kl_weight": (0.0, INF, (True, False)),
    "learning_rate": (0.0, INF, (False, False)),
    "batch_size": (1, INF, (True, False)),
    "first_day": (0, INF, (True, False)),
}


@dataclass(frozen=True)
class Distillation:
    """How an ensemble is distilled (the student's file records it as ``distillation``)."""

    days: int = 16
    """Training days the ensemble plays first (seeds ``first_day`` on)."""
    rounds: int = 2
    """DAgger rounds after them: days the student plays, labelled by the ensemble."""
    round_days: int = 8
    """Days the student plays in each round (round k's from seed ``first_day + 1000 k``)."""
    epochs: int = 12
    """Passes over the choices of the ensemble's days."""
    round_epochs: int = 6
    """Passes over all the choices so far after each round."""
    kl_weight: float = 1.0
    """Weight of the KL divergence of the allowed actions' softmaxes beside the squared
    error of their Q-values."""
    learning_rate: float = 3e-4
    """Adam's learning rate at the start of each fit, falling linearly to 0 over it."""
    batch_size: int = 1024
    """Choices per gradient step."""
    first_day: int = 20_000
    """The first day played (a training day: evaluation plays 0-9 and 900-929)."""

    def __post_init__(self) -> None:
        check_ranges(self, DISTILLATION_RANGES)

    def replace(self, overrides: dict[str, Any]) -> Distillation:
        """A copy with ``--hp key=value`` overrides, each checked against the field's type
        and range (one :class:`ConfigError` line)."""
        return replaced(self, overrides, "distillation setting")


class Recorder:
    """Plays ``player`` and keeps, at every decision with a choice, each deciding car's
    observation and its mask as ``teacher`` narrows it (the parking rule)."""

    def __init__(self, player: DQNPolicy, teacher: DQNPolicy) -> None:
        self.player, self.teacher = player, teacher
        self.obs: list[np.ndarray] = []
        self.masks: list[np.ndarray] = []

    def reset(self, seed: int | None = None) -> None:
        self.player.reset(seed)

    def act(self, obs: dict, infos: dict) -> dict[str, int]:
        agents = self.teacher.agents
        deciding = [i for i, agent in enumerate(agents) if infos[agent]["deciding"]]
        if deciding:
            x, masks = self.teacher.inputs(obs, deciding)
            choice = masks.sum(axis=1) >= 2
            self.obs.append(x[choice])
            self.masks.append(masks[choice])
        return self.player.act(obs, infos)


def teacher_on(model: Path) -> tuple[Any, DQNPolicy]:
    """An env of the building ``model`` was trained on, as it plays it, and the model."""
    trained = load_config(load_model(model)["config"])
    env = egcs.parallel_env(config_for(f"dqn:{model}", trained))
    return env, DQNPolicy.load(model, env)


def play(job: tuple[Path, int, dict | None]) -> tuple[np.ndarray, np.ndarray]:
    """The choices of day ``seed`` played by the ensemble at ``model`` or, given its
    weights, by the student."""
    model, seed, student = job
    env, teacher = teacher_on(model)
    player = teacher
    if student is not None:
        network = copy.deepcopy(teacher.networks[0].members[0])
        network.load_state_dict(student)
        player = DQNPolicy(env, [network], teacher.parking)
    seen = Recorder(player, teacher)
    run_episode(env, seen, seed)
    return np.concatenate(seen.obs), np.concatenate(seen.masks)


class Choices:
    """Observations, masks and the ensemble's Q-values at the choices of some days."""

    def __init__(self, days: list[tuple[np.ndarray, np.ndarray]], teacher: MeanQ) -> None:
        self.obs = torch.as_tensor(np.concatenate([d[0] for d in days]))
        self.masks = torch.as_tensor(np.concatenate([d[1] for d in days]))
        with torch.no_grad():
            self.q = teacher(self.obs)

    def extend(self, other: Choices) -> None:
        for key in ("obs", "masks", "q"):
            setattr(self, key, torch.cat([getattr(self, key), getattr(other, key)]))

    def agreement(self, network: torch.nn.Module) -> float:
        """The share of these choices where ``network`` picks the ensemble's action."""
        with torch.no_grad():
            mine = masked_argmax(network(self.obs), self.masks)
        return float((mine == masked_argmax(self.q, self.masks)).float().mean())

    def temperature(self) -> float:
        """The 10th percentile of the ensemble's gap between its best two actions."""
        top = self.q.masked_fill(~self.masks, -torch.inf).topk(2, dim=1).values
        return float(torch.quantile(top[:, 0] - top[:, 1], 0.1))


def fit(
    student: torch.nn.Module, data: Choices, epochs: int, how: Distillation, temperature: float
) -> None:
    """``epochs`` passes over ``data`` (Adam, the learning rate falling linearly to 0)."""
    optimizer = torch.optim.Adam(student.parameters(), lr=how.learning_rate)
    n = len(data.obs)
    steps = epochs * -(-n // how.batch_size)
    schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda k: 1 - k / steps)
    order = torch.Generator().manual_seed(0)
    for _ in range(epochs):
        for rows in torch.randperm(n, generator=order).split(how.batch_size):
            q, target, mask = student(data.obs[rows]), data.q[rows], data.masks[rows]
            squared = ((q - target)[mask] ** 2).mean()
            theirs = torch.log_softmax(target.masked_fill(~mask, -1e9) / temperature, dim=1)
            mine = torch.log_softmax(q.masked_fill(~mask, -1e9) / temperature, dim=1)
            kl = (theirs.exp() * (theirs - mine)).sum(dim=1).mean()
            optimizer.zero_grad()
            (squared + how.kl_weight * kl).backward()
            optimizer.step()
            schedule.step()


def check_ensemble(payload: dict[str, Any], name: str) -> None:
    """One :class:`ConfigError` line unless ``payload`` is an ensemble of shared DQNs
    deciding for the cars."""
    members = payload.get("members", [])
    if len(members) < 2:
        raise fail("distill", "needs an ensemble of two runs or more (egcs ensemble)", name)
    if payload["algo"] != "shared" or payload.get("cars"):
        raise fail("distill", "needs an ensemble of shared DQNs playing the cars", name)


def distill(
    model: str | Path,
    how: Distillation = Distillation(),
    workers: int | None = None,
    agree_seeds: Sequence[int] = AGREE_SEEDS,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The ``model.pt`` payload of the ensemble at ``model`` distilled into one network
    (full precision). Days are played by ``workers`` processes (default: one per core).
    ``log``, if given, gets a line after each stage: how often the network decides as the
    ensemble does on the choices of days ``agree_seeds``, in the ensemble's own play."""
    path = Path(model)
    payload = load_model(path)
    check_ensemble(payload, str(model))
    say = log or (lambda line: None)
    torch.set_num_threads(1)
    teacher = teacher_on(path)[1].networks[0]
    student = copy.deepcopy(teacher.members[0])
    with ProcessPoolExecutor(pool_size(workers), mp_context=pool_context()) as pool:

        def choices(seeds: Sequence[int], weights: dict | None = None) -> Choices:
            days = pool.map(play, [(path, seed, weights) for seed in seeds])
            return Choices(list(days), teacher)

        held = choices(agree_seeds)
        data = choices(range(how.first_day, how.first_day + how.days))
        temperature = data.temperature()
        if not temperature > 0:
            raise fail("distill", "the ensemble's best two actions tie too often", temperature)
        say(
            f"{len(teacher.members)} networks; on the choices of days {list(agree_seeds)} "
            f"the first decides as the ensemble does at {held.agreement(student):.4f}"
        )
        fit(student, data, how.epochs, how, temperature)
        say(
            f"after the {len(data.obs)} choices of the {how.days} days the ensemble played: "
            f"{held.agreement(student):.4f}"
        )
        for k in range(1, how.rounds + 1):
            first = how.first_day + 1000 * k
            more = choices(range(first, first + how.round_days), student.state_dict())
            own = more.agreement(student)
            data.extend(more)
            fit(student, data, how.round_epochs, how, temperature)
            say(
                f"round {k}: {own:.4f} on the {len(more.obs)} choices of {how.round_days} "
                f"days the student played; after it {held.agreement(student):.4f}"
            )
    single = {k: v for k, v in payload.items() if k != "members"}
    return {
        **single,
        "networks": [student.state_dict()],
        "distilled_from": payload["members"],
        "distillation": dataclasses.asdict(how),
        "versions": versions(),
    }
