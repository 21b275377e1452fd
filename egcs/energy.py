"""Energy drawn by the cars (DESIGN.md §8): runs charged from their motion profile, door
cycles and standby by the second. Joules inside, kWh in the metrics.

A run of a car with load ``L`` (kg) has ``M = car + L + counterweight`` moving and
``Δm = car + L − counterweight`` out of balance, the counterweight being ``car +
counterweight_ratio × capacity_kg``. Each phase of ``d`` metres with acceleration
``a_p`` along the motion (``+a`` speeding up, ``0`` at speed, ``−a`` braking) and
``σ = +1`` up, ``−1`` down does the mechanical work

    W = (σ · Δm · g + M · a_p) · d,    g = 9.81 m/s²,

drawn from the mains as ``W / η`` when ``W > 0``, and returned as ``regen_efficiency ×
η × |W|`` when ``W < 0``. ``trapezoid`` kinematics has the three phases (a run too short
to reach full speed has no cruise); ``constant`` has only a cruise, at ``floor_height_m /
floor_time_s``. Work is linear in distance within a phase, so a run in progress is
charged exactly for the metres it has covered so far.

This module does not import PettingZoo; the simulator owns one :class:`EnergyModel`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from mypy_extensions import mypyc_attr

from egcs.config import Config
from egcs.kinematics import Kinematics

if TYPE_CHECKING:
    from egcs.sim import Simulator

G = 9.81  # m/s²
J_PER_KWH = 3.6e6
DAY_S = 86400.0


@mypyc_attr(allow_interpreted_subclasses=True)
class EnergyModel:
    """The energy of runs, door cycles and standby for one building's cars (joules)."""

    def __init__(self, config: Config, kinematics: Kinematics) -> None:
        e, car = config.energy, config.car
        self.kinematics = kinematics
        self.car_kg = e.car_mass_kg
        self.counterweight_kg = e.car_mass_kg + e.counterweight_ratio * car.capacity_kg
        self.eta = e.drive_efficiency
        self.regen = e.regen_efficiency
        self.standby_w = e.standby_w
        self.door_w = e.door_w
        self.floor_m = config.building.floor_height_m
        #: None under constant kinematics: every metre is at cruise speed
        self.accel = car.accel_mps2 if car.kinematics == "trapezoid" else None
        if self.accel is None:
            self.speed = config.building.floor_height_m / car.floor_time_s
        else:
            assert car.speed_mps is not None  # a trapezoid config gives it
            self.speed = car.speed_mps

    def per_metre_j(self, load_kg: float, sense: int, accel: float) -> float:
        """Joules drawn (positive) or returned (negative) per metre of a phase: ``sense``
        +1 up or −1 down, ``accel`` along the motion (m/s²)."""
        unbalance = self.car_kg + load_kg - self.counterweight_kg
        moving = self.car_kg + load_kg + self.counterweight_kg
        force = sense * unbalance * G + moving * accel  # newtons along the motion
        return force / self.eta if force > 0 else self.regen * self.eta * force

    def phase_j(self, load_kg: float, sense: int, accel: float, metres: float) -> float:
        """Energy drawn (positive) or returned (negative) by one phase of a run."""
        return self.per_metre_j(load_kg, sense, accel) * metres

    def run_j(self, load_kg: float, sense: int, covered_m: float, length_m: float | None) -> float:
        """Energy of a run that has covered ``covered_m`` metres so far. ``length_m`` is
        the run's whole length once the car brakes for its stop, ``None`` while it is
        still speeding up or at speed (it then brakes only after ``covered_m``)."""
        if self.accel is None:
            return self.phase_j(load_kg, sense, 0.0, covered_m)
        a = self.accel
        if length_m is None:  # speeding up to full speed, then at speed
            up_m = min(covered_m, self.speed * self.speed / (2.0 * a))
            down_m = 0.0
        else:  # the whole profile is known: speed up to its peak, cruise, brake
            up_m_total = min(self.speed * self.speed, a * length_m) / (2.0 * a)
            up_m = min(covered_m, up_m_total)
            down_m = max(0.0, covered_m - (length_m - up_m_total))
        cruise_m = covered_m - up_m - down_m
        return (
            self.phase_j(load_kg, sense, a, up_m)
            + self.phase_j(load_kg, sense, 0.0, cruise_m)
            + self.phase_j(load_kg, sense, -a, down_m)
        )


def energy_by_hour(sim: Simulator) -> np.ndarray:
    """kWh drawn in each hour of the day (24 values) by the simulator's cars so far:
    standby spread over the hours it ran, each finished run and door cycle in the hour
    it ended, and what is under way at the end in the last hour."""
    kwh = np.zeros(24)
    hours = np.arange(25) * 3600.0
    start, end = sim.start_s % DAY_S, sim.start_s % DAY_S + (sim.time - sim.start_s)
    overlap = np.clip(np.minimum(hours[1:], end) - np.maximum(hours[:-1], start), 0.0, None)
    kwh += sim.energy.standby_w * len(sim.cars) * overlap / J_PER_KWH
    logged = 0.0
    for t, _, joules in sim.energy_log:
        kwh[int(t % DAY_S // 3600)] += joules / J_PER_KWH
        logged += joules
    standby_j = sim.energy.standby_w * len(sim.cars) * (sim.time - sim.start_s)
    under_way = sim.energy_kwh() * J_PER_KWH - standby_j - logged
    kwh[int(sim.time % DAY_S // 3600) % 24] += under_way / J_PER_KWH
    return kwh
