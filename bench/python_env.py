#!/usr/bin/python3
"""Env steps per second of bcpo.VectorEnv stepped from Python with random actions, beside
`bcpo bench env TASK` (the C++ env on one thread) in the same run, and threads=2 against
threads=1; the cost of one bcpo.make(...).step call against the C++ step on CartPole (native).
Medians of --repeats alternating repeats. The machine is shared: run it with the other core
idle for figures to quote.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_env.py [--bcpo build/bin/bcpo]
"""
import argparse
import json
import subprocess
import time

import numpy as np

import bcpo


def vector_rate(task, backend, num_envs, threads, steps):
    venv = bcpo.VectorEnv(task, num_envs, backend=backend, threads=threads, seed=0)
    rng = np.random.default_rng(0)
    low, high = venv.single_action_space.low, venv.single_action_space.high
    actions = [rng.uniform(low, high, size=(num_envs, low.shape[0])).astype(np.float32)
               for _ in range(64)]
    venv.reset(seed=0)
    start = time.perf_counter()
    for k in range(steps // num_envs):
        venv.step(actions[k % 64])
    return (steps // num_envs) * num_envs / (time.perf_counter() - start)


def single_step_seconds(steps):
    env = bcpo.make("cartpole", backend="native", seed=0)
    action = np.zeros(1, np.float32)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return (time.perf_counter() - start) / steps


def cpp_rate(exe, task, backend, steps):
    out = subprocess.run([exe, "bench", "env", task, "--backend", backend, "--steps", str(steps),
                          "--repeats", "1", "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["env_steps_per_second"]


def cpp_rollout_rate(exe, task, backend, steps):
    """`bcpo env TASK`: the C++ env stepped by a C++ random policy (for a backend such as native
    that `bcpo bench env` cannot time against bare physics)."""
    out = subprocess.run([exe, "env", task, "--backend", backend, "--steps", str(steps)],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["steps_per_second"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bcpo", default="build/bin/bcpo")
    parser.add_argument("--task", default="hopper")
    parser.add_argument("--backend", default="mujoco")
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=32000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rows = {"cpp": [], "vector_1": [], "vector_2": [], "cartpole_cpp": [], "cartpole_py": []}
    for _ in range(args.repeats):
        rows["cpp"].append(cpp_rate(args.bcpo, args.task, args.backend, args.steps))
        rows["vector_1"].append(vector_rate(args.task, args.backend, args.envs, 1, args.steps))
        rows["vector_2"].append(vector_rate(args.task, args.backend, args.envs, 2, args.steps))
        rows["cartpole_cpp"].append(1.0 / cpp_rollout_rate(args.bcpo, "cartpole", "native",
                                                           200000))
        rows["cartpole_py"].append(single_step_seconds(200000))
    med = {k: float(np.median(v)) for k, v in rows.items()}
    print(f"{args.task} on {args.backend}: C++ env {med['cpp']:.0f} steps/s; VectorEnv x"
          f"{args.envs} from Python, 1 thread {med['vector_1']:.0f} "
          f"({med['vector_1'] / med['cpp']:.2f}x), 2 threads {med['vector_2']:.0f} "
          f"({med['vector_2'] / med['vector_1']:.2f}x of 1 thread)")
    print(f"cartpole (native): C++ step {1e6 * med['cartpole_cpp']:.2f} us, bcpo.make step from "
          f"Python {1e6 * med['cartpole_py']:.2f} us "
          f"(+{1e6 * (med['cartpole_py'] - med['cartpole_cpp']):.2f} us)")
    print(json.dumps({"medians": med, "repeats": args.repeats, "envs": args.envs}))


if __name__ == "__main__":
    main()
