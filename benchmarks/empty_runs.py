"""Runs with nobody aboard: how many each policy's cars make in one day, and over how many
floors, read from the simulator's event log (runs still under way at the end are left
out). It is the diagnosis behind the README's "Trading waiting for energy".

    python benchmarks/empty_runs.py [--config office_4car] [--seed 0]
                                    [--policies eta,dqn:office_4car]
"""

from __future__ import annotations

import argparse
import datetime
import platform

from baselines.policy import config_for, make_policy, run_episode
from egcs.config import load_config
from egcs.env import ElevatorEnv
from egcs.sim import Simulator


def empty_runs(sim: Simulator) -> tuple[int, int]:
    """The runs that left with no load, and the floors they covered."""
    loads = iter(sim.run_loads_kg)
    leaving: dict[int, tuple[int, float]] = {}  # car -> (floor it left, its load)
    runs = floors = 0
    for _, car, floor, what, _ in sim.trace:
        if what == "depart":
            leaving[car] = (floor, next(loads))
        elif what == "stop":
            start, load = leaving.pop(car)
            if load == 0:
                runs, floors = runs + 1, floors + abs(floor - start)
    return runs, floors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="office_4car")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policies", default="eta,dqn:office_4car")
    args = parser.parse_args()
    config = load_config(args.config)
    print(f"{datetime.date.today()}, {platform.machine()}, {args.config}, seed {args.seed}")
    print(f"{'policy':<20} {'empty runs':>10} {'floors':>8} {'energy kWh':>10}")
    for name in args.policies.split(","):
        env = ElevatorEnv(config_for(name, config), trace=True)
        metrics = run_episode(env, make_policy(name, env), seed=args.seed)
        runs, floors = empty_runs(env.sim)
        print(f"{name:<20} {runs:>10,} {floors:>8,} {metrics['energy_kwh']:>10.1f}")


if __name__ == "__main__":
    main()
