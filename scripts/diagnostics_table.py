#!/usr/bin/env python3
"""Prints markdown tables of what a context-encoder study's runs say beyond their returns, from
method folders holding seed*/ run folders (a grid's <out>/<config>/ folders, or run-study.sh's):

1. per method and seed: the final window k, the OOD return on the extreme grid, the in-dist / OOD
   returns of the final grid evaluation and of the same grid with z pinned to the mean z of
   another context (`bcpo eval --z-from A`: does the agent use z?), and what `bcpo embed`
   measured of z (the linear probe's cross-validated R^2 of each feature, z's first principal
   component's rank correlation with it, the within-point share of z's variance);
2. the mean return at each point of the final grid (eval.csv), median over seeds per method.

Run the evaluations first (the commands of docs/results.md); a missing number prints as '-'.
Usage: diagnostics_table.py METHOD_DIR... [--backend mujoco]"""
import csv
import json
import statistics
import sys
from pathlib import Path


def load(path):
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def num(x, digits=0):
    return "-" if x is None else f"{x:.{digits}f}"


def main(argv):
    backend = "mujoco"
    if "--backend" in argv:
        i = argv.index("--backend")
        backend = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    folders = [Path(a) for a in argv]
    rows, per_point = [], {}
    pins = set()
    for folder in folders:
        for run in sorted(p for p in folder.glob("seed*") if (p / "summary.json").exists()):
            summary = load(run / "summary.json") or {}
            evals = (load(run / "eval_summary.json") or {}).get(backend, {})
            for grid in evals:
                if "+z_from=" in grid:
                    pins.add(grid.split("+z_from=")[1])
            embed = load(run / "embedding_summary.json") or {}
            rows.append((folder.name, run.name, summary, evals, embed))
            eval_csv = run / "eval.csv"
            if eval_csv.exists():
                with eval_csv.open() as f:
                    for r in csv.DictReader(f):
                        point = tuple((k, r[k]) for k in r
                                      if k not in ("backend", "in_train", "return_mean",
                                                   "return_std", "episodes"))
                        per_point.setdefault(folder.name, {}).setdefault(
                            (point, r["in_train"]), []).append(float(r["return_mean"]))
    if not rows:
        print("diagnostics_table: no run with summary.json", file=sys.stderr)
        return 2
    pins = sorted(pins, key=float)
    features = sorted({f for *_, e in rows for f in (e.get("features") or {})})
    head = ["method", "seed", "k", "in-dist", "OOD", "extreme OOD"]
    for a in pins:
        head += [f"in-dist, z of {a}", f"OOD, z of {a}"]
    for f in features:
        head += [f"probe R^2 {f}", f"PC1 rank corr. {f}"]
    head += ["within-point share of z's variance"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for method, seed, summary, evals, embed in rows:
        cells = [method, seed.replace("seed", ""), num(summary.get("encoder_window")),
                 num(summary.get("in_dist_return")), num(summary.get("ood_return")),
                 num((evals.get("extreme") or {}).get("ood_return"))]
        for a in pins:
            pinned = evals.get(f"ood+z_from={a}") or {}
            cells += [num(pinned.get("in_dist_return")), num(pinned.get("ood_return"))]
        for f in features:
            probe = (embed.get("features") or {}).get(f) or {}
            cells += [num(probe.get("probe_r2"), 2), num(probe.get("pc1_rank_correlation"), 2)]
        cells.append(num(embed.get("within_fraction"), 2))
        print("| " + " | ".join(cells) + " |")
    print()
    points = sorted({p for m in per_point.values() for p in m},
                    key=lambda p: [float(v) for _, v in p[0]])
    methods = list(per_point)
    print("| " + " | ".join(["context", "set"] + methods) + " |")
    print("|" + "---|" * (2 + len(methods)))
    for p in points:
        label = " ".join(f"{k}={v}" for k, v in p[0])
        cells = [label, "in" if p[1] == "1" else "ood"]
        for m in methods:
            values = per_point[m].get(p)
            cells.append(num(statistics.median(values)) if values else "-")
        print("| " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1:]))
