#!/usr/bin/python3
"""A numpy agent on a bcpo.VectorEnv: the cross-entropy method over linear policies a = clip(W s),
each candidate scored by one episode per env, every env drawing its own context (pole mass,
pole length, cart mass) at each reset. The policy never sees the context: the domain-
randomization setting, in a few lines of numpy over the C++ envs.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/vector_numpy_agent.py
"""
import argparse

import numpy as np

import bcpo


def episode_returns(venv, weights):
    """One episode per env, env i acting with weights[i]; the returns (num_envs,)."""
    obs, _ = venv.reset()
    low, high = venv.single_action_space.low, venv.single_action_space.high
    returns = np.zeros(venv.num_envs)
    running = np.ones(venv.num_envs, bool)
    while running.any():
        actions = np.clip(np.einsum("nao,no->na", weights, obs), low, high).astype(np.float32)
        obs, rewards, terminated, truncated, _ = venv.step(actions)
        returns += np.where(running, rewards, 0.0)
        running &= ~(terminated | truncated)  # an ended env's next step autoresets: not counted
    return returns


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="cartpole")
    parser.add_argument("--backend", default="native")
    parser.add_argument("--envs", type=int, default=32, help="candidates per iteration")
    parser.add_argument("--iterations", type=int, default=15)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    venv = bcpo.VectorEnv(args.task, args.envs, backend=args.backend, threads=args.threads,
                          seed=0)
    act_dim = venv.single_action_space.shape[0]
    obs_dim = venv.single_observation_space.shape[0]
    rng = np.random.default_rng(0)
    mean, std = np.zeros((act_dim, obs_dim)), np.ones((act_dim, obs_dim))
    elite = max(2, args.envs // 5)
    for it in range(args.iterations):
        weights = mean + std * rng.standard_normal((args.envs, act_dim, obs_dim))
        returns = episode_returns(venv, weights)
        best = weights[np.argsort(returns)[-elite:]]
        mean, std = best.mean(0), best.std(0) + 0.02
        print(f"iteration {it:2d}: return mean {returns.mean():8.1f}, best {returns.max():8.1f}")
    final = episode_returns(venv, np.repeat(mean[None], args.envs, 0))
    print(f"the mean policy over {args.envs} new contexts: return {final.mean():.1f} "
          f"[{final.min():.1f}, {final.max():.1f}]")
    venv.close()


if __name__ == "__main__":
    main()
