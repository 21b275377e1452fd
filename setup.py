"""Builds egcs. Pure Python by default; with ``EGCS_COMPILE=1`` the simulator core, the
env's stepping and the heuristics are compiled by mypyc from the same sources (needs a C
compiler; see README, "A compiled core"). Everything else about the package is in
pyproject.toml."""

import os

from setuptools import setup

#: The modules compiled: the event-driven simulator and what it calls at every event, the
#: env's stepping on it (the episode and the rewards' running costs), the observations a
#: learner reads at every step, and the dispatchers that decide from the building itself.
CORE = [
    "egcs/sim.py",
    "egcs/kinematics.py",
    "egcs/energy.py",
    "egcs/routes.py",
    "egcs/masks.py",
    "egcs/episode.py",
    "egcs/rewards.py",
    "egcs/assign.py",
    "egcs/observations.py",
    "baselines/naive.py",
    "baselines/group.py",
]

# Every class of CORE is marked ``@mypyc_attr(allow_interpreted_subclasses=True)``, so
# that it behaves as in Python where users and the trainer need it: Python code can
# subclass it (a dispatcher of one's own) and pickle and copy it (a trainer's saved state
# holds simulators). mypyc's own flag for pickling, ``serializable``, is no use: in mypy
# 2.4.1 a serializable class called from Python skips its ``__init__``.
ext_modules = []
if os.environ.get("EGCS_COMPILE") == "1":
    from mypyc.build import mypycify

    # Imports of modules left in Python are type-checked but not reported: only CORE
    # has to type-check for mypyc.
    flags = ["--ignore-missing-imports", "--follow-imports=silent"]
    ext_modules = mypycify([*flags, *CORE], opt_level="3", group_name="egcs_core")

setup(ext_modules=ext_modules)
