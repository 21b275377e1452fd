"""How the shipped models play against the same networks stored in more precision.

For each target (``benchmarks/learning.py``'s ``TARGETS``) it compares the shipped model
``dqn:NAME`` (compact: ``baselines.dqn.checkpoint.compact``) with a reference copy of it:
the model ``learning.py --train --out REFERENCE`` ships from ``REFERENCE/NAME`` (its
``model.pt``, or ``distilled.pt`` for a target with ``distill``: the same networks in
float32) or ``REFERENCE/NAME.pt`` (an earlier shipped file), which must
hold the networks the shipped file compacts (else one error line). It prints
both files' sizes; on the days ``--agree-seeds``, at every decision with a choice of
actions in the shipped model's own play, how often the reference would decide otherwise
(``agreement.py``); and on the days ``--seeds`` (the validation days 900-929 by default,
apart from the results table's 0-9), each one's means over the days of the target's
metric and of each day's worst wait, played on its own.

    python benchmarks/compaction.py --reference runs/models [--targets paper,up_peak]
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import torch
from agreement import compared
from learning import TARGETS, model_of, target_names
from retrained import metric_of

import egcs
from baselines.dqn.checkpoint import compact, load_model, model_file
from baselines.evaluate import evaluate, parse_seeds
from baselines.policy import check_policy_name, checkpoint_path
from egcs.config import fail


def reference_file(folder: Path, name: str) -> Path:
    """The model ``learning.py --train`` ships from ``folder/name`` (a run folder), else
    ``folder/name.pt``."""
    run = folder / name
    return model_file(model_of(run, TARGETS[name])) if run.is_dir() else folder / f"{name}.pt"


def same_networks(shipped: dict, reference: dict) -> bool:
    """Whether ``shipped`` is ``reference`` compacted: the same kept networks."""

    def kept(payload: dict) -> tuple[list[tuple[int, int]], int]:
        """Its runs' seeds and kept steps (not what trained them), and its own step."""
        return [(m["seed"], m["step"]) for m in payload.get("members", [])], payload["step"]

    same_steps = kept(shipped) == kept(reference)
    ours, theirs = shipped["networks"], compact(reference)["networks"]
    return (
        same_steps
        and len(ours) == len(theirs)
        and all(
            a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
            for a, b in zip(ours, theirs, strict=True)
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", required=True, help="a folder of NAME/ runs or NAME.pt")
    parser.add_argument("--targets", default=",".join(TARGETS))
    parser.add_argument("--agree-seeds", default="900:902")
    parser.add_argument("--seeds", default="900:930")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    try:
        names = target_names(args.targets)
        agree_seeds = parse_seeds(args.agree_seeds, "--agree-seeds")
        seeds = parse_seeds(args.seeds)
        references = {name: reference_file(Path(args.reference), name) for name in names}
        buildings = {name: TARGETS[name].building() for name in names}
        for name, path in references.items():
            if not path.is_file():
                raise fail("--reference", f"no {path.name} in a run folder or as a file", str(path))
            if not same_networks(load_model(checkpoint_path(f"dqn:{name}")), load_model(path)):
                raise fail("--reference", f"holds other networks than dqn:{name}", str(path))
            check_policy_name(f"dqn:{path}", buildings[name])
    except egcs.ConfigError as exc:
        parser.exit(2, f"error: {exc}\n")
    print(
        f"{platform.machine()}, Python {platform.python_version()}, egcs compiled: {egcs.compiled}"
    )
    print(
        f"decisions with a choice on days {agree_seeds[0]}-{agree_seeds[-1]}, and those where "
        f"the reference differs; means over days {seeds[0]}-{seeds[-1]} of the target's "
        f"metric and of each day's worst wait"
    )
    print(
        f"{'target':26} {'metric':22} {'file':9} {'bytes':>9} {'choices':>8} {'differ':>7} "
        f"{'metric':>9} {'max wait s':>11}"
    )
    for name in names:
        cfg, metric = buildings[name], metric_of(name)
        shipped, reference = f"dqn:{name}", f"dqn:{references[name]}"
        seen = compared(cfg, shipped, reference, agree_seeds)
        choices, apart = sum(seen.states.values()), sum(seen.differ.values())
        policies = [shipped, reference]
        results, _ = evaluate(cfg, policies, seeds, workers=args.workers, progress=False)
        for label, policy in (("shipped", shipped), ("reference", reference)):
            size = checkpoint_path(policy).stat().st_size
            mean = results["policies"][policy]["mean"]  # over the days
            counts = f"{choices:8} {apart:7}" if policy == shipped else f"{'':8} {'':7}"
            print(
                f"{name:26} {metric:22} {label:9} {size:9} {counts} "
                f"{mean[metric]:9.2f} {mean['max_wait_s']:11.1f}"
            )


if __name__ == "__main__":
    main()
