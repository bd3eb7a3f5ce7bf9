#!/usr/bin/python3
"""How much of kappa a window of an episode's first steps holds, before any encoder is trained:
the cross-validated R^2 of a ridge regression of kappa on the raw window (s, a, s' of k steps),
with the window's actions random (a fresh draw every episode), one fixed sequence (the same in
every episode, as train.window_actions: probe plays), or zero. A low R^2 under random actions
and a high one under a fixed sequence says the actions, not the physics, hide the context.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/window_readout.py --task ant
"""
import argparse

import numpy as np

import bcpo


def windows(task, backend, actions, k, start, per_kappa, kappas):
    env = bcpo.make(task, backend=backend, seed=0)
    shape, low, high = env.action_space.shape, env.action_space.low, env.action_space.high
    draws = np.random.default_rng(0)
    fixed = np.random.default_rng(1).uniform(low, high, (start + k,) + shape).astype(np.float32)
    rows, labels = [], []
    for i, kappa in enumerate(kappas):
        for episode in range(per_kappa):
            obs, _ = env.reset(seed=1000 * i + episode, options={"context": {"kappa": float(kappa)}})
            steps = []
            for t in range(start + k):
                if actions == "random":
                    action = draws.uniform(low, high).astype(np.float32)
                elif actions == "fixed":
                    action = fixed[t]
                else:
                    action = np.zeros(shape, np.float32)
                next_obs, _, terminated, truncated, _ = env.step(action)
                if t >= start:
                    steps.append(np.concatenate([obs, action, next_obs]))
                obs = next_obs
                if terminated or truncated:
                    break
            if len(steps) == k:  # episodes that ended inside the window are left out
                rows.append(np.concatenate(steps))
                labels.append(kappa)
    env.close()
    return np.array(rows), np.array(labels)


def cross_validated_r2(x, y, ridge, folds=5):
    order = np.random.default_rng(2).permutation(len(y))
    predicted = np.zeros(len(y))
    for held in np.array_split(order, folds):
        fit = np.setdiff1d(order, held)
        mean, scale = x[fit].mean(0), x[fit].std(0) + 1e-8
        a, b = (x[fit] - mean) / scale, (x[held] - mean) / scale
        w = np.linalg.solve(a.T @ a + ridge * np.eye(a.shape[1]), a.T @ (y[fit] - y[fit].mean()))
        predicted[held] = b @ w + y[fit].mean()
    return 1 - ((predicted - y) ** 2).sum() / ((y - y.mean()) ** 2).sum()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="ant")
    parser.add_argument("--backend", default="mujoco")
    parser.add_argument("--window", type=int, default=10, help="k, steps in the window")
    parser.add_argument("--start", type=int, default=0, help="steps after the reset it starts")
    parser.add_argument("--episodes", type=int, default=40, help="episodes per kappa")
    parser.add_argument("--ridge", type=float, nargs="+", default=[10.0, 100.0, 1000.0])
    args = parser.parse_args()
    kappas = np.linspace(0.5, 2.5, 9)  # the OOD grid of every locomotion task
    print(f"{args.task} on {args.backend}: k = {args.window} from step {args.start}, "
          f"{args.episodes} episodes at each of 9 kappa in [0.5, 2.5]")
    print("actions  episodes  " + "  ".join(f"R^2 (ridge {r:g})" for r in args.ridge))
    for actions in ("random", "fixed", "zero"):
        x, y = windows(args.task, args.backend, actions, args.window, args.start, args.episodes,
                       kappas)
        scores = [cross_validated_r2(x, y, r) for r in args.ridge]
        print(f"{actions:7}  {len(y):8}  " + "  ".join(f"{s:16.3f}" for s in scores))


if __name__ == "__main__":
    main()
