"""One episode as the env steps it, on the simulator: the actions checked and given, the
clock run to the next decision point, the team reward, and the end (DESIGN.md §2, §4).

:class:`egcs.env.ElevatorEnv` builds one at every reset and adds what PettingZoo asks
for (observations, infos, spaces); :meth:`Episode.play` is the same loop for a
dispatcher that needs no observations, without building observations or infos.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from mypy_extensions import mypyc_attr

from egcs.assign import DISPATCHER
from egcs.masks import Mask
from egcs.sim import Action, Simulator, integer

N_ACTIONS = len(Action)

#: ``mask(sim, car)``: the action mask of a car (:mod:`egcs.masks`).
MaskFunction = Callable[[Simulator, int], Mask]
#: A policy's ``act(observations, infos)`` (:class:`baselines.policy.Policy`).
Act = Callable[[dict[str, dict[str, Any]], dict[str, dict[str, Any]]], Mapping[str, Any]]


@mypyc_attr(allow_interpreted_subclasses=True)
class Episode:
    """The progress of one episode: its steps, its return and when it ends.

    Args:
        sim: the episode's day.
        cars: the cars' agent names, car 0 first.
        mask: the action mask a deciding car's action is checked against.
        cost: the running cost (a number; a NumPy one too); a step's reward is minus its
            increase times ``env.reward_scale``.
        end_s: the truncation instant (seconds).
        windowed: the episode is a window of the day, so it never terminates.
        max_cycles: truncate after this many steps (None: no limit).
        discount_per_s: γ per simulated second, to have the simulator discount each step
            from its start (None: not asked for).
    """

    def __init__(
        self,
        sim: Simulator,
        cars: list[str],
        mask: MaskFunction,
        cost: Callable[[Simulator], Any],
        end_s: float,
        windowed: bool,
        max_cycles: int | None,
        discount_per_s: float | None,
    ) -> None:
        self.sim = sim
        self.cars = cars
        self.index = {agent: i for i, agent in enumerate(cars)}
        self.mask = mask
        self.cost = cost
        self.end_s = end_s
        self.windowed = windowed
        self.max_cycles = max_cycles
        self.discount_per_s = discount_per_s
        self.has_dispatcher = sim.config.dispatcher_agent
        self.reward_scale = sim.config.env.reward_scale
        self.raise_illegal = sim.config.env.illegal_action == "raise"
        self.steps = 0
        self.episode_return = 0.0

    def registering(self) -> bool:
        """A passenger waits for the ``dispatcher`` agent to give them a car."""
        return self.has_dispatcher and self.sim.registering is not None

    def validate(self, actions: Mapping[Any, Any]) -> tuple[list[int], int | None]:
        """Each car's action as an int (a car left out idles) and the dispatcher's (None
        if it gave none), before anything is applied. Anything but an integer in the
        agent's space (a Python int, a NumPy integer or a 0-d integer array; not a bool)
        raises, as ``Discrete.contains`` would refuse it; so does a registration left
        without a car."""
        chosen = [int(Action.IDLE)] * len(self.cars)
        dispatcher: int | None = None
        for agent, action in actions.items():
            i = self.index.get(agent)
            value = integer(action)
            if i is not None:
                if not 0 <= value < N_ACTIONS:
                    raise ValueError(
                        f"actions[{agent!r}]: must be an integer in 0..{N_ACTIONS - 1} "
                        f"(got {action!r})"
                    )
                chosen[i] = value
            elif agent == DISPATCHER and self.has_dispatcher:
                n = len(self.cars)
                if not 0 <= value < n:
                    raise ValueError(
                        f"actions[{agent!r}]: must be a car index in 0..{n - 1} (got {action!r})"
                    )
                dispatcher = value
            else:
                raise ValueError(f"actions: unknown agent {agent!r} (got {agent!r})")
        if dispatcher is None and self.registering():
            raise ValueError(
                f"actions[{DISPATCHER!r}]: passenger {self.sim.registering} is registering "
                f"and needs a car (got no action)"
            )
        return chosen, dispatcher

    def act(self, chosen: list[int], masks: Sequence[Mask | None]) -> tuple[list[bool], list[bool]]:
        """Give each deciding car its action (a masked one becomes IDLE, or raises); return
        which cars decided and which actions were illegal."""
        sim = self.sim
        n = len(chosen)
        decided, illegal = [False] * n, [False] * n
        for i, action in enumerate(chosen):
            mask = masks[i]
            if not sim.cars[i].deciding or mask is None:
                illegal[i] = action != Action.IDLE  # a busy car's action is ignored
                continue
            if not mask[action]:
                if self.raise_illegal:
                    raise ValueError(
                        f"actions[{self.cars[i]!r}]: action {Action(action).name} is masked "
                        f"now (got {action})"
                    )
                illegal[i] = True
                action = Action.IDLE  # the no-op; always physically possible
            sim.apply(i, action)
            decided[i] = True
        return decided, illegal

    def assign(self, car: int | None) -> tuple[bool, bool]:
        """Give the registering passenger the dispatcher's ``car``; return whether it
        assigned one and whether its action was illegal (any but the first while nobody
        registers, which is ignored)."""
        if self.registering():
            assert car is not None, "validate() refuses a registration left without a car"
            self.sim.assign(car)
            return True, False
        return False, car is not None and car != 0

    def advance(self) -> tuple[float, float, bool, bool]:
        """Run to the next decision point; return the step's reward, its seconds, and
        whether the episode terminated or was truncated."""
        sim = self.sim
        before = float(self.cost(sim))
        if self.discount_per_s is not None:
            sim.discount_from(self.discount_per_s)
        dt = sim.advance(self.end_s)
        reward = -self.reward_scale * (float(self.cost(sim)) - before)
        self.episode_return += reward
        self.steps += 1
        terminated = sim.done and not self.windowed
        cycles_up = self.max_cycles is not None and self.steps >= self.max_cycles
        truncated = not terminated and (sim.time >= self.end_s or cycles_up)
        return reward, dt, terminated, truncated

    def play(self, act: Act) -> None:
        """Step to the end, asking ``act`` at every step as a policy is asked, with
        observations that hold only the deciding agents' action masks, as tuples of bools
        (``{agent: {"action_mask": mask}}``; while someone registers, the dispatcher's lets
        it choose any car), and no infos."""
        sim, cars, mask = self.sim, self.cars, self.mask
        anyone = (True,) * len(cars)
        while True:
            masks: list[Mask | None] = [None] * len(cars)
            shown: dict[str, dict[str, Any]] = {}
            for car in sim.cars:
                if car.deciding:
                    masks[car.index] = m = mask(sim, car.index)
                    shown[cars[car.index]] = {"action_mask": m}
            if self.registering():
                shown[DISPATCHER] = {"action_mask": anyone}
            chosen, dispatcher = self.validate(act(shown, {}))
            self.act(chosen, masks)
            self.assign(dispatcher)
            _, _, terminated, truncated = self.advance()
            if terminated or truncated:
                return
