"""Training from Python, on the C++ trainer in this process: bcpo.train."""
import json
import os
from pathlib import Path

from . import _bcpo


def train(config=None, overrides=(), out=None, overwrite=False, resume=None, quiet=False):
    """bcpo.train("configs/hopper_bcpo.yaml", ["seed=1", "train.total_steps=50000"]) runs
    `bcpo train CONFIG OVERRIDES... [--out OUT] [--overwrite] [--quiet]` in this process and
    returns the run's summary.json as a dict, with "run_dir" added. config=None trains the
    embedded default (BCPO on CartPole); resume=RUN_DIR continues a run from its checkpoint
    (only train.total_steps, train.threads and train.tensorboard may be overridden), ending
    bit-identical to an uninterrupted run. Progress goes to stderr unless quiet. Ctrl-C
    finishes the episode, writes the checkpoint and raises KeyboardInterrupt."""
    if isinstance(overrides, str):
        overrides = [overrides]
    run_dir = _bcpo.train("" if config is None else os.fspath(config),
                          [str(o) for o in overrides], "" if out is None else os.fspath(out),
                          bool(overwrite), "" if resume is None else os.fspath(resume),
                          bool(quiet))
    summary = json.loads((Path(run_dir) / "summary.json").read_text())
    summary["run_dir"] = run_dir
    return summary


def config_check(config=None, overrides=()):
    """`bcpo config check CONFIG OVERRIDES...`: builds every plugin the config names and makes
    every check `bcpo train` makes, writing nothing; returns the resolved config (a dict where
    python3-yaml is installed, else its YAML text). A bad config raises bcpo.ConfigError with
    file, line and key."""
    if isinstance(overrides, str):
        overrides = [overrides]
    text = _bcpo.config_check("" if config is None else os.fspath(config),
                              [str(o) for o in overrides])
    try:
        import yaml

        return yaml.safe_load(text)
    except ImportError:
        return text
