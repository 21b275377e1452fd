"""Checkpoints of a DQN run, written atomically (write, then rename).

A run folder holds ``model.pt`` (the best weights so far by the held-out evaluation, plus
what they were trained for: config,
hyperparameters, observation encoding and layout, versions; loadable with
``weights_only=True``), ``state.pt`` (everything ``--resume`` needs to continue exactly:
networks, optimisers, replay buffers, the vectorised buildings mid-day, random states)
and ``log.csv``.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

import numpy as np
import torch

from egcs.config import Config, fail, load_config
from egcs.observations import OBSERVATIONS

FORMAT = "egcs-dqn/2"  # model.pt
STATE_FORMAT = "egcs-dqn-state/3"  # state.pt: the pickled run, whose classes change
MODEL, STATE, LOG = "model.pt", "state.pt", "log.csv"


def versions() -> dict[str, str]:
    import egcs

    return {
        "egcs": egcs.__version__,
        "torch": str(torch.__version__),
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def save_atomic(obj: Any, path: Path) -> None:
    """``torch.save`` to a temporary name in the same folder, then rename over ``path``."""
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def model_file(path: str | Path) -> Path:
    """``path`` itself, or the ``model.pt`` inside a run folder."""
    p = Path(path)
    return p / MODEL if p.is_dir() else p


def load_model(path: str | Path) -> dict[str, Any]:
    """Read and check a ``model.pt``; any problem is one :class:`ConfigError` line."""
    file = model_file(path)
    if not file.is_file():
        raise fail("checkpoint", "no such checkpoint file or run folder", str(path))
    try:
        payload = torch.load(file, map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - torch raises many kinds on a bad file
        raise fail("checkpoint", "corrupt or truncated file, cannot be read", str(file)) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise fail("checkpoint", f"not an {FORMAT} checkpoint", str(file))
    return payload


def check_car_agents(config: Config, where: str) -> None:
    """The DQN learns the cars: refuse a building whose passengers wait for a
    ``dispatcher`` agent (destination control with ``env.assigner: agent``)."""
    if config.dispatcher_agent:
        what = f"{where} learns the cars only: give the building an assigner, etd or nearest"
        raise fail("env.assigner", what, "agent")


def check_fits(payload: dict[str, Any], config: Config, where: str) -> None:
    """Refuse a checkpoint trained for another building size, hall calls, hall sensing,
    action mask or observation layout, or a building it cannot play alone."""
    check_car_agents(config, where)
    trained = load_config(payload["config"])
    if trained.building.hall_calls != config.building.hall_calls:
        mine, theirs = trained.building.hall_calls, config.building.hall_calls
        raise fail(where, f"trained with {mine} hall calls, this building has {theirs}", theirs)
    for key in ("hall_sensing", "action_mask"):
        mine, theirs = getattr(trained.env, key), getattr(config.env, key)
        if mine != theirs:
            raise fail(where, f"trained with env.{key} {mine}, this env has {theirs}", theirs)
    if trained.building.floors != config.building.floors:
        raise fail(
            where,
            f"trained for {trained.building.floors} floors, this building has "
            f"{config.building.floors}",
            config.building.floors,
        )
    if payload["algo"] == "independent" and trained.n_cars != config.n_cars:
        raise fail(where, f"one network per car for {trained.n_cars} cars", config.n_cars)
    layout = OBSERVATIONS[payload["observation"]](config).layout
    if list(layout) != list(payload["layout"]):
        raise fail(
            where,
            f"observation layout differs from the one trained on ({payload['observation']}, "
            f"{len(payload['layout'])} values)",
            len(layout),
        )
