#!/usr/bin/python3
"""The README's results table says what its commands give: each row's `bcpo report` command is
run on docs/data (into a temporary folder), and every method's in-distribution / OOD / extreme
median in the row must be the report's, rounded as the README writes it. A cell the row's
command does not produce (Hopper's BCPO median pools runs of two grids that `bcpo report`
keeps apart) is computed from the runs' eval_summary.json files named in EXTRA_CELLS.

    check_readme_numbers.py SOURCE_DIR BCPO_EXE
"""
import csv
import json
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

# A method's group in a report: the config's name ends so (Humanoid's BCPO config is
# humanoid_bcpo, its window fixed at 10 by the grid).
METHODS = {"BCPO k = 10": ("_bcpo_k10", "_bcpo"), "DR": ("_dr",), "oracle": ("_oracle",)}
METRICS = ["in_dist_return", "ood_return", "ood_return@mujoco/extreme"]

# (row label, method) -> the run folders (globs under the source tree) whose median the cell is.
EXTRA_CELLS = {
    ("Hopper, 150k, 0-4", "BCPO k = 10"): [
        "docs/data/hopper_ablations/hopper_bcpo__beta_start=1e-4__beta_end=0.1__sampler=uniform"
        "__importance_clip=0.2__auto_window=false__window=10/seed*",
        "docs/data/hopper_confirm_k10/hopper_bcpo_k10/seed*"],
    # DR of the row above (bcpo report pools runs of one config across grids, so the row's
    # command leaves out the grid of the other BCPO runs and with it DR's).
    ("Ant, 200k, 0-2, with the probe and s' - s windows*", "DR"): [
        "docs/data/ant_walker2d_k10/ant_dr/seed*"],
}


def table_rows(readme):
    lines = readme.splitlines()
    header = next(i for i, l in enumerate(lines) if l.startswith("|") and "rebuild from" in l)
    names = [c.strip() for c in lines[header].strip("|").split("|")]
    rows = []
    for line in lines[header + 2:]:
        if not line.startswith("|"):
            break
        rows.append(dict(zip(names, (c.strip() for c in line.strip("|").split("|")))))
    return names, rows


def cell_values(cell):
    """'2064 / 728 / 545' -> [2064.0, 728.0, 545.0]; '-' -> None."""
    if cell.strip() == "-":
        return None
    return [float(v) for v in cell.split("/")]


def report_medians(source, exe, command, metric_flags, out):
    words = shlex.split(command.replace("$M", metric_flags))
    assert words[:2] == ["bcpo", "report"], command
    if "--out" in words:
        i = words.index("--out")
        words[i + 1] = str(out)
    else:
        words += ["--out", str(out)]
    words = [w for w in words if w != "$M"]
    expanded = []
    for w in words[2:]:  # brace expansion the shell would do: a{b,c} -> ab ac
        m = re.fullmatch(r"(.*)\{([^}]*)\}(.*)", w)
        expanded += [m.group(1) + x + m.group(3) for x in m.group(2).split(",")] if m else [w]
    subprocess.run([exe, "report"] + expanded, cwd=source, check=True, capture_output=True)
    medians = {}
    with open(out / "report.csv", newline="") as f:
        for row in csv.DictReader(f):
            medians[(row["group"], row["metric"])] = float(row["median"])
    return medians


def run_medians(source, globs):
    values = {m: [] for m in METRICS}
    for pattern in globs:
        for run in sorted(source.glob(pattern)):
            evals = json.loads((run / "eval_summary.json").read_text())["mujoco"]
            values["in_dist_return"].append(evals["ood"]["in_dist_return"])
            values["ood_return"].append(evals["ood"]["ood_return"])
            values["ood_return@mujoco/extreme"].append(evals["extreme"]["ood_return"])
    assert values["ood_return"], f"no runs under {globs}"
    return [statistics.median(values[m]) for m in METRICS]


def main():
    source, exe = Path(sys.argv[1]).resolve(), sys.argv[2]
    readme = (source / "README.md").read_text()
    metric_flags = re.search(r'`M="([^"]+)"`', readme).group(1)
    names, rows = table_rows(readme)
    command_column = next(n for n in names if n.startswith("rebuild from"))
    failures, checked = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        for i, row in enumerate(rows):
            label = row[names[0]]
            task = label.split(",")[0]
            command = re.search(r"`(bcpo report [^`]+)`", row[command_column]).group(1)
            medians = report_medians(source, exe, command, metric_flags, Path(tmp) / str(i))
            for method, suffixes in METHODS.items():
                column = next((n for n in names if n == method), None)
                wanted = cell_values(row[column]) if column else None
                if wanted is None:
                    continue
                groups = {g for g, _ in medians if g.startswith(task.lower()) and
                          g.endswith(suffixes[0])}
                if not groups:
                    groups = {g for g, _ in medians if g.startswith(task.lower()) and
                              any(g.endswith(x) for x in suffixes)}
                if (label, method) in EXTRA_CELLS:
                    got = run_medians(source, EXTRA_CELLS[(label, method)])
                elif len(groups) == 1:
                    group = groups.pop()
                    got = [medians[(group, m)] for m in METRICS]
                else:
                    failures.append(f"{task} {method}: the row's command gives groups "
                                    f"{sorted(g for g, _ in medians)}, none (or several) for it")
                    continue
                for metric, w, g in zip(METRICS, wanted, got):
                    checked += 1
                    if abs(w - g) > 0.5 + 1e-9:
                        failures.append(f"{task} {method} {metric}: README {w:g}, the data "
                                        f"{g:.1f} (command: {command})")
    if failures:
        print("README results table disagrees with its commands:\n  " + "\n  ".join(failures))
        return 1
    print(f"README results table: {checked} numbers in {len(rows)} rows equal their commands'")
    return 0


if __name__ == "__main__":
    sys.exit(main())
