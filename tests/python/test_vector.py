"""bcpo.VectorEnv: per-env contexts drawn at every reset or given exactly, next-step autoreset,
threads that change no number, and bad input."""
import numpy as np
import pytest

import bcpo


def random_actions(venv, rng):
    return rng.uniform(venv.single_action_space.low, venv.single_action_space.high,
                       size=(venv.num_envs,) + venv.single_action_space.shape).astype(np.float32)


def test_each_env_draws_its_own_context_at_each_reset_inside_the_train_range():
    venv = bcpo.VectorEnv("cartpole", 8, backend="native", seed=0,
                          train={"pole_mass": [0.05, 0.2], "cart_mass": 1.0})
    obs, info = venv.reset(seed=0)
    assert obs.shape == (8, 4) and obs.dtype == np.float32
    contexts = info["context"]
    assert info["context_names"] == ["pole_mass", "pole_length", "cart_mass"]
    assert contexts.shape == (8, 3)
    assert len(set(contexts[:, 0])) == 8  # each env its own mass
    assert np.all((contexts[:, 0] >= 0.05) & (contexts[:, 0] <= 0.2))
    assert np.all(contexts[:, 2] == 1.0)  # a fixed feature
    rng = np.random.default_rng(0)
    seen_resets = 0
    before = contexts.copy()
    ended = np.zeros(8, bool)
    for _ in range(400):
        obs, rewards, terminated, truncated, info = venv.step(random_actions(venv, rng))
        now = info["context"]
        # An env that ended last step was reset by this one: a new context, reward 0.
        for i in np.flatnonzero(ended):
            assert rewards[i] == 0 and not terminated[i] and not truncated[i]
            assert now[i, 0] != before[i, 0]
            seen_resets += 1
        for i in np.flatnonzero(~ended):
            assert now[i, 0] == before[i, 0]  # no change mid-episode
        ended = terminated | truncated
        before = now.copy()
    assert seen_resets > 8


def test_exact_contexts_for_the_next_resets_then_the_sampler_again():
    venv = bcpo.VectorEnv("hopper", 3, backend="mujoco",
                          contexts=[{"kappa": 0.5}, {"kappa": 1.0}, {"kappa": 2.5}])
    _, info = venv.reset(seed=1)
    assert list(info["context"][:, 0]) == [0.5, 1.0, 2.5]
    venv.set_contexts(np.array([[4.0], [0.1], [1.5]]))
    _, info = venv.reset(seed=1)
    assert list(info["context"][:, 0]) == [4.0, 0.1, 1.5]
    _, info = venv.reset(seed=1)
    assert np.all((info["context"][:, 0] >= 0.75) & (info["context"][:, 0] <= 2.0))  # drawn


def test_the_mass_changes_the_physics_of_its_env_only():
    venv = bcpo.VectorEnv("hopper", 2, backend="mujoco", contexts=[{"kappa": 0.5}, {"kappa": 0.5}])
    obs, _ = venv.reset(seed=3)
    same = [obs]
    actions = np.full((2, 3), 0.5, np.float32)
    for _ in range(20):
        same.append(venv.step(actions)[0])
    same = np.array(same)
    # Two envs, same context: different episode seeds, so their first states differ slightly,
    # but both stay hoppers of the same mass; a heavy one falls otherwise.
    heavy = bcpo.VectorEnv("hopper", 2, backend="mujoco", contexts=[{"kappa": 0.5}, {"kappa": 3.0}])
    obs, _ = heavy.reset(seed=3)
    trace = [obs]
    for _ in range(20):
        trace.append(heavy.step(actions)[0])
    trace = np.array(trace)
    assert np.array_equal(trace[:, 0], same[:, 0])  # env 0: the same seed and context
    assert not np.allclose(trace[:, 1], same[:, 1])


@pytest.mark.parametrize("engine", ["native", "mujoco"])
def test_two_threads_give_the_numbers_of_one(engine):
    task = "cartpole"
    runs = []
    for threads in (1, 2):
        venv = bcpo.VectorEnv(task, 6, backend=engine, threads=threads, seed=5)
        assert venv.threads == threads
        rng = np.random.default_rng(9)
        obs, info = venv.reset(seed=5)
        out = [obs, info["context"]]
        for _ in range(300):
            obs, rewards, terminated, truncated, info = venv.step(random_actions(venv, rng))
            out += [obs, rewards, terminated, truncated, info["context"]]
        runs.append(out)
    assert all(np.array_equal(a, b) for a, b in zip(*runs))


def test_visible_context_and_bad_input():
    venv = bcpo.VectorEnv("cartpole", 2, backend="native", visible_context=True,
                          contexts=[{"pole_mass": 0.2}, {"pole_mass": 0.05}])
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, 7)
    assert obs[0, 4] > obs[1, 4]
    with pytest.raises(ValueError, match=r"actions of shape \(2, 1\)"):
        venv.step(np.zeros((3, 1), np.float32))
    with pytest.raises(ValueError, match="NaN"):
        venv.step(np.full((2, 1), np.nan, np.float32))
    with pytest.raises(bcpo.ContextError, match="pole_mass"):
        venv.set_contexts([{"pole_mass": -1.0}, {}])
    with pytest.raises(bcpo.ContextError, match="unknown"):
        venv.set_contexts([{"kappa": 1.0}, {}])
    with pytest.raises(ValueError, match="num_envs"):
        bcpo.VectorEnv("cartpole", 0, backend="native")
    with pytest.raises(bcpo.ConfigError):
        bcpo.VectorEnv("cartpole", 2, backend="native", train={"pole_mass": [5, 1]})
    venv.close()
    with pytest.raises(bcpo.Error, match="closed"):
        venv.reset()
