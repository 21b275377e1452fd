"""The one interface every dispatcher and learner acts through (DESIGN.md §5)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from egcs.assign import DISPATCHER, etd
from egcs.config import Config, ConfigError, fail
from egcs.env import ElevatorEnv

Observations = dict[str, dict[str, np.ndarray]]
Infos = dict[str, dict[str, Any]]


class Policy(Protocol):
    """Chooses every car's action from the observations (and, for heuristics, the
    read-only building view ``env.unwrapped.building``).

    A policy whose ``needs_observations`` is False decides from the building view and
    the action masks alone: :func:`run_episode` then plays it through
    :meth:`egcs.env.ElevatorEnv.dispatch`, passing ``act`` only the deciding agents' masks
    as tuples of bools (``{agent: {"action_mask": mask}}``, the dispatcher's too while
    someone registers) and no infos, which is the same episode without the cost of
    observations."""

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, obs: Observations, infos: Infos) -> dict[str, int]: ...


def needs_observations(policy: Any) -> bool:
    """Whether ``policy`` decides from observations (a policy that does not say so does)."""
    return getattr(policy, "needs_observations", True)


class RandomPolicy:
    """Uniform over the actions each car's mask allows (IDLE alone for a busy car)."""

    needs_observations = False  # the masks are enough

    def __init__(self, env: Any, seed: int | None = 0) -> None:
        self.seed = seed
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(self.seed if seed is None else seed)

    def act(self, obs: Observations, infos: Infos) -> dict[str, int]:
        actions = {}
        for agent, o in obs.items():
            allowed = np.flatnonzero(o["action_mask"])
            actions[agent] = int(self.rng.choice(allowed)) if len(allowed) > 1 else int(allowed[0])
        return actions


def _naive(env: Any, seed: int | None) -> Policy:
    from baselines.naive import NaivePolicy

    return NaivePolicy(env, seed)


def _collective(env: Any, seed: int | None) -> Policy:
    from baselines.group import CollectivePolicy

    return CollectivePolicy(env, seed)


def _eta(env: Any, seed: int | None) -> Policy:
    from baselines.group import EtaPolicy

    return EtaPolicy(env, seed)


def assign_registering(building: Any, actions: dict[str, int], obs: Observations) -> dict[str, int]:
    """``actions`` and, while a passenger registers under ``assigner: agent`` and the
    ``dispatcher`` is among the agents in ``obs`` (a policy acts for the agents it is
    shown), that agent's car chosen by :func:`egcs.assign.etd`: how a heuristic car
    dispatcher plays that agent too (the same days as ``assigner: etd``)."""
    return {**actions, **etd_choice(building)} if DISPATCHER in obs else actions


def etd_choice(building: Any) -> dict[str, int]:
    """The ``dispatcher``'s car by :func:`egcs.assign.etd` while someone registers (else
    no action)."""
    registering = building.registering
    return {} if registering is None else {DISPATCHER: etd(building, *registering)}


class EtdDispatcher:
    """The ``dispatcher`` agent alone, by :func:`egcs.assign.etd` (the exploration guide of
    a learned dispatcher)."""

    needs_observations = False

    def __init__(self, env: Any, seed: int | None = 0) -> None:
        self.env = env.unwrapped

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Observations, infos: Infos) -> dict[str, int]:
        return etd_choice(self.env.building)


#: Policy names and how to build each (imports stay lazy).
FACTORIES = {"random": RandomPolicy, "naive": _naive, "collective": _collective, "eta": _eta}
#: The heuristics every learner is measured against.
REFERENCE_POLICIES = ("naive", "collective", "eta")
#: The held-out days of a learner's curve and checkpoint choice.
HELD_OUT_SEEDS = (900, 901, 902)
#: Learners draw their training days from seeds at and above this, never from
#: evaluation seeds (0.. and :data:`HELD_OUT_SEEDS`).
TRAIN_SEED_BASE = 10_000


#: The learned dispatchers that ship with egcs, one per bundled building (``dqn:paper``).
SHIPPED_MODELS = Path(__file__).resolve().parent / "dqn" / "models"


def shipped_models() -> dict[str, Path]:
    """The shipped DQN checkpoints, by name."""
    return {p.stem: p for p in sorted(SHIPPED_MODELS.glob("*.pt"))}


def checkpoint_path(name: str, field: str = "policy") -> Path:
    """The checkpoint behind ``dqn:PATH`` (a ``model.pt`` or a run folder) or ``dqn:NAME``
    (a shipped model); a path that exists wins over a shipped name. An error names
    ``field``."""
    target = name.removeprefix("dqn:")
    path = Path(target)
    if path.is_file() or (path / "model.pt").is_file():
        return path
    shipped = shipped_models()
    if target in shipped:
        return shipped[target]
    raise ConfigError(
        f"{field}: no DQN checkpoint at {target!r} and no shipped model of that name "
        f"(shipped: {', '.join(shipped) or 'none'}) (got {name!r})"
    )


def rllib_folder(name: str) -> Path:
    """The run folder behind ``rllib:PATH``."""
    return Path(name.removeprefix("rllib:"))


def check_policy_names(names: Sequence[str], where: str, config: Any = None) -> None:
    """Raise :class:`ConfigError` unless each of ``names`` is known to :func:`make_policy`
    (see :func:`check_policy_name`) and none is named twice."""
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise fail(where, "a policy is named twice", ",".join(twice))
    for name in names:  # every name before any day is played
        check_policy_name(name, config)


def check_policy_name(name: str, config: Any = None) -> None:
    """Raise :class:`ConfigError` unless :func:`make_policy` knows ``name``. For
    ``dqn:PATH``, ``dqn:NAME`` or ``rllib:PATH`` the checkpoint must exist and, given a
    ``config``, load and fit it (as :func:`config_for` adapts it)."""
    if name.startswith("dqn:"):
        path = checkpoint_path(name)
        if config is not None:
            from baselines.dqn.checkpoint import load_model
            from baselines.fit import check_fits

            check_fits(load_model(path), config_for(name, config), name)
        return
    if name.startswith("rllib:"):
        from baselines.fit import check_fits
        from baselines.rllib import read_run  # lazy: the run file is plain JSON

        run = read_run(rllib_folder(name), name)
        if config is not None:
            check_fits(run, config_for(name, config), name)
        return
    if name not in FACTORIES:
        shipped = [f"dqn:{m}" for m in shipped_models()]
        choices = ", ".join([*FACTORIES, "dqn:PATH", "rllib:PATH", *shipped])
        raise ConfigError(f"policy: unknown policy, expected one of {choices} (got {name!r})")


def config_for(name: str, config: Config) -> Config:
    """The config policy ``name`` plays on. A learned policy needs the env's observation
    encoding and action mask it was trained with; the building, traffic, reward and hall
    sensing stay ``config``'s. Heuristics play on ``config`` itself."""
    if name.startswith("dqn:"):
        from baselines.dqn.checkpoint import load_model

        trained = load_model(checkpoint_path(name))["config"]["env"]
    elif name.startswith("rllib:"):
        from baselines.rllib import read_run  # lazy: the run file is plain JSON

        trained = read_run(rllib_folder(name), name)["config"]["env"]
    else:
        return config
    keys = ("observation", "action_mask")
    return config.replace({f"env.{key}": trained[key] for key in keys})


def make_policy(name: str, env: Any, seed: int | None = 0) -> Policy:
    """A policy by name: ``random`` (masked), ``naive`` (the seed paper's dispatcher),
    ``collective`` or ``eta`` (classic group control, see :mod:`baselines.group`), or
    ``dqn:PATH`` (a trained checkpoint file or run folder) or ``dqn:NAME`` (a shipped
    model, e.g. ``dqn:office_4car``), or ``rllib:PATH`` (an ``egcs train --backend
    rllib`` run folder), with ``env`` built on :func:`config_for` its config."""
    check_policy_name(name)
    if name.startswith("dqn:"):
        from baselines.dqn.policy import DQNPolicy  # lazy: torch only when needed

        return DQNPolicy.load(checkpoint_path(name), env, name)
    if name.startswith("rllib:"):
        from baselines.rllib import RLlibPolicy  # lazy: ray only when needed

        return RLlibPolicy.load(rllib_folder(name), env, name)
    return FACTORIES[name](env, seed)


def play_days(config: Config, make: Callable[[Any], Policy], seeds: Sequence[int]) -> list[dict]:
    """The DESIGN.md §6 metrics of ``make(env)``'s policy on each day of ``seeds``, each
    played on a fresh env of ``config``."""
    days = []
    for seed in seeds:
        env = ElevatorEnv(config)
        days.append(run_episode(env, make(env), seed=seed))
    return days


def with_passengers(days: list[dict]) -> list[dict]:
    """The days of ``play_days`` that had passengers: an empty day (NaN waits) says
    nothing of a policy and is left out of a held-out score."""
    return [day for day in days if day["passengers"]]


def run_episode(
    env: Any,
    policy: Policy,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    on_step: Any = None,
) -> dict[str, Any]:
    """Play one episode to its end and return the DESIGN.md §6 metrics.

    ``seed`` draws the day (and reseeds the policy); ``options`` is passed to ``reset``
    (e.g. ``{"passengers": "day.csv"}``); ``on_step(env)`` is called after every step.
    """
    fast = env is env.unwrapped and not needs_observations(policy)
    if fast and on_step is None:
        policy.reset(seed)
        return env.unwrapped.dispatch(policy.act, seed, options)
    obs, infos = env.reset(seed=seed, options=options)
    policy.reset(seed)
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs, infos))
        if on_step is not None:
            on_step(env)
    return env.unwrapped.metrics()
