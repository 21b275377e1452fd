"""Passenger streams: the seed paper's Table 1 (``time_s, start_floor, destination_floor,
weight_kg``), generated from a traffic profile and a seed, or read from CSV.

Profiles (DESIGN.md §3): ``three_peak`` (the paper's office day), ``down_peak`` (Crites &
Barto 1996), ``up_peak`` (CIBSE / Barney), ``uniform`` and ``csv``. Times are seconds of
the simulated clock (27000 = 07:30); floors are labelled 1..F.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egcs.config import Config, ConfigError, fail

CSV_HEADER = ("time_s", "start_floor", "destination_floor", "weight_kg")

# Three-peak day (the paper and its authors' code): means and spreads in seconds.
ARRIVAL_MEAN_S, LUNCH_MEAN_S, EXIT_MEAN_S = 9 * 3600.0, 13 * 3600.0, 17 * 3600.0
PEAK_SD_S, PEAK_CUT_S = 1800.0, 5400.0
LUNCH_LENGTH_MEAN_S, LUNCH_LENGTH_SD_S, LUNCH_LENGTH_CUT_S = 1800.0, 300.0, 900.0
VISIT_MIN_S, VISIT_MAX_S = 300.0, 1800.0
# Body weight: half male N(91, 17) kg, half female N(78, 9) kg, clipped to a sane range.
MALE_KG, FEMALE_KG, WEIGHT_RANGE_KG = (91.0, 17.0), (78.0, 9.0), (40.0, 180.0)
#: No generated passenger weighs more (kg): a car must be able to carry them.
HEAVIEST_PASSENGER_KG = WEIGHT_RANGE_KG[1]


_DTYPES = (np.float64, np.int64, np.int64, np.float64)


@dataclass(frozen=True)
class Passengers:
    """A passenger stream sorted by arrival time; passenger ``i`` is row ``i``."""

    time_s: np.ndarray
    start_floor: np.ndarray
    destination_floor: np.ndarray
    weight_kg: np.ndarray

    @classmethod
    def from_columns(
        cls,
        time_s: Iterable[float],
        start_floor: Iterable[int],
        destination_floor: Iterable[int],
        weight_kg: Iterable[float],
        sort: bool = True,
    ) -> Passengers:
        """Build a stream from columns, sorted by time (stable for equal times) unless
        ``sort`` is False."""
        columns = (time_s, start_floor, destination_floor, weight_kg)
        stream = cls(*(np.asarray(list(c), dtype=d) for c, d in zip(columns, _DTYPES, strict=True)))
        return stream.by_time() if sort else stream

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[float]], sort: bool = True) -> Passengers:
        """Build a stream from ``(time_s, start, destination, weight_kg)`` rows."""
        cols = list(zip(*rows, strict=True)) if rows else [(), (), (), ()]
        return cls.from_columns(*cols, sort=sort)

    def by_time(self) -> Passengers:
        """The same passengers sorted by arrival time (stable for equal times)."""
        order = np.argsort(self.time_s, kind="stable")
        return Passengers(*(column[order] for column in self._columns()))

    def _columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.time_s, self.start_floor, self.destination_floor, self.weight_kg

    def __len__(self) -> int:
        return len(self.time_s)

    def rows(self) -> list[tuple[float, int, int, float]]:
        """The stream as plain Python rows (fast to iterate in the simulator)."""
        return list(
            zip(
                self.time_s.tolist(),
                self.start_floor.tolist(),
                self.destination_floor.tolist(),
                self.weight_kg.tolist(),
                strict=True,
            )
        )

    def window(self, start_s: float, end_s: float) -> Passengers:
        """The passengers arriving in ``[start_s, end_s)`` (seconds of the day)."""
        keep = (self.time_s >= start_s) & (self.time_s < end_s)
        if keep.all():
            return self
        return Passengers(*(column[keep] for column in self._columns()))

    def to_csv(self, path: str | Path) -> None:
        """Write the stream in the paper's Table 1 format."""
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(CSV_HEADER)
            for t, s, d, w in self.rows():
                writer.writerow((repr(t), s, d, repr(w)))

    def check(
        self,
        config: Config,
        where: str = "passengers: row",
        start_s: float | None = None,
        rows: Sequence[int] | None = None,
    ) -> None:
        """Reject the first row the building cannot serve: a floor out of range, start ==
        destination, a weight no car can carry, or a time that is not finite or comes
        before the clock starts (``start_s``, default ``traffic.start_s``; rows at or after
        the episode's end are cut from it, not refused). The error names ``where`` and the
        row's number (``rows[i]``, or ``i + 1``)."""
        t0 = config.traffic.start_s if start_s is None else start_s
        floors, cap = config.building.floors, config.car.capacity_kg
        t, start, dest, w = self.time_s, self.start_floor, self.destination_floor, self.weight_kg
        what = "traffic.start_s" if start_s is None else "the start of the clock"
        problems = (
            (~np.isfinite(t) | (t < t0), f"time_s must be finite and >= {what} = {t0:g}", t),
            ((start < 1) | (start > floors), f"start_floor must be in 1..{floors}", start),
            ((dest < 1) | (dest > floors), f"destination_floor must be in 1..{floors}", dest),
            (start == dest, "start_floor and destination_floor must differ", start),
            (~(np.isfinite(w) & (w > 0) & (w <= cap)),
             f"weight_kg must be > 0 and <= car.capacity_kg = {cap:g}", w),
        )  # fmt: skip
        first = None  # (row, problem) of the earliest bad row, its first problem
        for k, (bad, _, _) in enumerate(problems):
            hits = np.flatnonzero(bad)
            if len(hits) and (first is None or hits[0] < first[0]):
                first = (int(hits[0]), k)
        if first is not None:
            i, k = first
            _, what, values = problems[k]
            number = rows[i] if rows is not None else i + 1
            raise fail(f"{where} {number}", what, values[i].item())


def read_csv(path: str | Path, config: Config) -> Passengers:
    """Read and validate a stream in Table 1 format; bad rows are named by line number."""
    where = str(path)
    try:
        with open(path, newline="") as f:
            lines = list(csv.reader(f))
    except OSError as exc:
        raise fail("traffic.path", f"cannot read file: {exc.strerror}", where) from None
    if not lines or tuple(h.strip() for h in lines[0]) != CSV_HEADER:
        raise fail(f"{where}: line 1", f"header must be {','.join(CSV_HEADER)}", lines[:1])
    rows, numbers = [], []
    for number, cells in enumerate(lines[1:], start=2):
        if not cells or all(not c.strip() for c in cells):
            continue
        line = f"{where}: line {number}"
        if len(cells) != 4:
            raise fail(line, "must have 4 fields", ",".join(cells))
        try:
            rows.append((float(cells[0]), _floor(cells[1]), _floor(cells[2]), float(cells[3])))
        except ValueError:
            raise fail(line, "fields must be numbers", ",".join(cells)) from None
        numbers.append(number)
    stream = Passengers.from_rows(rows, sort=False)
    stream.check(config, f"{where}: line", rows=numbers)
    return stream.by_time()


def _floor(cell: str) -> int:
    value = float(cell)
    if not value.is_integer():
        raise ValueError(cell)
    return int(value)


def as_passengers(source: Passengers | str | Path | Sequence, config: Config) -> Passengers:
    """A stream from a table, a CSV path or rows, validated against ``config``."""
    if isinstance(source, (str, Path)):
        return read_csv(source, config)
    if isinstance(source, Passengers):
        source.check(config)
        return source
    stream = Passengers.from_rows(source, sort=False)
    stream.check(config)  # rows numbered as given
    return stream.by_time()


# --- generators ----------------------------------------------------------------------


def generate(config: Config, rng: np.random.Generator) -> Passengers:
    """Draw one day from the config's traffic profile, cut to the config's window
    ``[traffic.start_s, env.end_s)`` (never shifted) and checked against the building."""
    profile = config.traffic.profile
    if profile == "csv":
        path = Path(config.traffic.path)
        if not path.is_absolute() and config.source is not None:
            path = config.source.parent / path
        return read_csv(path, config)
    generators = {
        "three_peak": three_peak,
        "down_peak": down_peak,
        "up_peak": up_peak,
        "uniform": uniform,
    }
    day = generators[profile](config, rng).window(config.traffic.start_s, config.env.end_s)
    day.check(config, f"traffic.profile {profile}: row")
    return day


def _weights(rng: np.random.Generator, n: int) -> np.ndarray:
    male = rng.random(n) < 0.5
    w = np.where(
        male, rng.normal(MALE_KG[0], MALE_KG[1], n), rng.normal(FEMALE_KG[0], FEMALE_KG[1], n)
    )
    return np.clip(w, *WEIGHT_RANGE_KG)


def _truncated_normal(rng: np.random.Generator, mean: float, sd: float, cut: float, n: int):
    """``n`` draws of N(mean, sd) truncated to mean ± cut, by resampling."""
    out = rng.normal(mean, sd, n)
    bad = np.abs(out - mean) > cut
    while bad.any():
        out[bad] = rng.normal(mean, sd, int(bad.sum()))
        bad = np.abs(out - mean) > cut
    return out


def _pick(rng: np.random.Generator, floors: np.ndarray) -> int:
    """One of ``floors``, uniformly: the very draw of ``rng.choice(floors)``, at a fifth of
    its cost."""
    return int(floors[rng.integers(len(floors))])


def _office_floors(config: Config) -> np.ndarray:
    lobby = config.building.lobby
    return np.array([f for f in range(1, config.building.floors + 1) if f != lobby])


def three_peak(config: Config, rng: np.random.Generator) -> Passengers:
    """The paper's three-peak office day.

    Each of ``workers_per_car × cars`` workers has an office floor drawn uniformly from
    the non-lobby floors and makes four trips: in ~ N(09:00, 30 min), out to lunch ~
    N(13:00, 30 min) and back after N(30 min, 5 min), home ~ N(17:00, 30 min), each cut
    at ±90 min (lunch length at ±15 min). A fraction ``extra_trip_fraction`` of them also
    make 1–3 visits to another office floor (there and back, 5–30 min) while in the
    building and not at lunch. One body weight per worker, used for all their trips.
    """
    t = config.traffic
    lobby, n = config.building.lobby, t.workers_per_car * config.building.cars
    offices = _office_floors(config)
    office = rng.choice(offices, size=n)
    weight = _weights(rng, n)
    arrive = _truncated_normal(rng, ARRIVAL_MEAN_S, PEAK_SD_S, PEAK_CUT_S, n)
    lunch = _truncated_normal(rng, LUNCH_MEAN_S, PEAK_SD_S, PEAK_CUT_S, n)
    lunch_len = _truncated_normal(
        rng, LUNCH_LENGTH_MEAN_S, LUNCH_LENGTH_SD_S, LUNCH_LENGTH_CUT_S, n
    )
    leave = _truncated_normal(rng, EXIT_MEAN_S, PEAK_SD_S, PEAK_CUT_S, n)
    times, starts, dests, weights = [], [], [], []

    def trip(time: float, start: int, dest: int, w: float) -> None:
        times.append(time)
        starts.append(start)
        dests.append(dest)
        weights.append(w)

    visitors = rng.random(n) < t.extra_trip_fraction
    for i in range(n):
        home, w = int(office[i]), float(weight[i])
        # The cuts keep every day in order: in <= 10:30 < 11:30 <= lunch, back <= 15:15
        # < 15:30 <= home.
        a, l_out = float(arrive[i]), float(lunch[i])
        l_back, e = l_out + float(lunch_len[i]), float(leave[i])
        trip(a, lobby, home, w)
        trip(l_out, home, lobby, w)
        trip(l_back, lobby, home, w)
        trip(e, home, lobby, w)
        if not visitors[i] or len(offices) < 2:
            continue
        busy = [(l_out, l_back)]
        for _ in range(int(rng.integers(1, 4))):
            length = float(rng.uniform(VISIT_MIN_S, VISIT_MAX_S))
            go = float(rng.uniform(a, max(a, e - length)))
            back = go + length
            if back >= e or any(go < hi and back > lo for lo, hi in busy):
                continue
            busy.append((go, back))
            other = _pick(rng, offices[offices != home])
            trip(go, home, other, w)
            trip(back, other, home, w)
    return Passengers.from_columns(times, starts, dests, weights)


def _poisson_times(rng: np.random.Generator, rate_per_s: float, t0: float, t1: float):
    """Arrival instants of a Poisson process of ``rate_per_s`` on [t0, t1)."""
    if rate_per_s <= 0:
        return np.empty(0)
    n = rng.poisson(rate_per_s * (t1 - t0))
    return np.sort(rng.uniform(t0, t1, n))


def down_peak(config: Config, rng: np.random.Generator) -> Passengers:
    """Crites & Barto's down-peak: Poisson arrivals at every non-lobby floor with the
    per-floor rate ``rates_per_5min[k]`` in the k-th 5-minute interval, going to the lobby
    (or, with probability ``interfloor_fraction``, to another floor); plus up traffic from
    the lobby at ``lobby_up_per_min`` per minute to uniform floors."""
    t, lobby = config.traffic, config.building.lobby
    offices = _office_floors(config)
    times, starts, dests = [], [], []
    for k, rate in enumerate(t.rates_per_5min):
        t0 = t.start_s + 300.0 * k
        for floor in offices:
            other_offices = offices[offices != floor]
            for at in _poisson_times(rng, rate / 300.0, t0, t0 + 300.0):
                inter = len(other_offices) > 0 and rng.random() < t.interfloor_fraction
                times.append(at)
                starts.append(int(floor))
                dests.append(_pick(rng, other_offices) if inter else lobby)
        for at in _poisson_times(rng, t.lobby_up_per_min / 60.0, t0, t0 + 300.0):
            times.append(at)
            starts.append(lobby)
            dests.append(_pick(rng, offices))
    return Passengers.from_columns(times, starts, dests, _weights(rng, len(times)))


def up_peak(config: Config, rng: np.random.Generator) -> Passengers:
    """CIBSE / Barney up-peak: Poisson arrivals at the lobby at ``rate_per_5min`` percent of
    the population per 5 minutes for ``duration_s``; destinations weighted by floor
    population (``population_per_floor`` on every non-lobby floor)."""
    t, lobby = config.traffic, config.building.lobby
    offices = _office_floors(config)
    population = t.population_per_floor * len(offices)
    rate_per_s = population * t.rate_per_5min / 100.0 / 300.0
    times = _poisson_times(rng, rate_per_s, t.start_s, t.start_s + t.duration_s)
    dests = rng.choice(offices, size=len(times))
    return Passengers.from_columns(times, [lobby] * len(times), dests, _weights(rng, len(times)))


def uniform(config: Config, rng: np.random.Generator) -> Passengers:
    """Poisson arrivals at ``rate_per_s`` for ``duration_s``; origin and destination
    uniform over all floors and distinct."""
    t, floors = config.traffic, config.building.floors
    times = _poisson_times(rng, t.rate_per_s, t.start_s, t.start_s + t.duration_s)
    start = rng.integers(1, floors + 1, len(times))
    dest = rng.integers(1, floors, len(times))
    dest = dest + (dest >= start)  # uniform over the floors other than start
    return Passengers.from_columns(times, start, dest, _weights(rng, len(times)))


__all__ = ["CSV_HEADER", "ConfigError", "Passengers", "as_passengers", "generate", "read_csv"]
