"""The Python examples run as their docstrings say (small arguments, so they stay quick)."""
import os
import re
import subprocess
import sys

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run_example(name, *args):
    out = subprocess.run([sys.executable, os.path.join(SOURCE, "examples", "python", name),
                          *args], check=True, capture_output=True, text=True)
    return out.stdout


def test_the_numpy_agent_on_a_vector_env_learns_to_balance():
    out = run_example("vector_numpy_agent.py", "--iterations", "8", "--envs", "24")
    final = float(re.search(r"new contexts: return ([-\d.]+)", out).group(1))
    first = float(re.search(r"iteration  0: return mean +([-\d.]+)", out).group(1))
    assert final > first and final > 300, out


def test_window_readout_prints_a_row_per_action_kind():
    out = run_example("window_readout.py", "--task", "hopper", "--episodes", "6",
                      "--ridge", "100")
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
    assert set(rows) == {"random", "fixed", "zero"}, out
    assert int(rows["fixed"][1]) == 54  # 9 kappa values x 6 episodes, none ended inside k
    # With one fixed action sequence the window holds kappa (R^2 near 1 on Hopper).
    assert float(rows["fixed"][2]) > 0.8, out


def test_probe_windows_feed_the_encoder_readout(tmp_path):
    """examples/python/probe_windows.py writes windows bench/encoder_readout.cpp reads, and the
    read-out scores z on new windows: on Hopper a small kl encoder carries kappa to them (Hopper's
    probe windows are easy; Ant's need normalize_windows and delta, plugins/kl/README.md)."""
    readout = os.environ.get("BCPO_ENCODER_READOUT")
    if not readout:
        import pytest
        pytest.skip("BCPO_ENCODER_READOUT (the ctest entry sets it) names no bcpo_encoder_readout")
    windows = tmp_path / "hopper.bin"
    out = run_example("probe_windows.py", "--task", "hopper", "--train", "620",
                      "--test-per-value", "10", "--out", str(windows))
    assert "620 training windows, 90 test windows" in out, out
    result = subprocess.run(
        [readout, str(windows), "--encoder",
         "{name: kl, latent_dim: 4, hidden: [64], decoder_hidden: [32], lr: 1e-3, "
         "normalize_windows: true, window_next_state: delta}",
         "--train-windows", "120", "--updates", "5"],
        check=True, capture_output=True, text=True).stdout
    r2 = float(re.search(r"test windows: ([-\d.]+) \(fit on 500", result).group(1))
    assert r2 > 0.6, result
    bad = subprocess.run([readout, str(windows), "--encoder", "{name: kl}", "--train-windows",
                          "200"], capture_output=True, text=True)
    assert bad.returncode == 1 and "must leave 500" in bad.stderr, bad.stderr
