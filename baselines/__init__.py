"""Dispatchers and learners for egcs, all behind one interface (DESIGN.md §5)."""

from baselines.policy import Policy, RandomPolicy, make_policy, run_episode

__all__ = ["Policy", "RandomPolicy", "make_policy", "run_episode"]
