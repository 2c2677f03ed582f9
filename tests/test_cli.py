"""The command line (dynsim.cli): each command on an example file, its formats, its exit
codes, and ``python -m dynsim``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dynsim.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PENDULUM = str(EXAMPLES / "pendulum.toml")


def test_derive_shows_each_step(capsys):
    assert main(["derive", PENDULUM]) == 0
    out = capsys.readouterr().out
    assert "coordinate theta:" in out and "dL/dtheta'" in out


def test_state_space_and_linearize_as_json_and_latex(capsys):
    assert main(["state-space", PENDULUM, "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["states"] == ["theta", "theta_dot"] and data["inputs"] == ["tau"]
    # the file's initial state (theta = 0.5) is no equilibrium: refused, in words
    assert main(["linearize", PENDULUM, "--format", "json", "--params", "b=0.0"]) == 1
    assert "not an equilibrium" in capsys.readouterr().err
    assert main(["equilibria", PENDULUM, "--format", "latex"]) == 0
    assert capsys.readouterr().out.startswith("$")


def test_simulate_writes_csv_with_a_column_per_state(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", PENDULUM, "--format", "csv", "--t-end", "1.0", "-o",
                 str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "t,theta,theta_dot"
    assert float(lines[1].split(",")[1]) == pytest.approx(0.5)  # the file's initial angle
    assert float(lines[-1].split(",")[0]) == pytest.approx(1.0)


def test_quiet_simulate_draws_no_progress_bar_and_gives_the_same_numbers(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["simulate", PENDULUM, "--format", "csv", "--t-end", "1.0", "-o", str(a)]) == 0
    assert main(["simulate", PENDULUM, "--format", "csv", "--t-end", "1.0", "-q",
                 "-o", str(b)]) == 0
    assert a.read_text() == b.read_text()
    assert "simulate:" not in capsys.readouterr().err


def test_errors_exit_with_1_and_a_message(capsys, tmp_path):
    assert main(["simulate", PENDULUM, "--params", "mass=2"]) == 1
    assert "not a parameter of the model" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "lagrangian"\ncoordinates = ["q"]\n[lagrangian]\nT = "q\'**2 + z"\n')
    assert main(["check", str(bad)]) == 1
    assert "bad.toml:4:" in capsys.readouterr().err


def test_python_dash_m_dynsim_runs_the_command_line():
    out = subprocess.run([sys.executable, "-m", "dynsim", "check", PENDULUM],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "ok" in out.stdout
    usage = subprocess.run([sys.executable, "-m", "dynsim", "fly", PENDULUM],
                           capture_output=True, text=True, timeout=300)
    assert usage.returncode == 2 and "invalid choice" in usage.stderr


def test_check_runs_the_units_check_and_fails_on_the_printed_double_pendulum(capsys):
    """examples/double_pendulum_printed.toml is the handbook's example 2.3.10 as printed:
    torques T1, T2 on the right of equations whose terms are forces and accelerations."""
    assert main(["check", str(EXAMPLES / "double_pendulum_printed.toml")]) == 1
    err = capsys.readouterr().err
    assert "the equation of theta1: the term T1 is" in err
    assert "the equation of theta2: the term T2 is" in err
