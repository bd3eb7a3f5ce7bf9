#!/usr/bin/env python3
"""The sim-to-sim tables of a study folder (scripts/sim2sim-study.sh): for each method, a matrix
of train engine x evaluation engine, each cell the median and the range (min-max) over seeds of
the in-distribution and of the OOD return, from each run's eval_summary.json (grid "ood").

    python3 scripts/sim2sim_table.py STUDY_DIR [--grid ood]
"""

import argparse
import json
import os
import statistics
import sys

ENGINES = ["mujoco", "bullet", "box2d"]
TRAINED = ENGINES + ["mixture"]
LABELS = {"bcpo": "BCPO (KL)", "bcpo_infonce": "BCPO (InfoNCE)", "dr": "DR", "oracle": "Oracle"}


def cell(values):
    if not values:
        return "-"
    return f"{statistics.median(values):.0f} [{min(values):.0f}-{max(values):.0f}]"


def main(argv):
    parser = argparse.ArgumentParser(prog="sim2sim_table")
    parser.add_argument("study")
    parser.add_argument("--grid", default="ood")
    args = parser.parse_args(argv)
    table = {}  # (method, trained) -> engine -> metric -> values
    seeds = {}
    for name in sorted(os.listdir(args.study)):
        folder = os.path.join(args.study, name)
        if not os.path.isdir(folder) or "_" not in name:
            continue
        method, trained = name.rsplit("_", 1)
        for run in sorted(os.listdir(folder)):
            path = os.path.join(folder, run, "eval_summary.json")
            if not os.path.isfile(path):
                continue
            with open(path, encoding="utf-8") as f:
                summary = json.load(f)
            seeds.setdefault((method, trained), []).append(run)
            for engine, grids in summary.items():
                entry = grids.get(args.grid) if isinstance(grids, dict) else None
                if not isinstance(entry, dict):
                    continue
                for metric in ("in_dist_return", "ood_return"):
                    v = entry.get(metric)
                    if isinstance(v, (int, float)):
                        table.setdefault((method, trained), {}).setdefault(engine, {}).setdefault(
                            metric, []).append(float(v))
    if not table:
        print(f"sim2sim_table: no eval_summary.json under {args.study}", file=sys.stderr)
        return 1
    methods = sorted({m for m, _ in table}, key=lambda m: list(LABELS).index(m)
                     if m in LABELS else 99)
    for metric, title in (("in_dist_return", "in-distribution"), ("ood_return", "OOD")):
        print(f"\n{title} return, median [min-max] over seeds (grid {args.grid}):\n")
        print("| method | trained on | runs | " + " | ".join(f"on {e}" for e in ENGINES) + " |")
        print("|---|---|---|" + "---|" * len(ENGINES))
        for method in methods:
            for trained in TRAINED:
                per = table.get((method, trained))
                if per is None:
                    continue
                row = [cell(per.get(e, {}).get(metric, [])) for e in ENGINES]
                n = len(seeds[(method, trained)])
                print(f"| {LABELS.get(method, method)} | {trained} | {n} | " + " | ".join(row)
                      + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
