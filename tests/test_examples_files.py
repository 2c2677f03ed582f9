"""Every built-in example (each public function of dynsim.examples, found by introspection)
is also a model file in examples/, and the file is the same model: the same states, inputs
and parameter values, the same equations (E x' = phi entry by entry, exactly), and the
same simulated trajectory under the file's [initial] and [simulate] settings."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim import examples
from tests.helpers import public_examples

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# the file of each example: examples/<function>.toml, except where that name was taken
# (examples/pendulum.toml is the course notes' pendulum, damping b = 0.05)
FILES = {name: f"{name}.toml" for name in public_examples()}
FILES["pendulum"] = "pendulum_damped.toml"


def example_state_space(ex):
    """The example's StateSpace, formed as a user would from what it returns."""
    if hasattr(ex, "net"):
        return ex.net.state_space()
    if hasattr(ex, "ss"):
        return ex.ss
    model = ex.model
    return model if hasattr(model, "state_names") else model.equations().state_space()


def exactly_equal(a: sp.Matrix, b: sp.Matrix) -> bool:
    """Entry by entry a - b is 0 (structurally, else after simplification)."""
    return a.shape == b.shape and all(d == 0 or sp.simplify(d) == 0 for d in a - b)


def test_every_example_has_a_model_file():
    """A new example without a model file fails here."""
    missing = [n for n, f in FILES.items() if not (EXAMPLES / f).is_file()]
    assert not missing


@pytest.mark.parametrize("name", public_examples())
@pytest.mark.slow
def test_the_model_file_is_the_same_model_as_the_example(name):
    """Same names, parameter values and E, phi (exactly); then the file's run and the
    example's, under the same call: the same rtol/atol and the same t_eval grid for both.

    The grid must be shared. method="auto" books DOP853's dense-output stages (3 extra
    right-hand-side evaluations on each step that fills t_eval points) as work, and its
    switches to and from Radau follow that work. So a run without t_eval (its steps) and
    one with t_eval=those steps take different steps: dc_motor's second hand-over to Radau
    comes at t = 1.016 without t_eval and at t = 0.882 with it. The two then differ by
    8e-10 (star_network by 1.3e-10), which is the integration error at rtol = 1e-11 and
    not any difference between the models. Under one call the file and the example
    compile equal equations, but the file's terms may come in another order (its parse,
    not the example's construction): they round differently, and a stiff model's
    switches between methods follow those roundings. star_network (k = 1e4, m = 1e-3)
    was measured 2.6e-10 apart at rtol = 1e-11 in one CI run and bit for bit in others;
    the bound is 1e-9 (100 times rtol), far below what any difference in the model gives
    (the exact comparison of E and phi above is the model's check)."""
    with warnings.catch_warnings():
        # the rolling disc's multipliers are too large to compile (a ModelWarning says so)
        warnings.simplefilter("ignore", ds.ModelWarning)
        model = ds.load(EXAMPLES / FILES[name])
        ex = getattr(examples, name)()
        mine, ref = model.state_space(), example_state_space(ex)
    assert mine.state_names == ref.state_names
    assert [u.name for u in mine.inputs] == [u.name for u in ref.inputs]
    assert {p.name: v for p, v in model.parameters.items()} == \
        {p.name: v for p, v in ex.values.items()}
    (E1, phi1), (E2, phi2) = mine.implicit, ref.implicit
    assert exactly_equal(E1, E2) and exactly_equal(phi1, phi2)
    # and the run the file describes is the example's run
    t0, t_end = float(model.simulation.get("t0", 0.0)), float(model.simulation["t_end"])
    grid = np.linspace(t0, t_end, 301)
    res = model.simulate(rtol=1e-11, atol=1e-12, t_eval=grid)
    x0 = {**{n: 0.0 for n in ref.state_names}, **model.initial}
    again = ref.simulate((t0, t_end), x0=x0, params=ex.values,
                         inputs=model.simulation["inputs"], t_eval=grid, rtol=1e-11,
                         atol=1e-12)
    assert res.status == again.status == "ok"
    scale = np.maximum(1.0, np.abs(again.states))
    assert np.max(np.abs(res.states - again.states) / scale) <= 1e-9


@pytest.mark.slow
def test_the_pid_servo_file_is_the_python_loop_of_examples_servo_pid():
    """examples/servo_pid.toml's [controller] closes the same loop as examples/servo_pid.py
    (PID with filter, +-6 V, clamping): same states, same run to 1e-10."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("servo_pid", EXAMPLES / "servo_pid.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    loops, values = mod.loops()
    ref = loops["clamping"]
    model = ds.load(EXAMPLES / "servo_pid.toml")
    mine = model.state_space()
    assert mine.state_names == ref.state_names
    assert {p.name: v for p, v in model.parameters.items()} == \
        {p.name: v for p, v in values.items()}
    res = model.simulate(rtol=1e-11, atol=1e-12, t_eval=np.linspace(0, 3.0, 301))
    again = ref.simulate(3.0, x0={n: 0.0 for n in ref.state_names}, params=values,
                         inputs={"r": 10.0}, t_eval=res.t, rtol=1e-11, atol=1e-12)
    assert np.max(np.abs(res.states - again.states) / np.maximum(1, np.abs(again.states))) \
        <= 1e-10
    assert np.max(np.abs(res["pid.u"])) == pytest.approx(6.0)  # the actuator saturates


def test_a_state_feedback_controller_table_closes_the_loop_with_its_closed_form_poles():
    """J theta'' + b theta' = tau under tau = -k1 theta - k2 theta': the poles of
    J s^2 + (b + k2) s + k1, and the run is ds.state_feedback's of the same gain."""
    text = (EXAMPLES / "position_servo.toml").read_text().replace(
        "[parameters]\n", "[parameters]\nk1 = 4.0\nk2 = 0.3\n").replace(
        "[simulate]", '[controller]\ntype = "StateFeedback"\nK = [["k1", "k2"]]\n\n'
                      "[initial]\ntheta = 1.0\n\n[simulate]").replace(
        "inputs = { tau = 0.2 }\n", "")
    model = ds.loads(text, "loop.toml")
    loop = model.state_space()
    J, b, k1, k2 = 0.01, 0.1, 4.0, 0.3
    assert loop.inputs == []  # tau is the controller's
    lin = loop.linearize(params=model.parameters)
    poles = np.sort_complex(np.linalg.eigvals(np.asarray(lin.A.evalf(), dtype=float)))
    np.testing.assert_allclose(poles, np.sort_complex(np.roots([J, b + k2, k1])), rtol=1e-12)
    ex = examples.position_servo()
    k1s, k2s = ds.parameters("k1 k2")
    ref = ds.state_feedback(ex.ss, ds.StateFeedback([[k1s, k2s]], ["theta", "theta_dot"],
                                                    ["tau"]))
    res = model.simulate(t_end=1.0, rtol=1e-11, atol=1e-12)
    again = ref.simulate(1.0, x0={"theta": 1.0, "theta_dot": 0.0},
                         params={**ex.values, k1s: k1, k2s: k2},
                         t_eval=res.t, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(res.states, again.states, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_dynsim_check_passes_every_example_file_but_the_misprinted_one(path, capsys):
    """Every example file derives and its units agree term by term (where the file gives
    them), except the handbook's double pendulum as printed, whose torque terms do not."""
    from dynsim.files.cli import main

    code = main(["check", str(path)])
    captured = capsys.readouterr()
    if path.stem == "double_pendulum_printed":
        assert code == 1 and "the term T1" in captured.err
    else:
        assert code == 0 and captured.out.rstrip().endswith("ok"), captured.err
