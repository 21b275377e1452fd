"""Lift-traffic theory to validate the simulator against: the CIBSE Guide D / Barney
up-peak round trip time, and the same quantities measured on a simulated day.

Symbols (Barney, *Elevator Traffic Handbook*): N floors above the main terminal, P the
average car load (persons), L cars, t_v the time to pass one floor at rated speed, t_s
the time lost per stop (braking and accelerating plus the door cycle), t_p the transfer
time per passenger (s).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from egcs.config import Config
from egcs.kinematics import make_kinematics


@dataclass(frozen=True)
class UpPeak:
    """Round trip figures: S stops, H highest reversal floor (floors above the lobby),
    P persons per trip, RTT round trip (s), INT interval (s), HC handling capacity
    (persons per 5 minutes)."""

    S: float
    H: float
    P: float
    RTT: float
    INT: float
    HC: float


def cibse_uppeak(N: int, P: float, L: int, t_v: float, t_s: float, t_p: float) -> UpPeak:
    """``S = N[1-(1-1/N)^P]``, ``H = N - Σ_{j=1}^{N-1} (j/N)^P``,
    ``RTT = 2H·t_v + (S+1)·t_s + 2P·t_p``, ``INT = RTT/L``, ``HC = 300·P/INT``."""
    S = N * (1 - (1 - 1 / N) ** P)
    H = N - sum((j / N) ** P for j in range(1, N))
    rtt = 2 * H * t_v + (S + 1) * t_s + 2 * P * t_p
    interval = rtt / L
    return UpPeak(S=S, H=H, P=P, RTT=rtt, INT=interval, HC=300 * P / interval)


def config_times(config: Config) -> tuple[float, float, float]:
    """``t_v``, ``t_s`` and ``t_p`` of a config's own kinematics and doors (s): ``t_v`` is
    a floor's run at rated speed, ``t_s`` a one-floor stop-to-stop run minus ``t_v`` plus
    the door time."""
    car = config.car
    one_floor = make_kinematics(config).stop_time(1)
    if car.kinematics == "constant":
        t_v = car.floor_time_s
    else:
        t_v = config.building.floor_height_m / car.speed_mps
    return t_v, one_floor - t_v + car.door_time_s, car.transfer_time_s


def measured_uppeak(trace: list[tuple], lobby: int, window: tuple[float, float]) -> UpPeak:
    """Round trips read off a simulator trace (``trace=True``). A trip runs from one
    departure of a car from the lobby to its next; only trips leaving within ``window``
    (seconds of the day) count, to skip the start-up and the tail of the peak. P counts
    the riders who boarded at the lobby before the trip, S the floors where riders got
    off, H the highest floor reached above the lobby."""
    per_car: dict[int, list[tuple]] = defaultdict(list)
    for event in trace:
        per_car[event[1]].append(event)
    trips, departures = [], []
    for events in per_car.values():
        starts = [k for k, e in enumerate(events) if e[3] == "depart" and e[2] == lobby]
        departures += [events[k][0] for k in starts if window[0] <= events[k][0] < window[1]]
        for j, (a, b) in enumerate(zip(starts, starts[1:], strict=False)):
            if not window[0] <= events[a][0] < window[1]:
                continue
            loading = events[starts[j - 1] if j else 0 : a]
            riding = events[a:b]
            trips.append(
                (
                    sum(1 for e in loading if e[3] == "board" and e[2] == lobby),
                    len({e[2] for e in riding if e[3] == "alight" and e[2] != lobby}),
                    max(e[2] for e in riding) - lobby,
                    events[b][0] - events[a][0],
                )
            )
    if not trips:
        raise ValueError("measured_uppeak: no complete round trip in the window")
    p, s, h, rtt = (float(x) for x in np.mean(trips, axis=0))
    interval = float(np.mean(np.diff(np.sort(departures))))
    return UpPeak(S=s, H=h, P=p, RTT=rtt, INT=interval, HC=300 * p / interval)
