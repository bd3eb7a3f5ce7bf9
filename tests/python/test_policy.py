"""bcpo.load: a run trained by the CLI, evaluated from Python with the numbers of `bcpo eval`,
and its policy acting on z that a Python loop encodes from the episode's first k steps: that
loop, on the run's own env with bcpo eval's episode seeds, returns what bcpo eval returns."""
import csv
import os
import subprocess

import numpy as np
import pytest

import bcpo

BCPO_EXE = os.environ.get("BCPO_EXE")
SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

pytestmark = pytest.mark.skipif(not BCPO_EXE, reason="BCPO_EXE (the bcpo program) not set")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "bcpo"
    subprocess.run([BCPO_EXE, "train", f"{SOURCE}/configs/cartpole_sac.yaml", "encoder.name=kl",
                    "encoder.hidden=[32,32]", "train.encoder_batch_size=32",
                    "train.encoder_pretrain_steps=20", "train.encoder_updates=5",
                    "agent.actor_hidden=[32,32]", "agent.critic_hidden=[32,32]",
                    "train.warmup_steps=300", "train.batch_size=64", "train.total_steps=1500",
                    "train.eval_grid_episodes=1", "train.tensorboard=false", "--quiet",
                    "--out", str(out)], check=True, capture_output=True)
    return out


@pytest.fixture(scope="module")
def probe_run_dir(tmp_path_factory):
    """A short run whose window (4 steps from step 2) plays the probe sequence."""
    out = tmp_path_factory.mktemp("probe") / "bcpo"
    subprocess.run([BCPO_EXE, "train", f"{SOURCE}/configs/cartpole_sac.yaml", "encoder.name=kl",
                    "encoder.hidden=[16]", "encoder.window=4", "encoder.window_start=2",
                    "train.window_actions=probe", "train.probe_seed=3",
                    "train.encoder_batch_size=16", "train.encoder_pretrain_steps=2",
                    "train.encoder_updates=1", "agent.actor_hidden=[16]",
                    "agent.critic_hidden=[16]", "train.warmup_steps=200", "train.batch_size=32",
                    "train.total_steps=400", "train.eval_grid_episodes=1",
                    "train.tensorboard=false", "--quiet", "--out", str(out)],
                   check=True, capture_output=True)
    return out


def test_evaluate_equals_bcpo_eval(run_dir):
    policy = bcpo.load(run_dir)
    assert policy.task == "cartpole" and policy.latent_dim > 0 and policy.window > 0
    mine = policy.evaluate(grid="in", episodes=2, seed=3)
    subprocess.run([BCPO_EXE, "eval", str(run_dir), "--grid", "in", "--episodes", "2",
                    "--seed", "3"], check=True, capture_output=True)
    with open(run_dir / "eval_in.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(mine["points"])
    for row, point in zip(rows, mine["points"]):
        for name, value in point["context"].items():
            assert float(row[name]) == pytest.approx(value)
        assert float(row["return_mean"]) == pytest.approx(point["return_mean"], rel=1e-6)


def test_evaluate_on_another_engine_equals_bcpo_eval_backend(run_dir):
    policy = bcpo.load(run_dir)
    mine = policy.evaluate(grid="in", backend="mujoco", episodes=1, seed=4)
    assert mine["backend"] == "mujoco"
    subprocess.run([BCPO_EXE, "eval", str(run_dir), "--grid", "in", "--episodes", "1",
                    "--seed", "4", "--backend", "mujoco"], check=True, capture_output=True)
    with open(run_dir / "eval_mujoco_in.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["backend"] for r in rows] == ["mujoco"] * len(mine["points"])
    for row, point in zip(rows, mine["points"]):
        assert float(row["return_mean"]) == pytest.approx(point["return_mean"], rel=1e-6)
    own = policy.evaluate(grid="in", episodes=1, seed=4)
    assert own["backend"] == "native"
    assert [p["return_mean"] for p in own["points"]] != [p["return_mean"] for p in mine["points"]]


def test_encode_windows_of_0_to_k_steps(run_dir):
    policy = bcpo.load(run_dir)
    env = policy.make_env(context={"pole_mass": 0.2})
    obs, _ = env.reset(seed=0)
    window = [[], [], []]
    for _ in range(3):
        action = env.action_space.sample()
        next_obs, _, _, _, _ = env.step(action)
        for part, value in zip(window, (obs, action, next_obs)):
            part.append(value)
        obs = next_obs
    # The same window twice gives the same z, another window another z.
    a, _ = policy.encode(*(np.array(part)[None] for part in window))
    b, _ = policy.encode(*(np.array(part)[None] for part in window))
    c, _ = policy.encode(*(np.array(part[:2])[None] for part in window))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    # The empty window (z before the first step) is one z for every batch entry.
    empty, _ = policy.encode(np.zeros((2, 0, 4), np.float32), np.zeros((2, 0, 1), np.float32),
                             np.zeros((2, 0, 4), np.float32))
    assert empty.shape == (2, policy.latent_dim) and np.array_equal(empty[0], empty[1])
    with pytest.raises(ValueError, match="windows of 0 to"):
        long = np.zeros((1, policy.window + 1, 4), np.float32)
        policy.encode(long, np.zeros((1, policy.window + 1, 1), np.float32), long)


def test_bad_input_to_a_policy_raises():
    with pytest.raises(bcpo.Error, match="nowhere"):
        bcpo.load("/nowhere/run")


def test_act_checks_shapes(run_dir):
    policy = bcpo.load(run_dir)
    with pytest.raises(ValueError, match="acts on z"):
        policy.act(np.zeros(4, np.float32))
    with pytest.raises(ValueError, match="observations of shape"):
        policy.act(np.zeros((2, 5), np.float32), np.zeros((2, policy.latent_dim)))
    with pytest.raises(bcpo.PluginError, match="bulet"):
        policy.evaluate(backend="bulet")


def test_probe_runs_expose_the_probe_sequence(run_dir, probe_run_dir):
    plain = bcpo.load(run_dir)
    assert plain.window_actions == "policy"
    assert plain.probe_actions.shape == (0, plain.action_dim)
    out = probe_run_dir
    policy = bcpo.load(out)
    assert policy.window_actions == "probe"
    probe = policy.probe_actions
    assert probe.shape == (4, policy.action_dim) and probe.dtype == np.float32
    env = bcpo.make("cartpole", backend=policy.backend)
    assert all(env.action_space.contains(a) for a in probe)
    assert len({tuple(a) for a in probe}) == 4  # a sequence, not one action repeated
    mine = policy.evaluate(grid="in", episodes=1, seed=2)
    subprocess.run([BCPO_EXE, "eval", str(out), "--grid", "in", "--episodes", "1", "--seed", "2"],
                   check=True, capture_output=True)
    with open(out / "eval_in.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for row, point in zip(rows, mine["points"]):
        assert float(row["return_mean"]) == pytest.approx(point["return_mean"], rel=1e-6)


def python_episode(policy, env, context, episode_seed):
    """One episode as bcpo eval runs it, written in Python: z from the window recorded so far
    (the empty window before the first step), fixed once the window holds k steps; the probe's
    actions inside the window where the run has one."""
    obs, _ = env.reset(options={"context": context, "episode_seed": episode_seed})
    k, start = policy.window, policy.window_start
    recorded = []  # (s, a, s') of the window's steps
    total, t = 0.0, 0
    while True:
        if policy.window_actions == "probe" and start <= t < start + k:
            action = policy.probe_actions[t - start]
        else:
            z = None
            if policy.latent_dim:
                n = len(recorded)
                windows = [np.array([step[i] for step in recorded], np.float32).reshape(
                    1, n, dim) for i, dim in ((0, policy.observation_dim),
                                              (1, policy.action_dim),
                                              (2, policy.observation_dim))]
                z = policy.encode(*windows)[0][0]
            action = policy.act(obs, z=z)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        total += reward
        if start <= t < start + k:
            recorded.append((obs, action, next_obs))
        if terminated or truncated:
            return total
        obs, t = next_obs, t + 1


@pytest.mark.parametrize("probe", [False, True])
def test_a_python_loop_returns_what_bcpo_eval_returns(run_dir, probe_run_dir, probe):
    out = probe_run_dir if probe else run_dir
    policy = bcpo.load(out)
    env = policy.make_env()
    result = policy.evaluate(grid="in", episodes=2, seed=5)  # == bcpo eval (tests above)
    seeds = bcpo.evaluation_seeds(5, 2)
    for point in result["points"][:3]:
        mine = [python_episode(policy, env, point["context"], s) for s in seeds]
        assert mine == point["returns"], point["context"]


@pytest.mark.parametrize("backend", ["mujoco", "bullet", "box2d"])
def test_a_python_loop_on_another_engine_returns_what_evaluate_returns(run_dir, backend):
    """The Python env is the C++ plugin: stepped from Python with the evaluation's seeds, each
    engine gives the returns `bcpo eval --backend` gives (bit for bit)."""
    policy = bcpo.load(run_dir)
    try:
        result = policy.evaluate(grid="in", backend=backend, episodes=1, seed=6)
    except bcpo.Error as error:  # a build without that engine
        pytest.skip(str(error))
    dropped = {key.split(".", 1)[1] for key in result["dropped_keys"]}
    keys = {k: v for k, v in policy.env_keys.items() if k not in dropped}
    env = bcpo.make(policy.task, backend=backend, **keys)
    seeds = bcpo.evaluation_seeds(6, 1)
    for point in result["points"][:2]:
        mine = [python_episode(policy, env, point["context"], s) for s in seeds]
        assert mine == point["returns"], (backend, point["context"])
