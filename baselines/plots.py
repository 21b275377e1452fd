"""The PNG plots of ``egcs evaluate --out`` (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from egcs.render import clock_text  # noqa: E402

BIN_S = 300.0  # 5-minute bins


def _pooled(runs: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.concatenate([np.asarray(r[key], dtype=float) for r in runs]) if runs else np.empty(0)


def distributions(results: dict, runs: dict[str, list[dict]], path: Path) -> Path:
    """Histograms of wait and total times per policy, pooled over seeds."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, key, title in ((axes[0], "wait_s", "wait"), (axes[1], "total_s", "total time")):
        data = {n: _pooled(runs[n], key) for n in results["policies"]}
        top = max((np.percentile(v, 99) for v in data.values() if len(v)), default=1.0)
        bins = np.linspace(0, max(top, 1.0), 60)
        for name, values in data.items():
            ax.hist(
                values,
                bins=bins,
                histtype="step",
                linewidth=1.5,
                density=True,
                label=f"{name} (mean {values.mean():.1f} s)" if len(values) else name,
            )
        ax.set_xlabel(f"{title} (s)")
        ax.set_ylabel("share of passengers per s")
        ax.set_title(f"{title} per passenger, {len(results['seeds'])} seeds")
        ax.legend()
    fig.suptitle(f"{results['config']}: distribution of wait and total times")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def wait_by_time_of_day(results: dict, runs: dict[str, list[dict]], path: Path) -> Path:
    """Mean wait per 5-minute arrival bin for each policy, over the day's arrivals."""
    names = list(results["policies"])
    arrivals = _pooled(runs[names[0]], "arrival_s")
    lo = np.floor(arrivals.min() / BIN_S) * BIN_S if len(arrivals) else 0.0
    hi = np.ceil(arrivals.max() / BIN_S) * BIN_S + BIN_S if len(arrivals) else BIN_S
    edges = np.arange(lo, hi + 1, BIN_S)
    centres = (edges[:-1] + edges[1:]) / 2
    fig, ax = plt.subplots(figsize=(12, 4.5))
    traffic = ax.twinx()
    counts = np.histogram(arrivals, bins=edges)[0] / len(results["seeds"])
    traffic.bar(centres, counts, width=BIN_S * 0.9, color="0.85", zorder=0)
    traffic.set_ylabel("arrivals per 5 min (mean over seeds)")
    ax.set_zorder(traffic.get_zorder() + 1)
    ax.patch.set_visible(False)
    for name in names:
        t, w = _pooled(runs[name], "arrival_s"), _pooled(runs[name], "wait_s")
        idx = np.digitize(t, edges) - 1
        sums = np.bincount(idx, weights=w, minlength=len(centres))[: len(centres)]
        n = np.bincount(idx, minlength=len(centres))[: len(centres)]
        mean = np.divide(sums, n, out=np.full(len(centres), np.nan), where=n > 0)
        ax.plot(centres, mean, marker=".", label=name)
    ticks = edges[:: max(1, len(edges) // 12)]
    ax.set_xticks(ticks, [clock_text(x)[:5] for x in ticks])
    ax.set_xlabel("time of day (arrival)")
    ax.set_ylabel("mean wait (s)")
    ax.set_title(f"{results['config']}: mean wait by time of day (5-minute bins)")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def energy_by_time_of_day(results: dict, runs: dict[str, list[dict]], path: Path) -> Path:
    """kWh drawn in each hour of the day by each policy's cars (mean over seeds), beside
    the mean wait of the passengers arriving in that hour."""
    names = list(results["policies"])
    fig, (energy, wait) = plt.subplots(2, 1, figsize=(12, 7), sharex=True)
    hours = np.arange(24)
    width = 0.8 / len(names)
    for k, name in enumerate(names):
        kwh = np.mean([r["energy_by_hour_kwh"] for r in runs[name]], axis=0)
        energy.bar(hours + (k - (len(names) - 1) / 2) * width, kwh, width=width, label=name)
        t, w = _pooled(runs[name], "arrival_s"), _pooled(runs[name], "wait_s")
        idx = (t % 86400 // 3600).astype(int)
        n = np.bincount(idx, minlength=24)
        mean = np.divide(
            np.bincount(idx, weights=w, minlength=24), n, out=np.full(24, np.nan), where=n > 0
        )
        wait.plot(hours, mean, marker=".", label=name)
    energy.set_ylabel("kWh per hour (mean over seeds)")
    energy.set_title(f"{results['config']}: energy and waiting by hour of the day")
    energy.legend(loc="upper left")
    wait.set_ylabel("mean wait (s), by arrival hour")
    wait.set_xlabel("hour of the day")
    wait.set_xticks(hours, [f"{h:02d}" for h in hours])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def busiest_hour(runs: dict[str, list[dict]]) -> tuple[float, float]:
    """The clock hour (on 5-minute steps) with the most arrivals in the first run."""
    first = next(iter(runs.values()))[0]
    t = np.sort(np.asarray(first["arrival_s"], dtype=float))
    if not len(t):
        return 0.0, 3600.0
    starts = np.arange(np.floor(t[0] / BIN_S) * BIN_S, t[-1] + 1, BIN_S)
    counts = np.searchsorted(t, starts + 3600.0) - np.searchsorted(t, starts)
    start = float(starts[int(np.argmax(counts))])
    return start, start + 3600.0


def car_paths(replay: dict[str, Any]) -> list[list[tuple[float, float]]]:
    """Each car's ``(time s, floor)`` where a run of an ``egcs-replay/1`` trace leaves rest,
    changes phase and comes to rest (straight lines between them; at rest in between)."""
    paths: list[list[tuple[float, float]]] = [[] for _ in range(replay["cars"])]
    for car, depart_s, arrive_s, start, end, sense, pieces in replay["runs"]:
        path = paths[car]
        path.append((depart_s, start))
        path.extend((begin_s, start + sense * x) for begin_s, _, x, *_ in pieces)
        if arrive_s is not None:
            path.append((arrive_s, end))
    return paths


def space_time(
    results: dict, runs: dict[str, list[dict]], path: Path, window: tuple[float, float] | None
) -> Path:
    """Car positions over ``window`` (first seed) with boardings and alightings marked."""
    names = list(results["policies"])
    t0, t1 = window or busiest_hour(runs)
    floors = results["settings"]["building"]["floors"]
    fig, axes = plt.subplots(len(names), 1, figsize=(12, 3.2 * len(names)), squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        replay = runs[name][0]["replay"]
        for car, points in enumerate(car_paths(replay)):
            moves = [(t, f) for t, f in points if t0 - 600 <= t <= t1 + 600]
            if moves:
                ts, fs = zip(*moves, strict=True)
                ax.plot(ts, fs, linewidth=1.2, label=f"car_{car}")
        people = replay["passengers"]
        for kind, floor, marker, colour, label in (
            ("board_s", "origin", "^", "green", "boarding"),
            ("alight_s", "destination", "v", "red", "alighting"),
        ):
            points = [
                (t, f)
                for t, f in zip(people[kind], people[floor], strict=True)
                if t is not None and t0 <= t <= t1
            ]
            if points:
                ts, fs = zip(*points, strict=True)
                ax.scatter(ts, fs, marker=marker, s=14, color=colour, label=label, zorder=3)
        ax.set_xlim(t0, t1)
        ax.set_ylim(0.5, floors + 0.5)
        ticks = np.linspace(t0, t1, 7)
        ax.set_xticks(ticks, [clock_text(x)[:5] for x in ticks])
        ax.set_ylabel("floor")
        ax.set_title(
            f"{name}: seed {results['seeds'][0]}, {clock_text(t0)[:5]}-{clock_text(t1)[:5]}"
        )
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_all(
    results: dict, runs: dict[str, list[dict]], out: Path, window: tuple[float, float] | None
) -> list[Path]:
    return [
        distributions(results, runs, out / "wait_total_distribution.png"),
        wait_by_time_of_day(results, runs, out / "wait_by_time_of_day.png"),
        energy_by_time_of_day(results, runs, out / "energy_by_time_of_day.png"),
        space_time(results, runs, out / "space_time.png", window),
    ]


def curve_frame(values: list[float], reference: dict[str, float]) -> tuple[float, float] | None:
    """The y-range of a learning curve: from just below its lowest value (learner's or
    heuristic's) to just above its highest, so that a gap of a few per cent shows, the
    highest counted at most as twice the best heuristic, so that early, hopeless
    evaluations run off the top. None when nothing is finite."""
    finite = [v for v in [*values, *reference.values()] if np.isfinite(v)]
    if not finite:
        return None
    rules = [v for v in reference.values() if np.isfinite(v)]
    low, high = min(finite), min(max(finite), 2.0 * min(rules, default=np.inf))
    pad = 0.1 * (high - low) or 0.05 * abs(high) or 1.0
    return max(0.0, low - pad), high + pad


def learning_curve(
    log: list[dict], metric: str, reference: dict[str, float], title: str, path: Path
) -> Path:
    """A training run's held-out ``metric`` against building steps, with the heuristics'
    values on the same held-out days (``reference``) as horizontal lines."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    steps = [row["step"] for row in log]
    values = [row[f"eval_{metric}"] for row in log]
    ax.plot(steps, values, marker="o", color="black", label="learner (greedy)")
    best = [row["step"] for row in log if row["best"]]
    if best:
        ax.axvline(best[-1], color="0.7", linestyle=":", label="kept checkpoint")
    for k, (name, value) in enumerate(reference.items()):
        ax.axhline(value, color=f"C{k}", linestyle="--", label=f"{name} ({value:.1f})")
    frame = curve_frame(values, reference)
    if frame is not None:
        ax.set_ylim(*frame)
    ax.set_xlabel("building steps")
    ax.set_ylabel(f"{metric} on the held-out days")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
