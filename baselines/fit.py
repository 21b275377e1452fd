"""Whether a learned policy fits the building it is asked to play: DQN checkpoints and
RLlib runs alike, refused with one line (DESIGN.md §7). No torch here."""

from __future__ import annotations

from typing import Any

from egcs.assign import DISPATCHER
from egcs.config import Config, fail, load_config
from egcs.observations import OBSERVATIONS, DispatcherObservation


def check_agents(config: Config, where: str, dispatcher: bool) -> None:
    """A learned ``dispatcher`` needs a building whose passengers wait for that agent
    (destination control with ``env.assigner: agent``); a learner of the cars alone, a
    building that does not."""
    if dispatcher:
        config.require_dispatcher_agent(where)
    elif config.dispatcher_agent:
        what = f"{where} learns the cars only: give the building an assigner, etd or nearest"
        raise fail("env.assigner", what, "agent")


def check_fits(payload: dict[str, Any], config: Config, where: str) -> None:
    """Refuse a learned policy (``payload``: its training ``config`` as data, ``algo``,
    ``observation``, ``layout``, for an RLlib run each agent's ``modules``, and for a DQN
    dispatcher the heuristic ``cars`` it was trained beside) trained
    for another building size, hall calls, hall sensing, action mask, observation
    encoding or layout, or a building it cannot play alone (one that waits for a ``dispatcher``
    agent, unless the policy has a module for it); a dispatcher, for a building without
    that agent, or with another number of cars or dispatcher observation."""
    dispatcher_only = bool(payload.get("cars"))  # a DQN dispatcher beside heuristic cars
    if dispatcher_only:
        check_agents(config, f"{where}, a learned dispatcher,", dispatcher=True)
    elif DISPATCHER not in payload.get("modules", ()):
        check_agents(config, where, dispatcher=False)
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
    if dispatcher_only:
        if trained.n_cars != config.n_cars:
            raise fail(where, f"a dispatcher of {trained.n_cars} cars", config.n_cars)
        mine = len(payload["networks"][0]["low"])  # the network's input size
        theirs = DispatcherObservation(config).space.shape[0]
        if mine != theirs:
            what = f"trained on a dispatcher observation of {mine} values"
            raise fail(where, what, theirs)
    elif payload["algo"] == "independent" and trained.n_cars != config.n_cars:
        raise fail(where, f"one network per car for {trained.n_cars} cars", config.n_cars)
    if payload["observation"] != config.observation:
        what = f"trained on the {payload['observation']} observation, this env has"
        raise fail(where, f"{what} {config.observation}", config.observation)
    layout = OBSERVATIONS[payload["observation"]](config).layout
    if list(layout) != list(payload["layout"]):
        raise fail(
            where,
            f"observation layout differs from the one trained on ({payload['observation']}, "
            f"{len(payload['layout'])} values)",
            len(layout),
        )
