"""What looking ahead is worth: a rule against the lookahead planner over it.

The planner (``baselines.dqn.lookahead.LookaheadGuide``, the learner's optional guide)
plays every allowed action, then the rule, for a horizon on copies of the building and
takes the cheapest: with foresight the copies hold the day to come (an oracle), without
only those who have arrived, and with ``--imagined`` those joined by the later arrivals
of ``--futures`` days drawn anew from the profile. Each plays under every mask of
``--masks``: ``legal`` (what the building allows) and ``constrained`` (Crites & Barto's
constraints, the learner's mask). Prints the mean over the days of each one's mean
total, mean wait and worst total time, and its wall seconds a day.

    python benchmarks/lookahead.py [--config paper] [--base collective] [--seeds 900:903]
        [--horizons 120,300,600] [--without 120,300] [--imagined 300 --futures 4]
        [--masks legal,constrained]
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable
from statistics import fmean
from typing import Any

import egcs
from baselines.dqn.lookahead import LookaheadGuide
from baselines.evaluate import parse_seeds
from baselines.policy import make_policy, play_days
from egcs.masks import MASKS


def horizons(text: str) -> list[float]:
    return [float(h) for h in text.split(",") if h]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="paper")
    parser.add_argument("--base", default="collective", help="the rule planned over")
    parser.add_argument("--seeds", default="900:903")
    parser.add_argument("--horizons", type=horizons, default=[120.0, 300.0, 600.0],
                        help="lookahead seconds with foresight")  # fmt: skip
    parser.add_argument("--without", type=horizons, default=[120.0, 300.0],
                        help="lookahead seconds without foresight")  # fmt: skip
    parser.add_argument("--imagined", type=horizons, default=[],
                        help="lookahead seconds over --futures days drawn anew")  # fmt: skip
    parser.add_argument("--futures", type=int, default=4,
                        help="days drawn anew for each --imagined horizon")  # fmt: skip
    parser.add_argument("--masks", type=lambda text: text.split(","),
                        default=["legal", "constrained"],
                        help="env.action_mask values to play under")  # fmt: skip
    args = parser.parse_args()
    unknown = sorted(set(args.masks) - set(MASKS))
    if unknown:
        parser.error(f"--masks: each must be one of {', '.join(MASKS)} (got {unknown[0]!r})")
    seeds = parse_seeds(args.seeds)
    players: list[tuple[str, str, str, Callable[[Any], Any]]] = [
        (args.base, "", "", lambda env: make_policy(args.base, env, 0))
    ]
    for foresight, chosen in ((True, args.horizons), (False, args.without)):
        for h in chosen:
            players.append(
                ("lookahead", f"{h:g}", "yes" if foresight else "no",
                 lambda env, h=h, f=foresight: LookaheadGuide(env, args.base, h, f))
            )  # fmt: skip
    for h in args.imagined:
        players.append(
            ("lookahead", f"{h:g}", f"{args.futures} drawn",
             lambda env, h=h: LookaheadGuide(env, args.base, h, False, futures=args.futures))
        )  # fmt: skip
    build = "compiled" if egcs.compiled else "Python"
    print(f"{platform.machine()}, Python {platform.python_version()}, egcs {build}")
    print(f"{args.config}, days {args.seeds}, over {args.base}; means over the days")
    print(f"{'mask':<13}{'dispatcher':<12}{'horizon s':>10}{'foresight':>10}"
          f"{'mean total s':>14}{'mean wait s':>13}{'max total s':>13}"
          f"{'wall s/day':>12}")  # fmt: skip
    for mask in args.masks:
        config = egcs.load_config(args.config, {"env.action_mask": mask})
        for name, horizon, foresight, make in players:
            start = time.perf_counter()
            days = play_days(config, make, seeds)
            wall = (time.perf_counter() - start) / len(days)
            keys = ("mean_total_s", "mean_wait_s", "max_total_s")
            total, wait, worst = (fmean(d[key] for d in days) for key in keys)
            print(f"{mask:<13}{name:<12}{horizon:>10}{foresight:>10}{total:>14.1f}{wait:>13.1f}"
                  f"{worst:>13.1f}{wall:>12.1f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
