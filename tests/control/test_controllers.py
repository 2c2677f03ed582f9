"""Controllers as models (dynsim/controllers.py): signal names are identifiers, each once,
so that no row of C or D is dropped and every signal can be connected by name."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.errors import ModelError


def test_two_outputs_of_one_name_are_refused():
    """Review F-4 (R_CT19): outputs=['y', 'y'] kept only the second row of C (y(1) =
    2 exp(-1) where the first output is exp(-1)): refused naming the output."""
    with pytest.raises(ModelError, match="output y is named twice"):
        ds.LinearSystem([[-1]], [[1]], [[1], [2]], inputs=["u"], outputs=["y", "y"])


@settings(max_examples=20, deadline=None)
@given(kind=st.sampled_from(["inputs", "outputs"]), name=st.sampled_from(["u", "y", "a1"]))
def test_any_repeated_signal_name_is_refused(kind, name):
    """Inputs or outputs of a 2-input 2-output system given one name twice: refused, by
    that name, for either kind."""
    names = {"inputs": ["a", "b"], "outputs": ["c", "d"], kind: [name, name]}
    with pytest.raises(ModelError, match=f"{kind[:-1]} {name} is named twice"):
        ds.LinearSystem(-np.eye(2), np.eye(2), np.eye(2), **names)


@pytest.mark.parametrize("bad", ["my input", "1u", "u.v", ""])
def test_a_signal_name_must_be_an_identifier(bad):
    """CT20: inputs=['my input'] became the signal 'sys.my input'; names are identifiers
    as everywhere else in dynsim."""
    with pytest.raises(ModelError, match="not an identifier"):
        ds.LinearSystem([[-1]], [[1]], [[1]], inputs=[bad], outputs=["y"])


def test_state_feedback_refuses_a_repeated_plant_input():
    """StateFeedback keys its outputs by plant input name: a name twice lost a row of K."""
    with pytest.raises(ModelError, match="input u is named twice"):
        ds.StateFeedback([[1, 0], [0, 1]], states=["x1", "x2"], inputs=["u", "u"])


def test_distinct_outputs_each_keep_their_row_of_c():
    """The reference: C rows [1] and [2] on x' = -x give y1 = x, y2 = 2 x (static check of
    the output expressions, no run)."""
    m = ds.LinearSystem([[-1]], [[1]], [[1], [2]], inputs=["u"], outputs=["y1", "y2"])
    assert m.output_names == ["y1", "y2"]
    x = m.states[0]
    g = m.outputs
    assert sp.simplify(g["y1"] - x) == 0 and sp.simplify(g["y2"] - 2 * x) == 0
