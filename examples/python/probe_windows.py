#!/usr/bin/python3
"""Windows of an episode's first k steps under one fixed action sequence (as
train.window_actions: probe plays it), saved for bench/encoder_readout.cpp: a training set with
the context drawn over its train range, then a test set at the OOD grid's 9 values.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/probe_windows.py --task ant \
        --train 2000 --test-per-value 60 --out /tmp/ant_windows.bin

File layout (little-endian): int64 rows, columns, train rows, observation dim, action dim, k;
then float32 windows (rows x columns, one window per row: k steps of (s, a, s') as the replay
buffer records them); then float32 context values (rows), the first `train rows` of each for
training.
"""
import argparse

import numpy as np

import bcpo


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="ant")
    parser.add_argument("--backend", default="mujoco")
    parser.add_argument("--feature", default="kappa", help="the context feature to vary")
    parser.add_argument("--low", type=float, default=0.75, help="train range's low end")
    parser.add_argument("--high", type=float, default=2.0, help="train range's high end")
    parser.add_argument("--ood", type=float, nargs=2, default=[0.5, 2.5], help="the test grid's ends")
    parser.add_argument("--window", type=int, default=10, help="k")
    parser.add_argument("--train", type=int, default=2000, help="training windows")
    parser.add_argument("--test-per-value", type=int, default=60)
    parser.add_argument("--probe-seed", type=int, default=1)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()

    env = bcpo.make(args.task, backend=args.backend, seed=0)
    low, high = env.action_space.low, env.action_space.high
    probe = np.random.default_rng(args.probe_seed).uniform(
        low, high, (args.window,) + env.action_space.shape).astype(np.float32)

    def window(value, seed):
        obs, _ = env.reset(seed=seed, options={"context": {args.feature: float(value)}})
        steps = []
        for action in probe:
            next_obs, _, terminated, truncated, _ = env.step(action)
            steps.append(np.concatenate([obs, action, next_obs]))
            obs = next_obs
            if terminated or truncated:
                return None  # an episode that ended inside the window is left out
        return np.concatenate(steps).astype(np.float32)

    draws = np.random.default_rng(7)
    rows, values, seed = [], [], 100000
    while len(rows) < args.train:
        value = draws.uniform(args.low, args.high)
        w = window(value, seed)
        seed += 1
        if w is not None:
            rows.append(w)
            values.append(value)
    for value in np.linspace(args.ood[0], args.ood[1], 9):
        for _ in range(args.test_per_value):
            w = window(value, seed)
            seed += 1
            if w is not None:
                rows.append(w)
                values.append(value)
    env.close()
    x, y = np.array(rows, np.float32), np.array(values, np.float32)
    obs_dim = env.observation_space.shape[0]
    act_dim = env.action_space.shape[0]
    with open(args.out, "wb") as f:
        np.array([x.shape[0], x.shape[1], args.train, obs_dim, act_dim, args.window],
                 "<i8").tofile(f)
        x.astype("<f4").tofile(f)
        y.astype("<f4").tofile(f)
    print(f"{args.out}: {args.train} training windows, {x.shape[0] - args.train} test windows, "
          f"{x.shape[1]} values each")


if __name__ == "__main__":
    main()
