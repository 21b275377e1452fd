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

from egcs.config import fail

FORMAT = "egcs-dqn/2"  # model.pt
STATE_FORMAT = "egcs-dqn-state/6"  # state.pt: the pickled run, whose classes change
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
