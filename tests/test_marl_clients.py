"""Other clients of the parallel API, across episode ends: SuperSuit's vector envs keep the
last step's ``dt`` (the env's reset infos are lean), and TorchRL's ``PettingZooWrapper``
(BenchMARL's base) runs on :class:`~egcs.wrappers.FullResetInfos`. The TorchRL test needs
``torchrl`` (``make test-ray`` installs it); ``EGCS_RAY_TESTS=1`` makes its absence a
failure."""

from __future__ import annotations

import os

import numpy as np
import pytest
import supersuit as ss

import egcs
from egcs.assign import DISPATCHER
from egcs.env import ElevatorEnv
from egcs.wrappers import STEP_ONLY_INFOS, FullResetInfos

START_S, WINDOW_S = 28800.0, 600.0


def short_day(**kwargs) -> ElevatorEnv:
    """Ten minutes of the paper building from 08:00: an episode ends once everyone who
    came in them is served (at once if nobody came), or by truncation at 600 s."""
    overrides = {"traffic.start_s": START_S, "env.end_s": START_S + WINDOW_S}
    return ElevatorEnv("paper", overrides=overrides, **kwargs)


def test_supersuit_keeps_the_last_steps_dt_across_episode_ends():
    vec = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(short_day()), 1, num_cpus=1, base_class="gymnasium"
    )
    direct = short_day()
    obs, _ = vec.reset(seed=5)
    direct.reset(seed=5)
    ends, elapsed = 0, 0.0
    while ends < 3:
        action = int(np.flatnonzero(obs["action_mask"][0])[-1])
        obs, _, terms, truncs, infos = vec.step(np.array([action]))
        *_, terminated, truncated, direct_infos = direct.step({"car_0": action})
        assert infos[0]["dt"] == direct_infos["car_0"]["dt"]
        elapsed += infos[0]["dt"]
        assert (bool(terms[0]), bool(truncs[0])) == (terminated["car_0"], truncated["car_0"])
        if terms[0] or truncs[0]:
            end_s = direct_infos["car_0"]["time_s"]
            assert elapsed == pytest.approx(end_s - START_S, abs=1e-9)
            assert infos[0]["time_s"] == START_S  # the reset's state keys, merged over
            ends, elapsed = ends + 1, 0.0
            direct.reset()


@pytest.mark.parametrize("overrides", [{}, {"building.hall_calls": "destination"}])
def test_full_reset_infos_carry_every_step_key(overrides):
    cfg = egcs.load_config("office_4car", overrides)
    if overrides:
        cfg = cfg.replace({"env.assigner": "agent"})
    env = FullResetInfos(ElevatorEnv(cfg, discount_per_s=0.99))
    obs, reset_infos = env.reset(seed=0)
    actions = {a: int(np.flatnonzero(o["action_mask"])[0]) for a, o in obs.items()}
    *_, infos = env.step(actions)
    assert set(reset_infos) == set(infos)
    for agent, info in infos.items():
        assert set(reset_infos[agent]) == set(info), agent
        for key, value in STEP_ONLY_INFOS.items():
            assert reset_infos[agent][key] == value
        assert reset_infos[agent]["discounted_reward"] == 0.0
    assert (DISPATCHER in infos) == bool(overrides)
    # the lean env itself: reset infos hold the state keys only (DESIGN.md §4)
    _, lean = ElevatorEnv("paper").reset(seed=0)
    assert set(lean["car_0"]) == {"time_s", "deciding"}


def test_torchrl_rolls_out_across_episode_ends():
    if os.environ.get("EGCS_RAY_TESTS"):
        import torch
        from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    else:
        torch = pytest.importorskip("torch")
        pettingzoo_lib = pytest.importorskip("torchrl.envs.libs.pettingzoo")
        PettingZooWrapper = pettingzoo_lib.PettingZooWrapper
    torch.manual_seed(0)
    env = PettingZooWrapper(FullResetInfos(short_day()), categorical_actions=True, seed=0)
    rollout = env.rollout(300, break_when_any_done=False)
    info = rollout["next", "car", "info"]
    dt, time_s = (info[key].flatten().double().numpy() for key in ("dt", "time_s"))
    ends = np.flatnonzero(rollout["next", "done"].flatten().numpy())
    truncated = rollout["next", "car", "truncated"].flatten().numpy()[ends]
    assert len(ends) >= 3 and truncated.sum() >= 2
    start = 0
    for end in ends:  # every episode's steps cover its time, its last step's dt included
        assert dt[start : end + 1].sum() == pytest.approx(time_s[end] - START_S, abs=0.05)
        start = end + 1
    assert time_s[ends[truncated.astype(bool)][0]] == START_S + WINDOW_S
