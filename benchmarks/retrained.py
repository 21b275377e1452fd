"""Whether retrained models should replace the shipped ones, judged on validation days.

For each target (``benchmarks/learning.py``'s ``TARGETS``) it plays the best rules
(``collective``, ``eta``), the shipped model ``dqn:NAME`` and the model ``RUNS/NAME``
(the run folder, or the student ``RUNS/NAME/distilled.pt`` of a target with
``distill``) on the held-out days ``--seeds`` (900-929 by default: apart from the
results table's 0-9 and more days than the 900-902 a run keeps its best networks by),
and prints the means over the days of the target's metric and of each day's worst wait,
then the retrained model's day-by-day differences from the shipped one on both, ± their
standard errors (``egcs evaluate --against``). A retrained model is to replace the
shipped one only if it is better on both means.

    python benchmarks/retrained.py --runs runs/models --targets paper,office_4car
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

from learning import TARGETS, model_of, target_names

import egcs
from baselines.dqn.checkpoint import model_file
from baselines.dqn.config import DQNConfig
from baselines.evaluate import evaluate, paired, paired_cell, parse_seeds
from egcs.config import fail

#: The best rules, beside the models.
RULES = ("collective", "eta")


def metric_of(name: str) -> str:
    """What a target's model is kept by: its ``eval_metric``."""
    return TARGETS[name].hp.get("eval_metric", DQNConfig.eval_metric)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", required=True, help="a folder with one run folder per target")
    parser.add_argument("--targets", default=",".join(TARGETS))
    parser.add_argument("--seeds", default="900:930")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    try:
        names = target_names(args.targets)
    except egcs.ConfigError as exc:
        parser.exit(2, f"error: {exc}\n")
    models = {name: model_of(Path(args.runs) / name, TARGETS[name]) for name in names}
    for name, model in models.items():
        if not model_file(model).is_file():
            what = f"no run folder {name} with a {model_file(model).name}"
            parser.exit(2, f"error: {fail('--runs', what, args.runs)}\n")
    seeds = parse_seeds(args.seeds)
    print(
        f"{platform.machine()}, Python {platform.python_version()}, egcs compiled: {egcs.compiled}"
    )
    print(f"days {args.seeds}; means over the days of the target's metric and of the worst wait")
    retrained_of = {name: f"dqn:{model}" for name, model in models.items()}
    width = max([36, *map(len, retrained_of.values())])  # the policy column fits every name
    print(f"{'target':26} {'metric':22} {'policy':{width}} {'metric':>10} {'max wait s':>11}")
    for name in names:
        cfg, metric = TARGETS[name].building(), metric_of(name)
        shipped, retrained = f"dqn:{name}", retrained_of[name]
        policies = [*RULES, shipped, retrained]
        results, _ = evaluate(cfg, policies, seeds, workers=args.workers, progress=False)
        means = {}
        for policy in policies:
            mean = results["policies"][policy]["mean"]  # over the days
            means[policy] = value, worst = mean[metric], mean["max_wait_s"]
            print(f"{name:26} {metric:22} {policy:{width}} {value:10.2f} {worst:11.1f}")
        versus = paired(results, shipped)["policies"][retrained]
        keys = (metric, "max_wait_s")
        cells = ", ".join(f"{key} {paired_cell(versus[key], key)}" for key in keys)
        print(f"{name:26} retrained - shipped, day by day: {cells}")
        better = all(r < s for r, s in zip(means[retrained], means[shipped], strict=True))
        print(f"{name:26} replace the shipped model: {'yes' if better else 'no'}")


if __name__ == "__main__":
    main()
