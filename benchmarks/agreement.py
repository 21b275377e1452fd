"""How often a dispatcher decides as another would, in the states it reaches itself.

Plays each day with ``--policy``; at every decision of every car where the env's mask
allows more than one action it also asks ``--reference`` what it would do in the same
state (the reference only answers, it never acts), and prints the share of those choices
where they differ, by the car's state, and the commonest disagreements (reference's
action -> policy's). Both get the env's masks; a learned policy may narrow its own (the
DQN's parking rule). A learned dispatcher that is a near copy of a heuristic shows up
here as a handful of disagreements a day.

    python benchmarks/agreement.py --config paper --policy dqn:paper --reference collective
    python benchmarks/agreement.py --config crites_barto --set env.hall_sensing=buttons \
        --policy dqn:crites_barto_buttons --reference eta
"""

from __future__ import annotations

import argparse
from collections import Counter

import egcs
from baselines import make_policy, run_episode
from baselines.evaluate import parse_seeds
from baselines.policy import check_policy_name, config_for
from egcs.config import parse_assignment
from egcs.sim import Action, Phase


class Compared:
    """Plays ``player`` and, at every decision with a choice, notes what ``other`` would
    have done: a policy for ``run_episode``."""

    def __init__(self, env, player, other) -> None:
        self.env = env.unwrapped
        self.player, self.other = player, other
        self.decisions = 0
        self.states: Counter[str] = Counter()  # decisions with a choice, by the car's state
        self.differ: Counter[str] = Counter()
        self.pairs: Counter[tuple[str, str, str]] = Counter()

    def reset(self, seed: int | None = None) -> None:
        self.player.reset(seed)
        self.other.reset(seed)

    def act(self, obs: dict, infos: dict) -> dict[str, int]:
        chosen, answer = self.player.act(obs, infos), self.other.act(obs, infos)
        building = self.env.building  # the day's, made at reset
        for i, agent in enumerate(self.env.cars):
            if not building.deciding(i):
                continue
            self.decisions += 1
            if obs[agent]["action_mask"].sum() < 2:
                continue  # no choice: nobody could decide otherwise
            moving = building.car(i).phase == Phase.MOVING
            state = f"{'moving' if moving else 'at rest'}, "
            state += "loaded" if building.persons(i) else "empty"
            self.states[state] += 1
            if chosen[agent] != answer[agent]:
                self.differ[state] += 1
                self.pairs[state, Action(answer[agent]).name, Action(chosen[agent]).name] += 1
        return chosen


def compared(cfg: egcs.Config, policy: str, reference: str, seeds: list[int]) -> Compared:
    """``policy``'s days ``seeds`` on ``cfg`` (as it plays it, ``config_for``), with what
    ``reference`` would have done at each of its decisions."""
    env = egcs.parallel_env(config_for(policy, cfg))
    seen = Compared(env, make_policy(policy, env, seeds[0]), make_policy(reference, env, seeds[0]))
    for seed in seeds:
        run_episode(env, seen, seed)
    return seen


def agreement(
    config: str, policy: str, reference: str, seeds: list[int], sets: dict[str, object]
) -> None:
    for name in (policy, reference):
        check_policy_name(name)
    seen = compared(egcs.load_config(config, sets), policy, reference, seeds)
    total, apart = sum(seen.states.values()), sum(seen.differ.values())
    changed = "".join(f" {k}={v}" for k, v in sets.items())
    print(f"{config}{changed}, seeds {seeds[0]}..{seeds[-1]}: {policy} against {reference}")
    print(f"{seen.decisions} decisions, {total} with a choice of actions in the env's mask")
    print(f"{apart} of those {total} differ ({100 * apart / max(1, total):.2f} %)")
    print(f"{'car':<16} {'choices':>9} {'differ':>7}")
    for state, n in sorted(seen.states.items()):
        print(f"{state:<16} {n:>9} {seen.differ[state]:>7}")
    print(f"commonest ({reference} -> {policy}):")
    for (state, theirs, mine), n in seen.pairs.most_common(8):
        print(f"{n:>7}  {state}: {theirs} -> {mine}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="paper")
    parser.add_argument("--policy", default="dqn:paper")
    parser.add_argument("--reference", default="collective")
    parser.add_argument("--seeds", default="0:1")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    try:
        sets = dict(parse_assignment(a, "--set") for a in args.set)
        agreement(args.config, args.policy, args.reference, parse_seeds(args.seeds), sets)
    except egcs.ConfigError as exc:
        parser.exit(2, f"error: {exc}\n")


if __name__ == "__main__":
    main()
