#!/usr/bin/env python3
"""Prints how the encoder's z changed over training, from runs kept with train.snapshot_every and
their snapshots embedded (`bcpo embed RUN --snapshot S` for each S; docs/evaluation.md).

For each group of runs (a grid cell's folder with seed*/ runs, or a folder of seed*/ runs) and
each snapshot step: the median over seeds of the within-point share of z's variance (the seed's
"intra-cluster variance", which should shrink as beta grows), of the linear probe's R^2 and of
the rank correlation of z's first principal component with each context feature, and beta at
that step (the trainer's schedule, from the run's config.yaml and summary.json). The run's final
embedding (RUN/embedding_summary.json) is not a snapshot and is not read.

Usage: embedding_over_training.py GROUP_DIR... [--steps S1,S2,...]   (default: every step)"""
import os
import statistics
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bcpo_plot import read_config, read_json  # noqa: E402  (the run files, read alike)


def beta_schedule(run):
    """beta(step) as the trainer anneals it (linear from beta_start at the end of the warm-up to
    beta_end after beta_anneal_steps, or at total_steps), or None when unknown. The metrics'
    beta column is the last encoder update's, which after a window growth is the pretraining's."""
    train = read_config(str(run / "config.yaml")).get("train")
    keys = train if isinstance(train, dict) else {}
    summary = read_json(str(run / "summary.json"))
    try:
        start, end = float(keys["beta_start"]), float(keys["beta_end"])
        anneal, total = int(float(keys["beta_anneal_steps"])), int(float(keys["total_steps"]))
        learning_start = int(summary["warmup_end_step"])
    except (KeyError, ValueError, TypeError):
        return None
    span = anneal if anneal > 0 else max(total - learning_start, 1)

    def beta(step):
        progress = min(max((step - learning_start) / span, 0.0), 1.0)
        return start + (end - start) * progress

    return beta


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def num(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def main(argv):
    steps_wanted = None
    if "--steps" in argv:
        i = argv.index("--steps")
        steps_wanted = {int(s) for s in argv[i + 1].split(",") if s}
        argv = argv[:i] + argv[i + 2:]
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    lines, features = [], set()
    for group in (Path(a) for a in argv):
        runs = sorted(p for p in group.glob("seed*") if (p / "snapshots").is_dir())
        per_step = {}
        for run in runs:
            beta = beta_schedule(run)
            for snap in (run / "snapshots").glob("step_*"):
                summary = read_json(str(snap / "embedding_summary.json"))
                if not summary or not snap.name[5:].isdigit():
                    continue
                step = int(snap.name[5:])
                if steps_wanted is not None and step not in steps_wanted:
                    continue
                features.update(summary.get("features") or {})
                per_step.setdefault(step, []).append((summary, beta(step) if beta else None))
        for step in sorted(per_step):
            lines.append((group.name, step, per_step[step]))
    if not lines:
        print("embedding_over_training: no embedded snapshot (run bcpo embed RUN --snapshot S)",
              file=sys.stderr)
        return 2
    features = sorted(features)
    head = ["group", "step", "seeds", "beta", "within-point share of z's variance"]
    for f in features:
        head += [f"probe R^2 {f}", f"PC1 rank corr. {f}"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for group, step, entries in lines:
        cells = [group, str(step), str(len(entries)),
                 num(median([b for _, b in entries]), 4),
                 num(median([s.get("within_fraction") for s, _ in entries]))]
        for f in features:
            probes = [((s.get("features") or {}).get(f) or {}) for s, _ in entries]
            cells += [num(median([p.get("probe_r2") for p in probes])),
                      num(median([p.get("pc1_rank_correlation") for p in probes]))]
        print("| " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
