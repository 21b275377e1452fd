"""egcs: elevator group control as a PettingZoo parallel environment, one agent per car.

import egcs
env = egcs.parallel_env(config="paper")      # bundled name, YAML path or Config
obs, infos = env.reset(seed=0)
"""

from egcs import sim as _sim
from egcs.config import Config, ConfigError, load_config
from egcs.env import ElevatorEnv, env, parallel_env
from egcs.sim import Action, Direction, Simulator
from egcs.traffic import Passengers

__version__ = "0.1.0"

#: Whether this install runs the simulator core compiled by mypyc (``EGCS_COMPILE=1``
#: at install; see setup.py) rather than its Python source.
compiled = not _sim.__file__.endswith(".py")

__all__ = [
    "Action",
    "Config",
    "ConfigError",
    "Direction",
    "ElevatorEnv",
    "Passengers",
    "Simulator",
    "compiled",
    "env",
    "load_config",
    "parallel_env",
]


def _register_gymnasium() -> None:
    import gymnasium

    if "egcs/Elevator-v0" not in gymnasium.registry:
        gymnasium.register(id="egcs/Elevator-v0", entry_point="egcs.gym_env:ElevatorGymEnv")


_register_gymnasium()
