"""setuptools' PEP 517 backend, which also asks for mypy when ``EGCS_COMPILE=1`` asks for
the compiled core (setup.py).

setuptools answers the requirements hooks by running setup.py, which needs mypyc once
compiling; so then they answer without it (setup.py asks for nothing else).
"""

import os

from setuptools import build_meta
from setuptools.build_meta import *  # noqa: F403 (the backend's other hooks, unchanged)

COMPILE = os.environ.get("EGCS_COMPILE") == "1"
MYPYC = ["mypy>=2.0"]


def get_requires_for_build_wheel(config_settings=None):
    return MYPYC if COMPILE else build_meta.get_requires_for_build_wheel(config_settings)


def get_requires_for_build_editable(config_settings=None):
    return MYPYC if COMPILE else build_meta.get_requires_for_build_editable(config_settings)
