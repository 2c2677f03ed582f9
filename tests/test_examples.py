"""The worked examples in examples/ run and show what they claim (issue 11)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("control")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_lqr_holds_the_cart_pendulum_up_from_20_degrees_and_its_region_is_finite():
    out = load("cart_pendulum_lqr").run()
    assert out["open_loop"] == "unstable"
    theta = out["res"]["theta"]
    assert abs(theta[0] - np.radians(20)) < 1e-12 and abs(theta[-1]) < 2e-3
    # the loop linearized about the upright is stable (the eigenvalues of A - B K)
    assert out["loop"].linearize(params=out["vals"]).stability() == "stable"
    # with |F| <= 20 N it recovers from 20 degrees but not from every angle below 60
    ok = dict(zip(out["angles"], out["recovers"], strict=True))
    assert ok[20.0] and not ok[60.0]
    assert 20.0 <= out["largest_recovered"] < 60.0


@pytest.mark.slow
def test_anti_windup_keeps_a_saturated_servo_step_close_to_the_linear_one():
    info = load("servo_pid").run()
    for key in (None, "clamping", "back-calculation"):
        assert info[key]["max_voltage"] == pytest.approx(6.0)  # the actuator saturates
    assert info["linear"]["max_voltage"] > 100.0
    assert info["clamping"]["Overshoot"] < info[None]["Overshoot"]
    assert info["clamping"]["SettlingTime"] < info[None]["SettlingTime"]
    assert info["back-calculation"]["Overshoot"] < info[None]["Overshoot"]


def test_the_1khz_digital_servo_matches_python_controls_sampled_data_loop():
    out = load("servo_discrete").run()
    assert out["samples"] == 2000
    assert out["max_difference"] < 1e-9


@pytest.mark.slow
def test_stiction_makes_the_pid_servo_hunt_and_coulomb_friction_alone_does_not():
    out = load("servo_hunting").run()
    # Coulomb friction: no limit cycle predicted, none simulated (the error shrinks)
    assert len(out["prediction"]) == 0
    assert out["coulomb"]["amplitude"] < 5e-3 and out["coulomb"]["crossings"] <= 2
    # stiction: a sustained cycle of fixed period, larger with Fs - Fc
    for key in ("mild_stiction", "stiction"):
        h = out[key]
        assert h["status"] == "ok" and h["crossings"] >= 10 and h["period_spread"] < 0.01
    assert out["stiction"]["amplitude"] > 3 * out["mild_stiction"]["amplitude"] > 0.1


def test_the_example_notebook_runs_and_every_shown_object_renders():
    """examples/notebook.ipynb (executed and screenshotted by make screenshots): each code
    cell runs, and the value it shows has a LaTeX or HTML rendering that is not empty."""
    import ast
    import json

    import matplotlib
    matplotlib.use("Agg")
    nb = json.loads((EXAMPLES / "notebook.ipynb").read_text())
    assert nb["nbformat"] == 4
    ns: dict = {}
    shown = 0
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        assert not cell.get("outputs"), "the notebook is kept without outputs"
        tree = ast.parse("".join(cell["source"]))
        last = tree.body[-1]
        exec(compile(ast.Module(tree.body[:-1], []), "notebook", "exec"), ns)
        if isinstance(last, ast.Expr):
            value = eval(compile(ast.Expression(last.value), "notebook", "eval"), ns)
            mine = type(value).__module__.startswith("dynsim")
            for method in ("_repr_latex_", "_repr_html_"):
                if mine and hasattr(value, method):
                    assert (getattr(value, method)() or "").strip(), (method, type(value))
                    shown += 1
                    break
        else:
            exec(compile(ast.Module([last], []), "notebook", "exec"), ns)
    assert shown >= 9
