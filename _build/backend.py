"""setuptools' PEP 517 backend, which also asks for mypy when ``EGCS_COMPILE=1`` asks for
the compiled core (setup.py).

setuptools answers the wheel's requirements hook by running setup.py, which needs mypyc
once compiling; so then the hook answers without it (setup.py asks for nothing else). A
source distribution is the same source either way, so it is built without compiling.
An editable install cannot be compiled: mypyc would write its extension modules into the
checkout, where the Python source would no longer be what runs.
"""

import os
from contextlib import contextmanager

from setuptools import build_meta
from setuptools.build_meta import *  # noqa: F403 (the backend's other hooks, unchanged)

COMPILE = os.environ.get("EGCS_COMPILE") == "1"
MYPYC = ["mypy>=2.4,<3"]


def get_requires_for_build_wheel(config_settings=None):
    return MYPYC if COMPILE else build_meta.get_requires_for_build_wheel(config_settings)


def get_requires_for_build_editable(config_settings=None):
    if COMPILE:
        raise SystemExit("EGCS_COMPILE=1: build the compiled core with pip install . (got -e)")
    return build_meta.get_requires_for_build_editable(config_settings)


@contextmanager
def _not_compiling():
    compile_ = os.environ.pop("EGCS_COMPILE", None)
    try:
        yield
    finally:
        if compile_ is not None:
            os.environ["EGCS_COMPILE"] = compile_


def get_requires_for_build_sdist(config_settings=None):
    with _not_compiling():
        return build_meta.get_requires_for_build_sdist(config_settings)


def build_sdist(sdist_directory, config_settings=None):
    with _not_compiling():
        return build_meta.build_sdist(sdist_directory, config_settings)
