"""The command line (dynsim.files.cli): each command on an example file, its formats, its exit
codes, and ``python -m dynsim``."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynsim.files.cli import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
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


@pytest.mark.slow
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


# ------------------------------------------ refusals and output files (review F-6, CL) --
DECAY = ('name = "m"\nkind = "state_space"\ninputs = ["F"]\n[parameters]\nk = 2.0\n'
         '[state_space]\nstates = ["x"]\nf = ["-k*x + F"]\n[simulate]\nt_end = 1.0\n'
         'inputs = { F = 0 }\n[initial]\nx = 1.0\n')


@pytest.fixture
def decay_file(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(DECAY)
    return path


def _one_line_error(capsys, *words):
    """stderr is one line, "dynsim COMMAND: ...", holding the words (no traceback)."""
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("dynsim "), err
    assert "Traceback" not in err
    for w in words:
        assert w in err, (w, err)
    return err


def test_output_onto_the_model_file_is_refused_and_the_file_kept(decay_file, capsys,
                                                                 monkeypatch):
    """CL15: -o m.toml on m.toml (by the same or another path) is refused; the model file
    still reads as it did."""
    assert main(["simulate", str(decay_file), "--format", "csv", "-o", str(decay_file)]) == 2
    _one_line_error(capsys, f"-o {decay_file} is the model file itself")
    monkeypatch.chdir(decay_file.parent)
    assert main(["simulate", "m.toml", "--format", "csv", "-o", "./sub/../m.toml"]) == 2
    _one_line_error(capsys, "is the model file itself")
    assert main(["report", "m.toml", "-o", "m.toml"]) == 2
    _one_line_error(capsys, "dynsim report: -o m.toml is the model file itself")
    assert decay_file.read_text() == DECAY


def test_a_format_the_command_does_not_give_is_refused_by_name(decay_file, capsys):
    """CL17: --format latex on simulate was ignored (the text summary, exit 0)."""
    assert main(["simulate", str(decay_file), "--format", "latex"]) == 2
    _one_line_error(capsys, "--format latex is not for simulate", "text or json or csv")
    assert main(["state-space", str(decay_file), "--format", "csv"]) == 2
    _one_line_error(capsys, "--format csv is for simulate")
    assert main(["check", str(decay_file), "--format", "json"]) == 2
    _one_line_error(capsys, "--format json is not for check")


def test_a_parameter_given_twice_is_refused_not_the_last_taken(decay_file, capsys):
    """CL19: --params k=1 k=3 used k = 3 silently."""
    assert main(["simulate", str(decay_file), "--params", "k=1", "k=3"]) == 2
    _one_line_error(capsys, "--params gives k twice (k=1 and k=3)")
    assert main(["simulate", str(decay_file), "--params", "k=one"]) == 2
    _one_line_error(capsys, "k=one: the value must be a number")


def test_the_override_is_the_run(decay_file, tmp_path):
    """--params k=3 once: x(1) = exp(-3) (x' = -k x), to the solver's tolerance."""
    out = tmp_path / "o.json"
    assert main(["simulate", str(decay_file), "--params", "k=3", "--format", "json", "-o",
                 str(out)]) == 0
    t, x = json.loads(out.read_text())["data"][-1]
    assert t == 1.0 and x == pytest.approx(np.exp(-3.0), rel=1e-5)


@pytest.mark.parametrize("where", ["no such folder", "through a file", "a folder",
                                   "full device"])
def test_an_output_file_that_cannot_be_written_is_one_line_naming_it(decay_file, capsys,
                                                                     where):
    """CL01, CL18, CL13: -o into a missing folder, below a regular file, onto a folder, onto
    /dev/full: exit 1 and one line naming the file and why (no traceback)."""
    folder = decay_file.parent
    target, why = {
        "no such folder": (folder / "no" / "such" / "out.csv", "there is no folder"),
        "through a file": (decay_file / "out.csv", f"{decay_file} is a file, not a folder"),
        "a folder": (folder, "it is a folder"),
        "full device": (Path("/dev/full"), "no space left on the device")}[where]
    if where == "full device" and not target.exists():
        pytest.skip("no /dev/full here")
    assert main(["simulate", str(decay_file), "--format", "csv", "-o", str(target)]) == 1
    _one_line_error(capsys, f"cannot write {target}: {why}")


# -- the operating point (usability review S2, S3) -----------------------------------------
TANKS = '''name = "two_tanks"
kind = "state_space"
inputs = ["q"]

[parameters]
A1 = 0.02
A2 = 0.02
a1 = 1e-4
a2 = 1e-4
g = 9.81

[state_space]
states = ["h1", "h2"]
f = ["(q - a1*sqrt(2*g*h1))/A1", "(a1*sqrt(2*g*h1) - a2*sqrt(2*g*h2))/A2"]

[initial]
h1 = 0.3
h2 = 0.3

[simulate]
t_end = 600.0
inputs = { q = "QSIM" }
'''
Q = 2.92610799e-4
H = (Q / 1e-4) ** 2 / (2 * 9.81)  # q = a sqrt(2 g h) in both tanks


def tanks(tmp_path, qsim: str = f"{Q!r} + step(5e-5, at=50)", extra: str = "") -> str:
    path = tmp_path / "tanks.toml"
    path.write_text(TANKS.replace("QSIM", qsim) + extra)
    return str(path)


def tank_pole(h: float) -> float:
    """d/dh of -a sqrt(2 g h)/A: -a sqrt(2 g) / (2 A sqrt(h))."""
    return -1e-4 * (2 * 9.81) ** 0.5 / (2 * 0.02 * h**0.5)


def test_equilibria_use_the_simulate_inputs_at_t0_and_say_so(tmp_path, capsys):
    """S2: equilibria used q = 0 silently; now the [simulate] signal's value at t0 (the trim
    value before the step), printed, and h = (q/a)^2 / (2 g)."""
    assert main(["equilibria", tanks(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"inputs q = {Q:.6g} ([simulate] at t = 0)" in out
    assert main(["equilibria", tanks(tmp_path), "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["inputs"] == {"q": pytest.approx(Q, rel=1e-12)}
    assert float(data["equilibria"][0]["h1"]) == pytest.approx(H, rel=1e-12)


def test_linearize_at_the_operating_point_table_trims_and_matches_the_closed_form(tmp_path,
                                                                                 capsys):
    """S2: with [operating_point] inputs, the states it leaves out are trimmed; A is
    [[p, 0], [-p, p]] with p the closed-form tank pole at h, printed with the point."""
    path = tanks(tmp_path, extra=f"\n[operating_point]\ninputs = {{ q = {Q!r} }}\n")
    assert main(["linearize", path, "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    p = tank_pole(H)
    assert data["A"] == [[pytest.approx(p, rel=1e-9), 0.0],
                         [pytest.approx(-p, rel=1e-9), pytest.approx(p, rel=1e-9)]]
    assert data["x0"]["h1"] == pytest.approx(H, rel=1e-9)
    assert main(["linearize", path]) == 0
    assert capsys.readouterr().out.startswith("at the trimmed point h1 = ")


def test_an_operating_point_may_hold_a_state_and_solve_for_an_input(tmp_path, capsys):
    """h2 held at 0.3 and q solved for: q = a sqrt(2 g 0.3), h1 = 0.3."""
    path = tanks(tmp_path, extra='\n[operating_point]\nstates = { h2 = 0.3 }\nsolve = ["q"]\n')
    assert main(["linearize", path, "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["u0"]["q"] == pytest.approx(1e-4 * (2 * 9.81 * 0.3) ** 0.5, rel=1e-9)
    assert data["x0"]["h1"] == pytest.approx(0.3, rel=1e-9)
    assert data["A"][0][0] == pytest.approx(tank_pole(0.3), rel=1e-9)


def test_linearize_off_equilibrium_without_a_table_points_to_operating_point(tmp_path, capsys):
    assert main(["linearize", tanks(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "not an equilibrium" in err and "[operating_point] table" in err


@pytest.mark.parametrize("table, match", [
    ("inputs = { u = 1.0 }", "u is not an input of the file"),
    ('solve = ["h1"]', "solve = 'h1', which is not an input"),
    ("speed = 1", "unknown entry 'speed' of \\[operating_point\\]"),
    ('inputs = { q = "fast" }', "the value of q must be a number"),
])
def test_a_wrong_operating_point_table_is_refused_by_name(tmp_path, capsys, table, match):
    path = tanks(tmp_path, extra=f"\n[operating_point]\n{table}\n")
    assert main(["linearize", path]) == 1
    assert re.search(match, capsys.readouterr().err)


@pytest.mark.slow
def test_the_report_linearizes_the_tanks_at_their_trim_and_says_where(tmp_path):
    """S3: the report linearized at h = 0 (inputs at 0), where sqrt(h) is not
    differentiable, and showed no linear model; now at the equilibrium of the [simulate]
    inputs at t0, named in the section."""
    pytest.importorskip("matplotlib")
    out = tmp_path / "tanks.html"
    assert main(["report", tanks(tmp_path), "-o", str(out)]) == 0
    html = out.read_text()
    section = html[html.index('id="linear-model"'):html.index('id="modes"')]
    assert f"about equilibrium 1, inputs q = {Q:.6g} ([simulate] at t = 0)" in section
    assert "stability: stable" in section
    assert f"Equilibria (inputs q = {Q:.6g} ([simulate] at t = 0))" in html
