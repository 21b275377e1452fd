"""Evaluate policies on the same days, with the seed paper's base-line/n threshold.

Every policy plays the same seeds (so the same passenger streams). The base-line B is the
naïve dispatcher on the same building reduced to one car, replaying the n-car building's
streams; a policy *beats the threshold* when its mean total time is below B / n and it
left nobody undelivered on any seed (DESIGN.md §6). Summaries never drop a seed: a
metric undefined on one seed (nobody delivered) is undefined in the summary.
Runs go to a process pool, one day per task.
"""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.policy import check_policy_names, config_for, make_policy, run_episode
from egcs.config import Config, ConfigError, fail
from egcs.energy import energy_by_hour
from egcs.env import ElevatorEnv
from egcs.metrics import METRIC_KEYS, json_safe
from egcs.replay import trace, write_html
from egcs.traffic import generate

BASELINE = "naive_1car"
#: Metrics shown in the printed table, with their column titles.
TABLE = (
    ("delivered", "delivered"),
    ("mean_total_s", "mean total s"),
    ("median_total_s", "median total s"),
    ("max_total_s", "max total s"),
    ("sum_total_s", "sum total s"),
    ("mean_wait_s", "mean wait s"),
    ("p95_wait_s", "p95 wait s"),
    ("max_wait_s", "max wait s"),
    ("mean_squared_wait_s2", "mean sq. wait s2"),
    ("pct_wait_over_60s", "% wait>60s"),
    ("energy_kwh", "energy kWh"),
    ("energy_wh_per_passenger", "Wh/passenger"),
)
#: Metrics that scale with 1/n in the base-line/n row: the times.
SCALED = tuple(key for key, _ in TABLE if key.endswith("_s"))


def parse_seeds(text: str, field: str = "--seeds") -> list[int]:
    """``0:10`` is seeds 0..9; ``3,5,8`` a list; ``7`` one seed. Errors name ``field``."""
    try:
        if ":" in text:
            lo, hi = (int(x) for x in text.split(":"))
            seeds = list(range(lo, hi))
        else:
            seeds = [int(x) for x in text.split(",")]
    except ValueError:
        raise fail(field, "must look like 0:10 or 3,5,8", text) from None
    if not seeds:
        raise fail(field, "the range holds no seed", text)
    if min(seeds) < 0:
        raise fail(field, "seeds must be at least 0", text)
    return seeds


def parse_window(text: str) -> tuple[float, float]:
    """``08:30-09:30`` as seconds of the day."""
    try:
        start, end = text.split("-")
        t0, t1 = (int(h) * 3600 + int(m) * 60 for h, m in (x.split(":") for x in (start, end)))
    except ValueError:
        raise fail("--window", "must look like 08:30-09:30", text) from None
    if t1 <= t0:
        raise fail("--window", "must end after it starts", text)
    return float(t0), float(t1)


def one_car(config: Config) -> Config:
    """The same building with a single car (starting where the first car starts)."""
    return config.replace({"building.cars": 1, "car.start_floors": [config.start_floors[0]]})


@dataclass(frozen=True)
class Task:
    """One day: ``policy`` on ``config`` with ``seed``; the base-line replays the n-car
    building's stream on one car."""

    config: Config
    policy: str
    seed: int
    keep_trace: bool = False


def run_task(task: Task) -> dict[str, Any]:
    """Play one day; return its metrics, the delivered passengers' times and, if asked,
    its replay trace (:mod:`egcs.replay`)."""
    cfg, options = task.config, None
    if task.policy == BASELINE:
        options = {"passengers": generate(cfg, np.random.default_rng(task.seed))}
        cfg, name = one_car(cfg), "naive"
    else:
        cfg, name = config_for(task.policy, cfg), task.policy
    env = ElevatorEnv(cfg, trace=task.keep_trace)
    metrics = run_episode(env, make_policy(name, env, seed=task.seed), task.seed, options)
    sim = env.sim
    delivered = [p for p, a in enumerate(sim.alight_s) if not math.isnan(a)]
    return {
        "metrics": metrics,
        "arrival_s": [sim.arrival_s[p] for p in delivered],
        "wait_s": [sim.board_s[p] - sim.arrival_s[p] for p in delivered],
        "total_s": [sim.alight_s[p] - sim.arrival_s[p] for p in delivered],
        "replay": trace(sim, task.policy, task.seed) if task.keep_trace else None,
        "energy_by_hour_kwh": energy_by_hour(sim).tolist(),
    }


def summarise(per_seed: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Mean and standard deviation (ddof 0) of every metric over all seeds (NaN if the
    metric is undefined on any of them)."""
    mean, std = {}, {}
    for key in METRIC_KEYS:
        values = np.array([m[key] for m in per_seed], dtype=float)
        mean[key], std[key] = float(values.mean()), float(values.std())
    return {"mean": mean, "std": std}


#: What ``--against`` pairs day by day: the mean total and mean wait, the long waits
#: (p95, the worst) and the mean squared wait.
PAIRED = (
    ("mean_total_s", "mean total s"),
    ("mean_wait_s", "mean wait s"),
    ("p95_wait_s", "p95 wait s"),
    ("max_wait_s", "max wait s"),
    ("mean_squared_wait_s2", "mean sq. wait s2"),
)


def check_against(against: str, policies: list[str]) -> None:
    """``--against`` must name one of the policies compared."""
    if against not in policies:
        raise fail("--against", f"must be one of --policies ({', '.join(policies)})", against)


def paired(results: dict[str, Any], against: str) -> dict[str, Any]:
    """Every other policy against ``against`` on the same days: per metric of
    :data:`PAIRED`, the mean of the days' differences (policy - ``against``), its
    standard error (the differences' standard deviation, ddof 1, over √days; NaN on one
    day) and on how many days the policy was lower or higher. The days share their
    passengers, so the differences are far less noisy than the days are. A metric
    undefined on any day (nobody delivered) is NaN, without counts."""
    policies = results["policies"]
    check_against(against, list(policies))
    reference = policies[against]["per_seed"]
    out: dict[str, Any] = {}
    for name, res in policies.items():
        if name == against:
            continue
        out[name] = {}
        days = list(zip(res["per_seed"], reference, strict=True))
        for key, _ in PAIRED:
            d = np.array([m[key] - r[key] for m, r in days], dtype=float)
            if np.isnan(d).any():
                out[name][key] = {"mean": math.nan, "se": math.nan, "lower": None, "higher": None}
                continue
            se = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else math.nan
            lower, higher = int((d < 0).sum()), int((d > 0).sum())
            out[name][key] = {"mean": float(d.mean()), "se": se, "lower": lower, "higher": higher}
    return {"against": against, "days": len(reference), "policies": out}


def beats_threshold(per_seed: list[dict[str, Any]], threshold_s: float) -> bool:
    """Whether a policy beats base-line/n: its mean total time over the seeds is below
    ``threshold_s`` and it left nobody undelivered on any seed."""
    if any(m["undelivered"] for m in per_seed):
        return False  # a policy that strands passengers beats nothing
    return bool(np.mean([m["mean_total_s"] for m in per_seed]) < threshold_s)


def pool_context() -> multiprocessing.context.BaseContext:
    """The platform's way to start workers (fork on Linux before Python 3.14), unless
    torch is loaded here: a process forked after torch (or Ray) ran threads can hang on a
    lock held by a thread it did not inherit, so a fresh fork server (about 0.7 s more)
    forks them then."""
    if "torch" not in sys.modules or sys.platform == "win32":
        return multiprocessing.get_context()
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([__name__])
    return context


def pool_size(workers: int | None) -> int:
    """Worker processes to start: ``workers``, or one per core when it is unset (None or 0;
    the command line refuses 0)."""
    return workers or os.cpu_count() or 1


def evaluate(
    config: Config,
    policies: list[str],
    seeds: list[int],
    workers: int | None = None,
    keep_trace: bool = False,
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
) -> tuple[dict[str, Any], dict[str, list[dict[str, Any]]]]:
    """Run every policy and the base-line on every seed: in a local process pool, or
    (``backend="ray"``) as Ray tasks on local Ray or the cluster at ``address``, with the
    same results either way. Returns the results object (the ``--json`` content) and the
    raw runs per policy (for plots)."""
    check_policy_names(policies, "policies", config)
    names = [*policies, BASELINE]
    tasks = [Task(config, n, s, keep_trace and s == seeds[0]) for n in names for s in seeds]
    workers = pool_size(workers)
    runs: list[dict[str, Any]]
    if backend == "ray":
        from baselines.rllib import run_tasks_on_ray  # lazy: ray only when asked for

        runs = run_tasks_on_ray(run_task, tasks, address, workers)
    elif backend != "local":
        raise fail("--backend", "must be local or ray", backend)
    elif workers == 1:
        runs = [run_task(t) for t in _progress(tasks, progress)]
    else:
        with ProcessPoolExecutor(min(workers, len(tasks)), mp_context=pool_context()) as pool:
            runs = list(_progress(pool.map(run_task, tasks), progress, total=len(tasks)))
    by_policy = {n: runs[i * len(seeds) : (i + 1) * len(seeds)] for i, n in enumerate(names)}
    results: dict[str, Any] = {
        "config": config.name,
        "settings": config.to_dict(),
        "seeds": seeds,
        "policies": {},
    }
    for name in policies:
        per_seed = [r["metrics"] for r in by_policy[name]]
        results["policies"][name] = {"per_seed": per_seed, **summarise(per_seed)}
    base = [r["metrics"] for r in by_policy[BASELINE]]
    n = config.n_cars
    b_mean = float(np.mean([m["mean_total_s"] for m in base]))
    b_sum = float(np.mean([m["sum_total_s"] for m in base]))
    results["baseline_n"] = {
        "cars": n,
        "per_seed": base,
        **summarise(base),
        "mean_total_s": b_mean,
        "threshold_mean_total_s": b_mean / n,
        "sum_total_s": b_sum,
        "threshold_sum_total_s": b_sum / n,
        "beats": {
            name: beats_threshold(results["policies"][name]["per_seed"], b_mean / n)
            for name in policies
        },
    }
    return results, by_policy


def _progress(items, enabled: bool, total: int | None = None):
    if not enabled:
        return items
    from tqdm import tqdm

    return tqdm(items, total=total, desc="evaluate", unit="day", leave=False)


# --- output ------------------------------------------------------------------------


#: The footnote of a :func:`table` with a metric undefined on some day.
UNDEFINED = "n/a: undefined on at least one seed (nobody delivered that day)"


def _cell(mean: float, std: float, key: str) -> str:
    if math.isnan(mean):
        return "n/a"
    if key == "delivered":
        return f"{mean:.0f}"
    digits = 0 if key in ("sum_total_s", "mean_squared_wait_s2") else 1
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def format_table(results: dict[str, Any]) -> str:
    """One row per policy (mean ± std over seeds) and the base-line/n row."""
    base = results["baseline_n"]
    n = base["cars"]
    header = ["policy", *(title for _, title in TABLE), "beats B/n"]
    rows = []
    for name, res in results["policies"].items():
        cells = [_cell(res["mean"][k], res["std"][k], k) for k, _ in TABLE]
        stranded = sum(m["undelivered"] for m in res["per_seed"])
        verdict = "yes" if base["beats"][name] else "no"
        if stranded:
            verdict += f" ({stranded} stranded)"
        rows.append([name, *cells, verdict])
    cells = []
    for key, _ in TABLE:
        if key in SCALED:
            cells.append(_cell(base["mean"][key] / n, base["std"][key] / n, key))
        else:
            cells.append("")
    rows.append([f"base-line/{n}", *cells, ""])
    title = (
        f"{results['config']}: {len(results['seeds'])} seeds "
        f"({results['seeds'][0]}..{results['seeds'][-1]}), {n} car{'s' * (n > 1)}; "
        f"B = naive on 1 car, same streams = {base['mean_total_s']:.1f} s mean total"
    )
    return table(title, [header, *rows])


def paired_cell(m: dict[str, Any], key: str) -> str:
    """One metric of :func:`paired` as ``mean ± standard error (lower/higher)``: n/a if
    undefined, without ``± …`` over one day; whole s² for squared waits, else 0.01 s."""
    if math.isnan(m["mean"]):
        return "n/a"
    digits = 0 if key == "mean_squared_wait_s2" else 2
    error = "" if math.isnan(m["se"]) else f" ± {m['se']:.{digits}f}"
    return f"{m['mean']:+.{digits}f}{error} ({m['lower']}/{m['higher']})"


def format_paired(comparison: dict[str, Any]) -> str:
    """:func:`paired`'s comparison as a table: ``mean ± standard error (lower/higher)``
    (without ``± …`` over one day)."""
    against, days = comparison["against"], comparison["days"]
    header = ["policy", *(title for _, title in PAIRED)]
    rows = []
    for name, metrics in comparison["policies"].items():
        rows.append([name, *(paired_cell(metrics[key], key) for key, _ in PAIRED)])
    title = (
        f"against {against}, day by day: the mean of (policy - {against}) ± its standard "
        f"error over {days} day{'s' * (days > 1)} (days lower/higher)"
    )
    return table(title, [header, *rows])


def table(title: str, rows: list[list[str]]) -> str:
    """``title``, then ``rows`` (the header first) in columns, the first left-aligned and
    the others right-aligned, then a footnote if a cell is ``n/a``."""
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]))]
    lines = [
        "  ".join(
            str(c).ljust(w) if i == 0 else str(c).rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        )
        for r in rows
    ]
    if any("n/a" in r for r in rows):
        lines.append(UNDEFINED)
    return "\n".join([title, *lines])


def write_outputs(
    results: dict[str, Any],
    runs: dict[str, list[dict]],
    out: Path,
    window: tuple[float, float] | None,
) -> list[Path]:
    """``results.json``, ``results.csv``, the PNG plots and the replays of the first seed
    in ``out``: ``replay.html`` with every policy side by side, and one
    ``replay_<policy>.html`` each."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise fail("--out", f"cannot create folder: {exc.strerror}", str(out)) from None
    (out / "results.json").write_text(json.dumps(json_safe(results), indent=2) + "\n")
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["policy", "seed", *METRIC_KEYS])
        groups = {**results["policies"], BASELINE: results["baseline_n"]}
        for name, res in groups.items():
            for seed, m in zip(results["seeds"], res["per_seed"], strict=True):
                writer.writerow([name, seed, *(m[k] for k in METRIC_KEYS)])
            for stat in ("mean", "std"):
                writer.writerow([name, stat, *(res[stat][k] for k in METRIC_KEYS)])
    try:
        from baselines import plots  # lazy: matplotlib only when plots are asked for
    except ImportError as exc:
        raise fail("--out", "plots need matplotlib: pip install 'egcs[plot]'", exc.name) from None

    pictures = plots.draw_all(results, runs, out, window)
    replays = write_replays(results, runs, out)
    return [out / "results.json", out / "results.csv", *pictures, *replays]


def write_replays(results: dict[str, Any], runs: dict[str, list[dict]], out: Path) -> list[Path]:
    """The first seed's day as replays: all policies side by side, then one per policy."""
    names = list(results["policies"])
    traces = [runs[name][0]["replay"] for name in names]
    title = f"egcs replay: {results['config']}, seed {results['seeds'][0]}"
    written = [write_html(traces, out / "replay.html", title)]
    for name, one in zip(names, traces, strict=True):
        slug = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
        written.append(write_html([one], out / f"replay_{slug}.html", f"{title}, {name}"))
    return written


__all__ = [
    "ConfigError",
    "evaluate",
    "format_paired",
    "format_table",
    "paired",
    "parse_seeds",
    "parse_window",
]
