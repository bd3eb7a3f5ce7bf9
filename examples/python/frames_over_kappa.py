#!/usr/bin/python3
"""Pictures of Hopper under the same actions at three masses, on each engine this build has: a
grid of frames (engines down, kappa across) after the same number of steps of the same
constant action, drawn with env.render(). What the context does to a body, seen.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/frames_over_kappa.py --out hopper_frames.png
"""
import argparse

import numpy as np

import bcpo


def frame_after(backend, kappa, steps, action):
    env = bcpo.make("hopper", backend=backend, context={"kappa": kappa}, render_mode="rgb_array",
                    width=240, height=180)
    env.reset(seed=0)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(np.full(3, action, np.float32))
        if terminated or truncated:
            break
    picture = env.render()
    env.close()
    return picture


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="hopper_frames.png")
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--action", type=float, default=0.4, help="every joint's torque, -1..1")
    args = parser.parse_args()
    engines = [p["name"] for p in bcpo.plugins()
               if p["kind"] == "env backend" and p["name"] in ("mujoco", "bullet", "box2d")]
    rows = [np.concatenate([frame_after(e, k, args.steps, args.action) for k in (0.5, 1.0, 2.5)],
                           axis=1) for e in engines]
    import matplotlib.pyplot as plt

    plt.imsave(args.out, np.concatenate(rows, axis=0))
    print(f"{args.out}: {', '.join(engines)} down, kappa 0.5, 1, 2.5 across, after "
          f"{args.steps} steps")


if __name__ == "__main__":
    main()
