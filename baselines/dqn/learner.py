"""The learner: the Q-networks, their Polyak targets and Adam optimizers, and the gradient
step on a sampled batch, run in the trainer's process or in a process of its own.

The trainer hands a gradient step's batches over with ``start`` and collects its result
with ``finish``. ``Learner`` does the step inside ``finish``. ``LearnerProcess`` does it
in a child process from ``start`` on, while the trainer acts and steps the buildings, so
that learning and simulating share two cores. Given the same batches, and acting on the
same weights in between (those from before the step), both train the same networks to
the bit.
"""

from __future__ import annotations

import contextlib
import copy
import signal
import sys
import traceback
import types
from collections.abc import Callable
from typing import Any, NamedTuple, NoReturn

import numpy as np
import torch
import torch.multiprocessing as mp

from baselines.dqn.network import QNetwork, soft_update, td_update
from egcs.config import Config, ConfigError, fail

#: A batch of transitions, as ``ReplayBuffer.sample`` keys them, as tensors.
Batch = dict[str, torch.Tensor]
#: What a gradient step gives back: the last network's loss and mean Q of the taken
#: actions, and each network's absolute TD errors on its batch (``Learner.update``).
Update = tuple[float, float, dict[int, np.ndarray]]


class StepSettings(NamedTuple):
    """What one gradient step takes besides its batches (``Learner.update``)."""

    margin_weight: float  # of the margin loss beside the TD loss
    learning_rate: float  # Adam's step size


class Learner:
    """The networks (one shared, or one per car) and what trains them.

    Arguments: ``networks`` the online Q-networks; ``max_grad_norm`` the clipping norm;
    ``tau`` the Polyak rate per gradient step; ``margin`` DQfD's margin
    (``baselines.dqn.network.margin_loss``). Each step brings its own margin weight and
    learning rate (:class:`StepSettings`)."""

    def __init__(
        self,
        networks: list[QNetwork],
        max_grad_norm: float,
        tau: float,
        margin: float,
    ) -> None:
        self.q = networks
        self.q_target = [copy.deepcopy(q) for q in networks]
        # no learning rate here: each step sets its own (StepSettings)
        self.optimizers = [torch.optim.Adam(q.parameters(), foreach=True) for q in networks]
        self.max_grad_norm, self.tau, self.margin = max_grad_norm, tau, margin
        self.pending: tuple[dict[int, Batch], StepSettings] | None = None

    def update(self, batches: dict[int, Batch], settings: StepSettings) -> Update:
        """One gradient step of network ``k`` on ``batches[k]`` for each key, with
        ``settings``' margin weight and learning rate; returns the last one's loss and mean
        Q of the taken actions, and each batch's absolute TD errors by ``k``."""
        loss = mean_q = float("nan")
        td_errors = {}
        for k, batch in batches.items():
            q, target, optimizer = self.q[k], self.q_target[k], self.optimizers[k]
            for group in optimizer.param_groups:
                group["lr"] = settings.learning_rate
            loss, mean_q, td_errors[k] = td_update(
                q, target, optimizer, batch, self.max_grad_norm, self.margin, settings.margin_weight
            )
            soft_update(target, q, self.tau)
        return loss, mean_q, td_errors

    def start(self, batches: dict[int, Batch], settings: StepSettings) -> None:
        """Take the batches of one gradient step (done by ``finish``)."""
        self.pending = (batches, settings)

    def finish(self) -> Update | None:
        """Do the started gradient step; its ``Update``, or None if none was started."""
        if self.pending is None:
            return None
        batches, settings = self.pending
        self.pending = None
        return self.update(batches, settings) if batches else None

    def state(self) -> dict[str, list[dict[str, Any]]]:
        """The targets' and optimizers' state (the online networks are the caller's)."""
        return {
            "q_target": [t.state_dict() for t in self.q_target],
            "optimizers": [o.state_dict() for o in self.optimizers],
        }

    def load(self, state: dict[str, list[dict[str, Any]]]) -> None:
        for target, saved in zip(self.q_target, state["q_target"], strict=True):
            target.load_state_dict(saved)
        for optimizer, saved in zip(self.optimizers, state["optimizers"], strict=True):
            optimizer.load_state_dict(saved)


class LearnerProcess:
    """``learner``'s gradient steps in a child process (``spawn``), overlapped with acting
    and stepping the buildings.

    The online networks' weights live in shared memory: the child writes them, and
    ``finish`` copies them into ``actors``, the trainer's own networks, so that acting never
    reads weights being written. Between gradient steps the child also plays held-out
    days (``start_playing``), so evaluations use both cores too. Batches travel through
    shared tensors shaped like ``batch_like`` (one set per network), messages through a
    pipe. The targets and optimizers the child steps are its own: ``sync`` copies them
    into ``learner`` (for checkpoints). ``close`` stops the child. ``threads``: torch's
    CPU threads in it."""

    def __init__(self, learner: Learner, batch_like: Batch, threads: int) -> None:
        self.learner = learner
        for q in learner.q:
            q.share_memory()
        self.actors = [copy.deepcopy(q) for q in learner.q]
        self.batches = [
            {key: torch.zeros_like(v).share_memory_() for key, v in batch_like.items()}
            for _ in learner.q
        ]
        self.started = False
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        # The child's learner: the online networks themselves, its own copies of the
        # targets and optimizers (sending the trainer's would move them to shared memory).
        online = {id(x): x for q in learner.q for x in (q, *q.parameters(), *q.buffers())}
        args = (copy.deepcopy(learner, online), child, self.batches, threads)
        self.process = ctx.Process(target=serve, args=args, daemon=True)
        start_without_main(self.process)
        child.close()
        self.receive()  # ready: torch imported, so no gradient step waits for that

    def start(self, batches: dict[int, Batch], settings: StepSettings) -> None:
        """Hand the child one gradient step per network in ``batches``; returns at once."""
        if not batches:
            return
        self.require_idle("update")  # the child may still read the shared batches
        for k, batch in batches.items():
            for key, value in batch.items():
                self.batches[k][key].copy_(value)
        self.send("update", list(batches), settings)
        self.started = True

    def finish(self) -> Update | None:
        """Wait for the started gradient step; its ``Update``, or None if none was
        started. ``actors`` then hold the new weights."""
        if not self.started:
            return None
        self.started = False
        result = self.receive()
        with torch.no_grad():
            for actor, q in zip(self.actors, self.learner.q, strict=True):
                for a, p in zip(actor.parameters(), q.parameters(), strict=True):
                    a.copy_(p)
        return result

    def sync(self) -> None:
        """Copy the child's targets and optimizers into ``learner`` (between steps)."""
        self.require_idle("state")
        self.send("state")
        self.learner.load(copy.deepcopy(self.receive()))  # not the pipe's shared tensors

    def start_playing(self, config: Config, make: Callable[[Any], Any], seeds: list[int]) -> None:
        """Have the child play ``make(env)``'s policy on the days ``seeds`` (between
        gradient steps; ``make`` must pickle)."""
        self.require_idle("play")
        self.send("play", config, make, seeds)

    def finish_playing(self) -> list[dict[str, Any]]:
        """The metrics of the days handed over by ``start_playing``."""
        return self.receive()

    def require_idle(self, kind: str) -> None:
        if self.started:
            raise RuntimeError(f"the learner process is busy: {kind} must wait for finish()")

    def send(self, kind: str, *args: Any) -> None:
        try:
            self.conn.send((kind, args))
        except OSError:
            self.died()

    def receive(self) -> Any:
        """The child's answer; its ConfigError is raised here, and any other error with
        the child's traceback."""
        try:
            kind, payload = self.conn.recv()
        except (EOFError, OSError):
            self.died()
        if kind == "error":
            if isinstance(payload, ConfigError):
                raise payload
            raise RuntimeError(f"in the learner process:\n{payload}")
        return payload

    def died(self) -> NoReturn:
        self.process.join(timeout=1)
        raise fail("egcs train", "the learner process died", self.process.exitcode) from None

    def close(self) -> None:
        """Stop the child (it also stops by itself when the pipe closes)."""
        with contextlib.suppress(OSError):  # the child may be gone already
            self.conn.send(("stop", ()))
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.kill()
        self.conn.close()


def start_without_main(process: Any) -> None:
    """Start a ``spawn`` process that imports only what its target needs, never the
    caller's ``__main__``: a script that trains without an ``if __name__ == "__main__"``
    guard would otherwise run again in it (spawn re-imports ``__main__`` by its file)."""
    main = sys.modules["__main__"]
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        process.start()
    finally:
        sys.modules["__main__"] = main


def serve(learner: Learner, conn: Any, batches: list[Batch], threads: int) -> None:
    """The child's loop: gradient steps, state and held-out days on request, until told
    to stop. Ctrl-C is the trainer's to handle: it stops the child."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from baselines.policy import play_days

    torch.set_num_threads(threads)
    conn.send(("ok", None))
    while True:
        try:
            kind, args = conn.recv()
        except EOFError:  # the trainer is gone
            return
        try:
            if kind == "update":
                reply: Any = learner.update({k: batches[k] for k in args[0]}, args[1])
            elif kind == "state":
                reply = learner.state()
            elif kind == "play":
                reply = play_days(*args)
            else:
                return
        except Exception as exc:  # noqa: BLE001 - reported to the trainer, which raises it
            conn.send(("error", exc if isinstance(exc, ConfigError) else traceback.format_exc()))
            return
        conn.send(("ok", reply))
