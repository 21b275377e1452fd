"""Typed, validated configuration: the YAML schema of DESIGN.md §2b.

A :class:`Config` holds five frozen sections (``building``, ``car``, ``traffic``,
``env``, ``energy``). Every key has the seed paper's value as its default, so a YAML
file only needs the keys it changes. Bad input raises :class:`ConfigError` with one line of the
form ``<where>: <what is wrong> (got <value>)``.

Units: seconds, kilograms, metres; floors are labelled 1..F.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: The bundled configs ship inside the package; the top-level ``configs/`` links here.
CONFIG_DIR = Path(__file__).resolve().parent / "configs"

KINEMATICS = ("constant", "trapezoid")
PROFILES = ("three_peak", "down_peak", "up_peak", "uniform", "csv")
OBSERVATIONS = ("paper", "group", "group_lean", "group_eta")
REWARDS = ("system", "waiting", "squared_waiting")
ILLEGAL_ACTIONS = ("noop", "raise")
HALL_SENSING = ("counts", "buttons")
ACTION_MASKS = ("legal", "constrained")
HALL_CALLS = ("conventional", "destination")
#: Who assigns a registered passenger to a car in destination mode (DESIGN.md §9).
ASSIGNERS = ("etd", "nearest", "agent")
#: Crites & Barto's (1996) down-peak profile: arrivals per floor per 5 minutes.
CRITES_BARTO_RATES = (1, 2, 4, 4, 18, 12, 8, 7, 18, 5, 3, 2)


class ConfigError(ValueError):
    """A user mistake in a config, a CLI flag or a passenger table; the message is one line."""


def fail(where: str, what: str, got: Any) -> ConfigError:
    """The contract's error line: ``<where>: <what> (got <value>)``."""
    return ConfigError(f"{where}: {what} (got {show_value(got)})")


def show_value(value: Any) -> str:
    """A value as error lines and YAML write it (true, null, [1, 2])."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, tuple):
        return repr(list(value))
    return repr(value)


# --- field checkers: each returns the normalised value or raises via `fail` -------------


def _integer(minimum: int) -> Callable[[str, Any], int]:
    def check(where: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise fail(where, f"must be an integer >= {minimum}", v)
        return v

    return check


def _number(minimum: float, strict: bool) -> Callable[[str, Any], float]:
    op = ">" if strict else ">="

    def check(where: str, v: Any) -> float:
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or (v <= minimum if strict else v < minimum):
            raise fail(where, f"must be a number {op} {minimum:g}", v)
        return float(v)

    return check


def _optional(check: Callable[[str, Any], Any]) -> Callable[[str, Any], Any]:
    def optional(where: str, v: Any) -> Any:
        return None if v is None else check(where, v)

    return optional


def _choice(options: tuple[str, ...]) -> Callable[[str, Any], str]:
    def check(where: str, v: Any) -> str:
        if v not in options:
            raise fail(where, f"must be one of {', '.join(options)}", v)
        return v

    return check


def _text(where: str, v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise fail(where, "must be a non-empty string", v)
    return v


def _start_floors(where: str, v: Any) -> tuple[int, ...]:
    if isinstance(v, int) and not isinstance(v, bool):
        return (v,)
    if (
        isinstance(v, (list, tuple))
        and v
        and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
    ):
        return tuple(v)
    raise fail(where, "must be a floor number or a list of floor numbers", v)


def _rates(where: str, v: Any) -> tuple[float, ...]:
    if isinstance(v, (list, tuple)) and v:
        try:
            rates = tuple(_number(0.0, strict=False)(where, x) for x in v)
        except ConfigError:
            pass
        else:
            return rates
    raise fail(where, "must be a non-empty list of numbers >= 0", v)


_positive = _number(0.0, strict=True)
#: Checks a number >= 0 (seconds, kg): ``non_negative(where, value)`` returns a float or raises.
non_negative = _number(0.0, strict=False)


def _fraction(where: str, v: Any) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1
    if not ok:
        raise fail(where, "must be a fraction in 0..1", v)
    return float(v)


def _spec(default: Any, check: Callable[[str, Any], Any]) -> Any:
    return field(default=default, metadata={"check": check})


# --- the sections ------------------------------------------------------------------------


@dataclass(frozen=True)
class BuildingConfig:
    """The building: ``floors`` (labelled 1..F), the ``lobby`` floor, the number of cars,
    and its hall panels: ``conventional`` up/down buttons or ``destination`` control."""

    floors: int = _spec(8, _integer(2))
    lobby: int = _spec(1, _integer(1))
    cars: int = _spec(1, _integer(1))
    floor_height_m: float = _spec(4.5, _positive)
    hall_calls: str = _spec("conventional", _choice(HALL_CALLS))


@dataclass(frozen=True)
class CarConfig:
    """One car type shared by every car of the group (kg, seconds, metres)."""

    capacity_kg: float = _spec(1500.0, _positive)
    capacity_persons: int | None = _spec(None, _optional(_integer(1)))
    kinematics: str = _spec("constant", _choice(KINEMATICS))
    floor_time_s: float = _spec(5.0, _positive)
    speed_mps: float | None = _spec(None, _optional(_positive))
    accel_mps2: float | None = _spec(None, _optional(_positive))
    door_time_s: float = _spec(15.0, _positive)
    transfer_time_s: float = _spec(0.0, non_negative)
    turn_time_s: float = _spec(0.0, non_negative)
    start_floors: tuple[int, ...] = _spec((1,), _start_floors)


@dataclass(frozen=True)
class TrafficConfig:
    """The passenger stream. Keys of every profile are accepted; each profile reads its own.

    - ``three_peak``: ``workers_per_car``, ``extra_trip_fraction``.
    - ``down_peak``: ``rates_per_5min`` (per floor), ``lobby_up_per_min``,
      ``interfloor_fraction``.
    - ``up_peak``: ``rate_per_5min`` (percent of the population), ``population_per_floor``,
      ``duration_s``.
    - ``uniform``: ``rate_per_s``, ``duration_s``.
    - ``csv``: ``path`` (relative paths are taken from the config file's folder).
    """

    profile: str = _spec("three_peak", _choice(PROFILES))
    start_s: float = _spec(27000.0, non_negative)
    workers_per_car: int = _spec(200, _integer(1))
    patience_s: float | None = _spec(None, _optional(_positive))
    extra_trip_fraction: float = _spec(0.3, _fraction)
    rates_per_5min: tuple[float, ...] = _spec(CRITES_BARTO_RATES, _rates)
    lobby_up_per_min: float = _spec(0.0, non_negative)
    interfloor_fraction: float = _spec(0.0, _fraction)
    rate_per_5min: float = _spec(12.0, _positive)
    population_per_floor: int = _spec(100, _integer(1))
    rate_per_s: float = _spec(0.01, _positive)
    duration_s: float = _spec(3600.0, _positive)
    path: str | None = _spec(None, _optional(_text))


@dataclass(frozen=True)
class EnvConfig:
    """The RL view: observation and reward functions, idle wake-up, episode end, what
    the group knows about the halls (``hall_sensing``), the action mask and, in
    destination mode, who assigns passengers to cars (``assigner``)."""

    observation: str | None = _spec(None, _optional(_choice(OBSERVATIONS)))
    reward: str = _spec("system", _choice(REWARDS))
    reward_scale: float = _spec(1.0, _positive)
    idle_max_s: float = _spec(10.0, _positive)
    end_s: float = _spec(86400.0, _positive)
    illegal_action: str = _spec("noop", _choice(ILLEGAL_ACTIONS))
    hall_sensing: str = _spec("counts", _choice(HALL_SENSING))
    action_mask: str = _spec("legal", _choice(ACTION_MASKS))
    assigner: str = _spec("etd", _choice(ASSIGNERS))
    energy_weight_s_per_kwh: float = _spec(0.0, non_negative)


def _efficiency(where: str, v: Any) -> float:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v <= 1
    if not ok:
        raise fail(where, "must be a number in (0, 1]", v)
    return float(v)


@dataclass(frozen=True)
class EnergyConfig:
    """The drive's masses, efficiencies and standing loads (DESIGN.md §8): kg, W."""

    car_mass_kg: float = _spec(1000.0, _positive)
    counterweight_ratio: float = _spec(0.5, _fraction)
    drive_efficiency: float = _spec(0.8, _efficiency)
    regen_efficiency: float = _spec(0.0, _fraction)
    standby_w: float = _spec(100.0, non_negative)
    door_w: float = _spec(350.0, non_negative)


SECTIONS: dict[str, type] = {
    "building": BuildingConfig,
    "car": CarConfig,
    "traffic": TrafficConfig,
    "env": EnvConfig,
    "energy": EnergyConfig,
}


@dataclass(frozen=True)
class Config:
    """A whole, validated configuration. Build one with :func:`load_config`."""

    name: str = "custom"
    building: BuildingConfig = field(default_factory=BuildingConfig)
    car: CarConfig = field(default_factory=CarConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    energy: EnergyConfig = field(default_factory=EnergyConfig)
    source: Path | None = field(default=None, compare=False)

    @property
    def n_cars(self) -> int:
        return self.building.cars

    @property
    def destination_control(self) -> bool:
        """Whether hall calls carry destinations (``building.hall_calls: destination``)."""
        return self.building.hall_calls == "destination"

    @property
    def dispatcher_agent(self) -> bool:
        """Whether a ``dispatcher`` agent assigns passengers (``env.assigner: agent``,
        which validation admits only under destination control)."""
        return self.env.assigner == "agent"

    def require_dispatcher_agent(self, who: str) -> None:
        """Refuse, in one line naming ``who``, a building without the ``dispatcher`` agent."""
        if not self.dispatcher_agent:
            what = f"{who} needs the dispatcher agent (destination control, assigner agent)"
            raise fail("env.assigner", what, self.env.assigner)

    @property
    def observation(self) -> str:
        """The observation encoding: as configured, else ``paper`` for one car, ``group``."""
        if self.env.observation is not None:
            return self.env.observation
        return "paper" if self.building.cars == 1 else "group"

    @property
    def start_floors(self) -> tuple[int, ...]:
        """One start floor per car (a single value is used for every car)."""
        floors = self.car.start_floors
        return floors * self.building.cars if len(floors) == 1 else floors

    def to_dict(self) -> dict[str, Any]:
        """The config as plain YAML-ready data (the inverse of :func:`config_from_dict`)."""
        out: dict[str, Any] = {"name": self.name}
        for key in SECTIONS:
            section = dataclasses.asdict(getattr(self, key))
            out[key] = {k: list(v) if isinstance(v, tuple) else v for k, v in section.items()}
        return out

    def replace(self, overrides: Mapping[str, Any]) -> Config:
        """A copy with dotted-key overrides applied, e.g. ``{"building.cars": 2}``."""
        data = self.to_dict()
        apply_overrides(data, overrides)
        return config_from_dict(data, source=self.source)


def require_conventional_hall_calls(building: BuildingConfig) -> None:
    """``group_eta``'s condition (checked here for its name, and by the class itself):
    it estimates arrivals at hall calls, which destination control does not have."""
    if building.hall_calls != "conventional":
        what = "group_eta estimates arrivals at hall calls: needs building.hall_calls: conventional"
        raise fail("env.observation", what, "group_eta")


# --- building a Config from data ------------------------------------------------------


def _suggest(key: str, options: list[str]) -> str:
    close = difflib.get_close_matches(key, options, n=1)
    return f"unknown key, did you mean '{close[0]}'?" if close else "unknown key"


def _build_section(cls: type, where: str, data: Any) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise fail(where, "must be a mapping of keys to values", data)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for key, value in data.items():
        if key not in fields:
            raise fail(f"{where}.{key}", _suggest(str(key), list(fields)), value)
        values[key] = fields[key].metadata["check"](f"{where}.{key}", value)
    return cls(**values)


def config_from_dict(data: Any, source: Path | None = None) -> Config:
    """Validate plain data (as read from YAML) into a :class:`Config`."""
    if not isinstance(data, Mapping):
        raise fail(
            "config", "must be a mapping with sections building, car, traffic, env, energy", data
        )
    allowed = ["name", *SECTIONS]
    for key in data:
        if key not in allowed:
            raise fail(str(key), _suggest(str(key), allowed), data[key])
    name = _text("name", data.get("name", source.stem if source else "custom"))
    sections = {key: _build_section(cls, key, data.get(key)) for key, cls in SECTIONS.items()}
    cfg = Config(name=name, source=source, **sections)
    _check_consistency(cfg)
    return cfg


def _check_consistency(cfg: Config) -> None:
    b, c, t, e = cfg.building, cfg.car, cfg.traffic, cfg.env
    if b.lobby > b.floors:
        raise fail("building.lobby", f"must be a floor in 1..{b.floors}", b.lobby)
    if len(c.start_floors) not in (1, b.cars):
        raise fail("car.start_floors", f"must give one floor or {b.cars} floors", c.start_floors)
    for floor in c.start_floors:
        if not 1 <= floor <= b.floors:
            raise fail("car.start_floors", f"every floor must be in 1..{b.floors}", c.start_floors)
    if c.kinematics == "trapezoid":
        for key in ("speed_mps", "accel_mps2"):
            if getattr(c, key) is None:
                raise fail(f"car.{key}", "is required by trapezoid kinematics", None)
    if e.end_s <= t.start_s:
        raise fail("env.end_s", f"must be greater than traffic.start_s = {t.start_s:g}", e.end_s)
    if b.hall_calls == "conventional" and e.assigner != "etd":
        what = "assigns passengers to cars only under building.hall_calls: destination"
        raise fail("env.assigner", what, e.assigner)
    if e.observation == "group_eta":
        require_conventional_hall_calls(b)
    if b.hall_calls == "destination" and e.hall_sensing != "counts":
        what = "destination control registers every passenger: it needs counts"
        raise fail("env.hall_sensing", what, e.hall_sensing)
    if t.profile == "csv" and t.path is None:
        raise fail("traffic.path", "is required by the csv profile", None)
    if t.profile != "csv":
        from egcs.traffic import HEAVIEST_PASSENGER_KG  # lazy: traffic imports this module

        if c.capacity_kg < HEAVIEST_PASSENGER_KG:
            what = (
                f"must be at least {HEAVIEST_PASSENGER_KG:g}, the heaviest passenger "
                f"the {t.profile} profile can generate"
            )
            raise fail("car.capacity_kg", what, c.capacity_kg)


# --- overrides, files and bundled configs ---------------------------------------------


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any]) -> None:
    """Set dotted keys (``section.key``) in plain config data, in place."""
    for dotted, value in overrides.items():
        parts = str(dotted).split(".")
        if len(parts) == 1 and parts[0] == "name":
            data["name"] = value
            continue
        if len(parts) != 2 or parts[0] not in SECTIONS:
            raise fail(str(dotted), "must be a dotted key such as building.cars", value)
        section, key = parts
        if not isinstance(data.get(section), dict):
            data[section] = {}
        data[section][key] = value


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``5e-5`` and ``1e3`` as the numbers YAML 1.2 and
    every user mean (YAML 1.1, which PyYAML follows, wants a dot: ``5.0e-5``)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def load_yaml(text: str) -> Any:
    """``text`` as YAML, with exponents read as numbers (:class:`_Loader`)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass


def parse_assignment(text: str, where: str = "--set") -> tuple[str, Any]:
    """Parse a CLI ``--set key=value``; the value is read as YAML (``4``, ``null``, ``[1,2]``)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise fail(where, "must look like key=value", text)
    try:
        value = load_yaml(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def bundled_configs() -> dict[str, Path]:
    """The configs shipped in ``egcs/configs/`` (``configs/`` at the top level), by name."""
    return {p.stem: p for p in sorted(CONFIG_DIR.glob("*.yaml"))}


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text()
    except OSError as exc:
        raise fail("config", f"cannot read file: {exc.strerror}", str(path)) from None
    try:
        return load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark else ""
        raise fail("config", f"not valid YAML{line}", str(path)) from None


def load_config(
    config: str | Path | Config | Mapping[str, Any] = "paper",
    overrides: Mapping[str, Any] | None = None,
) -> Config:
    """Load a config by bundled name, YAML path, plain mapping or :class:`Config`.

    ``overrides`` maps dotted keys of the schema to values, e.g. ``{"building.cars": 2}``.
    """
    if isinstance(config, Config):
        cfg = config
    elif isinstance(config, Mapping):
        cfg = config_from_dict(config)
    elif isinstance(config, (str, Path)):
        bundled = bundled_configs()
        path = bundled.get(str(config)) if isinstance(config, str) else None
        path = path or Path(config)
        if not path.is_file():
            names = ", ".join(bundled)
            raise fail("config", f"no such bundled config or file (bundled: {names})", str(config))
        cfg = config_from_dict(_read_yaml(path), source=path.resolve())
    else:
        raise fail("config", "must be a name, a path, a mapping or a Config", config)
    return cfg.replace(overrides) if overrides else cfg
