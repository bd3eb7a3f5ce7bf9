"""A trained run's policy: bcpo.load(run_dir)."""
import numpy as np

from . import _bcpo


class Policy:
    """The policy a `bcpo train` run saved (model/, or snapshots/step_<S>/ with snapshot=S).

    act(obs, z=None, deterministic=True, seed=0): actions for a batch of observations (B x
    obs_dim, or one observation); BCPO runs act on [s, z], z from encode() (DR and plain runs
    take no z). encode(observations, actions, next_observations, contexts=None) -> (mean,
    log_std) of q(z | window) for B windows of up to `window` steps, each step (s, a, s') as the
    trainer records them from the episode's `window_start`-th step. With `window_actions`
    "probe" (train.window_actions), the window's k steps play `probe_actions` (k x action_dim)
    instead of act()'s actions, as in training and bcpo eval. evaluate(grid="ood",
    episodes=3, seed=0) is `bcpo eval RUN --grid ... --episodes ... --seed ...`: the same
    numbers."""

    def __init__(self, run_dir, snapshot=None):
        self._run = _bcpo.Run(str(run_dir), snapshot)
        info = self._run.info()
        self.run_dir = str(run_dir)
        self.task, self.backend = info["task"], info["backend"]
        self.observation_dim, self.action_dim = info["observation_dim"], info["action_dim"]
        self.latent_dim, self.window = info["latent_dim"], info["window"]
        self.window_start = info["window_start"]
        self.window_actions = info["window_actions"]
        self.probe_actions = self._run.probe_actions()
        self.env_keys = info["env_keys"]
        self.context_features = info["context_features"]
        self.uses_true_context = info["uses_true_context"]

    def make_env(self, **kwargs):
        """The run's own environment (its task, backend and env keys), as bcpo.make gives it;
        kwargs go to bcpo.make (context=..., seed=..., render_mode=...)."""
        from .env import make
        if self.env_keys is None:
            raise ValueError(f"{self.run_dir}: the run's env section has a list or map value, "
                             "which bcpo.make cannot take; use Policy.evaluate()")
        return make(self.task, backend=self.backend, **{**self.env_keys, **kwargs})

    def act(self, obs, z=None, deterministic=True, seed=0):
        obs = np.asarray(obs, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        zz = None
        if z is not None:
            zz = np.asarray(z, dtype=np.float32)
            zz = zz[None, :] if zz.ndim == 1 else zz
        actions = self._run.act(batch, zz, bool(deterministic), int(seed))
        return actions[0] if single else actions

    def encode(self, observations, actions, next_observations, contexts=None):
        return self._run.encode(np.asarray(observations, np.float32),
                                np.asarray(actions, np.float32),
                                np.asarray(next_observations, np.float32),
                                None if contexts is None else np.asarray(contexts, np.float32))

    def evaluate(self, grid="ood", backend=None, episodes=3, seed=0):
        """`bcpo eval RUN --grid GRID --episodes N --seed S [--backend B]` in-process (no file
        written): a dict with backend, grid, points (context, in_train, returns, return_mean,
        return_std), in_dist_return, ood_return and dropped_keys (the trained backend's own env
        keys another backend does not take)."""
        return self._run.evaluate(str(grid), int(episodes), int(seed), backend or "")

    def __repr__(self):
        return (f"<bcpo.Policy {self.task} on {self.backend}, z of {self.latent_dim} from "
                f"{self.window} steps>")


def load(run_dir, snapshot=None):
    """The trained policy of a run folder (snapshot=S: the one of snapshots/step_<S>/)."""
    return Policy(run_dir, snapshot)
