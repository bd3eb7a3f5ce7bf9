#!/usr/bin/python3
"""Random rollouts of Hopper over kappa (the scale of every mass) on each engine this build has:
the mean return and episode length of a uniform random policy against kappa, one
line per engine. A first look at what the context does to the physics, before any training.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/rollouts_over_kappa.py --out hopper_random.png
"""
import argparse

import numpy as np

import bcpo


def rollout(env, seed, rng):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(
            rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32))
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="hopper")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--out", default="rollouts_over_kappa.png")
    args = parser.parse_args()
    engines = [p["name"] for p in bcpo.plugins()
               if p["kind"] == "env backend" and p["name"] in ("mujoco", "bullet", "box2d")]
    kappas = np.linspace(0.5, 2.5, 9)
    results = {}
    for engine in engines:
        env = bcpo.make(args.task, backend=engine)
        rng = np.random.default_rng(0)
        rows = []
        for kappa in kappas:
            env.set_context({"kappa": float(kappa)})
            episodes = [rollout(env, seed, rng) for seed in range(args.episodes)]
            rows.append((np.mean([r for r, _ in episodes]), np.mean([s for _, s in episodes])))
            print(f"{engine:7s} kappa {kappa:.2f}: mass {env.total_mass():6.2f} kg, "
                  f"return {rows[-1][0]:7.1f}, {rows[-1][1]:5.1f} steps")
        results[engine] = np.array(rows)
        env.close()

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for engine, rows in results.items():
        axes[0].plot(kappas, rows[:, 0], marker="o", label=engine)
        axes[1].plot(kappas, rows[:, 1], marker="o", label=engine)
    for ax, what in zip(axes, ("mean return", "episode length (steps)")):
        ax.axvspan(0.75, 2.0, color="0.9", zorder=0)  # the training range
        ax.set_xlabel("kappa (scale of every mass)")
        ax.set_ylabel(what)
    axes[0].legend()
    fig.suptitle(f"{args.task}: a uniform random policy, {args.episodes} episodes per point")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
