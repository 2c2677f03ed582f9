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
from tests.helpers import IDEAL_SWITCHING, public_examples

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# the file of each example: examples/<function>.toml, except where that name was taken
# (examples/pendulum.toml is the course notes' pendulum, damping b = 0.05)
FILES = {name: f"{name}.toml" for name in public_examples()}
FILES["pendulum"] = "pendulum_damped.toml"
MARKS = {"half_wave_rectifier": [IDEAL_SWITCHING]}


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


@pytest.mark.parametrize("name", [pytest.param(n, marks=MARKS.get(n, [])) for n in
                                  public_examples()])
def test_the_model_file_is_the_same_model_as_the_example(name):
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
    res = model.simulate(rtol=1e-11, atol=1e-12)
    x0 = {**{n: 0.0 for n in ref.state_names}, **model.initial}
    again = ref.simulate(res.t[-1], x0=x0, params=ex.values,
                         inputs=model.simulation["inputs"], t_eval=res.t, rtol=1e-11,
                         atol=1e-12)
    assert res.status == again.status == "ok"
    scale = np.maximum(1.0, np.abs(again.states))
    assert np.max(np.abs(res.states - again.states) / scale) <= 1e-10
