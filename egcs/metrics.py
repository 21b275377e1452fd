"""Per-passenger records and the episode summary (DESIGN.md §6). Times in seconds.

Totals and waits are over delivered passengers; ``passengers == delivered + abandoned +
undelivered`` always, where ``undelivered`` counts everyone still waiting or riding, and
anyone who had not yet arrived, when the episode stopped. ``system_person_s`` counts
everyone: the person-seconds all passengers (delivered, abandoned or still inside) spent
waiting or riding from the start of the episode to its end; the ``system`` reward always
sums to minus it, times ``env.reward_scale``.
"""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path
from typing import Any

import numpy as np

from egcs.sim import Simulator, Status

METRIC_KEYS = (
    "passengers",
    "delivered",
    "abandoned",
    "undelivered",
    "events",
    "decisions",
    "mean_total_s",
    "median_total_s",
    "max_total_s",
    "sum_total_s",
    "mean_wait_s",
    "p95_wait_s",
    "max_wait_s",
    "mean_squared_wait_s2",
    "pct_wait_over_60s",
    "mean_ride_s",
    "episode_return",
    "system_person_s",
    "sim_end_s",
    "energy_kwh",
    "energy_wh_per_passenger",
)
RECORD_HEADER = (
    "id",
    "time_s",
    "start_floor",
    "destination_floor",
    "weight_kg",
    "status",
    "car",
    "board_s",
    "alight_s",
    "wait_s",
    "total_s",
)
STATUS_NAMES = {
    Status.NOT_ARRIVED: "not_arrived",
    Status.WAITING: "waiting",
    Status.RIDING: "riding",
    Status.DELIVERED: "delivered",
    Status.ABANDONED: "abandoned",
}


def _stat(values: np.ndarray, fn) -> float:
    return float(fn(values)) if len(values) else math.nan


def summary(sim: Simulator, episode_return: float) -> dict[str, Any]:
    """The DESIGN.md §6 metrics of a (finished or stopped) simulation."""
    status = np.asarray(sim.status)
    arrival = np.asarray(sim.arrival_s)
    board = np.asarray(sim.board_s)
    alight = np.asarray(sim.alight_s)
    done = status == Status.DELIVERED
    wait = board[done] - arrival[done]
    ride = alight[done] - board[done]
    total = alight[done] - arrival[done]
    delivered = int(done.sum())
    abandoned = int((status == Status.ABANDONED).sum())
    energy = sim.energy_kwh()
    return {
        "passengers": len(status),
        "delivered": delivered,
        "abandoned": abandoned,
        "undelivered": len(status) - delivered - abandoned,
        "events": sim.events,
        "decisions": sim.decisions,
        "mean_total_s": _stat(total, np.mean),
        # the same value as np.median's, without its NaN check importing numpy.ma (18 ms)
        "median_total_s": _stat(total, lambda t: statistics.median(t.tolist())),
        "max_total_s": _stat(total, np.max),
        "sum_total_s": float(total.sum()),
        "mean_wait_s": _stat(wait, np.mean),
        "p95_wait_s": _stat(wait, lambda w: np.percentile(w, 95)),
        "max_wait_s": _stat(wait, np.max),
        "mean_squared_wait_s2": _stat(wait * wait, np.mean),
        "pct_wait_over_60s": _stat(wait, lambda w: 100.0 * np.mean(w > 60.0)),
        "mean_ride_s": _stat(ride, np.mean),
        "episode_return": float(episode_return),
        "system_person_s": float(sim.system_person_s),
        "sim_end_s": float(sim.time),
        "energy_kwh": energy,
        "energy_wh_per_passenger": 1000.0 * energy / delivered if delivered else math.nan,
    }


def records(sim: Simulator) -> list[dict[str, Any]]:
    """One row per passenger with the RECORD_HEADER fields (NaN where not yet known)."""
    rows = []
    patience = sim.patience_s
    for pid, (t, s, d, w) in enumerate(sim.passengers.rows()):
        status = sim.status[pid]
        board, alight = sim.board_s[pid], sim.alight_s[pid]
        if status == Status.ABANDONED:
            wait = patience
        elif status == Status.WAITING:
            wait = sim.time - t
        else:
            wait = board - t
        rows.append(
            {
                "id": pid,
                "time_s": t,
                "start_floor": s,
                "destination_floor": d,
                "weight_kg": w,
                "status": STATUS_NAMES[status],
                "car": sim.car_of[pid] if sim.car_of[pid] >= 0 else "",
                "board_s": board,
                "alight_s": alight,
                "wait_s": wait,
                "total_s": alight - t,
            }
        )
    return rows


def write_records(sim: Simulator, path: str | Path) -> None:
    """Write :func:`records` as CSV (empty cells where a time is not known)."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=RECORD_HEADER)
        writer.writeheader()
        for row in records(sim):
            writer.writerow({k: "" if _is_nan(v) else v for k, v in row.items()})


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


def json_safe(value: Any) -> Any:
    """``NaN`` and infinities become ``None`` (JSON ``null``), recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value
