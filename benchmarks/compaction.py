"""How the shipped models play against the same networks stored in more precision.

For each target (``benchmarks/learning.py``'s ``TARGETS``) it compares the shipped model
``dqn:NAME`` (compact: ``baselines.dqn.checkpoint.compact``) with a reference copy of it,
``REFERENCE/NAME/model.pt`` (a run folder of ``learning.py --train --out REFERENCE``: the
same networks in float32) or ``REFERENCE/NAME.pt`` (an earlier shipped file). It prints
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

from agreement import Compared
from learning import TARGETS, target_names
from retrained import metric_of

import egcs
from baselines import make_policy, run_episode
from baselines.dqn.checkpoint import model_file
from baselines.evaluate import evaluate, parse_seeds
from baselines.policy import checkpoint_path, config_for
from egcs.config import fail


def reference_file(folder: Path, name: str) -> Path:
    """``folder/name``'s ``model.pt`` (a run folder), else ``folder/name.pt``."""
    run = folder / name
    return model_file(run) if run.is_dir() else folder / f"{name}.pt"


def differ(cfg: egcs.Config, shipped: str, reference: str, seeds: list[int]) -> tuple[int, int]:
    """Decisions with a choice in ``shipped``'s play of ``seeds``, and those of them where
    ``reference`` would have decided otherwise."""
    env = egcs.parallel_env(config_for(shipped, cfg))
    seen = Compared(env, make_policy(shipped, env, seeds[0]), make_policy(reference, env, seeds[0]))
    for seed in seeds:
        run_episode(env, seen, seed)
    return sum(seen.states.values()), sum(seen.differ.values())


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
        references = {name: reference_file(Path(args.reference), name) for name in names}
        for path in references.values():
            if not path.is_file():
                raise fail("--reference", f"no {path.name} in a run folder or as a file", str(path))
    except egcs.ConfigError as exc:
        parser.exit(2, f"error: {exc}\n")
    agree_seeds, seeds = parse_seeds(args.agree_seeds), parse_seeds(args.seeds)
    print(
        f"{platform.machine()}, Python {platform.python_version()}, egcs compiled: {egcs.compiled}"
    )
    print(
        f"decisions with a choice on days {args.agree_seeds}, and where the reference "
        f"differs; means over days {args.seeds} of the target's metric and the worst wait"
    )
    print(
        f"{'target':26} {'metric':22} {'file':9} {'bytes':>9} {'choices':>8} {'differ':>7} "
        f"{'metric':>9} {'max wait s':>11}"
    )
    for name in names:
        target, metric = TARGETS[name], metric_of(name)
        cfg = egcs.load_config(target.config, target.settings)
        shipped, reference = f"dqn:{name}", f"dqn:{references[name]}"
        choices, apart = differ(cfg, shipped, reference, agree_seeds)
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
