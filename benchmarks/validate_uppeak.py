"""Validate the simulator against the CIBSE / Barney up-peak round-trip-time formulas.

Simulates the ``up_peak`` config with a dispatcher, measures round trips from the event
log (P persons per trip, S stops, H highest floor, RTT, interval, handling capacity) and
prints them next to the formulas evaluated with the measured P and the config's own
``t_v``, ``t_s`` and ``t_p``. First it checks the formulas on the worked example.

    python benchmarks/validate_uppeak.py [--policy collective] [--seeds 0:5]
"""

from __future__ import annotations

import argparse
from dataclasses import fields

import numpy as np

import egcs
from baselines import make_policy, run_episode
from baselines.evaluate import parse_seeds
from baselines.theory import UpPeak, cibse_uppeak, config_times, measured_uppeak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="up_peak")
    parser.add_argument("--policy", default="collective")
    parser.add_argument("--seeds", default="0:5")
    args = parser.parse_args()

    check = cibse_uppeak(N=10, P=12.8, L=4, t_v=2.0625, t_s=7.9375, t_p=1.2)
    print("worked check (N=10, P=12.8, L=4, t_v=2.0625, t_s=7.9375, t_p=1.2):")
    print(
        f"  S={check.S:.3f} H={check.H:.3f} RTT={check.RTT:.1f} INT={check.INT:.1f} "
        f"HC={check.HC:.1f}   (expected 7.404, 9.671, 137.3, 34.3, 111.9)"
    )

    cfg = egcs.load_config(args.config)
    lobby, cars = cfg.building.lobby, cfg.n_cars
    n_floors = cfg.building.floors - 1
    population = cfg.traffic.population_per_floor * n_floors
    window = (cfg.traffic.start_s + 600.0, cfg.traffic.start_s + cfg.traffic.duration_s - 600.0)
    t_v, t_s, t_p = config_times(cfg)
    sims = []
    for seed in parse_seeds(args.seeds):
        env = egcs.parallel_env(cfg, trace=True)
        run_episode(env, make_policy(args.policy, env, seed=seed), seed=seed)
        sims.append(measured_uppeak(env.sim.trace, lobby, window))
    sim = UpPeak(*(float(np.mean([getattr(m, f.name) for m in sims])) for f in fields(UpPeak)))
    theory = cibse_uppeak(N=n_floors, P=sim.P, L=cars, t_v=t_v, t_s=t_s, t_p=t_p)
    print(
        f"\n{cfg.name}: N={n_floors}, L={cars}, t_v={t_v:.4f} s, t_s={t_s:.4f} s, "
        f"t_p={t_p:.2f} s, policy {args.policy}, seeds {args.seeds}, "
        f"demand {cfg.traffic.rate_per_5min:g} % of {population} per 5 min"
    )
    print(f"{'':8} {'simulated':>10} {'formula':>10} {'diff':>8}")
    rows = [
        ("P", "P"),
        ("S", "S"),
        ("H", "H"),
        ("RTT s", "RTT"),
        ("INT s", "INT"),
        ("HC /5min", "HC"),
    ]
    for label, key in rows:
        a, b = getattr(sim, key), getattr(theory, key)
        print(f"{label:8} {a:10.2f} {b:10.2f} {100 * (a - b) / b:+7.1f}%")
    print(f"{'HC %pop':8} {100 * sim.HC / population:10.2f} {100 * theory.HC / population:10.2f}")


if __name__ == "__main__":
    main()
