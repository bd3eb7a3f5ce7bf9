#!/usr/bin/env python3
"""Prints a markdown table comparing methods from run folders (one folder per method holding
seed*/ run folders, as scripts/run-study.sh writes them).

Per run: the final evaluation return (summary.json final_eval_return), the steps to 80% of it
(the first periodic evaluation whose mean return reaches 0.8 x the final one), the in-distribution
and OOD returns of the final grid evaluation, and the wall time. Per method: the median and the
range over seeds, then the list of per-seed values."""
import json
import statistics
import sys
from pathlib import Path


def steps_to_80(summary):
    final = summary.get("final_eval_return")
    if final is None or final <= 0:
        return None
    for e in summary.get("evaluations", []):
        if e["mean_return"] is not None and e["mean_return"] >= 0.8 * final:
            return e["step"]
    return None


def fmt(values, digits=0):
    values = [v for v in values if v is not None]
    if not values:
        return "n/a"
    med = statistics.median(values)
    if len(values) == 1:
        return f"{med:.{digits}f}"
    return f"{med:.{digits}f} [{min(values):.{digits}f}, {max(values):.{digits}f}]"


def main(folders):
    rows = []
    for folder in folders:
        folder = Path(folder)
        runs = sorted(p for p in folder.glob("seed*") if (p / "summary.json").exists())
        if not runs:
            print(f"summarize_runs: {folder}: no seed*/summary.json", file=sys.stderr)
            continue
        summaries = [json.loads((r / "summary.json").read_text()) for r in runs]
        rows.append((folder.name, len(runs), summaries))
    if not rows:
        return 2
    print("| method | seeds | steps to 80% of final | final eval return | in-dist return "
          "| OOD return | wall s |")
    print("|---|---|---|---|---|---|---|")
    for name, n, ss in rows:
        print(f"| {name} | {n} | {fmt([steps_to_80(s) for s in ss])} "
              f"| {fmt([s.get('final_eval_return') for s in ss], 1)} "
              f"| {fmt([s.get('in_dist_return') for s in ss], 1)} "
              f"| {fmt([s.get('ood_return') for s in ss], 1)} "
              f"| {fmt([s.get('wall_seconds') for s in ss])} |")
    print()
    print("Per seed (steps to 80% / final / in-dist / OOD):")
    for name, n, ss in rows:
        per = ", ".join(
            f"{steps_to_80(s)}/{s.get('final_eval_return'):.0f}/"
            f"{(s.get('in_dist_return') or float('nan')):.0f}/"
            f"{(s.get('ood_return') or float('nan')):.0f}" for s in ss)
        print(f"- {name}: {per}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) < 2:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1:]))
