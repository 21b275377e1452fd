"""Waiting against energy: the shared DQN trained with several energy weights.

Trains one shared DQN on ``office_4car`` per ``env.energy_weight_s_per_kwh`` (the
``waiting`` reward plus w × kWh, DESIGN.md §8), with the same settings and budget for
each (a run folder whose log already reaches ``--steps`` is reused), then evaluates them
beside naive, collective and eta on held-out seeds 0..9, prints one table (passengers
left undelivered, mean wait, p95 wait, mean total time, kWh a day, Wh per delivered
passenger) and draws the trade-off (mean wait against kWh) as ``energy_tradeoff.png`` in
``--out``.

    python benchmarks/energy_tradeoff.py [--weights 0,1000,4000] [--steps 200000]
                                         [--hp key=value ...] [--out runs/energy_tradeoff]

``--hp`` sets a hyperparameter of every run (``baselines.dqn.config.DQNConfig``), e.g.
``idle_only_when_quiet=false``.
"""

from __future__ import annotations

import argparse
import csv
import platform
import time
from datetime import date
from pathlib import Path

import egcs
from baselines.dqn.config import DQNConfig
from baselines.dqn.train import train
from baselines.evaluate import evaluate, parse_seeds
from baselines.policy import REFERENCE_POLICIES
from egcs.config import parse_assignment

COLUMNS = ("undelivered", "mean_wait_s", "p95_wait_s", "mean_total_s", "energy_kwh")
COLUMNS += ("energy_wh_per_passenger",)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="office_4car")
    parser.add_argument("--weights", default="0,1000,4000", help="s per kWh, comma-separated")
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--seeds", default="0:10")
    parser.add_argument("--out", default="runs/energy_tradeoff")
    parser.add_argument("--hp", action="append", default=[], help="key=value for every run")
    args = parser.parse_args()
    hp = DQNConfig(steps=args.steps).replace(dict(parse_assignment(a, "--hp") for a in args.hp))
    weights = [float(w) for w in args.weights.split(",")]
    cfg = egcs.load_config(args.config)
    out = Path(args.out)
    labels = {name: name for name in REFERENCE_POLICIES}
    for w in weights:
        run = out / f"w{w:g}"
        if not trained(run, args.steps):
            training = cfg.replace({"env.reward": "waiting", "env.energy_weight_s_per_kwh": w})
            start = time.perf_counter()
            train(training, hp, run, progress=False)
            print(f"w = {w:g} s/kWh: trained in {(time.perf_counter() - start) / 60:.1f} min")
        labels[f"dqn:{run}"] = f"dqn, w = {w:g} s/kWh"
    results, _ = evaluate(cfg, list(labels), parse_seeds(args.seeds), progress=False)
    print(
        f"\n{date.today()}, {platform.machine()}, Python {platform.python_version()}, "
        f"{args.config}, seeds {args.seeds}, {args.steps} training steps each"
        + "".join(f", {a}" for a in args.hp)
    )
    print(f"{'policy':<28}" + "".join(f"{c:>24}" for c in COLUMNS))
    points = []
    for name, res in results["policies"].items():
        mean, label = res["mean"], labels[name]
        print(f"{label:<28}" + "".join(f"{mean[c]:>24.2f}" for c in COLUMNS))
        points.append((label, mean["energy_kwh"], mean["mean_wait_s"]))
    draw(points, out / "energy_tradeoff.png")


def trained(run: Path, steps: int) -> bool:
    """Whether ``run`` holds a finished training of ``steps`` steps."""
    try:
        with open(run / "log.csv") as f:
            rows = list(csv.DictReader(f))
    except OSError:
        return False
    return bool(rows) and int(rows[-1]["step"]) >= steps and (run / "model.pt").is_file()


def draw(points: list[tuple[str, float, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    learned = [p for p in points if p[0].startswith("dqn")]
    ax.plot([p[1] for p in learned], [p[2] for p in learned], "o-", label="shared DQN")
    for label, kwh, wait in points:
        ax.annotate(label, (kwh, wait), textcoords="offset points", xytext=(4, 4), fontsize=8)
        if not label.startswith("dqn"):
            ax.plot(kwh, wait, "s", color="grey")
    ax.set_xlabel("energy (kWh a day)")
    ax.set_ylabel("mean wait (s)")
    ax.set_title("waiting against energy, held-out days")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
