"""Destination control against conventional hall calls on the same up-peak streams.

For ``up_peak`` and ``up_peak_dcs`` (the same building, hour and seeds; the second under
destination control with the ``etd`` assigner), with the ``collective`` car logic in
both: round trips measured on the event log (P persons and S stops per trip, RTT, the
interval and the handling capacity HC = 300·P/INT), mean wait and mean journey (total)
time, at the config's demand and at demands that saturate the group. A saturated
group's HC is the most it can carry: the up-peak handling capacity of lift-traffic
theory.

    python benchmarks/destination.py [--seeds 0:5] [--policy collective]
"""

from __future__ import annotations

import argparse
import platform
from dataclasses import fields
from datetime import date

import numpy as np

import egcs
from baselines import make_policy, run_episode
from baselines.evaluate import parse_seeds
from baselines.theory import UpPeak, measured_uppeak


def measure(
    config: str, demand: float, policy: str, seeds: list[int]
) -> tuple[UpPeak, float, float]:
    """Mean round-trip figures, mean wait and mean total time over ``seeds``."""
    cfg = egcs.load_config(config, {"traffic.rate_per_5min": demand})
    start, hour = cfg.traffic.start_s, cfg.traffic.duration_s
    window = (start + 600.0, start + hour - 600.0)  # skip the start-up and the tail
    trips, waits, totals = [], [], []
    for seed in seeds:
        env = egcs.parallel_env(cfg, trace=True)
        metrics = run_episode(env, make_policy(policy, env, seed=seed), seed=seed)
        trips.append(measured_uppeak(env.sim.trace, cfg.building.lobby, window))
        waits.append(metrics["mean_wait_s"])
        totals.append(metrics["mean_total_s"])
    mean = UpPeak(*(float(np.mean([getattr(t, f.name) for t in trips])) for f in fields(UpPeak)))
    return mean, float(np.mean(waits)), float(np.mean(totals))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0:5")
    parser.add_argument("--policy", default="collective")
    parser.add_argument("--demands", default="12,16,20", help="percent of the population per 5 min")
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds)
    base = egcs.load_config("up_peak")
    population = base.traffic.population_per_floor * (base.building.floors - 1)
    print(
        f"{date.today()}, {platform.machine()}, Python {platform.python_version()}, "
        f"policy {args.policy}, seeds {args.seeds}, population {population}"
    )
    print(
        f"{'demand %':>8} {'hall calls':<13} {'P':>6} {'S':>5} {'RTT s':>7} {'INT s':>6} "
        f"{'HC /5min':>8} {'HC %':>6} {'wait s':>7} {'total s':>8}"
    )
    for demand in (float(d) for d in args.demands.split(",")):
        for config, label in (("up_peak", "conventional"), ("up_peak_dcs", "destination")):
            trip, wait, total = measure(config, demand, args.policy, seeds)
            print(
                f"{demand:8.0f} {label:<13} {trip.P:6.2f} {trip.S:5.2f} {trip.RTT:7.1f} "
                f"{trip.INT:6.1f} {trip.HC:8.1f} {100 * trip.HC / population:6.2f} "
                f"{wait:7.1f} {total:8.1f}"
            )


if __name__ == "__main__":
    main()
