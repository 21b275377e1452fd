"""What a change saves, in instructions rather than seconds: valgrind's callgrind counts
the same for the same code and inputs whatever else the machine is doing, where this
VM's wall timings drift by ±25 % from run to run and by more from day to day.

Each revision is checked out in a temporary git worktree; or, with ``--python``, each
interpreter runs the egcs installed in its environment (a compiled build, say). Each
episode workload is counted twice under callgrind, once whole and once stopping after
its set-up (imports, config, env and policy), and the difference is the episode's
instructions; ``egcs simulate`` is counted as a whole process, start to exit. Every run
is made once without valgrind first, so that byte-compiling is not counted, and with a
fixed ``PYTHONHASHSEED``, so that string hashing does not move the count.

    python benchmarks/instructions.py REV [REV ...]   # e.g. a6048ba HEAD
    python benchmarks/instructions.py --python OLD/bin/python NEW/bin/python

Needs ``valgrind`` (Debian's package) and a git checkout; a workload takes about a
minute under callgrind.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: name -> (config, overrides, policy, reset options, through the step API)
WORKLOADS = {
    "paper day, naive, run_episode": ("paper", None, "naive", None, False),
    "heavy_day day, naive, run_episode": ("heavy_day", None, "naive", None, False),
    "office_4car day, eta, run_episode": ("office_4car", None, "eta", None, False),
    "office_4car 08:00-09:00, naive, reset/step": (
        "office_4car",
        None,
        "naive",
        {"start_s": 28800.0, "end_s": 32400.0},
        True,
    ),
}

#: The whole process of ``egcs simulate`` (nothing subtracted).
PROCESS = "egcs simulate heavy_day naive, whole process"
SIMULATE = (
    "from egcs.cli import main; main(['simulate', '--config', 'heavy_day', '--policy', 'naive'])"
)

#: Run inside the revision's checkout: set up, then play the episode unless told not to.
SNIPPET = """
import sys
import egcs
from baselines import make_policy, run_episode
config, overrides, policy, options, step = {workload!r}
env = egcs.parallel_env(config, overrides=overrides)
player = make_policy(policy, env, seed=0)
if sys.argv[1] == "play":
    if step:
        obs, infos = env.reset(seed=0, options=options)
        while env.agents:
            obs, _, _, _, infos = env.step(player.act(obs, infos))
    else:
        run_episode(env, player, seed=0, options=options)
"""


def instructions(python: str, cwd: Path, code: str, *args: str) -> int:
    """Instructions callgrind counts for one run of ``python -c code args`` in ``cwd``."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPATH")
    }
    env["PYTHONHASHSEED"] = "0"  # string hashing varies the count by about 1 % otherwise
    command = [python, "-c", code, *args]
    subprocess.run(command, env=env, check=True, cwd=cwd, capture_output=True)  # byte-compile
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp, "callgrind.out")
        grind = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *command]
        result = subprocess.run(grind, env=env, check=True, cwd=cwd, capture_output=True)
    found = re.search(rb"Collected : (\d+)", result.stderr)
    if found is None:
        raise SystemExit(f"instructions: callgrind printed no count (got {result.stderr[-200:]!r})")
    return int(found.group(1))


def counts(python: str, cwd: Path) -> dict[str, int]:
    """Every workload's instructions with the egcs ``python`` imports from ``cwd``."""
    found = {}
    for name, workload in WORKLOADS.items():
        code = SNIPPET.format(workload=workload)
        play = instructions(python, cwd, code, "play")
        found[name] = play - instructions(python, cwd, code, "setup")
    found[PROCESS] = instructions(python, cwd, SIMULATE)
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revs", nargs="*", help="git revisions to count")
    parser.add_argument("--python", nargs="+", default=[], help="interpreters to count")
    args = parser.parse_args()
    if bool(args.revs) == bool(args.python):
        parser.error("name git revisions or --python interpreters, not both")
    columns: list[tuple[str, dict[str, int]]] = []
    for rev in args.revs:
        with tempfile.TemporaryDirectory() as tmp:
            checkout = Path(tmp, "checkout")
            git = ["git", "-C", str(REPO), "worktree"]
            subprocess.run([*git, "add", "--detach", str(checkout), rev], check=True)
            try:
                columns.append((rev, counts(sys.executable, checkout)))
            finally:
                subprocess.run([*git, "remove", "--force", str(checkout)], check=True)
    for k, python in enumerate(args.python, 1):
        with tempfile.TemporaryDirectory() as away:  # no checkout on sys.path
            columns.append((f"python {k}", counts(python, Path(away))))
    for k, python in enumerate(args.python, 1):
        print(f"python {k}: {python}")
    print("\nmillions of instructions (callgrind; episodes with set-up subtracted)")
    print(f"{'workload':<44}" + "".join(f" {label:>12}" for label, _ in columns) + "   change")
    for name in [*WORKLOADS, PROCESS]:
        row = [found[name] for _, found in columns]
        change = f"{100 * (row[-1] / row[0] - 1):+7.1f} %" if len(row) > 1 else ""
        print(f"{name:<44}" + "".join(f" {n / 1e6:12.0f}" for n in row) + f"  {change}")


if __name__ == "__main__":
    main()
