"""Reading a run folder that `bcpo train` wrote, into Python objects and numpy arrays."""
import csv
import json
from pathlib import Path

import numpy as np

from . import _bcpo


def _table(path):
    """A CSV file of a run as a dict of column -> numpy array: numbers as float64 (an empty cell
    is NaN), a column holding any text (eval.csv's backend) as strings."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    columns = {}
    for i, name in enumerate(header):
        cells = [row[i] if i < len(row) else "" for row in body]
        try:
            columns[name] = np.array([float(c) if c != "" else np.nan for c in cells])
        except ValueError:
            columns[name] = np.array(cells)
    return columns


def read_run(run_dir):
    """bcpo.read_run("runs/x/seed0") -> dict with
    "config": the resolved config (a dict where python3-yaml is installed, else its text),
    "metrics": metrics.csv as column -> array (a row per episode),
    "summary": summary.json as a dict (None while the run has not finished),
    "eval": eval.csv as column -> array (None before the final evaluation).
    A folder without config.yaml and metrics.csv raises bcpo.Error naming it."""
    run = Path(run_dir)
    if not (run / "config.yaml").is_file() or not (run / "metrics.csv").is_file():
        raise _bcpo.Error(f"{run}: not a run folder (no config.yaml and metrics.csv; "
                          "bcpo train writes them)")
    text = (run / "config.yaml").read_text()
    try:
        import yaml

        config = yaml.safe_load(text)
    except ImportError:
        config = text
    summary = None
    if (run / "summary.json").is_file():
        summary = json.loads((run / "summary.json").read_text())
    evaluation = _table(run / "eval.csv") if (run / "eval.csv").is_file() else None
    return {"config": config, "metrics": _table(run / "metrics.csv"), "summary": summary,
            "eval": evaluation}
