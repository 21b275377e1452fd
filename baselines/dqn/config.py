"""The DQN's hyperparameters: :class:`DQNConfig`, its checks, and how a checkpoint's
recorded ones read (``recorded_hyperparameters``).

A module of its own so that what only reads checkpoints (``egcs models``, ``dqn:NAME``,
``egcs ensemble``) does not import the trainer and SuperSuit.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass
from typing import Any

from baselines.policy import FACTORIES, HELD_OUT_SEEDS, REFERENCE_POLICIES
from egcs.config import fail
from egcs.metrics import METRIC_KEYS
from egcs.observations import OBSERVATIONS

INF = float("inf")
#: The numeric hyperparameters' ranges: (low, high, (low included, high included)).
RANGES = {
    "num_envs": (1, INF, (True, False)),
    "window_s": (0.0, INF, (True, False)),
    "gamma": (0.0, 1.0, (False, False)),
    "learning_rate": (0.0, INF, (False, False)),
    "buffer_size": (1, INF, (True, False)),
    "batch_size": (1, INF, (True, False)),
    "priority_alpha": (0.0, 1.0, (True, True)),
    "priority_beta": (0.0, 1.0, (True, True)),
    "priority_beta_steps": (1, INF, (True, False)),
    "learning_starts": (0, INF, (True, False)),
    "train_every": (1, INF, (True, False)),
    "tau": (0.0, 1.0, (False, True)),
    "n_step": (1, INF, (True, False)),
    "epsilon_start": (0.0, 1.0, (True, True)),
    "epsilon_end": (0.0, 1.0, (True, True)),
    "epsilon_decay_steps": (0, INF, (True, False)),
    "reward_scale": (0.0, INF, (False, False)),
    "tail_s": (0.0, INF, (True, False)),
    "ride_weight": (0.0, 1.0, (True, True)),
    "max_grad_norm": (0.0, INF, (False, False)),
    "guide_share": (0.0, 1.0, (True, True)),
    "lookahead_s": (0.0, INF, (True, False)),
    "margin": (0.0, INF, (True, False)),
    "margin_weight": (0.0, INF, (True, False)),
    "margin_decay_steps": (0, INF, (True, False)),
    "lr_decay_steps": (0, INF, (True, False)),
    "other_cars_embed": (0, INF, (True, False)),
    "eval_every": (1, INF, (True, False)),
    "eval_worst_weight": (0.0, INF, (True, False)),
    "torch_threads": (1, INF, (True, False)),
}


@dataclass
class DQNConfig:
    """Hyperparameters. The defaults are the ones that learned (see README; the shipped
    models were trained in one process, ``overlap`` False). Steps count the learned
    agents' env steps: building steps, or with ``cars`` dispatcher steps (one per
    registration)."""

    algo: str = "shared"
    """``shared`` (one network for all cars) or ``independent`` (one per car)."""
    cars: str = ""
    """A heuristic (``naive``, ``collective``, ``eta``) that plays the cars while the
    network learns the ``dispatcher`` alone (destination control with ``env.assigner:
    agent``); "" learns the cars."""
    steps: int = 400_000
    """Building steps to train for, summed over the vectorised copies."""
    num_envs: int = 8
    """Copies of the building stepped together (SuperSuit ``concat_vec_envs_v1``)."""
    seed: int = 0
    """Seeds the networks, exploration, replay sampling and the training days."""
    observation: str = "group"
    """Observation encoding trained on (``group``: all the heuristics read; ``group_lean``:
    the earlier models' encoding; ``group_eta``: that with every car's estimated arrival
    at each lit call; see ``egcs.observations``)."""
    window_s: float = 3600.0
    """Train on windows of the day this long (0: whole days); see ``WindowedEnv``."""
    gamma: float = 0.99
    """Discount per simulated second: a transition spanning dt seconds is discounted γ^dt."""
    learning_rate: float = 1e-4
    """Adam step size."""
    lr_decay_steps: int = 0
    """Building steps over which Adam's step size falls linearly from ``learning_rate``
    to 0, where it then stays (0: it stays at ``learning_rate``)."""
    buffer_size: int = 100_000
    """Replay capacity in transitions (per network)."""
    priority_alpha: float = 0.0
    """Prioritized replay's exponent (Schaul et al. 2016): transitions are drawn with
    chance proportional to ``|TD error| ** priority_alpha`` (0: uniformly)."""
    priority_beta: float = 0.4
    """Importance-weight exponent of prioritized replay at the first step, rising
    linearly to 1 over ``priority_beta_steps``."""
    priority_beta_steps: int = 400_000
    """Building steps over which ``priority_beta`` rises to 1 (a count of its own, like
    ``epsilon_decay_steps``, so that ``--resume`` with more ``--steps`` keeps it)."""
    batch_size: int = 256
    """Transitions per gradient step."""
    learning_starts: int = 2_000
    """Transitions in a buffer before its network starts learning."""
    train_every: int = 1
    """Vector steps between gradient steps."""
    tau: float = 0.005
    """Polyak rate of the target network, per gradient step."""
    n_step: int = 1
    """Decisions of a car that one stored transition spans (n-step returns, bootstrapped
    from the n-th next decision; see ``baselines.dqn.smdp``)."""
    epsilon_start: float = 1.0
    """Initial chance that a deciding car explores (see ``guide``)."""
    epsilon_end: float = 0.05
    """Final chance that a deciding car explores."""
    epsilon_decay_steps: int = 120_000
    """Building steps over which ε falls linearly from start to end (a fixed count, so
    that extending a run with ``--resume`` does not change its past)."""
    reward_scale: float = 0.01
    """The one scale of the team reward the learner sees (person-seconds are large): the
    training env's ``env.reward_scale`` is set to it."""
    tail_s: float = 0.0
    """Weigh long waits more in the training reward (0: off; needs ``env.reward:
    waiting``): a passenger who has waited w seconds costs 1 + w / tail_s person-seconds
    per second (``egcs.rewards.tail_weighted``), so that the learner does not trade a few
    long waits for a lower mean. A looking-ahead guide weighs its choices by it too."""
    ride_weight: float = 0.0
    """Count riding in the training reward too (0: off; needs ``env.reward: waiting``):
    each second a rider spends in a car costs ``ride_weight`` person-seconds
    (``egcs.rewards.with_riding``; 1 without ``tail_s`` is the ``system`` cost), so that
    a learner of hall waiting also weighs the ride, which the mean total time counts."""
    max_grad_norm: float = 10.0
    """Gradient clipping norm."""
    hidden: tuple[int, ...] = (256, 256)
    """Widths of the hidden layers."""
    dueling: bool = True
    """Split the head into state value and action advantages."""
    other_cars_embed: int = 0
    """Encode each other car's block of a ``group`` observation with one shared layer of
    this many units and feed the MLP their sum (:class:`~baselines.dqn.network.QNetwork`),
    so the other cars are a set (0: the whole observation enters the MLP as it is)."""
    guide: str = "eta"
    """Dispatcher that exploration leans on ("" for none): an exploring car takes its
    action with chance ``guide_share``, else a uniform legal action (an exploring
    dispatcher follows ``etd``, whichever guide is named). A learned one (``dqn:NAME``
    or ``dqn:PATH``, trained on this observation encoding) decides from the cars'
    observations, so a run can start from an earlier run's policy.
    The greedy policy that is evaluated never consults it."""
    guide_share: float = 0.8
    """Share of exploring decisions that follow ``guide``."""
    lookahead_s: float = 0.0
    """Seconds the guide looks ahead (0: it does not): at each choice it plays every
    action the learner's mask allows, then itself, for this long on a copy of the
    building, and takes the cheapest (``baselines.dqn.lookahead``)."""
    foresight: bool = True
    """The looking-ahead guide's copies hold the day to come, so it knows who will come (an
    oracle, for training only); else only those who have arrived."""
    margin: float = 0.1
    """DQfD's large margin on the guide's decisions (0: off), in Q's units (scaled
    returns, so it weighs more at a smaller ``reward_scale``): Q of the guide's action is
    pushed above every other allowed action's by this much (``network.margin_loss``),
    so the greedy policy starts from the guide's and the TD loss improves on it."""
    margin_weight: float = 1.0
    """Weight of the margin loss beside the TD loss (with ``margin`` > 0)."""
    margin_decay_steps: int = 0
    """Building steps over which the margin loss's weight falls linearly to 0, leaving
    the TD loss alone to improve on the guide (0: the weight stays)."""
    constrained: bool = True
    """Train with the env's Crites & Barto mask (``env.action_mask: constrained``, see
    ``egcs.masks``), when acting and in the targets; the trained policy then plays on it."""
    idle_only_when_quiet: bool = True
    """On top of the env's mask, a learned empty car at rest parks only while no hall
    button is lit (``baselines.dqn.parking``; needs the ``group`` observation; with
    ``cars`` set no car is learned, and it does nothing)."""
    park_when_covered: bool = False
    """Loosens that rule: such a car may also park while every lit call is on another
    car's way (moving towards it and free to open for it) or being served there."""
    eval_every: int = 25_000
    """Building steps between evaluations and checkpoints."""
    eval_seeds: tuple[int, ...] = HELD_OUT_SEEDS
    """Held-out days for the periodic evaluation and for keeping the best networks
    (never trained on, and apart from the seeds 0..9 that final evaluations use)."""
    eval_metric: str = "mean_total_s"
    """The metric (lower is better, mean over ``eval_seeds``) that picks the networks kept
    in ``model.pt``; a policy that leaves anyone undelivered is never kept over one that
    does not."""
    eval_worst_weight: float = 0.0
    """Weight of the worst waits in that choice: a network's score is its ``eval_metric``
    plus this × the mean over the days of each day's longest wait (``max_wait_s``, logged
    as ``eval_max_wait_s``), in the metric's units per second (0: the metric alone)."""
    tensorboard: bool = False
    """Also log to TensorBoard (``out/tensorboard``); needs the ``tensorboard`` package."""
    torch_threads: int = 1
    """CPU threads for torch in each process (1 keeps runs reproducible)."""
    overlap: bool = True
    """Do the gradient steps in a process of their own while the cars act and the
    buildings step, so that the two share the CPU's cores (``baselines.dqn.learner``).
    A step's batch is then drawn before the step's transitions are stored; False keeps
    one process and draws it after (as the shipped models were trained)."""

    def check(self) -> None:
        if self.algo not in ("shared", "independent"):
            raise fail("--algo", "must be shared or independent", self.algo)
        if self.steps < 1:
            raise fail("--steps", "must be an integer >= 1", self.steps)
        if self.observation not in OBSERVATIONS:
            raise fail(
                "--hp observation", f"must be one of {', '.join(OBSERVATIONS)}", self.observation
            )
        if self.eval_metric not in METRIC_KEYS:
            raise fail(
                "--hp eval_metric", "must be a metric of egcs simulate --json", self.eval_metric
            )
        if self.cars and self.cars not in REFERENCE_POLICIES:
            heuristics = ", ".join(REFERENCE_POLICIES)
            raise fail("--hp cars", f"must be a heuristic: {heuristics}", self.cars)
        if self.idle_only_when_quiet and self.observation == "paper" and not self.cars:
            raise fail(
                "--hp idle_only_when_quiet",
                f"needs --hp observation={' or '.join(o for o in OBSERVATIONS if o != 'paper')}",
                self.observation,
            )
        if self.park_when_covered and not self.idle_only_when_quiet:
            raise fail(
                "--hp park_when_covered",
                "needs --hp idle_only_when_quiet=true",
                self.park_when_covered,
            )
        if self.other_cars_embed and self.cars:
            raise fail(
                "--hp other_cars_embed",
                "encodes the cars' observations, not the dispatcher's (--hp cars)",
                self.other_cars_embed,
            )
        learned_guide = self.guide.startswith("dqn:")
        if self.guide and not learned_guide and self.guide not in FACTORIES:
            names = ", ".join([*FACTORIES, "dqn:NAME", "dqn:PATH"])
            raise fail("--hp guide", f"must be one of {names}", self.guide)
        if learned_guide and self.cars:
            raise fail("--hp guide", "a learned dispatcher (--hp cars) explores by etd", self.guide)
        if self.lookahead_s and (self.cars or self.guide not in REFERENCE_POLICIES):
            heuristics = ", ".join(REFERENCE_POLICIES)
            raise fail(
                "--hp lookahead_s",
                f"looks ahead over a heuristic --hp guide ({heuristics}), with no --hp cars",
                self.lookahead_s,
            )
        check_ranges(self, RANGES)
        if not self.eval_seeds:
            raise fail("--hp eval_seeds", "must name at least one held-out day", self.eval_seeds)

    def replace(self, overrides: dict[str, Any]) -> DQNConfig:
        """A copy with ``--hp key=value`` overrides, each checked against the field's type."""
        return replaced(self, overrides, "hyperparameter")


def check_ranges(settings: Any, ranges: dict[str, tuple[float, float, tuple[bool, bool]]]) -> None:
    """One :class:`ConfigError` line for the first field of ``settings`` outside its range
    in ``ranges`` (``RANGES``' form; NaN is outside every range)."""
    for name, (low, high, closed) in ranges.items():
        value = getattr(settings, name)
        above = value >= low if closed[0] else value > low
        below = value <= high if closed[1] else value < high
        if not (above and below):
            left, right = "[" if closed[0] else "(", "]" if closed[1] else ")"
            raise fail(f"--hp {name}", f"must be in {left}{low:g}, {high:g}{right}", value)


def replaced(settings: Any, overrides: dict[str, Any], what: str) -> Any:
    """A copy of the dataclass ``settings`` with ``--hp key=value`` overrides (values as
    the command line parses them), each checked against the field's type; an unknown
    ``what`` (hyperparameter, setting) or a value of another type is one line."""
    fields = {f.name: f for f in dataclasses.fields(settings)}
    values = {}
    for key, value in overrides.items():
        if key not in fields:
            close = difflib.get_close_matches(key, list(fields), n=1)
            hint = f", did you mean '{close[0]}'?" if close else ""
            raise fail(f"--hp {key}", f"unknown {what}{hint}", value)
        default = getattr(settings, key)
        if isinstance(default, str) and value is None:
            value = ""  # `--hp guide=` switches a named helper off
        if isinstance(default, tuple):
            value = tuple(value) if isinstance(value, (list, tuple)) else (value,)
        kind = type(default)
        ok = isinstance(value, kind) or (kind is float and isinstance(value, int))
        if not ok or isinstance(value, bool) != isinstance(default, bool):
            article = "an" if kind.__name__[0] in "aeiou" else "a"
            raise fail(f"--hp {key}", f"must be {article} {kind.__name__}", value)
        values[key] = kind(value) if kind is float else value
    return dataclasses.replace(settings, **values)


#: What a checkpoint from before a hyperparameter existed was trained with, where that is
#: not today's default: one process (``overlap`` came later, on by default).
BEFORE_RECORDED: dict[str, Any] = {"overlap": False}


def recorded_hyperparameters(payload: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint's hyperparameters as :class:`DQNConfig` holds them (its lists as
    tuples), with those an older file lacks as it was trained: at today's default, or as
    :data:`BEFORE_RECORDED` says."""
    recorded = {**dataclasses.asdict(DQNConfig()), **BEFORE_RECORDED, **payload["hyperparameters"]}
    return {k: tuple(v) if isinstance(v, list) else v for k, v in recorded.items()}
