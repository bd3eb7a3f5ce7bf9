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
