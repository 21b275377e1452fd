"""Replays: a day's trace as data, and a self-contained HTML page that animates it.

:func:`trace` turns a finished :class:`~egcs.sim.Simulator` (built with ``trace=True``)
into the versioned trace format below; :func:`write_html` writes one page showing one or
more traces of the same day side by side. The page's scripts and styles are inline (no
network needed to open it); what it shows at a time ``t`` is computed by
``egcs/web/replay.js`` (``frameAt``), which the tests run in Node and in Chromium.

Trace format ``egcs-replay/1`` (one JSON object; times in seconds of the day, floors
1..F, positions and speeds in floors, floors/s and floors/s²):

- ``format``, ``label`` (the policy), ``config``, ``seed``, ``floors``, ``cars``,
  ``capacity_kg``, ``start_floors`` (each car's floor at the start), ``start_s`` and
  ``end_s`` (the clock at the start and at the end);
- ``passengers``: columns ``arrival_s``, ``origin``, ``destination``, ``weight_kg``,
  ``board_s``, ``alight_s``, ``abandon_s`` (``null`` where it did not happen) and
  ``car`` (-1 if never boarded). A passenger waits over ``[arrival_s, board_s or
  abandon_s)`` and rides over ``[board_s, alight_s)``;
- ``runs``: ``[car, depart_s, arrive_s, from, to, sense, pieces]``: the car leaves rest
  at ``depart_s`` (when told to move; it stands at ``from`` while it turns round) and
  comes to rest at ``to`` at ``arrive_s`` (both ``null`` for a run still under way at the
  end); ``sense`` is +1 up or -1 down; ``pieces`` are its phases of constant
  acceleration, ``[begin_s, end_s, x, v, a, j]`` (``end_s`` ``null`` if open-ended):
  from ``begin_s`` the car is ``x + v·τ + a·τ²/2`` floors from ``from`` (τ seconds since
  ``begin_s``) in its sense, drawing ``j`` joules per floor (negative: regenerated);
- ``doors``: ``[car, open_s, close_s, floor, served]``, a door cycle serving
  ``served`` (1 up, 2 down), ``close_s`` ``null`` if open at the end;
- ``energy``: ``standby_w`` (per car), ``door_w`` and ``charges``, ``[time_s, car,
  joules]`` of each run and door cycle as it finished (DESIGN.md §8): the energy drawn by
  time t is the charges so far, the part of the run or door cycle under way, and standby.

A car is moving over ``[depart_s, arrival at to)``, has its doors open over
``[open_s, close_s)``, and is at rest otherwise.
"""

from __future__ import annotations

import html
import json
import math
import re
from importlib import resources
from pathlib import Path
from typing import Any

from egcs.sim import SIGN, Phase, Simulator, Status

TRACE_FORMAT = "egcs-replay/1"


#: decimals kept: times to the microsecond, positions and speeds to 1e-9 floors, weights
#: to the gram, energy to the millijoule (a heavy day's trace stays a few MB)
_T, _X, _KG, _J = 6, 9, 3, 3


def _time(value: float) -> float | None:
    return None if math.isnan(value) else round(value, _T)


def _pieces(
    sim: Simulator, start_s: float, floors: int | None, load_kg: float, sense: int
) -> list[list[float | None]]:
    """A run's phases (:meth:`~egcs.kinematics.Kinematics.phases`) in floors, each with
    the joules its car draws per floor of it (DESIGN.md §8: linear within a phase)."""
    h, x, pieces = sim.energy.floor_m, 0.0, []
    for begin, end, accel, speed in sim.kinematics.phases(start_s, floors):
        finish = None if math.isinf(end) else round(end, _T)
        rates = [round(x, _X), round(speed / h, _X), round(accel / h, _X)]
        joules = round(sim.energy.per_metre_j(load_kg, sense, accel) * h, _J)
        pieces.append([round(begin, _T), finish, *rates, joules])
        if not math.isinf(end):
            tau = end - begin
            x += (speed * tau + 0.5 * accel * tau * tau) / h
    return pieces


def trace(sim: Simulator, label: str, seed: int | None = None) -> dict[str, Any]:
    """The ``egcs-replay/1`` trace of a simulation built with ``trace=True``."""
    if sim.trace is None:
        raise ValueError("trace: the simulator kept no event log (build it with trace=True)")
    n = len(sim.cars)
    runs: list[list[Any]] = []
    doors: list[list[Any]] = []
    open_run: dict[int, list[Any]] = {}
    open_doors: dict[int, list[Any]] = {}
    loads_kg = iter(sim.run_loads_kg or ())
    for t, car, floor, what, who in sim.trace:
        if what == "depart":
            open_run[car] = [car, round(t, _T), None, floor, None, SIGN[who], next(loads_kg)]
        elif what == "stop":
            run = open_run.pop(car)
            floors = abs(floor - run[3])
            run[2], run[4] = round(t, _T), floor
            # a run comes to rest exactly stop_time(floors) after it leaves rest (after any
            # turn): the simulator schedules its rest so
            start_s = t - sim.kinematics.stop_time(floors)
            run[6] = _pieces(sim, start_s, floors, run[6], run[5])
            runs.append(run)
        elif what == "open":
            open_doors[car] = [car, round(t, _T), None, floor, int(who)]
        elif what == "close":
            doors.append(open_doors.pop(car))
            doors[-1][2] = round(t, _T)
    for car, run in open_run.items():  # under way at the end: braking, or free to go on
        state = sim.cars[car]
        floors = state.run_floors if state.phase == Phase.BRAKING else None
        run[6] = _pieces(sim, state.run_start_s, floors, run[6], run[5])
        runs.append(run)
    doors.extend(open_doors.values())
    runs.sort(key=lambda r: (r[0], r[1]))
    doors.sort(key=lambda d: (d[0], d[1]))
    patience = sim.patience_s
    return {
        "format": TRACE_FORMAT,
        "label": label,
        "config": sim.config.name,
        "seed": seed,
        "floors": sim.floors,
        "cars": n,
        "capacity_kg": sim.capacity_kg,
        "start_floors": list(sim.config.start_floors),
        "start_s": sim.start_s,
        "end_s": round(sim.time, _T),
        "passengers": {
            "arrival_s": [round(t, _T) for t in sim.arrival_s],
            "origin": sim.origin,
            "destination": sim.destination,
            "weight_kg": [round(w, _KG) for w in sim.weight_kg],
            "board_s": [_time(t) for t in sim.board_s],
            "alight_s": [_time(t) for t in sim.alight_s],
            "abandon_s": [
                round(a + patience, _T) if s == Status.ABANDONED else None
                for a, s in zip(sim.arrival_s, sim.status, strict=True)
            ],
            "car": sim.car_of,
        },
        "runs": runs,
        "doors": doors,
        "energy": {
            "standby_w": sim.energy.standby_w,
            "door_w": sim.energy.door_w,
            "charges": [[round(t, _T), car, round(j, _J)] for t, car, j in sim.energy_log],
        },
    }


_EMBEDDED = re.compile(r'<script type="application/json" id="egcs-traces">(.*?)</script>', re.S)


def traces_in(page_text: str) -> list[dict[str, Any]]:
    """The traces a replay page (:func:`page`) plays, read back from its text."""
    found = _EMBEDDED.search(page_text)
    if found is None:
        raise ValueError("traces_in: not an egcs replay page (no embedded traces)")
    return json.loads(found.group(1))  # JSON reads the page's escaped "<\\/" as "</"


def _asset(name: str) -> str:
    return resources.files("egcs").joinpath("web", name).read_text(encoding="utf-8")


def page(traces: list[dict[str, Any]], title: str) -> str:
    """The HTML page that plays ``traces`` (the same day under several policies) side by
    side, with everything it needs inline."""
    if not traces:
        raise ValueError("page: give at least one trace")
    data = json.dumps(traces, separators=(",", ":"), allow_nan=False)
    parts = {
        "title": html.escape(title),
        "style": _asset("replay.css"),
        "data": data.replace("</", "<\\/"),
        "script": _asset("replay.js"),
    }
    return re.sub(r"\{\{(\w+)\}\}", lambda m: parts[m.group(1)], _asset("replay.html"))


def write_html(traces: list[dict[str, Any]], path: str | Path, title: str = "egcs replay") -> Path:
    """Write :func:`page` to ``path``; return it."""
    path = Path(path)
    path.write_text(page(traces, title), encoding="utf-8")
    return path
