"""bcpo.load: a run trained by the CLI, evaluated from Python with the numbers of `bcpo eval`,
and its policy acting on z that a Python loop encodes from the episode's first k steps (that
loop's return is not yet compared with `bcpo eval` at the same context: the evaluation's
episode seeds and its z before the first step are not reproduced here)."""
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


def test_a_python_loop_acts_on_z_encoded_from_the_episodes_first_steps(run_dir):
    policy = bcpo.load(run_dir)
    env = bcpo.make("cartpole", backend="native", context={"pole_mass": 0.2})
    obs, _ = env.reset(seed=0)
    window = [[], [], []]
    z = np.zeros(policy.latent_dim, np.float32)
    total, steps, done = 0.0, 0, False
    while not done:
        if steps > 0:
            mean, _ = policy.encode(np.array(window[0])[None], np.array(window[1])[None],
                                    np.array(window[2])[None])
            z = mean[0]
        action = policy.act(obs, z)
        assert action.shape == (1,) and np.all(np.abs(action) <= 1)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        if len(window[0]) < policy.window:
            for part, value in zip(window, (obs, action, next_obs)):
                part.append(value)
        obs, total, steps, done = next_obs, total + reward, steps + 1, terminated or truncated
    assert steps > 0 and total > 0
    # The same window twice gives the same z; a longer window is refused.
    a, _ = policy.encode(np.array(window[0])[None], np.array(window[1])[None],
                         np.array(window[2])[None])
    b, _ = policy.encode(np.array(window[0])[None], np.array(window[1])[None],
                         np.array(window[2])[None])
    assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="windows of 1 to"):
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


def test_probe_runs_expose_the_probe_sequence(run_dir, tmp_path):
    plain = bcpo.load(run_dir)
    assert plain.window_actions == "policy"
    assert plain.probe_actions.shape == (0, plain.action_dim)
    out = tmp_path / "probe"
    subprocess.run([BCPO_EXE, "train", f"{SOURCE}/configs/cartpole_sac.yaml", "encoder.name=kl",
                    "encoder.hidden=[16]", "encoder.window=4", "train.window_actions=probe",
                    "train.probe_seed=3", "train.encoder_batch_size=16",
                    "train.encoder_pretrain_steps=2", "train.encoder_updates=1",
                    "agent.actor_hidden=[16]", "agent.critic_hidden=[16]",
                    "train.warmup_steps=200", "train.batch_size=32", "train.total_steps=400",
                    "train.eval_grid_episodes=1", "train.tensorboard=false", "--quiet",
                    "--out", str(out)], check=True, capture_output=True)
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
