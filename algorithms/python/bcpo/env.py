"""One contextual environment with Gymnasium 1.x semantics (written from Gymnasium's documented
API; gymnasium itself is not required)."""
import warnings

import numpy as np

from . import _bcpo
from .spaces import Box, observation_box

_UINT64 = np.iinfo(np.uint64).max


def reset_options(task, options, names):
    """The options reset() takes (`names`), each None when not given; any other key is a
    ValueError."""
    if options is None:
        return [None] * len(names)
    unknown = set(options) - set(names)
    if unknown:
        raise ValueError(f"{task}: unknown reset option(s) {sorted(unknown)}; known: "
                         f"{', '.join(names)}")
    return [options.get(name) for name in names]


def reset_option(task, options, name):
    """The one option reset() takes (`name`), or None; any other key is a ValueError."""
    return reset_options(task, options, [name])[0]


class Env:
    """A task on a physics backend, its context hidden from the agent unless
    `visible_context` (then the context, normalized to [-1, 1] over its training range as the
    oracle sees it, is appended to each observation).

    reset(seed=None, options=None) -> (obs, info); options={"context": {"kappa": 1.5}} sets the
    context from the next episode on (the context= of make() until then);
    options={"episode_seed": s} gives the engine this episode's seed itself, as `bcpo eval`
    does (bcpo.evaluation_seeds), instead of drawing it from the env's stream. step(action) ->
    (obs, reward, terminated, truncated, info). info["context"] holds the episode's context.

    render_mode="rgb_array": render() returns the current state as a height x width x 3 uint8
    array, drawn by the renderer plugin (MuJoCo's renderer, headless, for every engine)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task, backend="mujoco", context=None, visible_context=False, seed=None,
                 render_mode=None, width=480, height=480, renderer="mujoco", **env_keys):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"{task}: render_mode {render_mode!r}; this env renders 'rgb_array' "
                             "(or None)")
        self.render_mode = render_mode
        self._render_size = (int(width), int(height))
        self._renderer = renderer
        self._env = _bcpo.Env(task, backend, env_keys)
        info = self._env.info()
        self.task, self.backend = info["task"], info["backend"]
        self.context_features = info["context_features"]
        self.max_episode_steps = info["max_steps"]
        self.dt = info["dt"]
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1.0 / self.dt))}
        self.visible_context = bool(visible_context)
        self.observation_space = observation_box(info["observation_low"], info["observation_high"],
                                                 len(self.context_features),
                                                 self.visible_context, seed)
        self.action_space = Box(info["action_low"], info["action_high"], seed=seed)
        if context is not None:
            self._env.set_context(dict(context))
        self._seeds = np.random.default_rng(seed)
        self._done = True
        self._started = False

    @property
    def unwrapped(self):
        return self

    @property
    def np_random(self):
        return self._seeds

    def _observation(self, raw):
        if not self.visible_context:
            return raw
        return np.concatenate([raw, self._env.normalized_context()])

    def _info(self):
        return {"context": self._env.context()}

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
        context, episode_seed = reset_options(self.task, options, ["context", "episode_seed"])
        if context is not None:
            self._env.set_context(dict(context))
        # One episode seed from the env's own stream: a seed given once makes every later
        # episode reproducible, as in Gymnasium.
        if episode_seed is None:
            episode_seed = int(self._seeds.integers(0, _UINT64, dtype=np.uint64, endpoint=True))
        elif not 0 <= int(episode_seed) <= _UINT64:
            raise ValueError(f"{self.task}: episode_seed {episode_seed} is not a 64-bit unsigned "
                             "integer")
        self._env.seed(int(episode_seed))
        obs = self._env.reset()
        self._done = False
        self._started = True
        return self._observation(obs), self._info()

    def step(self, action):
        if self._env.closed:
            raise _bcpo.Error(f"{self.task}: step() after close()")
        if not self._started:
            raise _bcpo.Error(f"{self.task}: step() before reset()")
        if self._done:
            raise _bcpo.Error(f"{self.task}: step() after the episode ended; call reset()")
        arr = np.asarray(action)
        if arr.dtype.kind not in "fiub":
            raise TypeError(f"{self.task}: an action of dtype {arr.dtype}, expected numbers "
                            "(float32)")
        obs, reward, terminated, truncated = self._env.step(arr)
        self._done = terminated or truncated
        return self._observation(obs), float(reward), bool(terminated), bool(truncated), \
            self._info()

    def set_context(self, context):
        """Sets the context of the next episode (and those after it): a dict feature -> value."""
        self._env.set_context(dict(context))

    @property
    def context(self):
        """The context of the current episode (between episodes: of the next one)."""
        return self._env.context()

    def total_mass(self):
        return self._env.total_mass()

    def close(self):
        self._env.close()

    def render(self):
        """The current state as a (height, width, 3) uint8 array with render_mode="rgb_array";
        None (with a warning, as in Gymnasium) without a render mode."""
        if self.render_mode is None:
            warnings.warn(f"{self.task}: render() without a render mode; make the env with "
                          "render_mode=\"rgb_array\"", stacklevel=2)
            return None
        width, height = self._render_size
        return self._env.render(width, height, self._renderer)

    def __repr__(self):
        return f"<bcpo.Env {self.task} on {self.backend}>"


def make(task, backend="mujoco", context=None, visible_context=False, seed=None,
         render_mode=None, width=480, height=480, renderer="mujoco", **env_keys):
    """bcpo.make("hopper", backend="bullet", context={"kappa": 0.5}, visible_context=False,
    seed=None, render_mode=None, width=480, height=480, **env_keys): one environment (env_keys
    are the env section's keys of a config, such as those `bcpo plugins --keys` lists for the
    backend; render_mode="rgb_array" makes render() return pictures of width x height)."""
    return Env(task, backend=backend, context=context, visible_context=visible_context,
               seed=seed, render_mode=render_mode, width=width, height=height,
               renderer=renderer, **env_keys)
