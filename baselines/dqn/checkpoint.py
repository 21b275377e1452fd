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

from baselines.dqn.config import recorded_hyperparameters
from egcs.config import ConfigError, fail, load_config

FORMAT = "egcs-dqn/2"  # model.pt
STATE_FORMAT = "egcs-dqn-state/8"  # state.pt: the pickled run, whose classes change
MODEL, STATE, LOG = "model.pt", "state.pt", "log.csv"


def versions() -> dict[str, str]:
    """What a run was trained with: the packages, and the processor with the kernels torch
    picks for it (``x86_64 AVX2, AMD EPYC``). Float results differ between kernels, so the
    same code and settings train the same networks bit for bit only on the same ``cpu``."""
    import egcs

    return {
        "egcs": egcs.__version__,
        "torch": str(torch.__version__),
        "numpy": np.__version__,
        "python": platform.python_version(),
        "cpu": f"{platform.machine()} {torch.backends.cpu.get_cpu_capability()}, {cpu_model()}",
    }


def cpu_model() -> str:
    """The processor's model name (Linux's ``/proc/cpuinfo``; elsewhere what ``platform``
    knows, or ``unknown``)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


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


#: What an ensemble's runs share besides their hyperparameters.
SETTINGS = ("algo", "cars", "config", "observation", "layout")


def flat(settings: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``settings`` with its nested dicts spread into dotted keys (``config.env.reward``),
    so that a difference is named by the one field that differs."""
    out: dict[str, Any] = {}
    for key, value in settings.items():
        if isinstance(value, dict):
            out.update(flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def ensemble(payloads: list[dict[str, Any]]) -> dict[str, Any]:
    """One ``model.pt`` payload of several runs trained alike but for their seeds: its
    networks are theirs, run after run, played as the mean of their Q-values; its
    ``members`` record each run's seed, kept step and ``versions`` (what trained it); the
    rest is the first run's, but ``versions``, which are the joining's. Runs that differ in
    anything else they record (a hyperparameter an older file lacks as it was trained:
    ``recorded_hyperparameters``) are one :class:`ConfigError` line."""
    if len(payloads) < 2:
        raise fail("ensemble", "needs two runs or more", len(payloads))
    for payload in payloads:
        if "distilled_from" in payload:
            seeds = [m["seed"] for m in payload["distilled_from"]]
            raise fail(
                "ensemble", "a distilled network; join the runs it was distilled from", seeds
            )

    def settings(payload: dict[str, Any]) -> dict[str, Any]:
        hp = recorded_hyperparameters(payload)
        shared = {k: payload[k] for k in SETTINGS if k in payload}
        shared["config"] = load_config(payload["config"]).to_dict()  # older: defaults filled in
        return {**flat(shared), **hp, "seed": None}

    first = settings(payloads[0])
    for other in map(settings, payloads[1:]):
        # a setting besides the hyperparameters that an older file lacks is not compared
        differs = sorted(key for key in first.keys() & other.keys() if first[key] != other[key])
        if differs:
            key = differs[0]
            raise ConfigError(
                f"ensemble: its runs must differ only in their seed "
                f"(got {key} {first[key]!r} and {other[key]!r})"
            )
    members = [m for p in payloads for m in p.get("members", [member(p)])]
    seeds = [m["seed"] for m in members]
    if len(set(seeds)) < len(seeds):
        raise fail("ensemble", "its runs must have different seeds", seeds)
    networks = [state for p in payloads for state in p["networks"]]
    return {**payloads[0], "members": members, "networks": networks, "versions": versions()}


def halved(key: str) -> bool:
    """Whether :func:`compact` stores a network's ``key`` in half precision: its weights
    and biases, not its input scaling (``low``, ``span``)."""
    return key.endswith(("weight", "bias"))


def compact(payload: dict[str, Any]) -> dict[str, Any]:
    """``payload`` as the package ships it: its networks' weights and biases in half
    precision (float16, half the bytes; ``load_state_dict`` reads them into float32
    networks), the input scaling as it was."""

    def half(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {k: v.half() if halved(k) else v for k, v in state.items()}

    return {**payload, "networks": [half(state) for state in payload["networks"]]}


def member(payload: dict[str, Any]) -> dict[str, Any]:
    """What an ensemble records of one run: its seed, the step its networks were kept and
    what it was trained with (its ``versions``)."""
    seed = payload["hyperparameters"]["seed"]
    return {"seed": seed, "step": payload["step"], "versions": payload["versions"]}
