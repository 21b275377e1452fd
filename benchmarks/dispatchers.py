"""The classic dispatchers on the bundled group buildings, under both hall sensings.

Prints ``egcs evaluate``'s table for ``office_4car``, and Crites & Barto's measures for
``crites_barto`` next to the figures they published, once with ``env.hall_sensing:
counts`` (the group knows how many wait at each call) and once with ``buttons`` (only
lit buttons and their ages, as a conventional installation knows).

    python benchmarks/dispatchers.py [--seeds 0:10]
"""

from __future__ import annotations

import argparse
import datetime
import platform

import egcs
from baselines.evaluate import evaluate, format_table, parse_seeds

POLICIES = ["naive", "collective", "eta"]
#: Crites & Barto (1996), down-peak without up or inter-floor traffic: AWT s, mean
#: squared wait s², system time s, % waits over 60 s.
CRITES_BARTO = {
    "SECTOR": (21.4, 674, 47.7, 1.12),
    "DLB": (19.4, 658, 53.2, 2.74),
    "LQF": (19.1, 534, 46.6, 0.89),
    "HUFF": (16.8, 396, 48.6, 0.16),
    "FIM": (16.0, 359, 47.9, 0.11),
    "ESA": (15.1, 338, 47.1, 0.25),
    "RL (one shared network)": (14.8, 320, 41.8, 0.09),
}
MEASURES = ("mean_wait_s", "mean_squared_wait_s2", "mean_total_s", "pct_wait_over_60s")


def crites_barto_table(results: dict) -> str:
    lines = [
        f"{'dispatcher':<28} {'AWT s':>7} {'mean sq. wait s2':>17} {'system time s':>14}"
        f" {'% waits > 60 s':>15} {'max wait s':>11}"
    ]
    for name, res in results["policies"].items():
        awt, sq, system, over = (res["mean"][k] for k in MEASURES)
        worst = res["mean"]["max_wait_s"]
        lines.append(
            f"{'egcs ' + name:<28} {awt:7.1f} {sq:17,.0f} {system:14.1f} {over:15.2f} {worst:11.1f}"
        )
    for name, (awt, sq, system, over) in CRITES_BARTO.items():
        lines.append(f"{'C&B ' + name:<28} {awt:7.1f} {sq:17,.0f} {system:14.1f} {over:15.2f}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0:10")
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds)
    now = datetime.date.today().isoformat()
    print(f"{now}, {platform.machine()}, Python {platform.python_version()}, seeds {args.seeds}")
    for sensing in ("counts", "buttons"):
        print(f"\n## hall_sensing: {sensing}\n")
        cfg = egcs.load_config("office_4car", {"env.hall_sensing": sensing})
        results, _ = evaluate(cfg, POLICIES, seeds, progress=False)
        print(format_table(results))
        cfg = egcs.load_config("crites_barto", {"env.hall_sensing": sensing})
        results, _ = evaluate(cfg, POLICIES, seeds, progress=False)
        print(f"\ncrites_barto ({len(seeds)} seeds), Crites & Barto's measures:")
        print(crites_barto_table(results))


if __name__ == "__main__":
    main()
