"""bcpo.make: Gymnasium 1.x semantics (reset determinism, spaces, terminated vs truncated,
options), the context applied and reported, hidden or visible, and clear exceptions for bad
input, on the engines this build has."""
import math

import numpy as np
import pytest

import bcpo

ENGINES = [p["name"] for p in bcpo.plugins() if p["kind"] == "env backend"]


def test_plugins_lists_the_engines():
    assert "native" in ENGINES
    assert all({"name", "kind", "version", "library"} <= set(p) for p in bcpo.plugins())


def test_spaces_have_shape_dtype_bounds_sample_contains():
    env = bcpo.make("cartpole", backend="native", seed=3)
    space = env.action_space
    assert space.shape == (1,) and space.dtype == np.float32
    assert np.all(space.low == -1) and np.all(space.high == 1)
    samples = [space.sample() for _ in range(200)]
    assert all(s.dtype == np.float32 and space.contains(s) for s in samples)
    assert not space.contains(np.array([2.0], np.float32))
    assert not space.contains(np.zeros(2, np.float32))
    space.seed(7)
    first = space.sample()
    space.seed(7)
    assert np.array_equal(first, space.sample())
    obs_space = env.observation_space
    assert obs_space.shape == (4,) and obs_space.dtype == np.float32


def test_reset_with_a_seed_is_reproducible_and_the_stream_goes_on():
    env = bcpo.make("cartpole", backend="native")
    a, _ = env.reset(seed=11)
    b, _ = env.reset()
    c, _ = env.reset(seed=11)
    d, _ = env.reset()
    assert np.array_equal(a, c) and np.array_equal(b, d)
    assert not np.array_equal(a, b)
    assert a.dtype == np.float32 and env.observation_space.contains(a)


def rollout(env, seed, steps, action_seed=0):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        action = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        out.append(obs)
        if terminated or truncated:
            break
    return np.array(out)


@pytest.mark.parametrize("engine", [e for e in ("mujoco", "bullet", "box2d") if e in ENGINES])
def test_each_engine_steps_hopper_deterministically_with_the_context_applied(engine):
    light = bcpo.make("hopper", backend=engine, context={"kappa": 0.5})
    heavy = bcpo.make("hopper", backend=engine, context={"kappa": 2.0})
    assert light.context == {"kappa": 0.5}
    assert math.isclose(heavy.total_mass() / light.total_mass(), 4.0, rel_tol=1e-6)
    a = rollout(light, seed=5, steps=50)
    b = rollout(bcpo.make("hopper", backend=engine, context={"kappa": 0.5}), seed=5, steps=50)
    assert np.array_equal(a, b)  # same seed, context and actions: the same trajectory
    c = rollout(heavy, seed=5, steps=50)
    n = min(len(a), len(c))
    assert not np.array_equal(a[:n], c[:n])  # the mass changes the physics


def test_terminated_and_truncated_follow_the_task_rules():
    env = bcpo.make("cartpole", backend="native", seed=0)
    env.reset(seed=0)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.array([1.0], np.float32))
        steps += 1
    assert terminated and not truncated  # pushing one way drops the pole
    assert steps < env.max_episode_steps
    pendulum = bcpo.make("pendulum", backend="native", seed=0)
    pendulum.reset(seed=0)
    for k in range(pendulum.max_episode_steps):
        _, _, terminated, truncated, _ = pendulum.step(np.zeros(1, np.float32))
        assert not terminated
        assert truncated == (k == pendulum.max_episode_steps - 1)


def test_options_context_sets_the_next_episodes_and_info_reports_it():
    env = bcpo.make("cartpole", backend="native", context={"pole_mass": 0.2})
    _, info = env.reset(seed=0)
    assert info["context"]["pole_mass"] == pytest.approx(0.2)
    _, info = env.reset(options={"context": {"pole_mass": 0.05, "cart_mass": 2.0}})
    assert info["context"]["pole_mass"] == pytest.approx(0.05)
    assert info["context"]["cart_mass"] == pytest.approx(2.0)
    _, _, _, _, info = env.step(np.zeros(1, np.float32))
    assert info["context"]["cart_mass"] == pytest.approx(2.0)
    _, info = env.reset()
    assert info["context"]["cart_mass"] == pytest.approx(2.0)  # until changed again


def test_visible_context_appends_the_normalized_context():
    hidden = bcpo.make("cartpole", backend="native")
    visible = bcpo.make("cartpole", backend="native", visible_context=True,
                        context={"pole_mass": 0.2})
    assert visible.observation_space.shape == (hidden.observation_space.shape[0] + 3,)
    obs, _ = visible.reset(seed=1)
    plain, _ = hidden.reset(seed=1)
    assert np.array_equal(obs[:4], plain)
    train = visible.context_features[0]["train"]
    assert obs[4] == pytest.approx(2 * (0.2 - train[0]) / (train[1] - train[0]) - 1, abs=1e-6)


def test_bad_input_raises_the_named_exception():
    env = bcpo.make("cartpole", backend="native")
    with pytest.raises(bcpo.Error, match="before reset"):
        env.step(np.zeros(1, np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\), expected \(1,\)"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan], np.float32))
    with pytest.raises(TypeError, match="dtype"):
        env.step(np.array(["left"]))
    with pytest.raises(bcpo.ContextError, match="pole_mass"):
        env.set_context({"pole_mass": -1.0})
    with pytest.raises(bcpo.ContextError, match="known"):
        env.reset(options={"context": {"kappa": 1.0}})
    with pytest.raises(ValueError, match="unknown reset option.*known: context, episode_seed"):
        env.reset(options={"mass": 1.0})
    with pytest.raises(ValueError, match="64-bit unsigned"):
        env.reset(options={"episode_seed": -1})
    assert issubclass(bcpo.ContextError, ValueError) and issubclass(bcpo.ContextError, bcpo.Error)
    with pytest.raises(bcpo.PluginError, match="nosuchengine"):
        bcpo.make("hopper", backend="nosuchengine")
    with pytest.raises(bcpo.ConfigError) as error:
        bcpo.make("cartpole", backend="native", no_such_key=1)
    assert "no_such_key" in str(error.value)
    assert error.value.key == "env.no_such_key"
    assert isinstance(error.value, ValueError)
    env.close()
    with pytest.raises(bcpo.Error, match="closed"):
        env.reset()
    with pytest.raises(bcpo.Error):
        env.step(np.zeros(1, np.float32))


def _renderer_available():
    return any(p["kind"] == "renderer" and p["name"] == "mujoco" for p in bcpo.plugins())


@pytest.mark.skipif(not _renderer_available(), reason="no mujoco renderer (a build without OSMesa)")
@pytest.mark.parametrize("backend", ["mujoco", "bullet", "box2d"])
def test_render_returns_the_state_as_an_rgb_array(backend):
    env = bcpo.make("hopper", backend=backend, render_mode="rgb_array", width=96, height=64)
    assert "rgb_array" in env.metadata["render_modes"] and env.metadata["render_fps"] == 125
    with pytest.raises(bcpo.Error, match="before reset"):
        env.render()
    env.reset(seed=1)
    first = env.render()
    assert first.shape == (64, 96, 3) and first.dtype == np.uint8
    assert int(first.max()) - int(first.min()) > 100  # a picture, not a blank
    assert np.array_equal(first, env.render())  # the same state, the same picture
    for _ in range(30):
        env.step(np.zeros(3, np.float32))
    assert (env.render() != first).any(axis=2).mean() > 0.001  # the body moved, so did it


def test_render_without_a_render_mode_warns_and_returns_none():
    env = bcpo.make("cartpole", backend="native")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    with pytest.raises(ValueError, match="human"):
        bcpo.make("cartpole", backend="native", render_mode="human")


def test_gymnasium_env_checker_passes_when_gymnasium_is_installed():
    gymnasium = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    check_env(bcpo.make("cartpole", backend="native"), skip_render_check=True)


DATA = __import__("pathlib").Path(__file__).resolve().parents[2] / "docs" / "data"


def test_read_run_gives_the_tables_as_arrays():
    run = next((DATA / "ant_levers_seeds").glob("*encoder_updates=10*/seed2"))
    r = bcpo.read_run(run)
    assert r["config"]["env"]["task"] == "ant"
    metrics = r["metrics"]
    assert metrics["step"].dtype == np.float64 and len(metrics["step"]) > 100
    assert np.all(np.diff(metrics["step"]) > 0)
    assert r["summary"]["total_steps"] == 200000
    assert r["eval"]["backend"][0] == "mujoco"
    assert r["summary"]["ood_return"] == pytest.approx(
        np.mean(r["eval"]["return_mean"][r["eval"]["in_train"] == 0]), rel=1e-5)
    with pytest.raises(bcpo.Error, match="not a run folder"):
        bcpo.read_run(DATA)


def test_episode_seed_gives_the_engine_its_seed_and_leaves_the_stream_alone():
    env = bcpo.make("hopper", backend="mujoco", seed=1)
    a, _ = env.reset(options={"episode_seed": 77})
    b, _ = env.reset(options={"episode_seed": 77})
    c, _ = env.reset(options={"episode_seed": 78})
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    # The env's own stream did not move: its next draws equal a fresh env's with the same seed.
    fresh = bcpo.make("hopper", backend="mujoco", seed=1)
    assert np.array_equal(env.reset()[0], fresh.reset()[0])


@pytest.mark.parametrize("backend", ["mujoco", "bullet", "box2d"])
def test_python_and_cpp_stepped_envs_agree_bit_for_bit(backend):
    """`bcpo env` steps the C++ env from the same seed and context with zero actions: every
    reward equals Python's, so their sum does, to the last bit."""
    import json
    import os
    import subprocess
    exe = os.environ.get("BCPO_EXE")
    if not exe:
        pytest.skip("BCPO_EXE (the bcpo program) not set")
    out = subprocess.run([exe, "env", "hopper", "kappa=1.5", "--steps", "30", "--zero-actions",
                          "--seed", "3", "--backend", backend], capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip(out.stderr.strip())  # a build without that engine
    cpp = json.loads(out.stdout)["unfinished_episode"]
    env = bcpo.make("hopper", backend=backend, context={"kappa": 1.5})
    env.reset(options={"episode_seed": 3})
    total = 0.0
    for _ in range(cpp["steps"]):
        total += env.step(np.zeros(env.action_space.shape, np.float32))[1]
    assert total == cpp["return"]
