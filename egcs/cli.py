"""The ``egcs`` command: ``simulate``, ``replay``, ``evaluate``, ``train``, ``ensemble``,
``distill``, ``traffic``, ``configs`` and ``models``.

User mistakes print one line, ``error: <where>: <what> (got <value>)``, and exit 2.
Heavy modules are imported only by the commands that need them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from egcs.config import ConfigError, bundled_configs, fail, load_config, parse_assignment
from egcs.metrics import json_safe

PAPER_LOG = (
    ("Number of Events", "events", "{:d}"),
    ("Number of Decisions", "decisions", "{:d}"),
    ("Number of Passengers", "passengers", "{:d}"),
    ("Number of People Moved", "delivered", "{:d}"),
    ("Abandoned", "abandoned", "{:d}"),
    ("Undelivered", "undelivered", "{:d}"),
    ("Mean Total Time", "mean_total_s", "{:.2f} s"),
    ("Median Total Time", "median_total_s", "{:.2f} s"),
    ("Max Total Time", "max_total_s", "{:.2f} s"),
    ("Sum Total Time", "sum_total_s", "{:.2f} s"),
    ("Mean Wait Time", "mean_wait_s", "{:.2f} s"),
    ("95th Percentile Wait", "p95_wait_s", "{:.2f} s"),
    ("Max Wait Time", "max_wait_s", "{:.2f} s"),
    ("Mean Squared Wait", "mean_squared_wait_s2", "{:.1f} s^2"),
    ("Waits Over 60 s", "pct_wait_over_60s", "{:.2f} %"),
    ("Mean Ride Time", "mean_ride_s", "{:.2f} s"),
    ("Energy", "energy_kwh", "{:.3f} kWh"),
    ("Energy per Passenger", "energy_wh_per_passenger", "{:.1f} Wh"),
    ("Episode Return", "episode_return", "{:.2f}"),
    ("Simulation End", "sim_end_s", "{:.1f} s"),
)


def _overrides(assignments: Sequence[str] | None, where: str = "--set") -> dict[str, Any]:
    return dict(parse_assignment(text, where) for text in assignments or ())


def format_metrics(metrics: dict[str, Any]) -> str:
    """The paper's log fields, one per line."""
    width = max(len(label) for label, _, _ in PAPER_LOG)
    lines = []
    for label, key, fmt in PAPER_LOG:
        value = metrics[key]
        text = "n/a" if isinstance(value, float) and math.isnan(value) else fmt.format(value)
        lines.append(f"{label + ':':<{width + 1}} {text}")
    return "\n".join(lines)


def check_workers(workers: int | None) -> None:
    """``--workers``: unset (one per core) or at least 1, else one line."""
    if workers is not None and workers < 1:
        raise fail("--workers", "must be at least 1", workers)


def _play(
    name: str,
    args: argparse.Namespace,
    options: dict[str, Any] | None,
    render: str | None = None,
    trace: bool = False,
) -> tuple[Any, dict[str, Any]]:
    """Play one day of ``args.config`` (with ``--set``) under policy ``name`` from seed
    ``args.seed`` with reset ``options``, printing a picture at every step if ``render``;
    return the env and the metrics."""
    import egcs
    from baselines import make_policy, run_episode
    from baselines.policy import check_policy_name, config_for

    check_policy_name(name)
    cfg = config_for(name, load_config(args.config, _overrides(args.set)))
    env = egcs.parallel_env(cfg, render_mode=render, trace=trace)
    policy = make_policy(name, env, seed=args.seed)
    frames = sys.stderr if getattr(args, "json", False) else sys.stdout

    def show(e: Any) -> None:
        print(e.render(), end="\n\n", file=frames)

    return env, run_episode(env, policy, args.seed, options, show if render else None)


def cmd_simulate(args: argparse.Namespace) -> int:
    options = {"passengers": args.passengers} if args.passengers else None
    env, metrics = _play(args.policy, args, options, render=args.render)
    if args.records:
        from egcs.metrics import write_records

        try:
            write_records(env.sim, args.records)
        except OSError as exc:
            raise ConfigError(
                f"--records: cannot write file: {exc.strerror} (got {args.records!r})"
            ) from None
    if args.json:
        by_car = env.sim.energy_kwh_by_car()
        print(json.dumps(json_safe({**metrics, "energy_kwh_by_car": by_car})))
    else:
        cfg = env.config
        print(
            f"egcs simulate: config {cfg.name} ({cfg.building.floors} floors, "
            f"{cfg.n_cars} car{'s' * (cfg.n_cars > 1)}), policy {args.policy}, seed {args.seed}"
        )
        print(format_metrics(metrics))
    return 0


def _policy_names(text: str, flag: str) -> list[str]:
    """The comma-separated policy names of ``flag``: at least one, none twice, each known."""
    from baselines.policy import check_policy_names

    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names:
        raise ConfigError(f"{flag}: name at least one policy (got {text!r})")
    check_policy_names(names, flag)
    return names


def cmd_replay(args: argparse.Namespace) -> int:
    from baselines.evaluate import parse_window
    from egcs.replay import trace, write_html

    names = _policy_names(args.policy, "--policy")
    options: dict[str, Any] = {}
    title = f"egcs replay: {args.config}, seed {args.seed}"
    if args.window:
        options["start_s"], options["end_s"] = parse_window(args.window)
        title += f", {args.window}"
    if args.passengers:
        options["passengers"] = args.passengers
    traces = []
    for name in names:
        env, _ = _play(name, args, options or None, trace=True)
        traces.append(trace(env.sim, name, args.seed))
    try:
        path = write_html(traces, args.out, title)
    except OSError as exc:
        raise ConfigError(f"--out: cannot write file: {exc.strerror} (got {args.out!r})") from None
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB): {', '.join(names)}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from baselines.evaluate import (
        check_against,
        evaluate,
        format_paired,
        format_table,
        paired,
        parse_seeds,
        parse_window,
        write_outputs,
    )

    cfg = load_config(args.config, _overrides(args.set))
    seeds = parse_seeds(args.seeds)
    policies = _policy_names(args.policies, "--policies")
    window = parse_window(args.window) if args.window else None
    if args.address and args.backend == "local":
        raise fail("--address", "runs the days on Ray, not with --backend local", args.address)
    backend = args.backend or ("ray" if args.address else "local")
    check_workers(args.workers)
    if args.against is not None:
        check_against(args.against, policies)
    results, runs = evaluate(
        cfg,
        policies,
        seeds,
        workers=args.workers,
        keep_trace=args.out is not None,
        backend=backend,
        address=args.address,
    )
    if args.against is not None:
        results["paired"] = paired(results, args.against)
    if args.out:
        from pathlib import Path

        written = write_outputs(results, runs, Path(args.out), window)
        print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    if args.json:
        print(json.dumps(json_safe(results)))
    else:
        print(format_table(results))
        if args.against is not None:
            print(format_paired(results["paired"]))
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from pathlib import Path

    cfg = load_config(args.config, _overrides(args.set))
    if args.backend == "rllib":
        from baselines import rllib

        if args.hp or args.resume:
            flag = "--hp" if args.hp else "--resume"
            raise ConfigError(
                f"{flag}: the rllib backend takes neither --hp nor --resume (got {flag})"
            )
        done = rllib.train(
            cfg,
            args.algo,
            args.steps,
            Path(args.out),
            args.num_env_runners,
            args.address,
            args.seed,
        )
        print(
            f"trained {args.algo} PPO on RLlib for {done['steps']} steps ({done['wall_s']:.0f} s); "
            f"held-out mean_total_s {done['last_eval']:.1f}; policy rllib:{args.out}"
        )
        return 0
    from baselines.dqn.config import DQNConfig
    from baselines.dqn.train import train

    given = _overrides(args.hp, "--hp")
    hp = DQNConfig(algo=args.algo, steps=args.steps, seed=args.seed).replace(given)
    run = train(cfg, hp, Path(args.out), resume=args.resume, given=set(given))
    print(
        f"trained {run.hp.algo} DQN for {run.step} steps ({run.episodes} episodes, "
        f"{run.wall_s:.0f} s); held-out {run.hp.eval_metric} {run.last_eval:.1f} (best kept "
        f"{run.best_score:.1f}{' by score' if run.hp.eval_worst_weight else ''}); "
        f"checkpoint and learning curve in {args.out}"
    )
    return 0


def cmd_traffic(args: argparse.Namespace) -> int:
    import numpy as np

    from egcs.traffic import generate

    cfg = load_config(args.config, _overrides(args.set))
    stream = generate(cfg, np.random.default_rng(args.seed))
    try:
        stream.to_csv(args.out)
    except OSError as exc:
        raise ConfigError(f"--out: cannot write file: {exc.strerror} (got {args.out!r})") from None
    print(f"wrote {len(stream)} passengers to {args.out}")
    return 0


def describe(cfg: Any) -> str:
    """One line on a config: building, kinematics, traffic, observation, reward."""
    b, c, t = cfg.building, cfg.car, cfg.traffic
    return (
        f"{b.floors} floors, {b.cars} car{'s' * (b.cars > 1)}, {c.kinematics} kinematics, "
        f"{t.profile} traffic, {cfg.observation} observation, {cfg.env.reward} reward"
    )


def cmd_configs(args: argparse.Namespace) -> int:
    for name, path in bundled_configs().items():
        print(f"{name:<14} {describe(load_config(path))}")
    return 0


def checkpoints(command: str) -> ModuleType:
    """:mod:`baselines.dqn.checkpoint`, or one line saying ``command`` needs torch."""
    try:
        from baselines.dqn import checkpoint
    except ModuleNotFoundError as exc:
        raise ConfigError(
            f"{command}: needs the learn extra, pip install 'egcs[learn]' (got {exc})"
        ) from None
    return checkpoint


def listed(members: list[dict[str, Any]], key: str) -> str:
    """An ensemble's members' ``key`` (seed or step), comma-separated."""
    return ", ".join(str(m[key]) for m in members)


def cmd_models(args: argparse.Namespace) -> int:
    from baselines.dqn.config import recorded_hyperparameters
    from baselines.policy import shipped_models

    load_model = checkpoints("models").load_model
    for name, path in shipped_models().items():
        payload = load_model(path)
        cfg = load_config(payload["config"])
        hp = recorded_hyperparameters(payload)
        members = payload.get("members") or payload.get("distilled_from")
        if members:
            what = f"ensemble of {len(members)} {payload['algo']} DQNs (seeds "
            what += f"{listed(members, 'seed')}) kept at steps {listed(members, 'step')}"
            if "distilled_from" in payload:
                what = f"one network distilled from an {what}"
        else:
            what = f"{payload['algo']} DQN kept at step {payload['step']}"
        tail = f" weighted by tail_s {hp['tail_s']:g}" if hp["tail_s"] else ""
        tail += f" with riding at {hp['ride_weight']:g}" if hp["ride_weight"] else ""
        print(
            f"dqn:{name:<26} {what} of {hp['steps']} (best held-out {hp['eval_metric']}), "
            f"on {describe(cfg)}{tail}, hall_sensing {cfg.env.hall_sensing}"
        )
    return 0


def model_out(command: str, text: str) -> Path:
    """``--out`` of a command that writes a ``model.pt``: a file in an existing folder."""
    out = Path(text)
    if not out.parent.is_dir() or out.is_dir():
        raise ConfigError(f"{command} --out: must be a file in an existing folder (got {text!r})")
    return out


def cmd_ensemble(args: argparse.Namespace) -> int:
    checkpoint = checkpoints("ensemble")
    out = model_out("ensemble", args.out)
    payload = checkpoint.ensemble([checkpoint.load_model(run) for run in args.runs])
    checkpoint.save_atomic(payload, out)
    members = payload["members"]
    print(
        f"wrote {args.out}: {len(members)} runs (seeds {listed(members, 'seed')}), dqn:{args.out}"
    )
    return 0


def cmd_distill(args: argparse.Namespace) -> int:
    import time

    checkpoint = checkpoints("distill")
    from baselines.dqn.distill import AGREE_SEEDS, Distillation, distill
    from baselines.evaluate import parse_seeds
    from baselines.policy import checkpoint_path

    out = model_out("distill", args.out)
    how = Distillation().replace(_overrides(args.hp, "--hp"))
    agree = (
        AGREE_SEEDS if args.agree_seeds is None else parse_seeds(args.agree_seeds, "--agree-seeds")
    )
    check_workers(args.workers)
    start = time.perf_counter()
    payload = distill(checkpoint_path(args.model, "model"), how, args.workers, agree, print)
    checkpoint.save_atomic(payload, out)
    runs = len(payload["distilled_from"])
    minutes = (time.perf_counter() - start) / 60
    print(
        f"wrote {args.out}: one network distilled from {runs} runs in {minutes:.1f} min, "
        f"dqn:{args.out}"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="egcs",
        description="Elevator group control: simulate, evaluate, train, generate traffic.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def assignments(p: argparse.ArgumentParser, flag: str, what: str) -> None:
        p.add_argument(flag, action="append", metavar="KEY=VALUE", help=f"{what} (repeatable)")

    def config_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--config", default="paper", help="bundled config name or YAML path")
        assignments(p, "--set", "override a config key, e.g. building.cars=4")
        p.add_argument("--seed", type=int, default=0, help="seed of the day's passenger stream")

    p = sub.add_parser("simulate", help="run one day with a dispatcher and print its metrics")
    config_args(p)
    policies = "random | naive | collective | eta | dqn:PATH | dqn:NAME (see egcs models)"
    p.add_argument("--policy", default="naive", help=policies)
    p.add_argument("--passengers", help="replay this CSV stream instead of drawing one")
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    p.add_argument("--records", help="write one row per passenger to this CSV file")
    p.add_argument("--render", choices=["ansi"], help="print a text picture at every step")
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("replay", help="write an HTML page that animates a day (side by side)")
    config_args(p)
    p.add_argument("--policy", default="naive", help="a policy, or several comma-separated")
    p.add_argument("--out", required=True, help="HTML file to write")
    p.add_argument("--window", help="replay only this window of the day, e.g. 08:30-09:30")
    p.add_argument("--passengers", help="replay this CSV stream instead of drawing one")
    p.set_defaults(run=cmd_replay)

    p = sub.add_parser("evaluate", help="compare policies on the same days, with base-line/n")
    config_args(p)
    p.add_argument("--policies", default="naive,collective,eta", help="comma-separated names")
    p.add_argument("--seeds", default="0:10", help="0:10 (seeds 0..9) or a list 3,5,8")
    p.add_argument("--out", help="folder for results.json, results.csv and PNG plots")
    p.add_argument("--window", help="space-time plot window, e.g. 08:30-09:30")
    p.add_argument("--workers", type=int, help="processes (default: one per core)")
    p.add_argument(
        "--against",
        help="one of --policies: every other one's day-by-day differences from it, "
        "with standard errors",
    )
    p.add_argument(
        "--backend",
        choices=["local", "ray"],
        help="a local process pool (default) or Ray tasks (pip install 'egcs[ray]')",
    )
    p.add_argument("--address", help="run the days on this Ray cluster (implies --backend ray)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.set_defaults(run=cmd_evaluate)

    p = sub.add_parser("train", help="train a shared or independent DQN")
    config_args(p)
    p.add_argument("--algo", default="shared", help="shared | independent")
    p.add_argument("--steps", type=int, default=400_000, help="building steps to train for")
    p.add_argument("--out", required=True, help="run folder for checkpoints and the log")
    p.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    assignments(p, "--hp", "override a hyperparameter of baselines.dqn.config.DQNConfig")
    p.add_argument(
        "--backend",
        choices=["local", "rllib"],
        default="local",
        help="local DQN (default) or PPO on Ray RLlib (pip install 'egcs[ray]')",
    )
    p.add_argument("--num-env-runners", type=int, default=0, help="rllib: env runner actors")
    p.add_argument("--address", help="rllib: a running Ray cluster (default: local Ray)")
    p.set_defaults(run=cmd_train)

    p = sub.add_parser("ensemble", help="join DQN runs that differ only in their seed")
    p.add_argument("runs", nargs="+", help="run folders or model.pt files")
    p.add_argument("--out", required=True, help="model.pt to write, played as dqn:OUT")
    p.set_defaults(run=cmd_ensemble)

    p = sub.add_parser("distill", help="put an ensemble's decisions into one network")
    p.add_argument("model", help="an ensemble: model.pt, run folder or shipped name")
    p.add_argument("--out", required=True, help="model.pt to write, played as dqn:OUT")
    assignments(p, "--hp", "override a setting of baselines.dqn.distill.Distillation")
    p.add_argument("--agree-seeds", help="days to report agreement on (default: 30000,30001)")
    p.add_argument("--workers", type=int, help="processes playing days (default: one per core)")
    p.set_defaults(run=cmd_distill)

    p = sub.add_parser("traffic", help="write a day's passenger stream to CSV")
    config_args(p)
    p.add_argument("--out", required=True, help="CSV file to write")
    p.set_defaults(run=cmd_traffic)

    p = sub.add_parser("configs", help="list the bundled configs")
    p.set_defaults(run=cmd_configs)

    p = sub.add_parser("models", help="list the shipped learned dispatchers (dqn:NAME)")
    p.set_defaults(run=cmd_models)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
