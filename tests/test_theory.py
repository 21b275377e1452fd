"""The CIBSE up-peak formulas, and the simulator measured against them."""

from __future__ import annotations

import pytest

import egcs
from baselines import make_policy, run_episode
from baselines.theory import cibse_uppeak, config_times, measured_uppeak


def test_cibse_worked_example():
    r = cibse_uppeak(N=10, P=12.8, L=4, t_v=2.0625, t_s=7.9375, t_p=1.2)
    assert (round(r.S, 3), round(r.H, 3)) == (7.404, 9.671)
    assert (round(r.RTT, 1), round(r.INT, 1), round(r.HC, 1)) == (137.3, 34.3, 111.9)


def test_config_times_follow_the_kinematics():
    t_v, t_s, t_p = config_times(egcs.load_config("up_peak"))
    assert t_v == pytest.approx(3.3 / 1.6)  # one floor at rated speed
    assert t_s == pytest.approx(1.6 / 1.0 + 6.0)  # v/a lost per stop, plus the doors
    assert t_p == 1.2
    assert config_times(egcs.load_config("paper")) == (5.0, 15.0, 0.0)


def test_simulated_round_trip_matches_theory_within_ten_percent():
    cfg = egcs.load_config("up_peak", {"traffic.duration_s": 1800})
    env = egcs.parallel_env(cfg, trace=True)
    run_episode(env, make_policy("collective", env, seed=0), seed=0)
    start = cfg.traffic.start_s
    sim = measured_uppeak(env.sim.trace, cfg.building.lobby, (start + 600, start + 1200))
    assert 1 <= sim.P <= 16
    theory = cibse_uppeak(10, sim.P, 4, *config_times(cfg))
    assert pytest.approx(theory.RTT, rel=0.1) == sim.RTT
    assert pytest.approx(theory.S, rel=0.1) == sim.S
