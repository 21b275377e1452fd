"""Shared-weight and independent DQN for elevator groups, CleanRL style.

Read top to bottom (the hyperparameters, ``DQNConfig``, are ``baselines.dqn.config``):
the vectorised buildings (SuperSuit), the networks, then one loop that acts (masked
ε-greedy, batched), folds steps into semi-Markov transitions per car, learns (double DQN
over legal actions, Huber loss, Polyak target), evaluates on held-out days, logs and
checkpoints.

``shared`` (Crites & Barto's RLp): one Q-network for every car, experience pooled.
``independent`` (their RLd): one network and one replay buffer per car.
With ``cars`` set (destination control, ``env.assigner: agent``) the network learns the
``dispatcher`` alone while that heuristic plays the cars (``egcs.wrappers.DispatcherOnly``):
each of its steps is one registration.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import functools
import time
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import supersuit as ss
import torch

from baselines.dqn.checkpoint import (
    FORMAT,
    LOG,
    MODEL,
    STATE,
    STATE_FORMAT,
    save_atomic,
    versions,
)
from baselines.dqn.config import DQNConfig
from baselines.dqn.learner import Learner, LearnerProcess, StepSettings
from baselines.dqn.lookahead import LookaheadGuide
from baselines.dqn.network import QNetwork, masked_argmax, q_network
from baselines.dqn.parking import QuietParking
from baselines.dqn.policy import DQNPolicy
from baselines.dqn.replay import ReplayBuffer
from baselines.dqn.smdp import TransitionBuilder
from baselines.fit import check_agents
from baselines.policy import (
    REFERENCE_POLICIES,
    TRAIN_SEED_BASE,
    EtdDispatcher,
    Policy,
    checkpoint_path,
    make_policy,
    needs_observations,
    play_days,
    with_passengers,
)
from egcs.config import Config, fail, show_value
from egcs.env import ElevatorEnv
from egcs.rewards import REWARDS, Cost, tail_weighted, with_riding
from egcs.traffic import generate
from egcs.wrappers import DispatcherOnly

#: The parts of a vector step, as ``log.csv`` times them (``Run.vector_step``): drawing
#: the batch (and handing it to the learner's process), acting, stepping the buildings
#: (and storing transitions), and the gradient step (with the learner's process, waiting
#: for it to finish).
PARTS = ("sample", "act", "step", "learn")

#: Drawn beside the learner in ``learning_curve.png``, played on the same held-out days.
CURVE = "learning_curve.png"


class WindowedEnv(ElevatorEnv):
    """The building, but every episode is a window of ``window_s`` seconds of a day, run
    with the env's own window option: the day is drawn as usual, the window starts where a
    passenger picked at random arrives (so busy hours come up more often) minus up to a
    window, the cars start empty at their start floors, and the episode ends by
    truncation at the window's end."""

    def __init__(
        self, config: Config, window_s: float, discount_per_s: float, reward: Cost
    ) -> None:
        super().__init__(config, reward=reward, discount_per_s=discount_per_s)
        self.window_s = window_s

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        day = generate(self.config, self._rng)
        start = self.config.traffic.start_s
        if len(day):
            pick = day.time_s[self._rng.integers(len(day))]
            start = max(start, pick - self._rng.uniform(0, self.window_s))
        window = {"passengers": day, "start_s": start, "end_s": start + self.window_s}
        return super().reset(options=window)


def training_config(config: Config, hp: DQNConfig) -> Config:
    """The building as the learner plays it: its observation encoding, the env's
    constrained mask (if ``hp.constrained``) and the one reward scale."""
    mask = "constrained" if hp.constrained else "legal"
    overrides = {"env.observation": hp.observation, "env.action_mask": mask}
    return config.replace({**overrides, "env.reward_scale": hp.reward_scale})


def training_reward(config: Config, hp: DQNConfig) -> Cost:
    """The cost the learner's reward counts: the building's ``env.reward``, or with
    ``hp.tail_s`` its waiting tail-weighted, and with ``hp.ride_weight`` riding too."""
    if not (hp.tail_s or hp.ride_weight):
        return REWARDS[config.env.reward]
    if config.env.reward != "waiting":
        field = "--hp tail_s" if hp.tail_s else "--hp ride_weight"
        raise fail(field, "needs --set env.reward=waiting", config.env.reward)
    cost = tail_weighted(hp.tail_s) if hp.tail_s else REWARDS["waiting"]
    return with_riding(cost, hp.ride_weight) if hp.ride_weight else cost


def make_vec_env(config: Config, hp: DQNConfig):
    """``num_envs`` copies of the building, every car a sub-env (SuperSuit); with
    ``hp.cars``, the dispatcher the only sub-env of each."""
    reward = training_reward(config, hp)
    if hp.window_s > 0:
        env: Any = WindowedEnv(config, hp.window_s, hp.gamma, reward)
    else:
        env = ElevatorEnv(config, reward=reward, discount_per_s=hp.gamma)
    if hp.cars:
        env = DispatcherOnly(env, make_policy(hp.cars, env, hp.seed))
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(vec, hp.num_envs, num_cpus=0, base_class="gymnasium")


def ramp(start: float, end: float, step: int, steps: int) -> float:
    """Linear from ``start`` to ``end`` over ``steps`` building steps, ``end`` after them
    (the schedules of ε, prioritized replay's β and the decays)."""
    return start + (end - start) * min(1.0, step / max(1, steps))


def decayed(value: float, step: int, decay_steps: int) -> float:
    """``value`` falling linearly to 0 over ``decay_steps`` building steps, 0 after them
    (``decay_steps`` 0: it stays)."""
    return ramp(value, 0.0, step, decay_steps) if decay_steps else value


def epsilon(hp: DQNConfig, step: int) -> float:
    """Linear from ``epsilon_start`` to ``epsilon_end`` over ``epsilon_decay_steps``."""
    return ramp(hp.epsilon_start, hp.epsilon_end, step, hp.epsilon_decay_steps)


class Run:
    """Everything a training run owns; pickled whole into ``state.pt`` for ``--resume``."""

    def __init__(self, config: Config, hp: DQNConfig) -> None:
        if not any(len(generate(config, np.random.default_rng(s))) for s in hp.eval_seeds):
            raise fail("--hp eval_seeds", "no held-out day has passengers", list(hp.eval_seeds))
        self.given_config = config  # as the user gave it: the heuristics' references
        self.config, self.hp = training_config(config, hp), hp
        config = self.config
        torch.manual_seed(hp.seed)
        self.rng = np.random.default_rng(hp.seed)
        self.vec = make_vec_env(config, hp)
        self.buildings = [v.par_env for v in self.vec.vec_envs]  # the envs inside SuperSuit
        self.learned = self.buildings[0].possible_agents  # of each building
        self.n_learned = len(self.learned)
        self.obs, self.infos = self.vec.reset(seed=TRAIN_SEED_BASE + 1000 * hp.seed)
        space = self.vec.observation_space["observation"]
        n_actions = self.vec.action_space.n
        self.deciding = np.array([info["deciding"] for info in self.infos], dtype=bool)
        n_nets = 1 if hp.algo == "shared" else self.n_learned
        layout = self.buildings[0].observe.layout
        fields = dataclasses.asdict(hp)
        networks = [q_network(space, n_actions, fields, layout) for _ in range(n_nets)]
        self.learner = Learner(networks, hp.max_grad_norm, hp.tau, hp.margin)
        self.remote: LearnerProcess | None = None  # the learner's process, while training
        self.guides = [self.make_guide(env.unwrapped) for env in self.buildings if hp.guide]
        self.parking = QuietParking.of(fields, layout, config.building.floors)
        self.mask = self.masks(self.obs["observation"], self.obs["action_mask"])
        self.buffers = [
            ReplayBuffer(hp.buffer_size, space.shape[0], n_actions, hp.priority_alpha)
            for _ in networks
        ]
        self.builder = TransitionBuilder(self.vec.num_envs, hp.gamma, hp.n_step)
        self.returns = np.zeros(hp.num_envs)  # running team return per building copy
        self.step = 0  # building steps so far
        self.episodes = 0
        self.last = {"loss": float("nan"), "q": float("nan"), "return": float("nan")}
        self.last_eval: float = float("nan")
        self.last_worst: float = float("nan")  # mean longest wait on the held-out days, s
        self.last_delivered: float = float("nan")
        self.best_score = float("inf")
        self.log: list[dict[str, Any]] = []
        self.wall_s = 0.0  # wall seconds of the run so far
        self.eval_wall_s = 0.0  # of which spent in held-out evaluations
        self.spent = dict.fromkeys(PARTS, 0.0)  # wall seconds in each part of a vector step
        self.reference: dict[str, float] = {}  # heuristics on the held-out days

    def __getstate__(self) -> dict[str, Any]:
        """What ``state.pt`` pickles: everything but the learner's process (``checkpoint``
        syncs the learner first)."""
        return {**self.__dict__, "remote": None}

    @property
    def networks(self) -> list[QNetwork]:
        """The networks the cars act with, as of the learner's last finished step: its own
        (only ``finish`` changes them), or the learner process's copies of them."""
        return self.learner.q if self.remote is None else self.remote.actors

    def net_of(self, sub_env: int) -> int:
        """Which network a sub-env (learned agent ``sub_env % n`` of a building copy) uses."""
        return 0 if len(self.buffers) == 1 else sub_env % self.n_learned

    def make_guide(self, env: ElevatorEnv) -> Policy:
        """The guide of one building copy: ``etd`` for a learned dispatcher, else
        ``hp.guide``, looking ahead with ``hp.lookahead_s``."""
        hp = self.hp
        if hp.cars:
            return EtdDispatcher(env)
        if hp.lookahead_s:
            return LookaheadGuide(env, hp.guide, hp.lookahead_s, hp.foresight, hp.seed)
        if hp.guide.startswith("dqn:"):  # it must fit the learner's env and encoding
            path = checkpoint_path(hp.guide, "--hp guide")
            return DQNPolicy.load(path, env, f"--hp guide {hp.guide}")
        return make_policy(hp.guide, env, hp.seed)

    # --- acting --------------------------------------------------------------------

    def masks(self, obs: np.ndarray, env_masks: np.ndarray) -> np.ndarray:
        """The env's masks (bool), narrowed by the parking rule if it is on."""
        if self.parking is None:
            return env_masks.astype(bool)
        return self.parking(obs, env_masks)

    def guide_view(self, b: int) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, bool]]]:
        """What building copy ``b``'s guide is shown, as observations and infos: one that
        ``needs_observations`` (a learned one, ``dqn:NAME``) every car's observation, env
        mask and ``deciding``, as the env gives them; a looking-ahead one the learner's
        masks of its deciding cars, to choose within; a heuristic nothing (it acts on the
        building, and a choice it makes outside the learner's masks is replaced by a
        uniform legal one)."""
        cars = list(enumerate(self.learned, start=b * self.n_learned))
        if needs_observations(self.guides[b]):
            x, masks = self.obs["observation"], self.obs["action_mask"]
            views = {agent: {"observation": x[j], "action_mask": masks[j]} for j, agent in cars}
            return views, {agent: {"deciding": bool(self.deciding[j])} for j, agent in cars}
        if self.hp.lookahead_s:
            deciding = [(j, agent) for j, agent in cars if self.deciding[j]]
            return {agent: {"action_mask": self.mask[j]} for j, agent in deciding}, {}
        return {}, {}

    def act(self, eps: float) -> np.ndarray:
        """Masked ε-greedy for the deciding agents, batched per network; action 0 (a car's
        IDLE) for the rest."""
        x, deciding, masks = self.obs["observation"], self.deciding, self.mask
        actions = np.zeros(len(x), dtype=np.int64)
        guided: dict[int, dict[str, int]] = {}  # building copy -> its guide's actions
        for k, q in enumerate(self.networks):
            rows = [j for j in np.flatnonzero(deciding) if self.net_of(j) == k]
            if not rows:
                continue
            with torch.no_grad():
                values = q(torch.as_tensor(x[rows]))
                greedy = masked_argmax(values, torch.as_tensor(masks[rows])).numpy()
            explore = self.rng.random(len(rows)) < eps
            for j, g, e in zip(rows, greedy, explore, strict=True):
                by_guide = False
                if not e:
                    actions[j] = g
                elif self.guides and self.rng.random() < self.hp.guide_share:
                    b, agent = divmod(j, self.n_learned)
                    if b not in guided:
                        guided[b] = self.guides[b].act(*self.guide_view(b))
                    actions[j] = guided[b][self.learned[agent]]
                    by_guide = bool(masks[j][actions[j]])
                    if not by_guide:  # the guide broke a constraint
                        actions[j] = self.rng.choice(np.flatnonzero(masks[j]))
                else:
                    actions[j] = self.rng.choice(np.flatnonzero(masks[j]))
                self.builder.start(j, x[j], masks[j], actions[j], by_guide)
        return actions

    # --- one vector step -----------------------------------------------------------

    def vector_step(self, eps: float) -> None:
        """Step every building copy once, with a gradient step every ``train_every``
        vector steps, and add each part's wall time to ``spent``. With ``hp.overlap`` the
        gradient step's batch is drawn first and learned from (by the learner's process)
        while the cars act and the buildings step; without, it is drawn after the step,
        from its transitions too (the order the shipped models were trained in)."""
        learning = (self.step // self.hp.num_envs + 1) % self.hp.train_every == 0
        t0 = time.perf_counter()
        if learning and self.hp.overlap:
            self.start_learning()
        t1 = time.perf_counter()
        actions = self.act(eps)
        t2 = time.perf_counter()
        self.env_step(actions)
        t3 = time.perf_counter()
        if learning and not self.hp.overlap:
            self.start_learning()
        t4 = time.perf_counter()
        self.finish_learning()
        t5 = time.perf_counter()
        self.spent["sample"] += (t1 - t0) + (t4 - t3)
        self.spent["act"] += t2 - t1
        self.spent["step"] += t3 - t2
        self.spent["learn"] += t5 - t4

    def env_step(self, actions: np.ndarray) -> None:
        """Step every building and store the transitions the step closed."""
        obs, rewards, terms, truncs, infos = self.vec.step(actions)
        terms, truncs = terms.astype(bool), truncs.astype(bool)
        final = {}
        for j in np.flatnonzero(terms | truncs):
            last = infos[j]["terminal_observation"]
            x = last["observation"]
            final[j] = (x, self.masks(x[None], last["action_mask"][None])[0])
        self.deciding = np.array([info["deciding"] for info in infos], dtype=bool)
        self.mask = self.masks(obs["observation"], obs["action_mask"])
        closed = self.builder.step(
            np.array([info["discounted_reward"] for info in infos]),
            np.array([info["dt"] for info in infos]),
            terms,
            truncs,
            self.deciding,
            obs["observation"],
            self.mask,
            final,
        )
        for t in closed:
            self.buffers[self.net_of(t.index)].add(t)
        per_building = rewards.reshape(self.hp.num_envs, self.n_learned)[:, 0]
        self.returns += per_building
        ended = (terms | truncs).reshape(self.hp.num_envs, self.n_learned).all(axis=1)
        for b in np.flatnonzero(ended):
            self.last["return"] = float(self.returns[b])
            self.returns[b] = 0.0
            self.episodes += 1
            if self.guides:
                self.guides[b].reset()
        self.obs, self.infos = obs, infos
        self.step += self.hp.num_envs

    # --- learning ------------------------------------------------------------------

    def start_learning(self) -> None:
        """Start a gradient step for every network whose buffer holds ``learning_starts``
        transitions, on a batch of those stored so far (done by ``finish_learning``, or
        meanwhile by the learner's process)."""
        hp = self.hp
        margin_weight = decayed(
            hp.margin_weight if hp.margin else 0.0, self.step, hp.margin_decay_steps
        )
        learning_rate = decayed(hp.learning_rate, self.step, hp.lr_decay_steps)
        beta = ramp(hp.priority_beta, 1.0, self.step, hp.priority_beta_steps)
        batches = {}
        for k, buf in enumerate(self.buffers):
            if buf.size >= hp.learning_starts:
                sample = buf.sample(hp.batch_size, self.rng, beta)
                batches[k] = {key: torch.as_tensor(v) for key, v in sample.items()}
        (self.remote or self.learner).start(batches, StepSettings(margin_weight, learning_rate))

    def finish_learning(self) -> None:
        """Collect the started gradient step, and give prioritized buffers its errors."""
        result = (self.remote or self.learner).finish()
        if result is not None:
            self.last["loss"], self.last["q"], td_errors = result
            if self.hp.priority_alpha:
                for k, td_error in td_errors.items():
                    self.buffers[k].prioritize(td_error)

    @contextlib.contextmanager
    def learner_process(self) -> Iterator[None]:
        """Inside, with ``hp.overlap``, the gradient steps run in a process of their own."""
        if not self.hp.overlap:
            yield
            return
        rows = self.buffers[0].rows(np.zeros(self.hp.batch_size, dtype=np.int64))
        like = {key: torch.as_tensor(v) for key, v in rows.items()}
        self.remote = LearnerProcess(self.learner, like, self.hp.torch_threads)
        try:
            yield
        finally:
            self.remote.close()
            self.remote = None

    # --- evaluation, logs, checkpoints ----------------------------------------------

    def held_out(self, make: Any, config: Config) -> list[dict[str, Any]]:
        """The metrics of ``make(env)``'s policy on each held-out day of ``config`` that
        has passengers (``__init__`` refuses a run with none); with the learner's process,
        it plays the second half of the days meanwhile."""
        seeds = list(self.hp.eval_seeds)
        if self.remote is None or len(seeds) < 2:
            days = play_days(config, make, seeds)
        else:
            half = len(seeds) // 2
            self.remote.start_playing(config, make, seeds[half:])
            days = play_days(config, make, seeds[:half]) + self.remote.finish_playing()
        return with_passengers(days)

    def evaluate(self) -> float:
        """The greedy policy's score on the held-out days that have passengers: its
        ``eval_metric``, plus ``eval_worst_weight`` × its mean longest wait; a policy that
        leaves anyone undelivered scores infinity."""
        metric = self.hp.eval_metric
        if not self.reference:  # on the config as given, as egcs evaluate plays them
            for name in REFERENCE_POLICIES:
                make = functools.partial(make_policy, name, seed=self.hp.seed)
                days = self.held_out(make, self.given_config)
                self.reference[name] = float(np.mean([m[metric] for m in days]))
        greedy = functools.partial(
            greedy_policy,
            networks=self.networks,
            parking=self.parking,
            cars=self.hp.cars,
            seed=self.hp.seed,
        )
        days = self.held_out(greedy, self.config)
        self.last_eval = float(np.mean([m[metric] for m in days]))
        self.last_worst = float(np.mean([m["max_wait_s"] for m in days]))
        self.last_delivered = float(np.mean([m["delivered"] / m["passengers"] for m in days]))
        if self.last_delivered < 1.0:
            return float("inf")
        return self.last_eval + self.hp.eval_worst_weight * self.last_worst

    def model_payload(self) -> dict[str, Any]:
        hp = dataclasses.asdict(self.hp)
        hp["hidden"] = list(self.hp.hidden)
        hp["eval_seeds"] = list(self.hp.eval_seeds)
        return {
            "format": FORMAT,
            "algo": self.hp.algo,
            "cars": self.hp.cars,
            "config": self.config.to_dict(),
            "hyperparameters": hp,
            "observation": self.hp.observation,
            "layout": list(ElevatorEnv(self.config).observe.layout),
            "step": self.step,
            "versions": versions(),
            "networks": [q.state_dict() for q in self.networks],
        }

    def checkpoint(self, out: Path, score: float) -> None:
        """``model.pt`` keeps the best networks so far by held-out ``score`` (lower is
        better); ``state.pt`` always the latest state, for ``--resume``."""
        if score <= self.best_score or not (out / MODEL).exists():
            self.best_score = score
            save_atomic(self.model_payload(), out / MODEL)
        if self.remote is not None:
            self.remote.sync()
        state = {
            "format": STATE_FORMAT,
            "run": self,
            "torch_rng": torch.get_rng_state(),
        }
        save_atomic(state, out / STATE)
        tmp = out / (LOG + ".tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(self.log[0]) if self.log else ["step"])
            writer.writeheader()
            writer.writerows(self.log)
        tmp.replace(out / LOG)
        if self.log:
            from baselines.plots import learning_curve  # lazy: matplotlib

            title = (
                f"{self.config.name}: {self.hp.algo} DQN, held-out days {list(self.hp.eval_seeds)}"
            )
            learning_curve(self.log, self.hp.eval_metric, self.reference, title, out / CURVE)


def greedy_policy(
    env: Any, networks: list[QNetwork], parking: QuietParking | None, cars: str, seed: int
) -> DQNPolicy:
    """``networks``, greedy, on ``env``, beside the heuristic ``cars`` (seeded with
    ``seed``) playing the cars if named."""
    return DQNPolicy(env, networks, parking, make_policy(cars, env, seed) if cars else None)


def load_run(out: Path) -> Run:
    """The run saved in ``out/state.pt``, ready to continue."""
    path = out / STATE
    if not path.is_file():
        raise fail("--resume", "no state.pt to resume from in the run folder", str(out))
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
        run = state["run"]
    except Exception:  # noqa: BLE001 - a damaged pickle fails in many ways
        raise fail("--resume", "state.pt is corrupt or truncated", str(path)) from None
    if state.get("format") != STATE_FORMAT or not isinstance(run, Run):
        raise fail("--resume", f"not an {STATE_FORMAT} training state", str(path))
    torch.set_rng_state(state["torch_rng"])
    return run


def train(
    config: Config,
    hp: DQNConfig,
    out: Path,
    resume: bool = False,
    progress: bool = True,
    given: Collection[str] = (),
) -> Run:
    """Train until ``hp.steps`` building steps; checkpoint every ``hp.eval_every``.
    ``given``: the hyperparameters the user set; with ``resume`` the run keeps its own,
    so each of those (``steps`` aside) must equal the run's."""
    hp.check()
    where = "learning the dispatcher (--hp cars)" if hp.cars else "egcs train"
    check_agents(config, where, dispatcher=bool(hp.cars))
    try:
        import matplotlib  # noqa: F401 - the learning curve needs it at every checkpoint
    except ModuleNotFoundError:
        raise fail("egcs train", "needs matplotlib: pip install 'egcs[learn]'", "none") from None
    run = load_run(out) if resume else Run(config, hp)  # a guide that does not fit: no folder
    out.mkdir(parents=True, exist_ok=True)
    if resume:
        for key in set(given) - {"steps"}:
            if getattr(hp, key) != getattr(run.hp, key):
                own = show_value(getattr(run.hp, key))
                kept = f"--resume continues the run with its own {key}, {own}"
                raise fail(f"--hp {key}", kept, getattr(hp, key))
        run.hp = dataclasses.replace(run.hp, steps=hp.steps)  # allow extending a run
    hp = run.hp
    torch.set_num_threads(hp.torch_threads)
    with contextlib.ExitStack() as stack:  # closes all on an error too: it prints below the bar
        writer = tensorboard_writer(out) if hp.tensorboard else None
        if writer is not None:
            stack.callback(writer.close)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = stack.enter_context(
                tqdm(total=hp.steps, initial=run.step, unit="step", desc=f"dqn {hp.algo}")
            )
        stack.enter_context(run.learner_process())
        next_eval = (run.step // hp.eval_every + 1) * hp.eval_every
        started = time.perf_counter() - run.wall_s
        while run.step < hp.steps:
            eps = epsilon(hp, run.step)
            run.vector_step(eps)
            if run.step >= next_eval or run.step >= hp.steps:
                next_eval += hp.eval_every
                eval_started = time.perf_counter()
                score = run.evaluate()
                run.eval_wall_s += time.perf_counter() - eval_started
                run.wall_s = time.perf_counter() - started
                run.log.append(
                    {
                        "step": run.step,
                        "episodes": run.episodes,
                        "epsilon": round(eps, 4),
                        "loss": run.last["loss"],
                        "mean_q": run.last["q"],
                        "last_return": run.last["return"],
                        f"eval_{hp.eval_metric}": run.last_eval,
                        "eval_max_wait_s": run.last_worst,
                        "eval_delivered": run.last_delivered,
                        "best": score <= run.best_score,
                        "transitions": sum(b.size for b in run.buffers),
                        "wall_s": round(run.wall_s, 1),
                        "eval_wall_s": round(run.eval_wall_s, 1),
                        **{f"{part}_s": round(secs, 2) for part, secs in run.spent.items()},
                    }
                )
                run.checkpoint(out, score)
                if writer is not None:
                    for key, value in run.log[-1].items():
                        if key != "step":
                            writer.add_scalar(key, float(value), run.step)
                    writer.flush()
            if bar is not None:
                bar.update(hp.num_envs)
                if run.step // hp.num_envs % 50 == 0:
                    bar.set_postfix(
                        eps=f"{eps:.2f}",
                        loss=f"{run.last['loss']:.3g}",
                        ret=f"{run.last['return']:.4g}",
                        eval=f"{run.last_eval:.1f}",
                    )
    return run


def tensorboard_writer(out: Path):
    """A TensorBoard writer in ``out/tensorboard``, or a one-line error if not installed."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise fail(
            "--hp tensorboard", "needs the tensorboard package (pip install tensorboard)", True
        ) from None
    return SummaryWriter(str(out / "tensorboard"))
