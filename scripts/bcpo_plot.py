#!/usr/bin/env python3
"""Figures from BCPO run folders; `bcpo plot RUN_DIR... [--out DIR]` runs this script.

Each RUN_DIR is a run folder written by `bcpo train` (config.yaml, metrics.csv, summary.json,
and, when the run has them, eval.csv and embedding.csv), or a folder whose subfolders are run
folders (runs/<name>/ with seed1/, seed2/, ...), or a run's snapshot folder
(RUN_DIR/snapshots/step_<S>/, after `bcpo embed RUN_DIR --snapshot S`; labelled with its step).
Runs are grouped by the config's `name` (the
seeds of one experiment) and labelled by method from the encoder they use.

Writes into --out (default ./plots), at 120 dpi:
  learning_curves.png   return vs environment steps, mean and 95% band across seeds
  ood_vs_context.png    evaluation return vs each context feature, training range shaded
  embedding.png         the encoder's z coloured by context (PCA to 2-D above 2 dimensions)
  mi_vs_fano.png        the I(C;Z) estimate against the Fano bound over training
  sim2sim.png           train engine x eval engine, median OOD return per method, from the
                        runs' eval_summary.json (bcpo eval --backend) when they hold 2+ engines
  performance_profile.png  for the final and the OOD return: the fraction of a group's runs
                        scoring above each threshold, with a 95% bootstrap band (with 2+ runs)
--groups FILE (what `bcpo report` passes) gives the groups instead: a JSON file
{"groups": [{"label": "...", "runs": ["RUN_DIR", ...]}, ...]}, labels kept as they are.
A figure no run has the data for is skipped with a note. Exit codes: 0 written, 2 bad
arguments (a folder that is not a run folder), 3 matplotlib missing.
"""

import argparse
import csv
import json
import math
import os
import sys

INSTALL_MESSAGE = "bcpo plot needs python3 with matplotlib: sudo apt-get install python3-matplotlib"

METHOD_LABELS = {"kl": "BCPO (KL)", "infonce": "BCPO (InfoNCE)", "dr": "DR", "oracle": "Oracle"}
METHOD_ORDER = ["DR", "Oracle", "BCPO (KL)", "BCPO (InfoNCE)"]
EVAL_NON_FEATURES = {"backend", "in_train", "return_mean", "return_std", "episodes"}
DPI = 120


class UsageError(Exception):
    pass


# --- config.yaml ---------------------------------------------------------------------------


def _scalar(text):
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    if text in ("", "~", "null"):
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _flow(text):
    """A value that may be a flow list `[a, b]` (no nesting needed for run configs)."""
    text = text.strip()
    if text.startswith("[") and text.endswith("]"):
        inner = text[1:-1].strip()
        return [_scalar(item) for item in inner.split(",")] if inner else []
    if text.startswith("{") and text.endswith("}"):
        out = {}
        for item in text[1:-1].split(","):
            if ":" in item:
                key, value = item.split(":", 1)
                out[key.strip()] = _scalar(value)
        return out
    return _scalar(text)


def _mini_yaml(text):
    """Block mappings and flow lists: enough for the resolved configs `bcpo train` writes when
    PyYAML (python3-yaml) is not installed. Block sequences become lists of scalars."""
    root = {}
    stack = [(-1, root)]  # (indent, container)
    pending = None  # (indent, parent dict, key) of a key whose value is the next block
    for raw in text.splitlines():
        line = raw.split(" #", 1)[0].rstrip() if not raw.lstrip().startswith("#") else ""
        if not line.strip() or line.strip() == "---":
            continue
        indent = len(line) - len(line.lstrip())
        body = line.strip()
        if pending is not None:
            p_indent, p_parent, p_key = pending
            pending = None
            if indent > p_indent:
                container = [] if body.startswith("- ") or body == "-" else {}
                p_parent[p_key] = container
                stack.append((p_indent, container))
        while len(stack) > 1 and indent <= stack[-1][0]:
            stack.pop()
        container = stack[-1][1]
        if body.startswith("-") and isinstance(container, list):
            container.append(_flow(body[1:]))
            continue
        if ":" not in body or not isinstance(container, dict):
            continue
        key, value = body.split(":", 1)
        key = key.strip().strip("'\"")
        if value.strip():
            container[key] = _flow(value)
        else:
            container[key] = None
            pending = (indent, container, key)
    return root


def read_config(path):
    if not os.path.isfile(path):
        return {}
    with open(path, encoding="utf-8") as f:
        text = f.read()
    try:
        import yaml  # python3-yaml

        data = yaml.safe_load(text)
    except ImportError:
        data = _mini_yaml(text)
    except Exception as e:  # a malformed config: plot what the other files allow
        print(f"plot: {path}: cannot parse ({e}); using the folder name", file=sys.stderr)
        data = {}
    return data if isinstance(data, dict) else {}


# --- csv / json ----------------------------------------------------------------------------


def _number(cell):
    try:
        return float(cell)
    except (TypeError, ValueError):
        return math.nan


def read_csv(path):
    """Columns as float lists (empty or non-numeric cells are NaN), in header order."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            return {}
        header = [h.strip() for h in header]
        columns = {h: [] for h in header}
        for row in reader:
            if not row:
                continue
            for i, h in enumerate(header):
                columns[h].append(_number(row[i]) if i < len(row) else math.nan)
    return columns


def read_json(path):
    if not os.path.isfile(path):
        return {}
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        print(f"plot: {path}: cannot read ({e})", file=sys.stderr)
        return {}
    return data if isinstance(data, dict) else {}


# --- runs ----------------------------------------------------------------------------------


class Run:
    def __init__(self, path):
        self.path = path
        self.config = read_config(os.path.join(path, "config.yaml"))
        metrics_path = os.path.join(path, "metrics.csv")
        # A snapshot folder (snapshots/step_<S>/ of a run) has a model and what bcpo embed / eval
        # wrote there, no training metrics.
        self.metrics = read_csv(metrics_path) if os.path.isfile(metrics_path) else {}
        self.snapshot_step = snapshot_step_of(path)
        self.summary = read_json(os.path.join(path, "summary.json"))
        eval_path = os.path.join(path, "eval.csv")
        self.eval = read_csv(eval_path) if os.path.isfile(eval_path) else None
        self.eval_summary = read_json(os.path.join(path, "eval_summary.json"))
        env = self.config.get("env")
        self.backend = str(env.get("backend")) if isinstance(env, dict) else None
        emb_path = os.path.join(path, "embedding.csv")
        self.embedding = read_csv(emb_path) if os.path.isfile(emb_path) else None
        name = self.config.get("name")
        self.name = str(name) if name is not None else os.path.basename(os.path.normpath(path))
        self.seed = self.config.get("seed")
        encoder = self.config.get("encoder")
        if isinstance(encoder, dict):
            encoder = encoder.get("name")
        self.encoder = str(encoder).lower() if encoder else "dr"
        self.method = METHOD_LABELS.get(self.encoder, self.encoder)
        self.label = self.method  # made unique per group later

    def seed_label(self):
        label = f"seed {self.seed}" if self.seed is not None else os.path.basename(self.path)
        return label if self.snapshot_step is None else f"{label}, step {self.snapshot_step}"

    def train_range(self, feature):
        """(lo, hi) of the feature's training range from config.yaml, or None."""
        context = self.config.get("context")
        train = context.get("train") if isinstance(context, dict) else None
        value = train.get(feature) if isinstance(train, dict) else None
        if isinstance(value, (list, tuple)) and len(value) == 2:
            lo, hi = _number(value[0]), _number(value[1])
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            lo = hi = float(value)
        else:
            return None
        return None if math.isnan(lo) or math.isnan(hi) else (min(lo, hi), max(lo, hi))


def snapshot_step_of(path):
    """S for a run's snapshots/step_<S> folder, else None."""
    norm = os.path.normpath(path)
    name, parent = os.path.basename(norm), os.path.basename(os.path.dirname(norm))
    if parent == "snapshots" and name.startswith("step_") and name[5:].isdigit():
        return int(name[5:])
    return None


def is_run_folder(path):
    """A run folder (metrics.csv), or a run's snapshot folder that bcpo embed or eval wrote to."""
    if os.path.isfile(os.path.join(path, "metrics.csv")):
        return True
    return snapshot_step_of(path) is not None and os.path.isfile(
        os.path.join(path, "config.yaml")) and (
            os.path.isfile(os.path.join(path, "embedding.csv"))
            or os.path.isfile(os.path.join(path, "eval.csv")))


def find_runs(paths):
    runs = []
    for given in paths:
        if is_run_folder(given):
            runs.append(given)
            continue
        if not os.path.isdir(given):
            raise UsageError(f"{given}: no such folder")
        children = sorted(
            os.path.join(given, c)
            for c in os.listdir(given)
            if is_run_folder(os.path.join(given, c))
        )
        if not children:
            raise UsageError(
                f"{given}: not a run folder (no metrics.csv in it or in its subfolders, and not "
                "a snapshot folder with an embedding.csv or eval.csv)"
            )
        runs.extend(children)
    unique, seen = [], set()
    for run in runs:  # a run named twice (or through its parent too) counts once
        key = os.path.realpath(run)
        if key not in seen:
            seen.add(key)
            unique.append(run)
    return unique


def group_runs(runs):
    """[(label, [runs])] grouped by config name, ordered by method then name."""
    groups = {}
    for run in runs:
        groups.setdefault(run.name, []).append(run)
    methods = {}
    for name, members in groups.items():
        methods.setdefault(members[0].method, []).append(name)
    labelled = []
    for name, members in groups.items():
        method = members[0].method
        label = method if len(methods[method]) == 1 else f"{method} [{name}]"
        for run in members:
            run.label = label
        members.sort(key=lambda r: (r.seed is None, r.seed if r.seed is not None else 0, r.path))
        rank = METHOD_ORDER.index(method) if method in METHOD_ORDER else len(METHOD_ORDER)
        labelled.append(((rank, method, name), label, members))
    labelled.sort(key=lambda item: item[0])
    return [(label, members) for _, label, members in labelled]


# --- statistics ----------------------------------------------------------------------------


def mean_and_band(np, values):
    """values: seeds x points (NaN where a seed has none). Mean and 95% half-width (1.96 sem);
    the half-width is NaN where fewer than two seeds have a value."""
    values = np.asarray(values, dtype=float)
    count = np.sum(~np.isnan(values), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(values, axis=0) / np.where(count > 0, count, 1)
        mean = np.where(count > 0, mean, np.nan)
        sq = np.nansum((values - mean) ** 2, axis=0)
        std = np.sqrt(sq / np.where(count > 1, count - 1, 1))
        half = np.where(count > 1, 1.96 * std / np.sqrt(np.maximum(count, 1)), np.nan)
    return mean, half


def moving_average(np, y, window):
    """Trailing mean over up to `window` points (shorter at the start)."""
    y = np.asarray(y, dtype=float)
    c = np.concatenate([[0.0], np.cumsum(y)])
    idx = np.arange(1, len(y) + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def finite_xy(np, x, y):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    order = np.argsort(x[keep], kind="stable")
    return x[keep][order], y[keep][order]


def common_grid(np, curves, max_points=400):
    starts = [c[0][0] for c in curves]
    ends = [c[0][-1] for c in curves]
    lo, hi = max(starts), min(ends)
    steps = np.unique(np.concatenate([c[0] for c in curves]))
    if lo <= hi:
        steps = steps[(steps >= lo) & (steps <= hi)]
    if len(steps) > max_points:
        steps = np.linspace(steps[0], steps[-1], max_points)
    return steps


# --- figures -------------------------------------------------------------------------------


def subplot_grid(plt, n, width=5.0, height=3.8, max_cols=3):
    cols = min(max_cols, max(1, n))
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    flat = list(axes.flat)
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


MAX_LEGEND = 12  # more groups than this (a large grid's cells): a note instead of a legend


def legend(ax, fontsize="small"):
    """A legend, unless it would list more than MAX_LEGEND lines (unreadable, and slow to lay
    out): then a note that report.md/report.csv name the groups."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    if len(handles) <= MAX_LEGEND:
        ax.legend(fontsize=fontsize)
    else:
        ax.text(0.01, 0.99, f"{len(handles)} groups: legend left out (see report.md)",
                transform=ax.transAxes, va="top", fontsize="x-small", color="0.3")


def save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    import matplotlib.pyplot as plt

    plt.close(fig)
    print(path)
    return path


def run_curve(np, run, use_evaluations):
    if use_evaluations:
        evals = run.summary.get("evaluations") or []
        steps = [_number(e.get("step")) for e in evals if isinstance(e, dict)]
        values = [_number(e.get("mean_return")) for e in evals if isinstance(e, dict)]
        return finite_xy(np, steps, values)
    x, y = finite_xy(np, run.metrics.get("step", []), run.metrics.get("return", []))
    if len(y) == 0:  # no episodes logged: whatever evaluations there are
        return run_curve(np, run, True)
    window = max(1, min(50, len(y) // 10))
    return x, moving_average(np, y, window)


def plot_learning_curves(np, plt, groups, out_dir, colors):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    drawn = 0
    sources = set()
    for label, members in groups:
        # Evaluation returns when every seed has at least two, else smoothed episode returns.
        use_evals = all(len(r.summary.get("evaluations") or []) >= 2 for r in members)
        curves = [run_curve(np, r, use_evals) for r in members]
        curves = [c for c in curves if len(c[0]) > 0]
        if not curves:
            continue
        sources.add("evaluation" if use_evals else "episode")
        color = colors[label]
        suffix = "" if use_evals else " (episode returns, smoothed)"
        if len(curves) == 1:
            x, y = curves[0]
            ax.plot(x, y, color=color, label=f"{label}{suffix}", marker="o" if len(x) < 30 else None)
        else:
            grid = common_grid(np, curves)
            values = [np.interp(grid, x, y) for x, y in curves]
            mean, half = mean_and_band(np, values)
            ax.plot(grid, mean, color=color, label=f"{label} (n={len(curves)}){suffix}",
                    marker="o" if len(grid) < 30 else None)
            ax.fill_between(grid, mean - half, mean + half, color=color, alpha=0.2, linewidth=0)
        drawn += 1
    if not drawn:
        plt.close(fig)
        print("plot: no run has returns to plot; skipping learning_curves.png")
        return None
    ax.set_xlabel("environment steps")
    ax.set_ylabel("evaluation return" if sources == {"evaluation"} else "return")
    ax.set_title("Learning curves (mean and 95% CI across seeds)")
    ax.grid(True, alpha=0.3)
    legend(ax)
    return save(fig, out_dir, "learning_curves.png")


def eval_features(run):
    return [c for c in run.eval.keys() if c not in EVAL_NON_FEATURES]


def most_frequent(np, values):
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return math.nan
    uniq, counts = np.unique(values, return_counts=True)
    return uniq[np.argmax(counts)]


def eval_slice(np, run, feature, features):
    """(x, return_mean, in_train, fixed) for the rows where the other features sit at their
    most frequent value (the default the other axes of the grid share)."""
    cols = run.eval
    n = len(cols.get(feature, []))
    keep = np.ones(n, dtype=bool)
    fixed = {}
    for other in features:
        if other == feature:
            continue
        values = np.asarray(cols[other], dtype=float)
        mode = most_frequent(np, values)
        fixed[other] = mode
        keep &= np.isclose(values, mode, rtol=1e-6, atol=1e-12)
    x = np.asarray(cols[feature], dtype=float)[keep]
    y = np.asarray(cols.get("return_mean", [math.nan] * n), dtype=float)[keep]
    tr = np.asarray(cols.get("in_train", [math.nan] * n), dtype=float)[keep]
    good = np.isfinite(x) & np.isfinite(y)
    return x[good], y[good], tr[good], fixed


def plot_ood(np, plt, groups, out_dir, colors):
    features = []
    for _, members in groups:
        for run in members:
            if run.eval and len(run.eval.get("return_mean", [])) > 0:
                for f in eval_features(run):
                    if f not in features:
                        features.append(f)
    if not features:
        print("plot: no run has eval.csv rows; skipping ood_vs_context.png")
        return None
    fig, axes = subplot_grid(plt, len(features), width=6.0 if len(features) == 1 else 5.0)
    drawn = 0
    for ax, feature in zip(axes, features):
        shaded = False
        fixed_note = {}
        for label, members in groups:
            per_run = []
            for run in members:
                if not run.eval or feature not in run.eval:
                    continue
                feats = eval_features(run)
                x, y, tr, fixed = eval_slice(np, run, feature, feats)
                if len(x) == 0:
                    continue
                fixed_note.update(fixed)
                points = {}
                for xi, yi in zip(x, y):
                    points.setdefault(float(xi), []).append(float(yi))
                per_run.append({k: sum(v) / len(v) for k, v in points.items()})
                if not shaded:
                    span = run.train_range(feature)
                    if span is None and np.any(tr > 0.5):
                        span = (float(np.min(x[tr > 0.5])), float(np.max(x[tr > 0.5])))
                    if span is not None:
                        ax.axvspan(span[0], span[1], color="0.6", alpha=0.2, linewidth=0,
                                   label="training range")
                        shaded = True
            if not per_run:
                continue
            xs = np.array(sorted(set().union(*[set(p) for p in per_run])))
            values = [[p.get(float(xv), math.nan) for xv in xs] for p in per_run]
            mean, half = mean_and_band(np, values)
            color = colors[label]
            drawn += 1
            ax.plot(xs, mean, color=color, marker="o", markersize=3,
                    label=label if len(per_run) == 1 else f"{label} (n={len(per_run)})")
            if len(per_run) > 1:
                ax.fill_between(xs, mean - half, mean + half, color=color, alpha=0.2,
                                linewidth=0)
        ax.set_xlabel(feature)
        ax.set_ylabel("evaluation return")
        title = f"Return vs {feature}"
        if fixed_note:
            title += "\n(" + ", ".join(f"{k}={v:g}" for k, v in fixed_note.items()) + ")"
        ax.set_title(title, fontsize="medium")
        ax.grid(True, alpha=0.3)
        legend(ax)
    if not drawn:
        plt.close(fig)
        print("plot: no run has evaluation returns in eval.csv; skipping ood_vs_context.png")
        return None
    return save(fig, out_dir, "ood_vs_context.png")


def embedding_2d(np, z):
    """(points, x label, y label): z itself up to 2 dimensions, else its first two principal
    components."""
    if z.shape[1] == 1:
        return z, "z0", None
    if z.shape[1] == 2:
        return z, "z0", "z1"
    centred = z - z.mean(axis=0)
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    var = s**2
    share = var / var.sum() if var.sum() > 0 else np.zeros_like(var)
    points = centred @ vt[:2].T
    return points, f"PC1 ({100 * share[0]:.0f}% var)", f"PC2 ({100 * share[1]:.0f}% var)"


def plot_embedding(np, plt, groups, out_dir):
    runs = [r for _, members in groups for r in members if r.embedding]
    panels = []
    for run in runs:
        cols = run.embedding
        zcols = sorted((c for c in cols if c.startswith("z") and c[1:].isdigit()),
                       key=lambda c: int(c[1:]))
        if not zcols:
            print(f"plot: {run.path}/embedding.csv has no z0.. columns; skipped")
            continue
        z = np.column_stack([np.asarray(cols[c], dtype=float) for c in zcols])
        ctx = [c for c in cols if c.startswith("context_")]
        colour_by = None
        for c in ctx:
            v = np.asarray(cols[c], dtype=float)
            if len(np.unique(v[np.isfinite(v)])) > 1:
                colour_by = c
                break
        if colour_by is None and ctx:
            colour_by = ctx[0]
        keep = np.all(np.isfinite(z), axis=1)
        if colour_by is not None:
            keep &= np.isfinite(np.asarray(cols[colour_by], dtype=float))
        if not np.any(keep):
            continue
        panels.append((run, z[keep], colour_by, keep))
    if not panels:
        print("plot: no run has a usable embedding.csv; skipping embedding.png")
        return None
    fig, axes = subplot_grid(plt, len(panels), width=5.2, height=4.2)
    for ax, (run, z, colour_by, keep) in zip(axes, panels):
        cols = run.embedding
        points, xlabel, ylabel = embedding_2d(np, z)
        c = np.asarray(cols[colour_by], dtype=float)[keep] if colour_by else None
        if points.shape[1] == 1:  # one latent dimension: z0 against the context itself
            yv = c if c is not None else np.zeros(len(points))
            ylabel = colour_by[len("context_"):] if colour_by else ""
            points = np.column_stack([points[:, 0], yv])
        in_train = np.asarray(cols.get("in_train", [1.0] * len(keep)), dtype=float)[keep]
        norm = None
        if c is not None:
            import matplotlib.colors as mcolors

            lo, hi = float(np.min(c)), float(np.max(c))
            norm = mcolors.Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1e-9)
        mappable = None
        for mask, marker, name in ((in_train > 0.5, "o", "in-distribution"),
                                   (~(in_train > 0.5), "^", "out-of-distribution")):
            if not np.any(mask):
                continue
            mappable = ax.scatter(points[mask, 0], points[mask, 1],
                                  c=c[mask] if c is not None else None,
                                  cmap="viridis" if c is not None else None, norm=norm,
                                  marker=marker, s=14, alpha=0.8, label=name)
        if c is not None and mappable is not None:
            fig.colorbar(mappable, ax=ax, label=colour_by[len("context_"):])
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel or "")
        ax.set_title(f"{run.label}, {run.seed_label()}", fontsize="medium")
        if np.any(in_train > 0.5) and np.any(~(in_train > 0.5)):
            legend(ax)
        ax.grid(True, alpha=0.3)
    return save(fig, out_dir, "embedding.png")


def plot_mi(np, plt, groups, out_dir):
    panels = []
    for label, members in groups:
        series = []
        for run in members:
            m = run.metrics
            if "mi_estimate" not in m or "fano_bound" not in m:
                continue
            mi = finite_xy(np, m.get("step", []), m["mi_estimate"])
            fano = finite_xy(np, m.get("step", []), m["fano_bound"])
            # Runs with train.mi_heldout_every also log the estimate on held-out episodes.
            heldout = finite_xy(np, m.get("step", []), m["mi_heldout"]) if "mi_heldout" in m \
                else ([], [])
            if len(mi[0]) or len(fano[0]):
                series.append((run, mi, fano, heldout))
        if series:
            panels.append((label, series))
    if not panels:
        print("plot: no run has mi_estimate and fano_bound in metrics.csv; skipping mi_vs_fano.png")
        return None
    fig, axes = subplot_grid(plt, len(panels), width=5.5, height=4.0)
    cmap = plt.get_cmap("tab10")
    with_heldout = 0
    for ax, (label, series) in zip(axes, panels):
        for i, (run, mi, fano, heldout) in enumerate(series):
            color = cmap(i % 10)
            ax.plot(mi[0], mi[1], color=color,
                    label=f"I(C;Z) in-sample, {run.seed_label()}" if len(heldout[0])
                    else f"I(C;Z) estimate, {run.seed_label()}")
            if len(heldout[0]):
                with_heldout += 1
                ax.plot(heldout[0], heldout[1], color=color, linestyle=":", linewidth=2,
                        label=f"I(C;Z) held-out, {run.seed_label()}")
            ax.plot(fano[0], fano[1], color=color, linestyle="--",
                    label=f"Fano bound, {run.seed_label()}")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("I(C;Z) (nats)")
        ax.set_title(label, fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small")
    if with_heldout:
        print(f"plot: mi_vs_fano.png shows the held-out I(C;Z) estimate of {with_heldout} run(s)")
    return save(fig, out_dir, "mi_vs_fano.png")


ENGINE_ORDER = ["mujoco", "bullet", "box2d", "native", "mixture"]


def engine_key(name):
    return (ENGINE_ORDER.index(name) if name in ENGINE_ORDER else len(ENGINE_ORDER), name)


def sim2sim_cells(runs, metric="ood_return", grid="ood"):
    """{method: {(train engine, eval engine): [values over runs]}} from eval_summary.json."""
    cells = {}
    for run in runs:
        if not run.backend or not isinstance(run.eval_summary, dict):
            continue
        for engine, grids in run.eval_summary.items():
            if engine == "mixture" or not isinstance(grids, dict):
                continue  # a mixture run's own evaluation mixes the engines
            entry = grids.get(grid)
            value = entry.get(metric) if isinstance(entry, dict) else None
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                cells.setdefault(run.method, {}).setdefault((run.backend, engine), []).append(
                    float(value))
    return cells


def plot_sim2sim(np, plt, runs, out_dir):
    cells = sim2sim_cells(runs)
    evaluated = {e for per in cells.values() for (_, e) in per}
    if len(evaluated) < 2:
        print("plot: no runs evaluated on two or more engines; skipping sim2sim.png")
        return None
    methods = sorted(cells, key=lambda m: METHOD_ORDER.index(m) if m in METHOD_ORDER else 99)
    fig, axes = subplot_grid(plt, len(methods), width=4.6, height=3.9)
    values = [v for per in cells.values() for vs in per.values() for v in vs]
    lo, hi = min(values), max(values)
    for ax, method in zip(axes, methods):
        per = cells[method]
        trained = sorted({t for (t, _) in per}, key=engine_key)
        on = sorted({e for (_, e) in per}, key=engine_key)
        matrix = np.full((len(trained), len(on)), np.nan)
        for i, t in enumerate(trained):
            for j, e in enumerate(on):
                vs = per.get((t, e))
                if vs:
                    matrix[i, j] = float(np.median(vs))
                    ax.text(j, i, f"{np.median(vs):.0f}\n[{min(vs):.0f}-{max(vs):.0f}]",
                            ha="center", va="center", fontsize="x-small")
        image = ax.imshow(matrix, cmap="viridis", vmin=lo, vmax=hi, alpha=0.85)
        ax.set_xticks(range(len(on)), on)
        ax.set_yticks(range(len(trained)), trained)
        ax.set_xlabel("evaluated on")
        ax.set_ylabel("trained on")
        n = max(len(vs) for vs in per.values())
        ax.set_title(f"{method}: OOD return (median, n={n})", fontsize="medium")
        fig.colorbar(image, ax=ax, shrink=0.8)
    return save(fig, out_dir, "sim2sim.png")


PROFILE_METRICS = [("final_eval_return", "final evaluation return"), ("ood_return", "OOD return")]


def plot_profiles(np, plt, groups, out_dir, colors, resamples=500):
    """Performance profiles (Agarwal et al. 2021): per group, the fraction of runs whose score
    exceeds tau, for every tau; the band is the 2.5-97.5 percentile over bootstrap resamples of
    the group's runs (fixed seed)."""
    panels = []
    for key, title in PROFILE_METRICS:
        per_group = []
        for label, members in groups:
            scores = [_number(r.summary.get(key)) for r in members]
            scores = np.array([v for v in scores if v is not None and math.isfinite(v)])
            if len(scores) > 0:
                per_group.append((label, scores))
        if per_group:
            panels.append((key, title, per_group))
    if not panels:
        print("plot: no run has final or OOD returns in summary.json; skipping "
              "performance_profile.png")
        return None
    rng = np.random.default_rng(0)
    fig, axes = subplot_grid(plt, len(panels), width=6.0)
    for ax, (key, title, per_group) in zip(axes, panels):
        everything = np.concatenate([s for _, s in per_group])
        lo, hi = float(np.min(everything)), float(np.max(everything))
        pad = 0.02 * (hi - lo) if hi > lo else 1.0
        taus = np.linspace(lo - pad, hi + pad, 300)
        for label, scores in per_group:
            profile = np.mean(scores[None, :] > taus[:, None], axis=1)
            color = colors[label]
            ax.step(taus, profile, where="post", color=color, label=f"{label} (n={len(scores)})")
            if len(scores) > 1:
                picks = rng.integers(0, len(scores), size=(resamples, len(scores)))
                boot = np.mean(scores[picks][:, None, :] > taus[None, :, None], axis=2)
                low, high = np.percentile(boot, [2.5, 97.5], axis=0)
                ax.fill_between(taus, low, high, step="post", color=color, alpha=0.15,
                                linewidth=0)
        ax.set_xlabel(f"{title} threshold tau")
        ax.set_ylabel("fraction of runs with score > tau")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"Performance profile: {title}", fontsize="medium")
        ax.grid(True, alpha=0.3)
        legend(ax)
    return save(fig, out_dir, "performance_profile.png")


def read_groups(path):
    """[(label, [run paths])] from a --groups file."""
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        raise UsageError(f"{path}: cannot read the groups file ({e})")
    groups = data.get("groups") if isinstance(data, dict) else None
    if not isinstance(groups, list):
        raise UsageError(f"{path}: expected {{\"groups\": [{{\"label\": ..., \"runs\": [...]}}]}}")
    out = []
    for g in groups:
        if not isinstance(g, dict) or not isinstance(g.get("runs"), list):
            raise UsageError(f"{path}: a group without a 'runs' list")
        label = str(g.get("label", ""))
        runs = [str(r) for r in g["runs"]]
        for r in runs:
            if not is_run_folder(r):
                raise UsageError(f"{path}: group '{label}': {r} is not a run folder")
        if runs:
            out.append((label, runs))
    return out


def main(argv):
    parser = argparse.ArgumentParser(
        prog="bcpo plot",
        description="Write PNG figures (learning curves, OOD return vs context, embedding, "
        "I(C;Z) vs Fano bound) from run folders.",
    )
    parser.add_argument("runs", nargs="*", metavar="RUN_DIR",
                        help="run folders, or folders whose subfolders are run folders")
    parser.add_argument("--out", default="plots", help="output folder (default: ./plots)")
    parser.add_argument("--groups", help="a JSON file of labelled groups of run folders "
                        "(written by bcpo report) instead of grouping by config name")
    args = parser.parse_args(argv)

    try:
        given_groups = read_groups(args.groups) if args.groups else None
        if (given_groups is None) == (not args.runs):
            raise UsageError("give run folders, or --groups FILE (not both)")
        paths = find_runs(args.runs) if args.runs else []
    except UsageError as e:
        print(f"bcpo plot: {e}", file=sys.stderr)
        return 2

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"{INSTALL_MESSAGE} ({e})", file=sys.stderr)
        return 3
    try:
        import numpy as np
    except ImportError as e:
        print(f"bcpo plot needs python3 with numpy: sudo apt-get install python3-numpy ({e})",
              file=sys.stderr)
        return 3

    try:
        if given_groups is not None:
            groups = [(label, [Run(p) for p in members]) for label, members in given_groups]
            for label, members in groups:
                for run in members:
                    run.label = label
            runs = [r for _, members in groups for r in members]
        else:
            runs = [Run(p) for p in paths]
            groups = group_runs(runs)
    except OSError as e:
        print(f"bcpo plot: {e}", file=sys.stderr)
        return 2
    # A run folder whose metrics.csv has no rows (stopped before its first episode, or
    # emptied) adds nothing to the curves: say so, instead of leaving it out without a word.
    for run in runs:
        if run.snapshot_step is None and not run.metrics.get("step") and \
                not run.summary.get("evaluations"):
            print(f"plot: warning: {run.path}: metrics.csv has no rows and summary.json no "
                  "evaluations; the run adds nothing to the learning curves", file=sys.stderr)
    cycle = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
    colors = {label: cycle[i % len(cycle)] for i, (label, _) in enumerate(groups)}

    os.makedirs(args.out, exist_ok=True)
    plot_learning_curves(np, plt, groups, args.out, colors)
    plot_ood(np, plt, groups, args.out, colors)
    plot_embedding(np, plt, groups, args.out)
    plot_mi(np, plt, groups, args.out)
    plot_sim2sim(np, plt, runs, args.out)
    plot_profiles(np, plt, groups, args.out, colors)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
