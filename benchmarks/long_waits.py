"""Where each policy's long waits fall: how many passengers waited longer than ``--over``
seconds, by hour of the day and by hall call (floor and direction), over days
``--seeds``. It is the diagnosis behind the README's note on ``office_4car``'s worst
waits.

    python benchmarks/long_waits.py [--config office_4car] [--seeds 940:946]
                                    [--policies eta,dqn:office_4car] [--over 120]
"""

from __future__ import annotations

import argparse
import datetime
import platform
from collections import Counter

from baselines.evaluate import parse_seeds
from baselines.policy import config_for, make_policy, run_episode
from egcs.config import Config, load_config
from egcs.env import ElevatorEnv
from egcs.metrics import records


def long_waits(name: str, config: Config, seeds: list[int], over_s: float) -> list[dict]:
    """The passengers of days ``seeds`` who waited longer than ``over_s`` seconds under
    policy ``name`` (their :func:`egcs.metrics.records` rows)."""
    rows = []
    for seed in seeds:
        env = ElevatorEnv(config_for(name, config))
        run_episode(env, make_policy(name, env, seed), seed=seed)
        rows += [r for r in records(env.sim) if r["wait_s"] > over_s]
    return rows


def call(row: dict) -> str:
    """A passenger's hall call: start floor and direction, e.g. ``2 down``."""
    up = row["destination_floor"] > row["start_floor"]
    return f"{row['start_floor']} {'up' if up else 'down'}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="office_4car")
    parser.add_argument("--seeds", default="940:946")
    parser.add_argument("--policies", default="eta,dqn:office_4car")
    parser.add_argument("--over", type=float, default=120.0, help="seconds")
    args = parser.parse_args()
    config, seeds = load_config(args.config), parse_seeds(args.seeds)
    print(f"{datetime.date.today()}, {platform.machine()}, {args.config}, days {args.seeds}")
    for name in args.policies.split(","):
        rows = long_waits(name, config, seeds, args.over)
        longest = max((r["wait_s"] for r in rows), default=0.0)
        print(f"{name}: {len(rows)} waited over {args.over:g} s (longest {longest:.0f} s)")
        hours = Counter(int(r["time_s"] // 3600) for r in rows)
        print("  by hour:", ", ".join(f"{h}h {n}" for h, n in sorted(hours.items())))
        calls = Counter(call(r) for r in rows)
        print("  by call:", ", ".join(f"{c} {n}" for c, n in calls.most_common()))


if __name__ == "__main__":
    main()
