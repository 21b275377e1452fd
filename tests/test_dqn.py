"""DQN pieces: the TD target by hand, the SMDP transition builder on a scripted episode,
and `egcs train` smoke runs (checkpoint, evaluate, resume, refusal of bad checkpoints)."""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from baselines.dqn.checkpoint import STATE_FORMAT
from baselines.dqn.network import QNetwork, td_targets, td_update
from baselines.dqn.replay import PRIORITY_FLOOR, ReplayBuffer
from baselines.dqn.smdp import Transition, TransitionBuilder
from baselines.dqn.train import PARTS
from baselines.plots import curve_frame
from egcs.cli import main

INF = float("inf")


def constant_network(values: list[float], obs_size: int = 3) -> QNetwork:
    """A linear Q-network that returns ``values`` whatever the observation."""
    net = QNetwork(np.zeros(obs_size), np.ones(obs_size), len(values), hidden=())
    with torch.no_grad():
        net.head.weight.zero_()
        net.head.bias.copy_(torch.tensor(values))
    return net


def batch(discount: float, mask: list[bool]) -> dict[str, torch.Tensor]:
    return {
        "obs": torch.zeros(1, 3),
        "mask": torch.tensor([mask]),
        "action": torch.tensor([1]),
        "guided": torch.tensor([True]),
        "reward": torch.tensor([1.0]),
        "discount": torch.tensor([discount]),
        "next_obs": torch.zeros(1, 3),
        "next_mask": torch.tensor([mask]),
    }


def test_td_target_masked_double_dqn_by_hand():
    online = constant_network([1.0, 2.0, 3.0, 4.0, 5.0])
    target = constant_network([10.0, 20.0, 30.0, 40.0, 50.0])
    legal = [True, False, True, False, False]  # best legal action by the online net: 2
    gamma_dt = 0.99**5.0
    y = td_targets(online, target, batch(gamma_dt, legal))
    assert float(y) == pytest.approx(1.0 + gamma_dt * 30.0)
    # a truncated transition bootstraps the same way; a terminal one does not
    assert float(td_targets(online, target, batch(0.0, legal))) == 1.0
    # all legal: the online net's argmax (4) picks the target's 50
    assert float(td_targets(online, target, batch(0.5, [True] * 5))) == pytest.approx(26.0)


def test_margin_loss_by_hand():
    from baselines.dqn.network import margin_loss

    q = torch.tensor([[1.0, 2.0, 3.0, 4.0, 5.0], [1.0, 2.0, 3.0, 4.0, 5.0]])
    b = {
        "action": torch.tensor([2, 4]),  # the guide chose 2, then 4
        "mask": torch.tensor([[True, False, True, True, False], [True] * 5]),
        "guided": torch.tensor([True, False]),  # only the first was the guide's
    }
    # allowed 0, 2, 3: max(1 + 0.8, 3 + 0, 4 + 0.8) - Q(2) = 4.8 - 3
    assert float(margin_loss(q, b, margin=0.8)) == pytest.approx(1.8)
    b["guided"] = torch.tensor([False, False])
    assert float(margin_loss(q, b, margin=0.8)) == 0.0


def test_one_gradient_step_moves_q_toward_the_target():
    online = constant_network([1.0, 2.0, 3.0, 4.0, 5.0])
    target = constant_network([10.0, 20.0, 30.0, 40.0, 50.0])
    b = batch(0.9, [True, False, True, False, False])
    y = float(td_targets(online, target, b))
    with torch.no_grad():
        before = float(online(b["obs"])[0, 1])
    optimizer = torch.optim.SGD(online.parameters(), lr=0.1)
    td_update(online, target, optimizer, b, max_grad_norm=10.0)
    with torch.no_grad():
        after = float(online(b["obs"])[0, 1])
    assert before < after < y


def stored(reward: float) -> Transition:
    """A one-second transition, told apart by its reward."""
    mask = np.ones(5, dtype=bool)
    obs = np.zeros(1)
    return Transition(0, obs, mask, 0, False, reward, 1.0, 0.9, obs, mask)


def filled_buffer(n: int, alpha: float) -> ReplayBuffer:
    """A buffer of capacity 4 given transitions of rewards 0..n-1."""
    buf = ReplayBuffer(4, 1, 5, alpha)
    for i in range(n):
        buf.add(stored(i))
    return buf


def test_prioritized_replay_draws_by_priority_with_importance_weights():
    buf = filled_buffer(2, alpha=1.0)
    rng = np.random.default_rng(0)
    assert buf.sample(2, rng)["weight"].tolist() == [1.0, 1.0]  # new ones: the top priority
    buf.drawn = np.array([0, 1])
    buf.prioritize(np.array([1.0, 3.0]) - PRIORITY_FLOOR)  # priorities 1 and 3: P = 1/4, 3/4
    drawn = buf.sample(4, rng, beta=1.0)  # one draw from each quarter of the total
    assert drawn["reward"].tolist() == [0.0, 1.0, 1.0, 1.0]
    assert drawn["weight"] == pytest.approx([1.0, 1 / 3, 1 / 3, 1 / 3])  # (P / P_min)^-β
    assert buf.sample(4, rng, beta=0.5)["weight"] == pytest.approx([1.0, *[3**-0.5] * 3])
    buf.add(stored(2))
    assert buf.priority[:3].tolist() == pytest.approx([1.0, 3.0, 3.0])  # the largest so far
    assert buf.sample(7, rng)["reward"].tolist() == [0, 1, 1, 1, 2, 2, 2]  # 1 : 3 : 3
    buf.prioritize(np.array([2, 5, 5, 5, 4, 4, 4]) - PRIORITY_FLOOR)  # for those drawn
    assert buf.priority[:3].tolist() == pytest.approx([2.0, 5.0, 4.0])
    assert not filled_buffer(2, alpha=0.0).sample(3, rng).keys() & {"weight"}  # uniform


def test_a_priority_goes_only_to_the_transition_that_was_drawn():
    buf = filled_buffer(4, alpha=0.5)
    buf.drawn = np.array([1, 2])  # drawn, then row 1 is written over by transition 5
    buf.add(stored(4))
    buf.add(stored(5))
    buf.prioritize(-(np.array([16.0, 4.0]) - PRIORITY_FLOOR))  # |TD error|
    assert buf.priority.tolist() == pytest.approx([1.0, 1.0, 2.0, 1.0])  # row 2 only: 4^0.5


def test_importance_weights_scale_each_rows_td_loss_and_errors_come_back():
    """Ones weigh as the plain Huber mean; the errors are |Q - target| before the step."""
    online = constant_network([1.0, 2.0, 3.0, 4.0, 5.0])
    target = constant_network([10.0, 20.0, 30.0, 40.0, 50.0])
    b = batch(0.9, [True, False, True, False, False])
    y = float(td_targets(online, target, b))  # 1 + 0.9 * 30
    sgd = torch.optim.SGD(online.parameters(), lr=0.0)  # a step that changes nothing
    plain = td_update(online, target, sgd, b, max_grad_norm=10.0)
    ones = td_update(online, target, sgd, {**b, "weight": torch.tensor([1.0])}, 10.0)
    half = td_update(online, target, sgd, {**b, "weight": torch.tensor([0.5])}, 10.0)
    assert plain[0] == ones[0] == pytest.approx(y - 2.0 - 0.5)  # Huber, |error| > 1
    assert half[0] == pytest.approx(0.5 * plain[0])
    assert plain[2].tolist() == pytest.approx([y - 2.0])


def test_transition_builder_on_a_scripted_episode():
    g = 0.9
    builder = TransitionBuilder(2, gamma=g)
    s0, s1 = np.array([0.0]), np.array([1.0])
    m = np.ones((2, 5), dtype=bool)
    builder.start(0, s0, m[0], action=3)
    builder.start(1, s0, m[1], action=1)
    # step 1: 2 s, reward -1; car 0 busy, car 1 decides again
    nxt = np.array([[10.0], [11.0]])
    out = builder.step(
        np.array([-1.0, -1.0]), np.array([2.0, 2.0]), np.zeros(2, bool), np.zeros(2, bool),
        np.array([False, True]), nxt, m, {},
    )  # fmt: skip
    assert [(t.index, t.action, t.reward, t.dt, t.discount) for t in out] == [
        (1, 1, -1.0, 2.0, g**2)
    ]
    assert out[0].next_obs.tolist() == [11.0]
    builder.start(1, s1, m[1], action=4)
    # step 2: 3 s, reward -2; the episode is truncated: both close on the final observation
    final = {0: (np.array([20.0]), m[0]), 1: (np.array([21.0]), m[1])}
    out = builder.step(
        np.array([-2.0, -2.0]), np.array([3.0, 3.0]), np.zeros(2, bool), np.ones(2, bool),
        np.array([True, True]), np.array([[0.0], [0.0]]), m, final,
    )  # fmt: skip
    car0, car1 = out
    assert (car0.index, car0.action, car0.dt) == (0, 3, 5.0)
    assert car0.reward == pytest.approx(-1.0 + g**2 * -2.0)  # discounted from its decision
    assert car0.discount == pytest.approx(g**5) and car0.next_obs.tolist() == [20.0]
    assert (car1.reward, car1.dt, car1.discount) == (-2.0, 3.0, pytest.approx(g**3))
    # a termination closes with no bootstrap
    builder.start(0, s0, m[0], action=0)
    out = builder.step(
        np.array([-4.0, 0.0]), np.array([1.0, 1.0]), np.array([True, True]), np.zeros(2, bool),
        np.array([True, True]), np.array([[0.0], [0.0]]), m, final,
    )  # fmt: skip
    assert [(t.index, t.reward, t.discount) for t in out] == [(0, -4.0, 0.0)]
    # a truncation that finds a car busy (its mask IDLE only) drops that car's transition
    builder.start(0, s0, m[0], action=3)
    builder.start(1, s1, m[1], action=4)
    busy = np.array([True, False, False, False, False])
    final = {0: (np.array([30.0]), busy), 1: (np.array([31.0]), m[1])}
    out = builder.step(
        np.array([-1.0, -1.0]), np.array([2.0, 2.0]), np.zeros(2, bool), np.ones(2, bool),
        np.array([True, True]), np.array([[0.0], [0.0]]), m, final,
    )  # fmt: skip
    assert [(t.index, t.action, t.next_obs.tolist()) for t in out] == [(1, 4, [31.0])]
    assert builder.open == [None, None]


def test_n_step_transitions_join_consecutive_decisions_of_a_car():
    g = 0.9
    builder = TransitionBuilder(1, gamma=g, n_step=2)
    m = np.ones((1, 5), dtype=bool)
    no, yes = np.zeros(1, bool), np.ones(1, bool)

    def step(reward, dt, terminated=no, truncated=no, final=None):
        obs = np.array([[100.0 + reward]])
        return builder.step(
            np.array([reward]), np.array([dt]), terminated, truncated, yes, obs, m, final or {}
        )

    builder.start(0, np.array([0.0]), m[0], action=1)
    assert step(-1.0, 2.0) == []  # one decision: the chain waits for a second
    builder.start(0, np.array([1.0]), m[0], action=2, guided=True)
    (t,) = step(-2.0, 3.0)
    assert (t.obs.tolist(), t.action, t.guided, t.dt) == ([0.0], 1, False, 5.0)
    assert t.reward == pytest.approx(-1.0 + g**2 * -2.0)
    assert t.discount == pytest.approx(g**5) and t.next_obs.tolist() == [98.0]
    # a termination closes both chains still open: two decisions, then one
    builder.start(0, np.array([2.0]), m[0], action=3)
    two, one = step(-4.0, 1.0, terminated=yes, final={0: (np.array([9.0]), m[0])})
    assert (two.action, two.guided, two.dt, two.discount) == (2, True, 4.0, 0.0)
    assert two.reward == pytest.approx(-2.0 + g**3 * -4.0) and two.next_obs.tolist() == [9.0]
    assert (one.action, one.reward, one.dt, one.discount) == (3, -4.0, 1.0, 0.0)
    # a truncation that finds the car busy drops its open transition, not the chain before
    builder.start(0, np.array([3.0]), m[0], action=4)
    assert step(-1.0, 2.0) == []
    builder.start(0, np.array([4.0]), m[0], action=1)
    busy = np.array([True, False, False, False, False])
    (t,) = step(-3.0, 1.0, truncated=yes, final={0: (np.array([8.0]), busy)})
    assert (t.action, t.reward, t.discount, t.next_obs.tolist()) == (4, -1.0, g**2, [99.0])
    assert builder.open == [None] and builder.chains == [[]]
    # a chain whose car has no open transition at the end is flushed all the same
    builder.start(0, np.array([5.0]), m[0], action=3)
    assert step(-1.0, 1.0) == []  # and the car is not started again
    (t,) = step(-5.0, 1.0, truncated=yes, final={0: (np.array([7.0]), m[0])})
    assert (t.action, t.reward, t.next_obs.tolist()) == (3, -1.0, [99.0])
    assert builder.chains == [[]]


SMALL = [
    "--config", "paper",
    "--set", "building.cars=2",
    "--set", "traffic.profile=uniform",
    "--set", "traffic.rate_per_s=0.05",
    "--set", "traffic.duration_s=400",
    "--set", "env.end_s=28200",
]  # fmt: skip
FAST = ["--hp", "learning_starts=64", "--hp", "batch_size=32", "--hp", "num_envs=2",
        "--hp", "buffer_size=2000", "--hp", "hidden=[32]", "--hp", "eval_seeds=[900]",
        "--hp", "epsilon_decay_steps=300"]  # fmt: skip


def train(out, algo, steps, *extra):
    args = ["train", *SMALL, *FAST, "--algo", algo, "--steps", str(steps), "--out", str(out)]
    return main([*args, "--hp", "eval_every=200", *extra])


def weights(path):
    payload = torch.load(path / "model.pt", weights_only=True)
    return [torch.cat([p.flatten() for p in net.values()]) for net in payload["networks"]]


@pytest.mark.parametrize(
    "weight, delivered, score", [(0.0, 4, 105.0), (0.5, 4, 105.0 + 0.5 * 250.0), (0.5, 3, INF)]
)
def test_the_networks_kept_are_scored_by_the_metric_and_the_weighted_worst_waits(
    weight, delivered, score
):
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run

    cfg = egcs.load_config("paper", {"traffic.duration_s": 400, "env.end_s": 28200})
    run = Run(cfg, DQNConfig(num_envs=1, hidden=(8,), eval_worst_weight=weight))
    days = [  # two held-out days, as play_days gives their metrics
        {"mean_total_s": 100.0, "max_wait_s": 200.0, "delivered": delivered, "passengers": 4},
        {"mean_total_s": 110.0, "max_wait_s": 300.0, "delivered": 4, "passengers": 4},
    ]
    run.held_out = lambda make, config: days
    run.reference = {"naive": 1.0}  # the heuristics' days are not played here
    assert run.evaluate() == score
    assert (run.last_eval, run.last_worst) == (105.0, 250.0)


def test_a_learning_curve_frames_a_gap_of_a_few_per_cent():
    rules = {"naive": 74.0, "collective": 76.0, "eta": 70.0}
    # office-like: the learner crosses eta by about 1 %; the frame spans 69..76, padded
    low, high = curve_frame([72.0, 70.5, 69.0], rules)
    assert (low, high) == (pytest.approx(68.3), pytest.approx(76.7))
    # an early, hopeless evaluation runs off the top: at most twice the best rule, 140
    assert curve_frame([2000.0, 69.0], rules) == (pytest.approx(61.9), pytest.approx(147.1))
    assert curve_frame([float("nan")], {}) is None
    assert curve_frame([50.0], {}) == (pytest.approx(47.5), pytest.approx(52.5))


@pytest.mark.parametrize("algo", ["shared", "independent"])
def test_train_writes_a_checkpoint_that_evaluate_loads(tmp_path, capsys, algo):
    out = tmp_path / algo
    assert train(out, algo, 400) == 0
    assert {p.name for p in out.iterdir()} >= {"model.pt", "state.pt", "log.csv"}
    with open(out / "log.csv") as f:
        last = list(csv.DictReader(f))[-1]
    assert float(last["eval_max_wait_s"]) > 0
    parts = [float(last[f"{part}_s"]) for part in PARTS]  # where the loop's time went
    loop_s = float(last["wall_s"]) - float(last["eval_wall_s"])
    assert min(parts) > 0 and sum(parts) <= loop_s + 0.1  # the log rounds to 0.1 s
    assert (out / "learning_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(weights(out)) == (1 if algo == "shared" else 2)
    capsys.readouterr()
    args = ["evaluate", *SMALL, "--policies", f"naive,dqn:{out}", "--seeds", "0:2", "--json"]
    assert main([*args, "--workers", "1"]) == 0
    results = json.loads(capsys.readouterr().out)
    metrics = results["policies"][f"dqn:{out}"]["per_seed"]
    assert len(metrics) == 2
    naive = results["policies"]["naive"]["per_seed"]
    assert [m["passengers"] for m in metrics] == [m["passengers"] for m in naive]  # same days


def test_resume_gives_the_same_weights_as_an_uninterrupted_run(tmp_path):
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    assert train(straight, "shared", 600) == 0
    assert train(resumed, "shared", 400) == 0
    assert train(resumed, "shared", 600, "--resume") == 0  # FAST's --hp values, unchanged
    for a, b in zip(weights(straight), weights(resumed), strict=True):
        assert torch.equal(a, b)
    learners = [torch.load(out / "state.pt", weights_only=False)["run"].learner
                for out in (straight, resumed)]  # fmt: skip
    assert same_tensors(*map(learner_tensors, learners))  # as of the last step


def learner_tensors(learner):
    """Every tensor of a learner: networks, targets, Adam's moments."""
    nets = [*learner.q, *learner.q_target]
    tensors = [p for net in nets for p in net.state_dict().values()]
    for optimizer in learner.optimizers:
        tensors += [v for state in optimizer.state.values() for v in state.values()]
    return tensors


def same_tensors(a, b):
    """Two lists of tensors, equal one for one (and as long)."""
    return len(a) == len(b) and all(map(torch.equal, a, b))


@pytest.mark.parametrize(
    "algo, alpha", [("shared", 0.0), ("independent", 0.0), ("shared", 0.6), ("independent", 0.6)]
)
def test_the_learner_process_trains_what_one_process_trains_in_the_same_order(algo, alpha):
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run

    short = {"traffic.rate_per_s": 0.05, "traffic.duration_s": 400, "env.end_s": 28200}
    cfg = egcs.load_config("paper", {"building.cars": 2, "traffic.profile": "uniform", **short})
    hp = DQNConfig(
        algo=algo, num_envs=2, hidden=(16,), batch_size=16, learning_starts=32, eval_seeds=(1, 2, 3)
    )
    # the learning rate falls over the 300 steps, so the child must take each step's
    hp = dataclasses.replace(hp, priority_alpha=alpha, lr_decay_steps=400)
    threads = torch.get_num_threads()
    torch.set_num_threads(hp.torch_threads)  # as the child's
    runs = [Run(cfg, hp), Run(cfg, hp)]  # with hp.overlap: the same order of work
    try:
        with runs[0].learner_process():  # its gradient steps in a child process
            assert runs[0].remote is not None and runs[1].remote is None
            for run in runs:
                for _ in range(150):  # learning starts after about 20 vector steps
                    run.vector_step(eps=0.5)
            runs[0].remote.sync()
            together, apart = (learner_tensors(run.learner) for run in runs)
            assert len(together) > 4 * len(runs[0].learner.q)  # Adam has stepped
            assert same_tensors(together, apart)
            acting = [[p for net in run.networks for p in net.parameters()] for run in runs]
            assert same_tensors(*acting)  # the cars act on the same weights
            if alpha:  # the child's TD errors came back, to every network's buffer
                for together_buf, apart_buf in zip(*(run.buffers for run in runs), strict=True):
                    assert np.array_equal(together_buf.priority, apart_buf.priority)
                    assert len(np.unique(together_buf.priority)) > 2
            played = []  # the days the child plays while the trainer plays the first
            start_playing = runs[0].remote.start_playing
            runs[0].remote.start_playing = lambda c, m, seeds: (
                played.append(seeds),
                start_playing(c, m, seeds),
            )
            scores = [(run.evaluate(), run.last_eval, run.last_delivered) for run in runs]
            assert scores[0] == scores[1] and 0 < scores[0][1] < float("inf")  # a real mean
            assert runs[0].reference == runs[1].reference and len(runs[0].reference) == 3
            assert played == [[2, 3]] * 4  # three heuristics' days, then the learner's
    finally:
        torch.set_num_threads(threads)


def test_the_learning_rate_falls_linearly_to_zero_over_lr_decay_steps():
    """``lr_decay_steps``: each gradient step's Adam step size is the learning rate times
    ``1 - step / lr_decay_steps`` (0 from then on, when no weight moves any more); the
    same ``ramp`` schedules ε and β."""
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run, decayed, ramp

    assert [ramp(1.0, 0.5, s, 100) for s in (0, 50, 100, 500)] == [1.0, 0.75, 0.5, 0.5]
    assert ramp(1.0, 0.5, 1, 0) == 0.5  # over 0 steps: at the end at once
    assert [decayed(2.0, s, 400) for s in (0, 100, 400, 500)] == [2.0, 1.5, 0.0, 0.0]
    assert decayed(2.0, 500, 0) == 2.0  # 0: it stays
    short = {"traffic.rate_per_s": 0.05, "traffic.duration_s": 400, "env.end_s": 28200}
    cfg = egcs.load_config("paper", {"building.cars": 2, "traffic.profile": "uniform", **short})
    hp = DQNConfig(num_envs=2, hidden=(16,), batch_size=16, learning_starts=32, overlap=False)
    run = Run(cfg, dataclasses.replace(hp, lr_decay_steps=200))
    rates = []
    for _ in range(120):
        run.vector_step(eps=0.5)  # without overlap, its gradient step follows its step
        if run.buffers[0].size >= hp.learning_starts:  # a gradient step was taken
            rates.append((run.step, run.learner.optimizers[0].param_groups[0]["lr"]))
    assert rates[0][0] < 200 <= rates[-1][0]
    assert all(lr == decayed(1e-4, step, 200) for step, lr in rates)
    frozen = [p.detach().clone() for p in run.networks[0].parameters()]
    run.vector_step(eps=0.5)  # at a rate of 0
    assert same_tensors(frozen, list(run.networks[0].parameters()))


def test_a_held_out_day_without_passengers_is_left_out_of_the_score(tmp_path, capsys):
    """Seeds 2 and 3 draw empty days of this traffic, seed 1 two passengers: the score
    over days 1, 2 is day 1's, and a run whose every held-out day is empty is refused
    before it writes anything."""
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run

    sparse = {"traffic.rate_per_s": 0.002, "traffic.duration_s": 400, "env.end_s": 28200}
    cfg = egcs.load_config("paper", {"building.cars": 2, "traffic.profile": "uniform", **sparse})
    hp = DQNConfig(num_envs=1, hidden=(8,))

    def score(seeds):
        run = Run(cfg, dataclasses.replace(hp, eval_seeds=seeds))
        return run.evaluate(), run.last_eval, run.last_delivered, run.reference

    alone = score((1,))
    assert alone[2] == 1.0 and alone[0] == alone[1] < INF  # both delivered: a real mean
    assert score((1, 2)) == alone
    sets = [a for key, value in sparse.items() for a in ("--set", f"{key}={value}")]
    out = tmp_path / "run"
    building = ["--config", "paper", "--set", "building.cars=2", "--set", "traffic.profile=uniform"]
    args = [
        "train",
        *building,
        *sets,
        "--steps",
        "8",
        "--hp",
        "eval_seeds=[2, 3]",
        "--out",
        str(out),
    ]
    assert main(args) == 2 and not out.exists()
    err = "error: --hp eval_seeds: no held-out day has passengers (got [2, 3])\n"
    assert capsys.readouterr().err == err


def test_tail_s_weighs_the_training_reward_and_needs_the_waiting_reward(tmp_path, capsys):
    """With ``--hp tail_s`` the training buildings count ``waiting`` tail-weighted (the
    held-out days are scored on metrics, not rewards); under another reward the run is
    refused before it writes anything."""
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run
    from egcs.rewards import TailWeighted

    cfg = egcs.load_config("paper", {"env.reward": "waiting"})
    run = Run(cfg, DQNConfig(num_envs=2, hidden=(8,), tail_s=60.0))
    envs = [building.unwrapped for building in run.buildings]
    costs = [c for env in envs for c in (env.cost, env.discounted_cost)]  # both, for SMDP
    assert all(isinstance(c, TailWeighted) and c.tail_s == 60.0 for c in costs)
    out = tmp_path / "run"
    args = ["train", "--config", "paper", "--steps", "8", "--hp", "tail_s=60", "--out", str(out)]
    assert main(args) == 2 and not out.exists()
    err = "error: --hp tail_s: needs --set env.reward=waiting (got 'system')\n"
    assert capsys.readouterr().err == err


def test_ride_weight_adds_riding_to_the_training_reward_and_needs_the_waiting_reward(
    tmp_path, capsys
):
    """``--hp ride_weight`` counts the riders' seconds on top of (tail-weighted) waiting
    in the training buildings, and under another reward is refused as ``tail_s`` is."""
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run
    from egcs.rewards import RunningCost, TailWeighted, WithRiding

    cfg = egcs.load_config("paper", {"env.reward": "waiting"})
    for tail_s, inner in [(60.0, TailWeighted), (0.0, RunningCost)]:
        hp = DQNConfig(num_envs=2, hidden=(8,), tail_s=tail_s, ride_weight=0.25)
        envs = [building.unwrapped for building in Run(cfg, hp).buildings]
        costs = [c for env in envs for c in (env.cost, env.discounted_cost)]
        assert all(isinstance(c, WithRiding) and c.ride_weight == 0.25 for c in costs)
        assert all(isinstance(c.cost, inner) for c in costs)
        if inner is RunningCost:  # plain waiting beneath
            assert {c.cost.attr for c in costs} == {
                "waiting_person_s",
                "discounted_waiting_person_s",
            }
    out = tmp_path / "run"
    args = ["train", "--config", "paper", "--steps", "8", "--hp", "ride_weight=0.5"]
    assert main([*args, "--out", str(out)]) == 2 and not out.exists()
    err = "error: --hp ride_weight: needs --set env.reward=waiting (got 'system')\n"
    assert capsys.readouterr().err == err


@pytest.mark.parametrize("algo", ["shared", "independent"])
def test_an_ensemble_of_runs_plays_the_mean_of_their_q_values(tmp_path, capsys, algo):
    """``egcs ensemble`` joins runs that differ only in their seed: each car's Q is the mean
    of the runs' Q for that car, and it evaluates as ``dqn:FILE``."""
    import egcs
    from baselines.dqn.policy import DQNPolicy
    from baselines.policy import config_for
    from egcs.config import parse_assignment

    runs = [tmp_path / f"seed_{s}" for s in (0, 1)]
    for seed, run in enumerate(runs):
        assert train(run, algo, 200, "--hp", f"seed={seed}") == 0
    out = tmp_path / "ensemble.pt"
    capsys.readouterr()
    assert main(["ensemble", *map(str, runs), "--out", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}: 2 runs (seeds 0, 1), dqn:{out}\n"
    small = egcs.load_config("paper", dict(map(parse_assignment, SMALL[3::2])))
    env = egcs.parallel_env(config_for(f"dqn:{out}", small))
    joined, *members = (DQNPolicy.load(path, env) for path in (out, *runs))
    space = env.observation_space(env.possible_agents[0])["observation"]
    x = torch.as_tensor(np.stack([space.sample() for _ in range(5)]))
    assert len(joined.networks) == len(members[0].networks) == (1 if algo == "shared" else 2)
    for i, q in enumerate(joined.networks):
        mean = (members[0].networks[i](x) + members[1].networks[i](x)) / 2
        assert torch.allclose(q(x), mean) and not torch.allclose(q(x), members[0].networks[i](x))
    args = ["evaluate", *SMALL, "--policies", f"dqn:{out}", "--seeds", "0:1", "--json"]
    assert main([*args, "--workers", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["policies"][f"dqn:{out}"]["mean"]["passengers"] > 0


def test_an_ensemble_needs_runs_alike_but_for_their_seeds(tmp_path, capsys):
    """Runs of one seed, runs that differ in a hyperparameter, one run alone, or a place
    it cannot write to are each refused in one line."""
    from baselines.dqn.checkpoint import load_model, save_atomic

    a, b = tmp_path / "a", tmp_path / "b"
    assert train(a, "shared", 200) == 0
    assert train(b, "shared", 200, "--hp", "seed=1", "--hp", "gamma=0.98") == 0
    out = str(tmp_path / "e.pt")
    capsys.readouterr()
    assert main(["ensemble", str(a), str(a), "--out", out]) == 2
    assert capsys.readouterr().err == (
        "error: ensemble: its runs must have different seeds (got [0, 0])\n"
    )
    assert main(["ensemble", str(a), str(b), "--out", out]) == 2
    assert capsys.readouterr().err == (
        "error: ensemble: its runs must differ only in their seed (got gamma 0.99 and 0.98)\n"
    )
    c = tmp_path / "c"
    assert train(c, "shared", 200, "--hp", "seed=2", "--set", "env.reward=waiting") == 0
    capsys.readouterr()
    assert main(["ensemble", str(a), str(c), "--out", out]) == 2
    assert capsys.readouterr().err == (
        "error: ensemble: its runs must differ only in their seed "
        "(got config.env.reward 'system' and 'waiting')\n"
    )
    # a file from before a hyperparameter existed played it at its default
    old = load_model(c)
    for key in ("tail_s", "ride_weight"):
        del old["hyperparameters"][key]
    save_atomic(old, c / "model.pt")
    d = tmp_path / "d"
    assert (
        train(
            d, "shared", 200, "--hp", "seed=3", "--set", "env.reward=waiting", "--hp", "tail_s=60"
        )
        == 0
    )
    capsys.readouterr()
    assert main(["ensemble", str(c), str(d), "--out", out]) == 2
    assert capsys.readouterr().err == (
        "error: ensemble: its runs must differ only in their seed (got tail_s 0.0 and 60.0)\n"
    )
    assert main(["ensemble", str(a), "--out", out]) == 2
    assert capsys.readouterr().err == "error: ensemble: needs two runs or more (got 1)\n"
    nowhere = str(tmp_path / "no" / "e.pt")
    assert main(["ensemble", str(a), str(b), "--out", nowhere]) == 2
    assert capsys.readouterr().err == (
        f"error: ensemble --out: must be a file in an existing folder (got {nowhere!r})\n"
    )


DISTILL = ["--hp", "days=2", "--hp", "rounds=1", "--hp", "round_days=1", "--hp", "epochs=4",
           "--hp", "round_epochs=2", "--agree-seeds", "30000", "--workers", "1"]  # fmt: skip


def test_distilling_an_ensemble_puts_its_decisions_into_one_network(tmp_path, capsys, monkeypatch):
    """``egcs distill`` fits one network of a member's shape to the ensemble's Q-values at
    its choices: on a day neither played it is closer to them than the ensemble's first
    member is, its file says what it was distilled from and how, it plays as
    ``dqn:FILE``, and the same ensemble and settings give it again bit for bit."""
    from baselines.dqn.checkpoint import load_model
    from baselines.dqn.distill import Choices, Distillation, distill, play, teacher_on
    from baselines.dqn.policy import DQNPolicy

    runs = [tmp_path / f"seed_{s}" for s in (0, 1)]
    for seed, run in enumerate(runs):
        assert train(run, "shared", 200, "--hp", f"seed={seed}") == 0
    joined, out = tmp_path / "ensemble.pt", tmp_path / "one.pt"
    assert main(["ensemble", *map(str, runs), "--out", str(joined)]) == 0
    capsys.readouterr()
    assert main(["distill", str(joined), "--out", str(out), *DISTILL]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4, lines
    assert re.fullmatch(
        r"2 networks; on the choices of days \[30000\] the first decides as the ensemble "
        r"does at [01]\.\d{4}",
        lines[0],
    )
    assert re.fullmatch(
        r"after the \d+ choices of the 2 days the ensemble played: [01]\.\d{4}", lines[1]
    )
    assert re.fullmatch(
        r"round 1: [01]\.\d{4} on the \d+ choices of 1 days the student played; after it "
        r"[01]\.\d{4}",
        lines[2],
    )
    assert re.fullmatch(
        rf"wrote {re.escape(str(out))}: one network distilled from 2 runs in \d+\.\d min, "
        rf"dqn:{re.escape(str(out))}",
        lines[3],
    )
    capsys.readouterr()
    assert main(["ensemble", str(out), str(runs[0]), "--out", str(tmp_path / "x.pt")]) == 2
    assert capsys.readouterr().err == (
        "error: ensemble: a distilled network; join the runs it was distilled from (got [0, 1])\n"
    )
    student, ensemble = load_model(out), load_model(joined)
    assert len(student["networks"]) == 1 and "members" not in student
    assert student["distilled_from"] == ensemble["members"]
    how = Distillation(days=2, rounds=1, round_days=1, epochs=4, round_epochs=2)
    assert student["distillation"] == dataclasses.asdict(how)
    again = distill(joined, how, workers=2, agree_seeds=[30000])["networks"][0]  # 1 above
    assert all(torch.equal(again[k], v) for k, v in student["networks"][0].items())
    env, teacher = teacher_on(joined)
    day = Choices([play((joined, 31_000, None))], teacher.networks[0])
    one = DQNPolicy.load(out, env).networks[0]

    def error(network: torch.nn.Module) -> float:
        with torch.no_grad():
            return float(((network(day.obs) - day.q)[day.masks] ** 2).mean())

    assert error(one) < error(teacher.networks[0].members[0])
    args = ["evaluate", *SMALL, "--policies", f"dqn:{out}", "--seeds", "0:1", "--json"]
    assert main([*args, "--workers", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["policies"][f"dqn:{out}"]["mean"]["passengers"] > 0
    # an ensemble whose best two actions tie too often leaves no temperature: one line
    monkeypatch.setattr(Choices, "temperature", lambda self: 0.0)
    assert main(["distill", str(joined), "--out", str(tmp_path / "tie.pt"), *DISTILL]) == 2
    err = "error: distill: the ensemble's best two actions tie too often (got 0.0)\n"
    assert capsys.readouterr().err == err and not (tmp_path / "tie.pt").exists()


def test_distill_refuses_what_it_cannot_distil_in_one_line(tmp_path, capsys):
    """One run, an ensemble of independent DQNs, a setting it does not have or out of
    range, no workers, or a place it cannot write to: each one line, nothing written."""
    from baselines.dqn.checkpoint import ensemble, load_model, save_atomic

    run = tmp_path / "run"
    assert train(run, "shared", 200) == 0
    first = load_model(run)
    second = {**first, "hyperparameters": {**first["hyperparameters"], "seed": 1}}
    independent = tmp_path / "independent.pt"
    save_atomic({**ensemble([first, second]), "algo": "independent"}, independent)
    out = tmp_path / "one.pt"
    nowhere = str(tmp_path / "no" / "one.pt")
    cases = [
        ([str(run)], f"distill: needs an ensemble of two runs or more (egcs ensemble) "
                     f"(got {str(run)!r})"),
        ([str(independent)], f"distill: needs an ensemble of shared DQNs playing the cars "
                             f"(got {str(independent)!r})"),
        ([str(independent), "--hp", "days=0"], "--hp days: must be in [1, 1000] (got 0)"),
        ([str(independent), "--hp", "round_days=1001"],
         "--hp round_days: must be in [1, 1000] (got 1001)"),
        ([str(independent), "--hp", "dayz=3"],
         "--hp dayz: unknown distillation setting, did you mean 'days'? (got 3)"),
        ([str(independent), "--hp", "kl_weight=-1"],
         "--hp kl_weight: must be in [0, inf) (got -1.0)"),
        ([str(independent), "--hp", "epochs=2.5"], "--hp epochs: must be an int (got 2.5)"),
        ([str(independent), "--workers", "0"], "--workers: must be at least 1 (got 0)"),
        ([str(independent), "--hp", "kl_weight=.nan"],
         "--hp kl_weight: must be in [0, inf) (got nan)"),
        ([str(independent), "--agree-seeds", "-1"],
         "--agree-seeds: seeds must be at least 0 (got '-1')"),
    ]  # fmt: skip
    capsys.readouterr()
    for args, message in cases:
        assert main(["distill", *args, "--out", str(out)]) == 2, args
        assert capsys.readouterr().err == f"error: {message}\n", args
    assert main(["distill", str(independent), "--out", nowhere]) == 2
    assert capsys.readouterr().err == (
        f"error: distill --out: must be a file in an existing folder (got {nowhere!r})\n"
    )
    assert not out.exists()


def test_a_compact_model_plays_its_weights_rounded_to_half_precision(tmp_path):
    """What ``make models`` ships: weights and biases in float16, about half the bytes,
    the input scaling as it was; loaded, its networks are the run's with each weight
    rounded to the nearest float16."""
    import egcs
    from baselines.dqn.checkpoint import compact, halved, load_model, save_atomic
    from baselines.dqn.policy import DQNPolicy
    from baselines.policy import config_for
    from egcs.config import parse_assignment

    run, out = tmp_path / "run", tmp_path / "compact.pt"
    assert train(run, "shared", 200, "--hp", "hidden=[256,256]") == 0
    full = load_model(run)
    save_atomic(compact(full), out)
    assert out.stat().st_size < 0.6 * (run / "model.pt").stat().st_size
    (state,), (halved_state,) = full["networks"], load_model(out)["networks"]
    assert halved_state.keys() == state.keys()
    for key, value in halved_state.items():
        if halved(key):
            assert value.dtype == torch.float16 and torch.equal(value, state[key].half())
        else:  # low, span
            assert value.dtype == torch.float32 and torch.equal(value, state[key])
    small = egcs.load_config("paper", dict(map(parse_assignment, SMALL[3::2])))
    env = egcs.parallel_env(config_for(f"dqn:{run}", small))
    (q_full,), (q_half,) = (DQNPolicy.load(path, env).networks for path in (run, out))
    assert all(p.dtype == torch.float32 for p in q_half.parameters())
    space = env.observation_space(env.possible_agents[0])["observation"]
    space.seed(0)
    x = torch.as_tensor(np.stack([space.sample() for _ in range(5)]))
    assert torch.allclose(q_half(x), q_full(x), rtol=1e-2, atol=1e-3)
    assert not torch.equal(q_half(x), q_full(x))  # rounded, not the same weights


def test_bad_checkpoints_are_refused_with_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert train(out, "shared", 200) == 0
    older = tmp_path / "older"  # a state.pt of an older format: its classes have changed
    shutil.copytree(out, older)
    state = torch.load(older / "state.pt", weights_only=False)
    torch.save({**state, "format": "egcs-dqn-state/5"}, older / "state.pt")
    capsys.readouterr()
    assert train(older, "shared", 400, "--resume") == 2
    assert f"--resume: not an {STATE_FORMAT} training state" in capsys.readouterr().err
    assert train(out, "shared", 400, "--resume", "--hp", "overlap=false") == 2
    own = "--hp overlap: --resume continues the run with its own overlap, true (got false)"
    assert capsys.readouterr().err.strip().endswith(own)
    corrupt = tmp_path / "corrupt"
    shutil.copytree(out, corrupt)
    data = (corrupt / "model.pt").read_bytes()
    (corrupt / "model.pt").write_bytes(data[: len(data) // 2])
    cases = [
        (["--policies", f"dqn:{corrupt}"], "corrupt or truncated"),
        (["--policies", f"dqn:{out}", "--set", "building.floors=9"], "trained for 8 floors"),
        (["--policies", f"dqn:{out}", "--set", "building.cars=3"], "observation layout differs"),
        (["--policies", f"dqn:{tmp_path / 'nothing'}"], "no DQN checkpoint"),
    ]
    for extra, message in cases:
        cmd = [sys.executable, "-m", "egcs.cli", "evaluate", *SMALL, "--seeds", "0", *extra]
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1
        assert "Traceback" not in result.stderr
    assert main(["train", *SMALL, "--out", str(tmp_path / "x"), "--hp", "gama=0.9"]) == 2
    assert main(["train", *SMALL, "--out", str(tmp_path / "x"), "--algo", "central"]) == 2
    assert main(["train", *SMALL, "--out", str(tmp_path / "x"), "--hp", "gamma=fast"]) == 2


@pytest.mark.parametrize(
    "hp, message",
    [
        ("gamma=1.5", "--hp gamma: must be in (0, 1) (got 1.5)"),
        ("gamma=0", "--hp gamma: must be in (0, 1) (got 0.0)"),
        ("reward_scale=0", "--hp reward_scale: must be in (0, inf) (got 0.0)"),
        ("margin=-1", "--hp margin: must be in [0, inf) (got -1.0)"),
        ("guide_share=2", "--hp guide_share: must be in [0, 1] (got 2.0)"),
        ("eval_every=0", "--hp eval_every: must be in [1, inf) (got 0)"),
        ("num_envs=0", "--hp num_envs: must be in [1, inf) (got 0)"),
        ("other_cars_embed=-1", "--hp other_cars_embed: must be in [0, inf) (got -1)"),
        ("eval_seeds=[]", "--hp eval_seeds: must name at least one held-out day (got [])"),
        (
            "guide=etaa",
            "--hp guide: must be one of random, naive, collective, eta, dqn:NAME, "
            "dqn:PATH (got 'etaa')",
        ),
        (
            "guide=rllib:x",
            "--hp guide: must be one of random, naive, collective, eta, dqn:NAME, "
            "dqn:PATH (got 'rllib:x')",
        ),
        (
            "guide=dqn:office_4car",
            "--hp guide dqn:office_4car: trained on the group_lean "
            "observation, this env has group (got 'group')",
        ),
    ],
)
def test_bad_hyperparameters_are_one_line(tmp_path, capsys, hp, message):
    out = tmp_path / "x"
    assert main(["train", *SMALL, "--out", str(out), "--hp", hp]) == 2
    assert capsys.readouterr().err == f"error: {message}\n"
    assert not out.exists()


def test_park_when_covered_without_the_parking_rule_is_refused():
    from baselines.dqn.config import DQNConfig
    from egcs.config import ConfigError

    with pytest.raises(ConfigError) as refused:
        DQNConfig(idle_only_when_quiet=False, park_when_covered=True).check()
    assert str(refused.value) == (
        "--hp park_when_covered: needs --hp idle_only_when_quiet=true (got true)"
    )


def test_the_other_cars_embedding_is_not_for_the_dispatcher():
    from baselines.dqn.config import DQNConfig
    from egcs.config import ConfigError

    with pytest.raises(ConfigError) as refused:
        DQNConfig(other_cars_embed=8, cars="eta").check()
    assert str(refused.value) == (
        "--hp other_cars_embed: encodes the cars' observations, not the dispatcher's "
        "(--hp cars) (got 8)"
    )


def test_the_other_cars_enter_the_network_as_a_set():
    """With ``other_cars_embed`` the other cars' blocks of a ``group`` observation are
    encoded alike and summed: Q does not depend on the order they are listed in."""
    import egcs
    from baselines.dqn.network import OtherCars, q_network

    env = egcs.parallel_env("office_4car", overrides={"env.observation": "group_lean"})
    layout, own = env.unwrapped.observe.layout, env.unwrapped.observe.own
    others = OtherCars.of(layout)
    start = layout.index("other_1_position")
    assert others == (start, 3, own)
    assert layout[start + 2 * own : start + 3 * own] == [f"other_3_{x}" for x in layout[:own]]
    one_car = egcs.parallel_env("paper", overrides={"env.observation": "group_lean"})
    assert OtherCars.of(one_car.unwrapped.observe.layout) is None  # nobody else
    space = env.observation_space(env.possible_agents[0])["observation"]
    torch.manual_seed(0)
    hp = {"hidden": (32,), "dueling": True}
    setwise = q_network(space, 5, {**hp, "other_cars_embed": 16}, layout)
    plain = q_network(space, 5, {**hp, "other_cars_embed": 0}, layout)
    assert setwise.body[0].in_features == len(layout) - 3 * own + 16
    assert plain.body[0].in_features == len(layout)
    x = torch.as_tensor(np.stack([space.sample() for _ in range(4)]))
    swapped = x.clone()  # the first and third other cars change places
    first, third = slice(start, start + own), slice(start + 2 * own, start + 3 * own)
    swapped[:, first], swapped[:, third] = x[:, third], x[:, first]
    with torch.no_grad():
        assert torch.allclose(setwise(swapped), setwise(x), atol=1e-6)
        assert not torch.allclose(plain(swapped), plain(x), atol=1e-3)
        changed = x.clone()  # but what the first other car does counts
        changed[:, first] = 1 - x[:, first]
        assert not torch.allclose(setwise(changed), setwise(x), atol=1e-3)


@pytest.mark.parametrize(
    "without_others",
    [
        ["--set", "building.cars=1", "--hp", "observation=group_lean"],  # nobody else
        ["--hp", "observation=paper", "--hp", "idle_only_when_quiet=false"],  # not shown
    ],
)
def test_the_other_cars_embedding_needs_a_group_observation_of_other_cars(
    tmp_path, capsys, without_others
):
    out = tmp_path / "x"
    assert train(out, "shared", 200, *without_others, "--hp", "other_cars_embed=8") == 2
    message = "--hp other_cars_embed: needs a group observation of two cars or more (got 8)"
    assert capsys.readouterr().err == f"error: {message}\n"


def test_a_run_with_the_other_cars_embedding_loads_and_evaluates(tmp_path, capsys):
    import egcs
    from baselines.dqn.policy import DQNPolicy
    from baselines.policy import config_for
    from egcs.config import parse_assignment

    out = tmp_path / "set"
    assert train(out, "shared", 200, "--hp", "other_cars_embed=8") == 0
    small = egcs.load_config("paper", dict(map(parse_assignment, SMALL[3::2])))
    env = egcs.parallel_env(config_for(f"dqn:{out}", small))
    (net,) = DQNPolicy.load(out, env).networks
    stored = torch.load(out / "model.pt", weights_only=True)["networks"][0]
    assert net.embed[0].in_features == env.unwrapped.observe.own  # the one other car's block
    assert torch.equal(net.embed[0].weight, stored["embed.0.weight"])
    capsys.readouterr()
    args = ["evaluate", *SMALL, "--policies", f"dqn:{out}", "--seeds", "0:1", "--json"]
    assert main([*args, "--workers", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["policies"][f"dqn:{out}"]["mean"]["passengers"] > 0


def test_tensorboard_logging_or_a_clear_error(tmp_path, capsys):
    import importlib.util

    code = train(tmp_path / "tb", "shared", 200, "--hp", "tensorboard=true")
    if importlib.util.find_spec("tensorboard") is None:
        assert code == 2
        assert "needs the tensorboard package" in capsys.readouterr().err
    else:
        assert code == 0 and any((tmp_path / "tb" / "tensorboard").iterdir())


def test_the_learner_masks_are_the_envs_constrained_masks():
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run
    from egcs.masks import constrained_mask

    cfg = egcs.load_config("office_4car")  # the legal mask, as bundled
    hp = DQNConfig(num_envs=2, hidden=(8,), buffer_size=10, idle_only_when_quiet=False)
    run = Run(cfg, hp)
    assert all(env.config.env.action_mask == "constrained" for env in run.buildings)
    for _ in range(30):
        run.env_step(run.act(eps=1.0))
        for j, row in enumerate(run.mask):
            building, car = divmod(j, cfg.n_cars)
            assert tuple(row) == constrained_mask(run.buildings[building].sim, car)
    # the parking rule only ever removes IDLE, and only for an empty car at rest
    run = Run(cfg, DQNConfig(num_envs=2, hidden=(8,), buffer_size=10))
    layout = run.buildings[0].observe.layout
    load, moving = layout.index("load"), [layout.index("moving_up"), layout.index("moving_down")]
    for _ in range(30):
        run.env_step(run.act(eps=1.0))
        env_mask = run.obs["action_mask"].astype(bool)
        changed = np.flatnonzero((run.mask != env_mask).any(axis=1))
        for j in changed:
            assert np.array_equal(np.flatnonzero(run.mask[j] != env_mask[j]), [0])
            x = run.obs["observation"][j]
            assert x[load] == 0 and not x[moving].any()


def test_the_parking_rule_when_covered_lets_a_car_park_only_while_another_heads_for_each_call():
    """Two cars on 8 floors, the first empty at rest at floor 3, a lit call at floor 5:
    the plain rule sends it off; with ``covered`` it may park while the other car is on
    the call's way (moving towards it, empty or going the call's way, or open there with
    the call's indicator), and not while the other car cannot take the call on its way,
    nor while any other lit call is nobody's way."""
    import egcs
    from baselines.dqn.parking import QuietParking
    from egcs.env import ElevatorEnv

    cfg = egcs.load_config("paper", {"building.cars": 2, "env.observation": "group"})
    layout = ElevatorEnv(cfg).observe.layout
    at = {name: i for i, name in enumerate(layout)}

    def observation(other: dict[str, float], calls: tuple[str, ...]) -> np.ndarray:
        x = np.zeros(len(layout), dtype=np.float32)
        x[at["position"]] = 2 / 7
        for call in calls:
            x[at[call]] = 1.0
        for name, value in other.items():
            x[at[f"other_1_{name}"]] = value
        return x

    up, down = ("hall_up_5",), ("hall_down_5",)
    loaded = {"load": 0.3}
    cases = [  # the lit calls, the other car, and whether the first may park
        (up, {"position": 0 / 7, "moving_up": 1}, True),  # below, rising
        (up, {"position": 6 / 7, "moving_down": 1}, True),  # above, falling, empty
        (up, {"position": 6 / 7, "moving_down": 1, **loaded}, False),  # not its way
        (up, {"position": 6 / 7, "moving_up": 1}, False),  # above, rising away
        (up, {"position": 4 / 7, "doors_open": 1, "indicator_up": 1}, True),  # serving it
        (up, {"position": 4 / 7, "doors_open": 1, "indicator_down": 1}, False),  # other way
        (up, {"position": 4 / 7}, False),  # at rest there, doors closed
        (up, {"position": 4 / 7, "doors_open": 1}, False),  # open there, no indicator
        (down, {"position": 6 / 7, "moving_down": 1, **loaded}, True),  # above, falling
        (down, {"position": 0 / 7, "moving_up": 1}, True),  # below, rising, empty
        (down, {"position": 0 / 7, "moving_up": 1, **loaded}, False),  # not its way
        (down, {"position": 0 / 7, "moving_down": 1}, False),  # below, falling away
        (down, {"position": 4 / 7, "doors_open": 1, "indicator_down": 1}, True),
        (down, {"position": 4 / 7, "doors_open": 1, "indicator_up": 1}, False),
        # every lit call must be covered: the down call at 5 is, the up call at 2 is not
        (("hall_down_5", "hall_up_2"), {"position": 6 / 7, "moving_down": 1, **loaded}, False),
    ]
    everything = np.ones((len(cases), 5), dtype=np.int8)
    obs = np.stack([observation(other, calls) for calls, other, _ in cases])
    plain = QuietParking(layout, 8)(obs, everything)
    covered = QuietParking(layout, 8, covered=True)(obs, everything)
    assert not plain[:, 0].any() and plain[:, 1:].all()
    assert covered[:, 0].tolist() == [may_park for _, _, may_park in cases]
    assert covered[:, 1:].all()


def test_the_learner_sees_the_reward_scaled_once(tmp_path):
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run

    cfg = egcs.load_config("paper", {"env.reward_scale": 0.5})  # replaced for training
    hp = DQNConfig(num_envs=1, hidden=(8,), buffer_size=100, reward_scale=0.01, window_s=0)
    run = Run(cfg, hp)
    env = run.buildings[0]
    total = 0.0
    for _ in range(50):
        before = env.sim.system_person_s
        run.env_step(run.act(eps=1.0))
        total += env.sim.system_person_s - before
    assert env.config.env.reward_scale == 0.01
    assert run.returns[0] == pytest.approx(-0.01 * total, rel=1e-5)  # float32 rewards


def test_transitions_carry_the_exactly_discounted_scaled_reward():
    """What reaches the replay: R = Σ γ^τ_i · discounted_reward_i over the steps of a
    decision, from the env's infos (scaled there once, by the learner's reward_scale)."""
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import Run

    cfg = egcs.load_config("paper", {"env.reward_scale": 0.5, "building.cars": 2})
    hp = DQNConfig(num_envs=1, hidden=(8,), buffer_size=1000, window_s=0, gamma=0.9)
    run = Run(cfg, hp)
    assert run.deciding.all()  # both cars start at a decision point
    expected, current, tau, steps, spans = [], [0.0, 0.0], [0.0, 0.0], [0, 0], []
    for _ in range(400):
        run.env_step(run.act(eps=1.0))
        for car, info in enumerate(run.infos):
            current[car] += hp.gamma ** tau[car] * info["discounted_reward"]
            tau[car] += info["dt"]
            steps[car] += 1
            if run.deciding[car]:  # a decision closes the car's transition
                expected.append(current[car])
                spans.append(steps[car])
                current[car], tau[car], steps[car] = 0.0, 0.0, 0
    stored = run.buffers[0].reward[: run.buffers[0].size]
    assert len(expected) == len(stored) > 20
    assert np.allclose(np.sort(stored), np.sort(expected), rtol=1e-5, atol=1e-7)
    assert sum(abs(x) > 1e-3 for x in expected) > 10  # people waited: rewards are not all 0
    assert max(spans) > 1  # some fold several steps (the other car's decisions)


def test_the_trained_policy_decides_from_observations_masks_and_infos_alone(tmp_path):
    """DESIGN.md §5: built on an env that never ran (no building to read), the policy
    still plays another env's episode from what that env hands out."""
    from baselines.dqn.policy import DQNPolicy
    from baselines.policy import config_for
    from egcs.config import load_config, parse_assignment
    from egcs.env import ElevatorEnv

    out = tmp_path / "run"
    assert train(out, "shared", 200) == 0
    overrides = dict(parse_assignment(a) for a in SMALL[3::2])
    cfg = config_for(f"dqn:{out}", load_config("paper", overrides))
    blind = ElevatorEnv(cfg)  # never reset: its sim and building are None
    policy = DQNPolicy.load(out, blind)
    player = ElevatorEnv(cfg)
    obs, infos = player.reset(seed=0)
    while player.agents:
        obs, _, _, _, infos = player.step(policy.act(obs, infos))
    assert blind.sim is None and player.metrics()["passengers"] > 0


DISPATCHING = [*SMALL, "--set", "building.hall_calls=destination", "--set", "env.assigner=agent"]


def test_the_dispatcher_learns_alone_beside_heuristic_cars(tmp_path, capsys):
    """``--hp cars=eta``: one network for the dispatcher (two cars, two actions), kept in a
    checkpoint that plays beside eta's cars and is refused where it does not fit."""
    from baselines.dqn.checkpoint import load_model
    from baselines.fit import check_fits
    from baselines.policy import config_for
    from egcs.config import ConfigError, load_config, parse_assignment

    out = tmp_path / "dispatcher"
    args = ["train", *DISPATCHING, *FAST, "--hp", "cars=eta", "--steps", "300"]
    assert main([*args, "--hp", "eval_every=150", "--out", str(out)]) == 0
    payload = load_model(out)
    assert payload["cars"] == "eta" and len(payload["networks"]) == 1
    assert payload["networks"][0]["head.bias"].shape == (2,)  # dueling: A's head per car
    capsys.readouterr()
    evaluate = ["evaluate", *DISPATCHING, "--policies", f"eta,dqn:{out}", "--seeds", "0"]
    assert main([*evaluate, "--json", "--workers", "1"]) == 0
    day = json.loads(capsys.readouterr().out)["policies"][f"dqn:{out}"]["per_seed"][0]
    assert day["delivered"] == day["passengers"] > 0
    cases = [
        (["--set", "env.assigner=etd"], f"env.assigner: dqn:{out}, a learned dispatcher, needs"),
        (["--set", "building.cars=3"], "a dispatcher of 2 cars (got 3)"),
    ]
    for extra, message in cases:
        assert main([*evaluate, *extra]) == 2
        assert message in capsys.readouterr().err
    overrides = dict(parse_assignment(a) for a in DISPATCHING[3::2])
    trained = payload["networks"][0]["low"]
    payload["networks"][0]["low"] = trained[:-1]  # as if trained on another observation
    size = f"trained on a dispatcher observation of {len(trained) - 1} values (got {len(trained)})"
    with pytest.raises(ConfigError, match=re.escape(size)):
        check_fits(payload, config_for(f"dqn:{out}", load_config("paper", overrides)), "dqn:run")
    bad = [
        (["--hp", "cars=random"], "--hp cars: must be a heuristic: naive, collective, eta"),
        (["--set", "building.hall_calls=conventional", "--set", "env.assigner=etd",
          "--hp", "cars=eta"], "env.assigner: learning the dispatcher (--hp cars) needs the"),
        ([], "env.assigner: egcs train learns the cars only"),
    ]  # fmt: skip
    for extra, message in bad:
        assert main(["train", *DISPATCHING, *extra, "--out", str(tmp_path / "x")]) == 2
        assert capsys.readouterr().err.startswith(f"error: {message}")


def test_the_dispatcher_network_assigns_and_explores_by_etd():
    """The greedy network's car is every passenger's car; an exploring dispatcher that
    follows its guide takes etd's car."""
    import egcs
    from baselines import make_policy, run_episode
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.policy import DQNPolicy
    from baselines.dqn.train import Run
    from egcs.assign import etd

    cfg = egcs.load_config("up_peak_dcs", {"env.assigner": "agent", "traffic.duration_s": 600.0})
    env = egcs.parallel_env(cfg)
    size = env.observation_space("dispatcher")["observation"].shape[0]
    favour_car_2 = constant_network([0.0, 0.0, 1.0, 0.0], size)
    policy = DQNPolicy(env, [favour_car_2], None, make_policy("eta", env))
    metrics = run_episode(env, policy, seed=1)
    assert metrics["delivered"] == metrics["passengers"] > 50
    assert set(env.sim.car_of) == {2}

    hp = DQNConfig(cars="eta", num_envs=2, hidden=(8,), buffer_size=100, guide_share=1.0)
    run = Run(cfg, hp)
    guided, chosen = 0, []
    for _ in range(40):
        expected = {
            b: etd(env.building, *env.building.registering)
            for b, env in enumerate(e.unwrapped for e in run.buildings)
            if env.building.registering is not None
        }
        actions = run.act(eps=1.0)
        assert {b: actions[b] for b in expected} == expected
        guided += len(expected)
        chosen += expected.values()
        run.env_step(actions)
    assert guided > 40 and len(set(chosen)) > 1  # etd spreads them over the cars


def test_the_lookahead_guide_takes_what_pays_later_on_a_copy_of_the_day():
    """One passenger will call the car from floor 8 in 30 s. Collective control parks the
    car at floor 1 until then; the lookahead guide, which plays each action and then
    collective on a copy of the day, sends it up (85 person-seconds over the next five
    minutes if it parks, as the day itself gives, 80 if it goes up) and leaves the
    building as it was."""
    import egcs
    from baselines import make_policy, run_episode
    from baselines.dqn.lookahead import LookaheadGuide
    from egcs.sim import Action

    env = egcs.parallel_env("paper")
    s = env.config.traffic.start_s
    day = {"passengers": [(s + 30.0, 8, 1, 75.0)], "start_s": s, "end_s": s + 300.0}
    parked = run_episode(env, make_policy("collective", env), options=day)["sum_total_s"]
    obs, infos = env.reset(options=day)
    guide = LookaheadGuide(env, "collective", horizon_s=300.0)
    car = env.cars[0]
    costs = {a: guide.cost_of({car: a}) for a in (Action.IDLE, Action.UP)}
    assert costs == {Action.IDLE: parked, Action.UP: 80.0} and parked == 85.0
    assert make_policy("collective", env).act(obs, infos) == {car: Action.IDLE}
    assert guide.act(obs, infos) == {car: Action.UP}
    assert (env.sim.time, env.sim.events, env.sim.n_waiting) == (s, 0, 0)
    # without foresight nobody is coming: every action costs nothing, and at the tie it
    # keeps collective's
    blind = LookaheadGuide(env, "collective", horizon_s=300.0, foresight=False)
    assert {a: blind.cost_of({car: a}) for a in (Action.IDLE, Action.UP)} == {
        Action.IDLE: 0.0,
        Action.UP: 0.0,
    }
    assert blind.act(obs, infos) == {car: Action.IDLE}
    # imagining a day that holds that one passenger, it prices each action as foresight
    # does; imagining it and an empty day, at half that
    from egcs.traffic import Passengers

    imagining = LookaheadGuide(env, "collective", horizon_s=300.0, foresight=False, futures=2)
    imagining.imagined = [Passengers.from_rows(day["passengers"])] * 2
    assert {a: imagining.cost_of({car: a}) for a in (Action.IDLE, Action.UP)} == costs
    imagining.imagined[1] = Passengers.from_rows([])
    assert {a: imagining.cost_of({car: a}) for a in (Action.IDLE, Action.UP)} == {
        Action.IDLE: 42.5,
        Action.UP: 40.0,
    }
    assert imagining.act(obs, infos) == {car: Action.UP}


def test_a_lookahead_guide_imagines_days_of_its_own_from_the_profile():
    """With ``futures`` the guide draws that many days from the traffic profile at each
    reset: the same for the same seed, never the day's own draw, new ones on the next
    reset; it needs foresight off."""
    import egcs
    from baselines.dqn.lookahead import LookaheadGuide
    from egcs.traffic import generate

    env = egcs.parallel_env("paper")
    guide = LookaheadGuide(env, "collective", 300.0, foresight=False, futures=2)
    guide.reset(seed=5)
    first = [day.time_s.tolist() for day in guide.imagined]
    own = generate(env.config, np.random.default_rng(5)).time_s.tolist()
    assert len(first) == 2 and first[0] != first[1] and own not in first
    guide.reset()
    assert [day.time_s.tolist() for day in guide.imagined] != first
    guide.reset(seed=5)
    assert [day.time_s.tolist() for day in guide.imagined] == first
    message = r"^LookaheadGuide futures: needs foresight off \(got 2\)$"
    with pytest.raises(egcs.ConfigError, match=message):
        LookaheadGuide(env, "collective", 300.0, futures=2)


def test_lookahead_needs_a_heuristic_guide_and_learned_cars(tmp_path, capsys):
    out = tmp_path / "x"
    hp = ["--hp", "lookahead_s=60", "--hp", "guide="]
    assert main(["train", *SMALL, "--out", str(out), *hp]) == 2
    message = "looks ahead over a heuristic --hp guide (naive, collective, eta), with no --hp cars"
    assert capsys.readouterr().err == f"error: --hp lookahead_s: {message} (got 60.0)\n"
    assert not out.exists()


def test_a_learned_guide_plays_an_earlier_runs_policy_on_the_cars_observations(tmp_path):
    """With ``--hp guide=dqn:RUN`` an exploring car that follows its guide takes what the
    earlier run's greedy policy takes on the building's own observations."""
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.policy import DQNPolicy
    from baselines.dqn.train import Run
    from egcs.config import parse_assignment

    first = tmp_path / "first"
    assert train(first, "shared", 200) == 0
    cfg = egcs.load_config("paper", dict(map(parse_assignment, SMALL[3::2])))
    hp = DQNConfig(num_envs=2, hidden=(8,), buffer_size=10, guide_share=1.0)
    run = Run(cfg, hp.replace({"guide": f"dqn:{first}"}))
    assert all(isinstance(guide, DQNPolicy) for guide in run.guides)
    earlier = DQNPolicy.load(first, run.buildings[0])

    def expected():
        actions = []
        for b, building in enumerate(run.buildings):
            cars = list(enumerate(run.learned, start=b * run.n_learned))
            infos = {agent: {"deciding": bool(run.deciding[j])} for j, agent in cars}
            actions.append(earlier.act(building.unwrapped._observations(), infos))
        return actions

    assert choices_following_the_guide(run, 60, expected) > 5
    with pytest.raises(egcs.ConfigError, match=r"^--hp guide: a learned dispatcher \(--hp cars\)"):
        hp.replace({"cars": "eta", "guide": f"dqn:{first}"}).check()


def choices_following_the_guide(run, steps: int, expected) -> int:
    """Play ``steps`` vector steps of ``run`` with every deciding car exploring and
    following its guide; each car's action must be allowed by the learner's mask and be
    ``expected()[building copy][car]`` (taken before the step). Returns how many of those
    decisions had a choice."""
    choices = 0
    for _ in range(steps):
        wanted = expected()
        actions = run.act(eps=1.0)
        for j in np.flatnonzero(run.deciding):
            b, car = divmod(j, run.n_learned)
            assert run.mask[j][actions[j]] and actions[j] == wanted[b][run.learned[car]]
            choices += int(run.mask[j].sum() > 1)
        run.env_step(actions)
    return choices


def test_a_lookahead_guide_chooses_within_the_learners_masks():
    """With ``lookahead_s``, an exploring car that follows its guide takes the guide's
    choice among the actions the learner's own mask (the parking rule included) allows."""
    import egcs
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.lookahead import LookaheadGuide
    from baselines.dqn.train import Run

    cfg = egcs.load_config("office_4car")
    hp = DQNConfig(num_envs=2, hidden=(8,), buffer_size=10, guide_share=1.0, lookahead_s=60.0)
    run = Run(cfg, hp)
    assert all(isinstance(guide, LookaheadGuide) for guide in run.guides)

    def expected():
        return [guide.act(*run.guide_view(b)) for b, guide in enumerate(run.guides)]

    assert choices_following_the_guide(run, 30, expected) > 20
