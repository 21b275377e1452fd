"""The Q-network and its TD update (double DQN over legal actions, Huber loss)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
import torch
from gymnasium import spaces
from torch import nn

from egcs.config import fail


class OtherCars(NamedTuple):
    """Where an observation holds the other cars' blocks: ``count`` blocks of ``width``
    features each, one after another from index ``start``."""

    start: int
    count: int
    width: int

    @classmethod
    def of(cls, layout: Sequence[str]) -> OtherCars | None:
        """The other cars' blocks in a ``group`` layout (``other_J_FEATURE``, J = 1..n-1,
        each block the car's own features in order), or None where there are none."""
        at = [i for i, name in enumerate(layout) if name.startswith("other_")]
        if not at:
            return None
        width = sum(name.startswith("other_1_") for name in layout)
        blocks = cls(at[0], len(at) // width, width)
        expected = [f"other_{j}_{x}" for j in range(1, blocks.count + 1) for x in layout[:width]]
        if layout[blocks.start : blocks.start + len(at)] != expected:
            raise ValueError(f"the other cars' blocks are not one after another: {layout}")
        return blocks


class QNetwork(nn.Module):
    """An MLP from an observation to one Q-value per action. The observation is first
    scaled to [0, 1] with the observation space's bounds (kept as buffers). With
    ``dueling`` the head splits into a state value and action advantages (Wang et al.
    2016): in a lift the value of a state (how many people wait) dwarfs the differences
    between actions, and the split lets the net learn those differences directly.

    With ``others`` the other cars' blocks do not enter the MLP as they are: one layer
    (``embed_units`` ReLU units, the same weights for every other car)
    encodes each, and the MLP reads the sum of the codes (Deep Sets, Zaheer et al.
    2017). The other cars are then a set, as they are in the building: which of them is
    listed first does not change Q, and what one learns about a car serves every slot."""

    def __init__(
        self,
        low: np.ndarray,
        high: np.ndarray,
        n_actions: int,
        hidden: tuple[int, ...],
        dueling: bool = False,
        others: OtherCars | None = None,
        embed_units: int = 0,
    ):
        super().__init__()
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32))
        span = np.where(high > low, high - low, 1.0)
        self.register_buffer("span", torch.as_tensor(span, dtype=torch.float32))
        self.others = others
        self.embed = None
        size = len(low)
        if others is not None:
            self.embed = nn.Sequential(nn.Linear(others.width, embed_units), nn.ReLU())
            size += embed_units - others.count * others.width
        layers: list[nn.Module] = []
        for width in hidden:
            layers += [nn.Linear(size, width), nn.ReLU()]
            size = width
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(size, n_actions)
        self.value = nn.Linear(size, 1) if dueling else None

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = (obs - self.low) / self.span
        if self.others is not None:
            start, count, width = self.others
            end = start + count * width
            codes = self.embed(x[:, start:end].reshape(len(x), count, width)).sum(dim=1)
            x = torch.cat([x[:, :start], x[:, end:], codes], dim=1)
        h = self.body(x)
        q = self.head(h)
        if self.value is None:
            return q
        return self.value(h) + q - q.mean(dim=1, keepdim=True)


def q_network(
    space: spaces.Box, n_actions: int, hp: Mapping[str, Any], layout: Sequence[str]
) -> QNetwork:
    """The network ``hp`` (:class:`~baselines.dqn.config.DQNConfig`'s fields) describes
    for observations in ``space``, laid out as ``layout``: what training builds and what
    a checkpoint is loaded into."""
    embed = hp["other_cars_embed"]
    others = OtherCars.of(layout) if embed else None
    if embed and others is None:
        raise fail("--hp other_cars_embed", "needs a group observation of two cars or more", embed)
    hidden, dueling = tuple(hp["hidden"]), hp["dueling"]
    return QNetwork(space.low, space.high, n_actions, hidden, dueling, others, embed)


class MeanQ(nn.Module):
    """An ensemble: the mean of its members' Q-values (networks trained alike from other
    seeds), over which a greedy choice averages out some of each member's errors."""

    def __init__(self, members: list[nn.Module]) -> None:
        super().__init__()
        self.members = nn.ModuleList(members)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.stack([q(obs) for q in self.members]).mean(dim=0)


def masked_argmax(q: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The best legal action per row."""
    return q.masked_fill(~mask, -torch.inf).argmax(dim=1)


def td_targets(q: QNetwork, q_target: QNetwork, batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """``R + γ^dt · Q_target(s', argmax_{legal a'} Q(s', a'))``; ``discount`` is 0 after
    a termination, so those targets are ``R`` alone."""
    with torch.no_grad():
        best = masked_argmax(q(batch["next_obs"]), batch["next_mask"])
        value = q_target(batch["next_obs"]).gather(1, best[:, None]).squeeze(1)
        return batch["reward"] + batch["discount"] * value


def margin_loss(q_all: torch.Tensor, batch: dict[str, torch.Tensor], margin: float):
    """DQfD's large-margin loss (Hester et al. 2018) on the guided transitions: the guide's
    action must beat every other allowed action by ``margin``, i.e. the mean of
    ``max_a [Q(s, a) + margin·(a ≠ a_guide)] - Q(s, a_guide)`` over allowed ``a``."""
    guided = batch["guided"]
    if not guided.any():
        return q_all.new_zeros(())
    q, action, mask = q_all[guided], batch["action"][guided], batch["mask"][guided]
    bonus = torch.full_like(q, margin).scatter(1, action[:, None], 0.0)
    best = (q + bonus).masked_fill(~mask, -torch.inf).max(dim=1).values
    return (best - q.gather(1, action[:, None]).squeeze(1)).mean()


def td_update(
    q: QNetwork,
    q_target: QNetwork,
    optimizer: torch.optim.Optimizer,
    batch: dict[str, torch.Tensor],
    max_grad_norm: float,
    margin: float = 0.0,
    margin_weight: float = 0.0,
) -> tuple[float, float, np.ndarray]:
    """One gradient step of the Huber TD loss (each row's weighted by ``batch["weight"]``
    if the batch has one, prioritized replay's importance weights), plus ``margin_weight``
    × :func:`margin_loss` if asked; returns (loss, mean Q of the taken actions, each row's
    absolute TD error before the step)."""
    target = td_targets(q, q_target, batch)
    q_all = q(batch["obs"])
    q_taken = q_all.gather(1, batch["action"][:, None]).squeeze(1)
    if "weight" in batch:
        rows = nn.functional.smooth_l1_loss(q_taken, target, reduction="none")
        loss = (batch["weight"] * rows).mean()
    else:  # the plain mean, so that uniform replay trains bit for bit as it always did
        loss = nn.functional.smooth_l1_loss(q_taken, target)
    if margin_weight:
        loss = loss + margin_weight * margin_loss(q_all, batch, margin)
    optimizer.zero_grad()
    loss.backward()
    nn.utils.clip_grad_norm_(q.parameters(), max_grad_norm)
    optimizer.step()
    td_error = (q_taken.detach() - target).abs().numpy()
    return float(loss.detach()), float(q_taken.detach().mean()), td_error


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Polyak averaging: ``target ← (1 - tau)·target + tau·source``."""
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters(), strict=True):
            t.lerp_(s, tau)
