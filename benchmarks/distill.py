"""Distil a shipped ensemble into one network, and how often it decides as the ensemble.

Policy distillation (Rusu et al. 2016) with DAgger (Ross et al. 2011): a copy of the
ensemble's first member (one network of the shape of each member) learns the ensemble's
Q-values at every decision with a choice of actions (after the learner's parking rule)
on whole training days (seeds from 20000; the results table plays 0-9 and the
validation days are 900-929): first on ``--days`` days the ensemble plays, then, for each
of ``--rounds`` rounds, on ``--round-days`` more days the student plays itself, labelled by
the ensemble, so that it learns the states its own mistakes lead to. The loss is the
squared error of the allowed actions' Q-values plus ``--kl-weight`` × the KL divergence
of their softmaxes at a temperature of the ensemble's 10th-percentile gap between its
best two actions (so the closest choices weigh most). It prints, on the days
``--agree-seeds``, the share of the choices where the first member and then the student
decide as the ensemble does, in the ensemble's own play; ``--out`` writes the student as a
model file (compacted as shipped), playable as ``dqn:FILE``.

    python benchmarks/distill.py --target office_4car --out runs/office_4car_one.pt
"""

from __future__ import annotations

import argparse
import copy
import platform
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
from learning import TARGETS

import egcs
from baselines import run_episode
from baselines.dqn.checkpoint import compact, load_model, save_atomic
from baselines.dqn.network import MeanQ, masked_argmax
from baselines.dqn.policy import DQNPolicy
from baselines.evaluate import parse_seeds, pool_context
from baselines.policy import checkpoint_path, config_for
from egcs.config import fail

#: The first training day distillation plays (each round starts 1000 days further on).
FIRST_DAY = 20_000
BATCH = 1024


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


def teacher_on(name: str) -> tuple[object, DQNPolicy]:
    """An env of target ``name``'s building as its model plays it, and the model."""
    env = egcs.parallel_env(config_for(f"dqn:{name}", TARGETS[name].building()))
    return env, DQNPolicy.load(checkpoint_path(f"dqn:{name}"), env)


def play(job: tuple[str, int, dict | None]) -> tuple[np.ndarray, np.ndarray]:
    """The choices of day ``seed`` of target ``name``, played by its ensemble or, given
    its weights, by the student."""
    name, seed, student = job
    env, teacher = teacher_on(name)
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


def fit(student: torch.nn.Module, data: Choices, epochs: int, args, temperature: float) -> None:
    """``epochs`` passes over ``data`` (Adam, the learning rate falling linearly to 0)."""
    optimizer = torch.optim.Adam(student.parameters(), lr=args.learning_rate)
    n = len(data.obs)
    steps = epochs * -(-n // BATCH)
    schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda k: 1 - k / steps)
    order = torch.Generator().manual_seed(0)
    for _ in range(epochs):
        for rows in torch.randperm(n, generator=order).split(BATCH):
            q, target, mask = student(data.obs[rows]), data.q[rows], data.masks[rows]
            squared = ((q - target)[mask] ** 2).mean()
            theirs = torch.log_softmax(target.masked_fill(~mask, -1e9) / temperature, dim=1)
            mine = torch.log_softmax(q.masked_fill(~mask, -1e9) / temperature, dim=1)
            kl = (theirs.exp() * (theirs - mine)).sum(dim=1).mean()
            optimizer.zero_grad()
            (squared + args.kl_weight * kl).backward()
            optimizer.step()
            schedule.step()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", default="office_4car")
    parser.add_argument("--days", type=int, default=16)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--round-days", type=int, default=8)
    parser.add_argument("--epochs", type=int, default=12)
    parser.add_argument("--round-epochs", type=int, default=6)
    parser.add_argument("--kl-weight", type=float, default=1.0)
    parser.add_argument("--learning-rate", type=float, default=3e-4)
    parser.add_argument("--agree-seeds", default="30000:30002")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", help="write the student here (a model file)")
    args = parser.parse_args()
    try:
        for flag in ("days", "round_days", "epochs", "round_epochs", "workers"):
            if getattr(args, flag) < 1:
                raise fail(f"--{flag.replace('_', '-')}", "must be at least 1", getattr(args, flag))
        if args.rounds < 0:
            raise fail("--rounds", "must be at least 0", args.rounds)
        if args.target not in TARGETS or len(TARGETS[args.target].seeds) < 2:
            ensembles = ", ".join(n for n, t in TARGETS.items() if len(t.seeds) > 1)
            raise fail("--target", f"not a shipped ensemble; those are {ensembles}", args.target)
        agree_seeds = parse_seeds(args.agree_seeds, "--agree-seeds")
    except egcs.ConfigError as exc:
        parser.exit(2, f"error: {exc}\n")
    torch.set_num_threads(1)
    torch.manual_seed(0)
    name, start = args.target, time.perf_counter()
    teacher = teacher_on(name)[1].networks[0]
    student = copy.deepcopy(teacher.members[0])
    print(
        f"{platform.machine()}, Python {platform.python_version()}, egcs compiled: {egcs.compiled}"
    )
    with ProcessPoolExecutor(args.workers, mp_context=pool_context()) as pool:

        def choices(seeds: range | list[int], weights: dict | None = None) -> Choices:
            days = pool.map(play, [(name, seed, weights) for seed in seeds])
            return Choices(list(days), teacher)

        held = choices(agree_seeds)
        data = choices(range(FIRST_DAY, FIRST_DAY + args.days))
        temperature = data.temperature()
        print(
            f"{name}: {len(teacher.members)} networks; choices on days {args.agree_seeds} "
            f"decided as the ensemble does, by its first network: {held.agreement(student):.4f}"
        )
        fit(student, data, args.epochs, args, temperature)
        print(
            f"{len(data.obs)} choices of {args.days} days it played: {held.agreement(student):.4f}"
        )
        for k in range(1, args.rounds + 1):
            first = FIRST_DAY + 1000 * k
            more = choices(range(first, first + args.round_days), student.state_dict())
            own = more.agreement(student)
            data.extend(more)
            fit(student, data, args.round_epochs, args, temperature)
            print(
                f"round {k}: {own:.4f} on the {len(more.obs)} choices of {args.round_days} days "
                f"the student played; after it {held.agreement(student):.4f}"
            )
    print(f"{(time.perf_counter() - start) / 60:.1f} min")
    if args.out:
        payload = load_model(checkpoint_path(f"dqn:{name}"))
        single = {k: v for k, v in payload.items() if k != "members"}
        single["networks"] = [student.state_dict()]
        single["distilled_from"] = payload["members"]
        save_atomic(compact(single), Path(args.out))
        print(f"wrote {args.out}: dqn:{args.out}")


if __name__ == "__main__":
    main()
