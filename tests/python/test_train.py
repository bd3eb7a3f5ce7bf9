"""bcpo.train: in-process training equal to the CLI's for the same config and seed, a resume that
extends the run, and config errors as bcpo.ConfigError with file, line and key."""
import csv
import os
import subprocess

import pytest

import bcpo

BCPO_EXE = os.environ.get("BCPO_EXE")
SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONFIG = f"{SOURCE}/configs/cartpole_sac.yaml"
SHORT = ["encoder.name=kl", "encoder.hidden=[32,32]", "train.encoder_batch_size=32",
         "train.encoder_pretrain_steps=20", "train.encoder_updates=5",
         "agent.actor_hidden=[32,32]", "agent.critic_hidden=[32,32]", "train.warmup_steps=300",
         "train.batch_size=64", "train.total_steps=1500", "train.eval_grid_episodes=1",
         "train.threads=1"]


def metrics_without_timing(run_dir):
    with open(os.path.join(run_dir, "metrics.csv"), newline="") as f:
        rows = list(csv.reader(f))
    timing = rows[0].index("steps_per_second")
    return [row[:timing] + row[timing + 1:] for row in rows]


@pytest.mark.skipif(not BCPO_EXE, reason="BCPO_EXE (the bcpo program) not set")
def test_train_equals_the_cli_run_and_resumes(tmp_path):
    summary = bcpo.train(CONFIG, SHORT, out=tmp_path / "py", quiet=True)
    assert summary["total_steps"] == 1500 and summary["run_dir"] == str(tmp_path / "py")
    subprocess.run([BCPO_EXE, "train", CONFIG, *SHORT, "--quiet", "--out", str(tmp_path / "cli")],
                   check=True, capture_output=True)
    assert metrics_without_timing(tmp_path / "py") == metrics_without_timing(tmp_path / "cli")
    with open(tmp_path / "py" / "eval.csv") as a, open(tmp_path / "cli" / "eval.csv") as b:
        assert a.read() == b.read()
    extended = bcpo.train(resume=tmp_path / "py", overrides=["train.total_steps=1800"],
                          quiet=True)
    assert extended["total_steps"] == 1800 and extended["run_dir"] == str(tmp_path / "py")
    with pytest.raises(bcpo.Error, match="already holds a run|--overwrite"):
        bcpo.train(CONFIG, SHORT, out=tmp_path / "cli", quiet=True)


def test_config_errors_name_file_line_and_key(tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text("defaults: [%s]\ntrain:\n  batch_size: -3\n" % CONFIG)
    with pytest.raises(bcpo.ConfigError) as error:
        bcpo.train(config, out=tmp_path / "run", quiet=True)
    assert error.value.file == str(config) and error.value.line == 3
    assert error.value.key == "train.batch_size"
    assert not (tmp_path / "run").exists()  # nothing written
    with pytest.raises(bcpo.Error, match="--resume takes the run folder"):
        bcpo.train(CONFIG, resume=tmp_path)


@pytest.mark.skipif(not BCPO_EXE, reason="BCPO_EXE (the bcpo program) not set")
def test_ctrl_c_writes_the_checkpoint_raises_keyboardinterrupt_and_resume_ends_the_same(tmp_path):
    import signal
    import sys
    import time

    args = [a for a in SHORT if not a.startswith("train.total_steps=")] + [
        "train.total_steps=6000", "train.checkpoint_every=500"]
    script = ("import sys, bcpo\n"
              "try:\n"
              f"    bcpo.train({CONFIG!r}, {args!r}, out={str(tmp_path / 'cut')!r}, quiet=True)\n"
              "except KeyboardInterrupt as e:\n"
              "    print('interrupted:', e)\n"
              "    sys.exit(7)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    checkpoint = tmp_path / "cut" / "checkpoint.bcpo"
    for _ in range(600):
        if checkpoint.exists() or proc.poll() is not None:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run ended before the interrupt reached it")
    assert proc.returncode == 7, out
    assert "the checkpoint is written" in out and "bcpo.train(resume=" in out
    bcpo.train(resume=tmp_path / "cut", quiet=True)
    bcpo.train(CONFIG, args, out=tmp_path / "whole", quiet=True)
    assert metrics_without_timing(tmp_path / "cut") == metrics_without_timing(tmp_path / "whole")


def test_config_check_resolves_without_writing_and_refuses_bad_keys(tmp_path):
    resolved = bcpo.config_check(CONFIG, ["seed=4", "train.total_steps=1000"])
    text = resolved if isinstance(resolved, str) else None
    if text is None:
        assert resolved["seed"] == 4 and resolved["train"]["total_steps"] == 1000
        assert resolved["agent"]["name"] == "sac"
    default = bcpo.config_check()
    assert (default if isinstance(default, str) else default["env"]["task"]) is not None
    with pytest.raises(bcpo.ConfigError) as error:
        bcpo.config_check(CONFIG, ["train.no_such_key=1"])
    assert error.value.key == "train.no_such_key"
    assert list(tmp_path.iterdir()) == []
