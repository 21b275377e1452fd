"""The learner's one rule on top of the env's constrained mask, read from observations.

An empty car at rest may park (IDLE) only while no hall button is lit: a greedy learner
otherwise finds parking-while-people-wait loops early in training. The rule reads the
``group`` observation alone (load, motion and hall buttons), so the trained policy keeps
deciding from observations and masks only, behind any wrapper.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from egcs.sim import Action


class QuietParking:
    """Narrows a batch of action masks by the parking rule, from the observations laid out
    as ``layout`` (the ``group`` encoding's element names)."""

    def __init__(self, layout: Sequence[str], floors: int) -> None:
        index = {name: i for i, name in enumerate(layout)}
        try:
            self.load = index["load"]
            self.moving = [index["moving_up"], index["moving_down"]]
            self.halls = [
                index[f"hall_{d}_{k}"] for d in ("up", "down") for k in range(1, floors + 1)
            ]
        except KeyError as missing:
            raise ValueError(
                f"QuietParking: needs the group observation (got no {missing})"
            ) from None

    def __call__(self, obs: np.ndarray, masks: np.ndarray) -> np.ndarray:
        """``masks`` (bool, one row per observation) without IDLE for an empty car at rest
        while a hall button is lit; a row left with nothing allowed keeps its own mask."""
        parked = (obs[:, self.load] == 0) & ~obs[:, self.moving].any(axis=1)
        parked &= obs[:, self.halls].any(axis=1)
        out = masks.astype(bool)  # a copy
        out[parked, Action.IDLE] = False
        empty = ~out.any(axis=1)
        out[empty] = masks[empty]
        return out
