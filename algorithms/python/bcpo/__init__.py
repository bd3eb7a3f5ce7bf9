"""BCPO from Python: the framework's contextual environments on every engine, over the same
C++ objects as the `bcpo` command line (docs/python.md).

    import bcpo
    env = bcpo.make("hopper", backend="mujoco", context={"kappa": 1.5})
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
"""
from ._bcpo import ConfigError, ContextError, Error, PluginError, plugin_api_version
from ._bcpo import version as __version__
from .env import Env, make
from .policy import Policy, load
from .runs import read_run
from .spaces import Box
from .training import config_check, train
from .vector import VectorEnv


def evaluation_seeds(seed, episodes):
    """The engine seeds of `bcpo eval --seed SEED --episodes N`'s episodes: the n-th episode at
    every point of a grid starts from the n-th (reset(options={"episode_seed": s}))."""
    from ._bcpo import evaluation_seeds as _seeds

    return [int(s) for s in _seeds(int(seed), int(episodes))]


def plugins():
    """The plugins the registry finds, as dicts: name, kind, version, description, library."""
    from ._bcpo import plugins as _plugins

    return _plugins()


__all__ = ["Box", "ConfigError", "ContextError", "Env", "Error", "PluginError", "Policy", "load", "make",
           "plugins", "plugin_api_version", "read_run", "train", "config_check", "VectorEnv",
           "evaluation_seeds"]
