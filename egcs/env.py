"""The PettingZoo parallel environment: one agent per car, over :mod:`egcs.sim`."""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Real
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec

from egcs.assign import DISPATCHER
from egcs.config import Config, fail, load_config, non_negative
from egcs.episode import N_ACTIONS, Act, Episode
from egcs.masks import MASKS, Mask
from egcs.metrics import summary
from egcs.observations import OBSERVATIONS, DispatcherObservation, GlobalState
from egcs.rewards import REWARDS, Cost, CostFunction
from egcs.sim import BuildingView, Simulator, integer
from egcs.traffic import Passengers, as_passengers, generate


class ElevatorEnv(ParallelEnv):
    """A group of lift cars serving one building's passengers; each car is an agent.

    ## Description
    An event-driven simulation of the seed paper's office (one car, 8 floors, a
    three-peak day) grown to any number of cars, floors and traffic profiles. Time jumps
    from one decision point to the next: a step ends as soon as any car can choose again.
    Hall calls are shared by every car. Floors are labelled 1..F; times are seconds.

    ## Actions
    ``Discrete(5)`` per car: 0 IDLE, 1 OPEN_UP, 2 OPEN_DOWN, 3 UP, 4 DOWN (DESIGN.md §2),
    as a Python or NumPy integer. A car that is not at a decision point is busy: its
    action is ignored (and flagged ``infos[agent]["illegal_action"]`` unless IDLE). A
    deciding car's masked action is a no-op (IDLE) flagged the same way, or raises
    ``ValueError`` with ``env.illegal_action: raise``. An action outside the space (a
    float, a bool, 7) or an unknown agent raises ``ValueError``. A car missing from the
    dict idles.

    Under destination control (``building.hall_calls: destination``) every arriving
    passenger is assigned a car at once, by ``env.assigner`` (``etd``, ``nearest``), or
    with ``assigner: agent`` by one more agent, ``dispatcher``: ``Discrete(n_cars)``, at
    a decision point at every registration and nowhere else (its action is then required;
    otherwise it is ignored, and flagged unless 0, as a busy car's), ``infos
    ["dispatcher"]`` naming the passenger's ``origin`` and ``destination`` floors.

    ## Observations
    ``Dict(observation=Box(float32), action_mask=Box(0, 1, (5,), int8))``; the encoding is
    ``paper``, ``group``, ``group_lean`` or ``group_eta`` (see :mod:`egcs.observations`),
    the hall features as ``env.hall_sensing`` reveals them (``counts`` or ``buttons``), the
    mask ``legal`` or ``constrained`` by ``env.action_mask`` (see :mod:`egcs.masks`).
    ``state()`` is the whole building. The ``dispatcher`` sees the registering passenger,
    each car's ETD estimate for them, and the whole building, with a mask of the cars it
    may choose (every car while someone registers, only the first otherwise).

    ## Rewards
    One team reward, the same for every car: minus the cost the step added, times
    ``env.reward_scale``. ``system`` (default) counts person-seconds in the building
    (waiting and riding), ``waiting`` hall waiting only, ``squared_waiting`` Crites &
    Barto's Σ(w_end² - w_start²) (see :mod:`egcs.rewards`). With ``discount_per_s`` the
    infos also carry the step's reward discounted from its start, exactly, for
    semi-Markov learners.

    ## Episode End
    Terminated when every passenger of the day has arrived and been delivered or has
    abandoned; truncated when the clock reaches ``env.end_s`` or after ``max_cycles``
    steps. A window of the day (``reset(options={"start_s": a, "end_s": b})``) is never
    terminated: it is truncated at ``b``. Every car stays alive until that common end.

    ## Infos
    ``dt`` (seconds the step covered), ``time_s`` (the clock), ``decision`` (this car's
    action in the step was a real decision), ``deciding`` (it is at a decision point now:
    its next action counts) and ``illegal_action``. ``reset`` gives only the state keys,
    ``time_s`` and ``deciding``, so that a vector wrapper merging reset infos into the last
    step's infos (SuperSuit does) keeps that step's ``dt``.

    ## Arguments
    - ``config``: a bundled name, a YAML path, a mapping or a :class:`~egcs.config.Config`.
    - ``render_mode``: ``None``, ``"ansi"`` or ``"rgb_array"``.
    - ``max_cycles``: truncate after this many steps (``None``: no limit).
    - ``overrides``: dotted config keys to change, e.g. ``{"building.cars": 2}``.
    - ``observation``, ``reward``: a name, or a custom observation class / cost function;
      a reward may also be a :class:`~egcs.rewards.Cost` (a cost and its discounted twin,
      as :func:`~egcs.rewards.tail_weighted` gives).
    - ``discount_per_s``: γ per simulated second (0 < γ < 1): ``infos[agent]
      ["discounted_reward"]`` is then ∫ γ^(τ - step start) r(τ) dτ over the step, so an
      SMDP learner's return is ``Σ γ^(τ_i) · discounted_reward_i`` exactly (named
      rewards and Costs only).
    - ``trace``: keep the simulator's event log (``env.unwrapped.sim.trace``) for plots.
    """

    metadata = {
        "name": "elevator_v0",
        "render_modes": ["ansi", "rgb_array"],
        "render_fps": 4,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: str | Path | Config | Mapping[str, Any] = "paper",
        render_mode: str | None = None,
        max_cycles: int | None = None,
        overrides: Mapping[str, Any] | None = None,
        observation: str | type | None = None,
        reward: str | Cost | CostFunction | None = None,
        trace: bool = False,
        discount_per_s: float | None = None,
    ) -> None:
        self.config = load_config(config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: must be ansi or rgb_array (got {render_mode!r})")
        cycles = None if max_cycles is None else integer(max_cycles)  # NumPy ints too
        if cycles is not None and cycles < 1:
            raise ValueError(f"max_cycles: must be an integer >= 1 or None (got {max_cycles!r})")
        self.render_mode = render_mode
        self.max_cycles = cycles
        self.trace = trace
        n = self.config.n_cars
        self.cars = [f"car_{i}" for i in range(n)]
        self.has_dispatcher = self.config.dispatcher_agent
        self.possible_agents = self.cars + [DISPATCHER] * self.has_dispatcher
        self.agents: list[str] = []
        observe = observation or self.config.observation
        observe_class = OBSERVATIONS[observe] if isinstance(observe, str) else observe
        self.observe = observe_class(self.config)
        cost = reward or self.config.env.reward
        pair = REWARDS.get(cost) if isinstance(cost, str) else cost
        pair = pair if isinstance(pair, Cost) else None  # a cost and its discounted twin
        self.cost: CostFunction = pair.total if pair else cost
        if discount_per_s is not None:
            if pair is None:
                raise ValueError(f"discount_per_s: needs a named reward or a Cost (got {cost!r})")
            real = isinstance(discount_per_s, Real) and not isinstance(discount_per_s, bool)
            if not (real and 0.0 < discount_per_s < 1.0):
                raise ValueError(f"discount_per_s: must be in (0, 1) (got {discount_per_s!r})")
            discount_per_s = float(discount_per_s)  # NumPy floats too, in both builds
        self.discount_per_s = discount_per_s
        self.discounted_cost = pair.discounted if pair else None
        self.mask = MASKS[self.config.env.action_mask]
        self._state = GlobalState(self.config)
        # one space object per env, returned by every call (the PettingZoo idiom)
        self._obs_space = spaces.Dict(
            {
                "observation": self.observe.space,
                "action_mask": spaces.Box(0, 1, (N_ACTIONS,), dtype=np.int8),
            }
        )
        self._action_space = spaces.Discrete(N_ACTIONS)
        if self.has_dispatcher:
            self.observe_dispatcher = DispatcherObservation(self.config)
            self._dispatcher_obs_space = spaces.Dict(
                {
                    "observation": self.observe_dispatcher.space,
                    "action_mask": spaces.Box(0, 1, (n,), dtype=np.int8),
                }
            )
            self._dispatcher_action_space = spaces.Discrete(n)
            # while someone registers every car may take them (each serves every floor);
            # otherwise, as for a busy car, only the first action, which is ignored
            self._assigning_mask = np.ones(n, dtype=np.int8)
            self._idle_mask = np.eye(1, n, dtype=np.int8)[0]
        self._rng = np.random.default_rng()
        self.sim: Simulator | None = None
        self.building: BuildingView | None = None
        self.episode: Episode | None = None
        self._masks: list[Mask] = []  # the cars' masks the latest observations showed

    # --- spaces -------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._dispatcher_obs_space if agent == DISPATCHER else self._obs_space

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._dispatcher_action_space if agent == DISPATCHER else self._action_space

    @property
    def state_space(self) -> spaces.Box:
        return self._state.space

    def state(self) -> np.ndarray:
        return self._state(self._require_sim())

    # --- the episode ----------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        """Start a day. ``seed`` draws the stream. ``options`` (other keys are ignored):

        - ``passengers``: replay this stream instead (a :class:`~egcs.traffic.Passengers`,
          a CSV path or ``(time_s, start, destination, weight_kg)`` rows);
        - ``start_s``, ``end_s``: run the window ``[start_s, end_s)`` of the day (either
          alone is allowed): the same day, cut to the window, the clock starting at
          ``start_s``; the episode ends by truncation at ``end_s``.
        """
        self._start(seed, options)
        infos = {
            agent: {"time_s": self.sim.time, "deciding": self.sim.cars[i].deciding}
            for i, agent in enumerate(self.cars)
        }
        if self.has_dispatcher:
            infos[DISPATCHER] = {"time_s": self.sim.time, **self._dispatcher_state()}
        return self._observations(), infos

    def _start(self, seed: int | None, options: dict[str, Any] | None) -> None:
        """Draw or load the day, cut it to the window and run to the first instant."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = options or {}  # other keys are ignored, as PettingZoo's API test expects
        start_s, end_s = self._window(options)
        if options.get("passengers") is not None:
            stream = as_passengers(options["passengers"], self.config)
        else:
            stream = generate(self.config, self._rng)
        windowed = options.get("start_s") is not None or options.get("end_s") is not None
        stream = stream.window(start_s, end_s)  # nobody arrives outside the episode
        self.sim = sim = Simulator(
            self.config, stream, start_s=start_s, stop_when_done=not windowed, trace=self.trace
        )
        self.building = BuildingView(sim)
        self.episode = Episode(
            sim, self.cars, self.mask, self.cost, end_s, windowed, self.max_cycles,
            self.discount_per_s,
        )  # fmt: skip
        self.agents = list(self.possible_agents)
        sim.advance(end_s)  # arrivals at the first instant

    @property
    def end_s(self) -> float:
        """The current episode's truncation instant (seconds)."""
        return self.config.env.end_s if self.episode is None else self.episode.end_s

    def _window(self, options: Mapping[str, Any]) -> tuple[float, float]:
        """The episode's ``[start_s, end_s)`` from the reset options and the config."""
        start, end = options.get("start_s"), options.get("end_s")
        if start is None:
            start = self.config.traffic.start_s
        else:
            start = non_negative("options.start_s", start)
        end = self.config.env.end_s if end is None else non_negative("options.end_s", end)
        if end <= start:
            raise fail("options.end_s", f"must be a finite time after start_s = {start:g}", end)
        return start, end

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        sim = self._require_sim()
        if not self.agents:
            raise ValueError("step: the episode has ended; call reset() first (got a step)")
        episode = self.episode
        chosen, dispatcher = episode.validate(actions)
        decided, illegal = episode.act(chosen, self._masks)
        dispatched = episode.assign(dispatcher)
        reward, dt, terminated, truncated = episode.advance()
        agents = self.agents
        obs = self._observations()
        rewards = dict.fromkeys(agents, reward)
        terminations = dict.fromkeys(agents, terminated)
        truncations = dict.fromkeys(agents, truncated)
        infos = self._infos(dt, decided, illegal, dispatched)
        if self.discount_per_s is not None:
            discounted = -episode.reward_scale * self.discounted_cost(sim)
            for info in infos.values():
                info["discounted_reward"] = discounted
        if terminated or truncated:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def dispatch(
        self, act: Act, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        """Play one episode for a dispatcher that reads :attr:`building` and returns the
        DESIGN.md §6 metrics: the same episode, records and metrics as ``reset`` and
        ``step`` give for the same actions, without building observations or infos.
        ``act`` is asked as a policy is (:meth:`egcs.episode.Episode.play`), and its
        actions are validated as ``step`` validates them."""
        self._start(seed, options)
        self.episode.play(act)
        self.agents = []
        return self.metrics()

    def _dispatcher_state(self) -> dict[str, Any]:
        """The dispatcher's state infos: whether it decides now, and the floors of the
        passenger it assigns (0 when nobody registers)."""
        sim = self.sim
        pid = sim.registering
        return {
            "deciding": pid is not None,
            "origin": 0 if pid is None else sim.origin[pid],
            "destination": 0 if pid is None else sim.destination[pid],
        }

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        sim = self.sim
        vectors = self.observe(sim)
        car_mask = self.mask
        self._masks = [car_mask(sim, i) for i in range(len(vectors))]  # step checks these
        masks = np.array(self._masks, dtype=np.int8)
        obs = {
            agent: {"observation": vectors[i], "action_mask": masks[i].copy()}
            for i, agent in enumerate(self.cars)
        }
        if self.has_dispatcher:
            anyone = self.episode.registering()
            dispatcher_mask = self._assigning_mask if anyone else self._idle_mask
            obs[DISPATCHER] = {
                "observation": self.observe_dispatcher(sim),
                "action_mask": dispatcher_mask.copy(),
            }
        return obs

    def _infos(
        self, dt: float, decided: list[bool], illegal: list[bool], dispatched: tuple[bool, bool]
    ) -> dict:
        sim = self.sim
        infos = {
            agent: {
                "dt": dt,
                "time_s": sim.time,
                "decision": decided[i],
                "deciding": sim.cars[i].deciding,
                "illegal_action": illegal[i],
            }
            for i, agent in enumerate(self.cars)
        }
        if self.has_dispatcher:
            assigned, illegal_car = dispatched
            infos[DISPATCHER] = {
                "dt": dt,
                "time_s": sim.time,
                "decision": assigned,
                "illegal_action": illegal_car,
                **self._dispatcher_state(),
            }
        return infos

    def _require_sim(self) -> Simulator:
        if self.sim is None:
            raise ValueError("env: call reset() before step(), state() or render() (got none)")
        return self.sim

    # --- results and pictures ---------------------------------------------------------

    def metrics(self) -> dict[str, Any]:
        """The DESIGN.md §6 summary of the current (or last) episode."""
        return summary(self._require_sim(), self.episode.episode_return)

    @property
    def passengers(self) -> Passengers:
        """The stream of the current episode."""
        return self._require_sim().passengers

    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None:
            return None
        from egcs import render  # lazy: drawing is never on the stepping path

        sim = self._require_sim()
        if self.render_mode == "ansi":
            return render.ansi(sim)
        return render.rgb_array(sim)

    def close(self) -> None:
        pass


def parallel_env(
    config: str | Path | Config | Mapping[str, Any] = "paper",
    render_mode: str | None = None,
    max_cycles: int | None = None,
    **kwargs: Any,
) -> ElevatorEnv:
    """The parallel environment (``possible_agents``: ``car_0 … car_{n-1}``)."""
    return ElevatorEnv(config, render_mode=render_mode, max_cycles=max_cycles, **kwargs)


def env(config: str | Path | Config | Mapping[str, Any] = "paper", **kwargs: Any):
    """The AEC view: PettingZoo's ``parallel_to_aec`` of :func:`parallel_env`."""
    return parallel_to_aec(parallel_env(config, **kwargs))
