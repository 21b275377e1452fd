"""The learned dispatchers against the heuristics on held-out days, and how they are made.

Every target is a bundled building (and, for some, its ``hall_sensing: buttons`` twin)
with the settings its shipped model was trained with. By default this evaluates the
shipped models (``dqn:NAME``) beside naive, collective, eta and the base-line/n threshold
on seeds 0..9, which training never draws (training days come from seeds >= 10000), and
prints per target a table and every policy's day-by-day differences from the heuristic
the learner issue's target names (``rival``), with standard errors: the README's
learning table. ``--train`` first trains every target from scratch into ``--out``
(timed; a target of several seeds as ``NAME/seed_S`` folders and their ensemble
``NAME/model.pt``; for a target with ``distill`` that ensemble in half precision, as it
would ship, and its student, ``NAME/distilled.pt``) and evaluates those; ``--ship``
then copies each model into the package, its weights in half precision (``make
models``).

    python benchmarks/learning.py [--targets paper,office_4car] [--train [--ship]]
"""

from __future__ import annotations

import argparse
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import egcs
from baselines.evaluate import evaluate, format_paired, format_table, paired, parse_seeds
from baselines.policy import REFERENCE_POLICIES, SHIPPED_MODELS
from egcs.config import fail


@dataclass(frozen=True)
class Target:
    """A shipped model: what it is trained on and how."""

    config: str
    settings: dict[str, Any] = field(default_factory=dict)  # config overrides, training too
    training: dict[str, Any] = field(default_factory=dict)  # config overrides for training only
    algo: str = "shared"
    steps: int = 400_000
    hp: dict[str, Any] = field(default_factory=dict)  # DQNConfig overrides
    seeds: tuple[int, ...] = (0,)  # training seeds (not in hp); several: their runs' ensemble
    distill: dict[str, Any] | None = None  # Distillation overrides: ship the ensemble in one net
    rival: str = "eta"  # the heuristic the learner issue's target names for this building

    def building(self) -> egcs.Config:
        """The building its model is evaluated on (``settings``, without ``training``)."""
        return egcs.load_config(self.config, self.settings)


#: The shipped models, by name. Groups train on hall waiting (``env.reward=waiting``):
#: boarding then pays at once, where the system reward pays only at the far end of the
#: ride; the constraints make sure that whoever boards is delivered. ``crites_barto``
#: trains on its native squared waits (Crites & Barto's own objective).
#: The shipped models were trained with the gradient steps in the trainer's process, which
#: draws each batch after the step (``DQNConfig.overlap``); keeping that order is needed
#: for ``make models`` to retrain them bit for bit, though not enough: torch's kernels for
#: the processor count too (README, Results on held-out days).
#: They were also all trained on ``group_lean``, the observation from before ``group``
#: held all that the heuristics read (a target retrained on ``group`` says so in its hp).
AS_SHIPPED = {"overlap": False, "observation": "group_lean"}
SQUARED = {"reward_scale": 0.001, "eval_metric": "mean_squared_wait_s2"}
WAITING = {"env.reward": "waiting"}
BUTTONS = {"env.hall_sensing": "buttons"}
TARGETS = {
    "paper": Target(
        "paper",
        hp={"gamma": 0.995, "priority_alpha": 0.6},
        seeds=(0, 1, 2, 3, 4),
        distill={},
        rival="collective",
    ),
    "office_4car": Target(
        "office_4car",
        training=WAITING,
        steps=800_000,
        hp={"hidden": (512, 512), "tail_s": 60.0},
        seeds=(0, 1, 2, 3, 4),
        distill={},
    ),
    "office_4car_buttons": Target(
        "office_4car",
        BUTTONS,
        WAITING,
        steps=800_000,
        hp={"hidden": (512, 512)},
        seeds=(0, 1, 2),
        distill={"days": 64, "round_days": 16},
    ),
    "crites_barto": Target("crites_barto", hp=SQUARED),
    "crites_barto_independent": Target("crites_barto", algo="independent", hp=SQUARED),
    "crites_barto_buttons": Target("crites_barto", BUTTONS, hp=SQUARED),
    "up_peak": Target(
        "up_peak",
        training=WAITING,
        hp={"eval_metric": "mean_wait_s", "park_when_covered": True, "hidden": (512, 512)},
        seeds=(0, 1, 2, 3, 4),
        distill={"days": 128, "rounds": 3, "round_days": 32},
    ),
    "up_peak_dcs": Target(
        "up_peak_dcs",
        training=WAITING,
        hp={"eval_metric": "mean_wait_s", "park_when_covered": True, "hidden": (512, 512)},
    ),
    "heavy_day": Target("heavy_day", training=WAITING, hp={"eval_metric": "mean_wait_s"}),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", default=",".join(TARGETS))
    parser.add_argument("--train", action="store_true", help="train every target first")
    parser.add_argument("--ship", action="store_true", help="with --train: ship the models")
    parser.add_argument("--out", default="runs/learning", help="run folders for --train")
    parser.add_argument("--seeds", default="0:10")
    args = parser.parse_args()
    try:
        names = check(args)
    except egcs.ConfigError as exc:
        parser.exit(2, f"error: {exc}\n")
    seeds = parse_seeds(args.seeds)
    print(f"{platform.machine()}, Python {platform.python_version()}, torch on CPU")
    for name in names:
        target = TARGETS[name]
        policy = f"dqn:{name}"
        if args.train:
            model = train(name, target, Path(args.out) / name)
            policy = f"dqn:{model}"
            if args.ship:
                ship(model, name)
                policy = f"dqn:{name}"
        results, _ = evaluate(
            target.building(), [*REFERENCE_POLICIES, policy], seeds, progress=False
        )
        print(format_table(results))
        print(format_paired(paired(results, target.rival)))
        print()


def check(args: argparse.Namespace) -> list[str]:
    """The target names asked for; a bad one, or ``--ship`` alone, is one line."""
    if args.ship and not args.train:
        raise fail("--ship", "needs --train (it ships the models that run trains)", "--ship")
    return target_names(args.targets)


def target_names(text: str) -> list[str]:
    """The comma-separated target names of ``--targets``; an unknown one is one line."""
    names = text.split(",")
    for name in names:
        if name not in TARGETS:
            raise fail("--targets", f"unknown target; known: {', '.join(TARGETS)}", name)
    return names


#: The file a target with ``distill`` writes its ensemble's student to, beside the ensemble.
DISTILLED = "distilled.pt"


def train(name: str, target: Target, out: Path) -> Path:
    """Train ``target`` into ``out`` (one run folder, or with several seeds one folder per
    seed, ``seed_S``, and their ensemble as ``out/model.pt``, distilled into
    ``out/distilled.pt`` if the target says so); the model it ships."""
    from baselines.dqn.checkpoint import MODEL, compact, ensemble, load_model, save_atomic
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import train as train_dqn

    cfg = egcs.load_config(target.config, {**target.settings, **target.training})
    hp = DQNConfig(algo=target.algo, steps=target.steps).replace({**AS_SHIPPED, **target.hp})
    runs = [out] if len(target.seeds) == 1 else [out / f"seed_{s}" for s in target.seeds]
    start = time.perf_counter()
    for seed, run in zip(target.seeds, runs, strict=True):
        train_dqn(cfg, hp.replace({"seed": seed}), run, progress=False)
    if len(runs) > 1:
        joined = ensemble([load_model(run) for run in runs])
        # the ensemble a student learns from is the one that would ship (half precision)
        save_atomic(joined if target.distill is None else compact(joined), out / MODEL)
    minutes = (time.perf_counter() - start) / 60
    what = f"{target.algo} DQN" if len(runs) == 1 else f"{len(runs)} {target.algo} DQNs"
    print(f"{name}: trained {what} for {target.steps} steps in {minutes:.1f} min")
    if target.distill is None:
        return out
    from baselines.dqn.distill import Distillation, distill

    start = time.perf_counter()
    save_atomic(distill(out / MODEL, Distillation().replace(target.distill)), out / DISTILLED)
    minutes = (time.perf_counter() - start) / 60
    print(f"{name}: distilled the {len(runs)} into one network in {minutes:.1f} min")
    return model_of(out, target)


def model_of(folder: Path, target: Target) -> Path:
    """The model :func:`train` makes of ``target`` in ``folder`` and ships: the run folder
    (its ``model.pt``: the run's, or its runs' ensemble), or with ``distill`` the student."""
    return folder if target.distill is None else folder / DISTILLED


def ship(model: Path, name: str) -> None:
    """Copy ``model`` (a file or run folder) into the package as ``dqn:name``, compacted
    (float16 weights: the shipped models are a few MB in all)."""
    from baselines.dqn.checkpoint import compact, load_model, save_atomic

    SHIPPED_MODELS.mkdir(parents=True, exist_ok=True)
    save_atomic(compact(load_model(model)), SHIPPED_MODELS / f"{name}.pt")


if __name__ == "__main__":
    main()
