"""How often a dispatcher decides as another would, in the states it reaches itself.

Plays each day with ``--policy``; at every decision of every car where the env's mask
allows more than one action it also asks ``--reference`` what it would do in the same
state (the reference only answers, it never acts), and prints the share of those choices
where they differ, by the car's state, and the commonest disagreements (reference's
action -> policy's). Both get the env's masks; a learned policy may narrow its own (the
DQN's parking rule). A learned dispatcher that is a near copy of a heuristic shows up
here as a handful of disagreements a day.

    python benchmarks/agreement.py --config paper --policy dqn:paper --reference collective
"""

from __future__ import annotations

import argparse
from collections import Counter

import egcs
from baselines import make_policy
from baselines.evaluate import parse_seeds
from baselines.policy import check_policy_name, config_for
from egcs.sim import Action, Phase


def agreement(config: str, policy: str, reference: str, seeds: list[int]) -> None:
    for name in (policy, reference):
        check_policy_name(name)
    cfg = config_for(policy, egcs.load_config(config))
    decisions = 0
    states: Counter[str] = Counter()  # decisions with a choice, by the car's state
    differ: Counter[str] = Counter()
    pairs: Counter[tuple[str, str, str]] = Counter()
    for seed in seeds:
        env = egcs.parallel_env(cfg)
        player, other = make_policy(policy, env, seed), make_policy(reference, env, seed)
        obs, infos = env.reset(seed=seed)
        player.reset(seed)
        other.reset(seed)
        building = env.unwrapped.building
        while env.agents:
            chosen, answer = player.act(obs, infos), other.act(obs, infos)
            for i, agent in enumerate(env.unwrapped.cars):
                if not building.deciding(i):
                    continue
                decisions += 1
                if obs[agent]["action_mask"].sum() < 2:
                    continue  # no choice: nobody could decide otherwise
                car = building.car(i)
                state = f"{'moving' if car.phase == Phase.MOVING else 'at rest'}, "
                state += "loaded" if car.persons else "empty"
                states[state] += 1
                if chosen[agent] != answer[agent]:
                    differ[state] += 1
                    pairs[state, Action(answer[agent]).name, Action(chosen[agent]).name] += 1
            obs, _, _, _, infos = env.step(chosen)
    total, apart = sum(states.values()), sum(differ.values())
    print(f"{config}, seeds {seeds[0]}..{seeds[-1]}: {policy} against {reference}")
    print(f"{decisions} decisions, {total} with a choice of actions in the env's mask")
    print(f"{apart} of those {total} differ ({100 * apart / max(1, total):.2f} %)")
    print(f"{'car':<16} {'choices':>9} {'differ':>7}")
    for state, n in sorted(states.items()):
        print(f"{state:<16} {n:>9} {differ[state]:>7}")
    print(f"commonest ({reference} -> {policy}):")
    for (state, theirs, mine), n in pairs.most_common(8):
        print(f"{n:>7}  {state}: {theirs} -> {mine}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="paper")
    parser.add_argument("--policy", default="dqn:paper")
    parser.add_argument("--reference", default="collective")
    parser.add_argument("--seeds", default="0:1")
    args = parser.parse_args()
    try:
        agreement(args.config, args.policy, args.reference, parse_seeds(args.seeds))
    except egcs.ConfigError as exc:
        parser.exit(2, f"error: {exc}\n")


if __name__ == "__main__":
    main()
