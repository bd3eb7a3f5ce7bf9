#!/usr/bin/python3
"""The tutorial's walk-through runs as written, with a tiny budget: every `sh` block of
docs/tutorial.md that works on runs/tutorial/ is run in order, in a scratch folder that sees the
source tree's configs/ and scripts/ and the build's bcpo as build/bin/bcpo, and each command must
exit 0. train.total_steps=6000 becomes 1200 and checkpoint_every 1000 becomes 500 (the
tutorial stops its first run with Ctrl-C and resumes it; here it runs to its end and the resume
finds it done).

    run_tutorial.py SOURCE_DIR BCPO_EXE
"""
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

BUDGET = [("train.total_steps=6000", "train.total_steps=1200"),
          ("train.checkpoint_every=1000", "train.checkpoint_every=500")]


def blocks(text):
    return re.findall(r"```sh\n(.*?)```", text, re.S)


def commands(block):
    """The block's commands: continuation lines joined, comments and blank lines dropped."""
    out, pending = [], ""
    for line in block.splitlines():
        line = re.sub(r"\s+#.*$", "", line) if not line.lstrip().startswith("#") else ""
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        line = (pending + line).strip()
        pending = ""
        if line:
            out.append(line)
    return out


def main():
    source, exe = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    walk = [b for b in blocks((source / "docs" / "tutorial.md").read_text())
            if "runs/tutorial/" in b]
    assert len(walk) >= 4, "the tutorial's walk-through blocks were not found"
    with tempfile.TemporaryDirectory() as tmp:
        scratch = Path(tmp)
        for name in ("configs", "scripts"):
            (scratch / name).symlink_to(source / name)
        (scratch / "build" / "bin").mkdir(parents=True)
        (scratch / "build" / "bin" / "bcpo").symlink_to(exe)
        env = dict(os.environ, MPLBACKEND="Agg")
        ran = 0
        for block in walk:
            for command in commands(block):
                for old, new in BUDGET:
                    command = command.replace(old, new)
                done = subprocess.run(command, shell=True, cwd=scratch, env=env,
                                      capture_output=True, text=True)
                if done.returncode != 0:
                    print(f"tutorial command failed (exit {done.returncode}): {command}\n"
                          f"{done.stdout[-2000:]}{done.stderr[-2000:]}")
                    return 1
                ran += 1
        for made in ("runs/tutorial/bcpo/summary.json", "runs/tutorial/bcpo/embedding.csv"):
            if not (scratch / made).is_file():
                print(f"the tutorial's commands did not write {made}")
                return 1
    print(f"tutorial: {ran} commands of {len(walk)} blocks ran and exited 0")
    return 0


if __name__ == "__main__":
    sys.exit(main())
