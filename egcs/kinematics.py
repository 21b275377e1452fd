"""Car motion models (DESIGN.md §2). Times in seconds, distances in floors travelled.

A *run* starts from rest at one floor and ends at rest at another. Both models answer
three questions about a run that has covered ``n`` floors so far:

- :meth:`decision_time`: seconds from the run's start to the last instant at which the car
  can still stop at the floor ``n`` floors away (its decision point for that floor);
- :meth:`stop_time`: seconds from the run's start to coming to rest ``n`` floors away;
- :meth:`floors_covered`: how far the car has got after ``elapsed`` seconds of a run that
  will stop ``n`` floors away (for renders and observations);
- :meth:`phases`: the run's phases of constant acceleration, in seconds of the day, m/s²
  and m/s (for the energy model and replays).
"""

from __future__ import annotations

import math
from typing import Protocol

from mypy_extensions import mypyc_attr

from egcs.config import Config

#: A phase of a run: ``(from_s, to_s, accel along the motion, speed at from_s)``.
Phase = tuple[float, float, float, float]


class Kinematics(Protocol):
    def decision_time(self, n: int) -> float: ...
    def stop_time(self, n: int) -> float: ...
    def floors_covered(self, elapsed: float, n: int) -> float: ...
    def phases(self, start_s: float, n: int | None) -> list[Phase]: ...


@mypyc_attr(allow_interpreted_subclasses=True)
class ConstantKinematics:
    """The paper's model: every floor takes ``floor_time_s``; stopping costs nothing extra."""

    def __init__(self, floor_time_s: float, floor_height_m: float) -> None:
        self.floor_time_s = floor_time_s
        self.speed_mps = floor_height_m / floor_time_s

    def decision_time(self, n: int) -> float:
        return n * self.floor_time_s

    def stop_time(self, n: int) -> float:
        return n * self.floor_time_s

    def floors_covered(self, elapsed: float, n: int) -> float:
        return min(elapsed / self.floor_time_s, float(n))

    def phases(self, start_s: float, n: int | None) -> list[Phase]:
        """One phase at speed: ending after ``n`` floors, or open-ended (``n`` None)."""
        end = math.inf if n is None else start_s + self.stop_time(n)
        return [(start_s, end, 0.0, self.speed_mps)]


@mypyc_attr(allow_interpreted_subclasses=True)
class TrapezoidKinematics:
    """Rated speed ``v`` (m/s), acceleration and braking ``a`` (m/s²), floor height ``h`` (m).

    Rest to rest over ``D`` metres takes ``D/v + v/a`` when the car reaches full speed
    (``D >= v²/a``), else ``2·sqrt(D/a)``. Braking for a floor starts at ``D/v`` (or
    ``sqrt(D/a)``) into the run, so continuing past a floor only extends the same profile.
    """

    def __init__(self, speed_mps: float, accel_mps2: float, floor_height_m: float) -> None:
        self.v, self.a, self.h = speed_mps, accel_mps2, floor_height_m
        self._full_speed_m = speed_mps * speed_mps / accel_mps2

    def decision_time(self, n: int) -> float:
        d = n * self.h
        return d / self.v if d >= self._full_speed_m else math.sqrt(d / self.a)

    def stop_time(self, n: int) -> float:
        d = n * self.h
        if d >= self._full_speed_m:
            return d / self.v + self.v / self.a
        return 2 * math.sqrt(d / self.a)

    def floors_covered(self, elapsed: float, n: int) -> float:
        d, a = n * self.h, self.a
        total = self.stop_time(n)
        t = min(max(elapsed, 0.0), total)
        peak = min(self.v, math.sqrt(a * d))  # top speed of this run
        t_acc = peak / a
        if t <= t_acc:
            x = 0.5 * a * t * t
        elif t <= total - t_acc:
            x = 0.5 * a * t_acc * t_acc + peak * (t - t_acc)
        else:
            left = total - t
            x = d - 0.5 * a * left * left
        return min(x / self.h, float(n))

    def phases(self, start_s: float, n: int | None) -> list[Phase]:
        """Speeding up, at speed, braking for a run of ``n`` floors; while ``n`` is None
        (the car may still go on) speeding up to full speed, then open-ended at it."""
        a, v = self.a, self.v
        if n is None:
            return [(start_s, start_s + v / a, a, 0.0), (start_s + v / a, math.inf, 0.0, v)]
        peak = min(v, math.sqrt(a * n * self.h))
        t_up = peak / a
        end = start_s + self.stop_time(n)
        return [
            (start_s, start_s + t_up, a, 0.0),
            (start_s + t_up, end - t_up, 0.0, peak),
            (end - t_up, end, -a, peak),
        ]


def make_kinematics(config: Config) -> Kinematics:
    """The motion model a config asks for."""
    car = config.car
    if car.kinematics == "constant":
        return ConstantKinematics(car.floor_time_s, config.building.floor_height_m)
    assert car.speed_mps is not None and car.accel_mps2 is not None
    return TrapezoidKinematics(car.speed_mps, car.accel_mps2, config.building.floor_height_m)
