"""A batch of contextual environments stepped in C++: bcpo.VectorEnv."""
import numpy as np

from . import _bcpo
from .env import reset_option
from .spaces import Box, observation_box

_UINT64 = np.iinfo(np.uint64).max


class VectorEnv:
    """num_envs copies of a task on a backend, stepped together in C++ on `threads` threads
    (1 or 2), with Gymnasium 1.0's vector API: reset(seed=None, options=None) -> (obs, info),
    step(actions) -> (obs, rewards, terminated, truncated, info), arrays with a row per env.

    Contexts: each env draws its own context at each of its resets from `sampler` (uniform
    over the training ranges by default; any sampler plugin, e.g. "curriculum"; `train=`
    narrows or moves the ranges as a config's context.train does), unless `contexts=` (an
    array, a row per env, or a list of dicts) or set_contexts() gives the contexts of the next
    resets. info["context"] is a (num_envs, features) array of the contexts in force,
    info["context_names"] their names.

    Autoreset is Gymnasium 1.0's next-step mode: after an env's episode ends, its next step()
    ignores its action, resets it (a new context) and returns the new first observation with
    reward 0 and both flags False. Every array returned is a fresh copy, safe to keep.
    `visible_context=True` appends each env's normalized context (over the training range) to
    its observation, as the oracle sees it."""

    metadata = {"autoreset_mode": "next_step"}

    def __init__(self, task, num_envs, backend="mujoco", sampler="uniform", contexts=None,
                 threads=1, visible_context=False, train=None, seed=None, **env_keys):
        section = {"sampler": sampler}
        if train is not None:
            section["train"] = dict(train)
        self._env = _bcpo.VectorEnv(task, int(num_envs), backend, env_keys, section,
                                    int(threads))
        info = self._env.info()
        self.num_envs = int(num_envs)
        self.task, self.backend = info["task"], info["backend"]
        self.context_features = info["context_features"]  # with this VectorEnv's train ranges
        self.context_names = [f["name"] for f in self.context_features]
        self.max_episode_steps = info["max_steps"]
        self.visible_context = bool(visible_context)
        self.single_observation_space = observation_box(
            info["observation_low"], info["observation_high"], len(self.context_names),
            self.visible_context, seed)
        self.single_action_space = Box(info["action_low"], info["action_high"], seed=seed)
        self._seeds = np.random.default_rng(seed)
        if contexts is not None:
            self.set_contexts(contexts)

    @property
    def threads(self):
        return self._env.threads

    def _rows(self, contexts):
        if isinstance(contexts, (list, tuple)) and contexts and isinstance(contexts[0], dict):
            unknown = {k for c in contexts for k in c} - set(self.context_names)
            if unknown:
                raise _bcpo.ContextError(f"{self.task}: unknown context feature(s) "
                                         f"{sorted(unknown)}; known: {self.context_names}")
            base = [f["default"] for f in self.context_features]
            rows = np.array([[c.get(name, base[j]) for j, name in enumerate(self.context_names)]
                             for c in contexts], dtype=np.float64)
            return rows
        return np.asarray(contexts, dtype=np.float64)

    def set_contexts(self, contexts):
        """The contexts of every env's next reset (then the sampler again); None: the sampler."""
        self._env.set_contexts(None if contexts is None else self._rows(contexts))

    def _with_context(self, obs):
        if not self.visible_context:
            return obs
        return np.concatenate([obs, self._env.normalized_contexts()], axis=1)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._seeds = np.random.default_rng(seed)
        contexts = reset_option(self.task, options, "contexts")
        if contexts is not None:
            self.set_contexts(contexts)
        obs, contexts = self._env.reset(
            int(self._seeds.integers(0, _UINT64, dtype=np.uint64, endpoint=True)))
        return self._with_context(obs), {"context": contexts,
                                                   "context_names": self.context_names}

    def step(self, actions):
        arr = np.asarray(actions)
        if arr.dtype.kind not in "fiub":
            raise TypeError(f"{self.task}: actions of dtype {arr.dtype}, expected numbers")
        obs, rewards, terminated, truncated, contexts = self._env.step(arr)
        return (self._with_context(obs), rewards, terminated, truncated,
                {"context": contexts, "context_names": self.context_names})

    def close(self):
        self._env.close()

    def __repr__(self):
        return (f"<bcpo.VectorEnv {self.num_envs} x {self.task} on {self.backend}, "
                f"{self.threads} thread(s)>")
