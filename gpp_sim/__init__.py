"""gpp_sim: the Bidirectional A* / quadratic-potential global planner of Ahmed et al.
with ROS-compatible maps and cost maps, and a MuJoCo TurtleBot3 Burger closed loop.

Importing it registers the Gymnasium environment ``gpp_sim/Nav-v0`` (:mod:`gpp_sim.envs`):
at once when Gymnasium is already imported, else as soon as it is, so that ``import gpp_sim``
and the command line do not pay Gymnasium's import time."""

import importlib.util
import sys

__version__ = "0.1.0"


def _register_env() -> None:
    from .envs import register

    register()


class _RegisterAfterGymnasium:
    """A one-shot import hook: lets Gymnasium load as usual, then registers the environment."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        load = spec.loader.exec_module

        def exec_module(module):
            load(module)
            _register_env()

        spec.loader.exec_module = exec_module
        return spec


if "gymnasium" in sys.modules:
    _register_env()
elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterGymnasium())
