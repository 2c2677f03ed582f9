"""dynsim/dense.py on known polynomials (no simulation): a piecewise polynomial of degree
<= 15 sampled at the Chebyshev nodes of its pieces is rebuilt exactly, and its values,
level crossings, extrema and integrals are exact to rounding; a variable whose samples the
interpolant misses is refused by name."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dynsim.numeric.dense import NODES, DenseOutput, DenseOutputError, sample_times


def build(f, t, rtol=1e-8, exact=()):
    """The dense output of f on the pieces between the times t (with a repeated time: an
    event, where f is the same function on both sides here)."""
    nodes, checks = sample_times(t[:-1][np.diff(t) > 0], t[1:][np.diff(t) > 0])
    return DenseOutput.from_samples(t, {"f": f(t)}, {"f": f(nodes)}, {"f": f(checks)}, rtol,
                                    exact=exact)


@settings(max_examples=30, deadline=None)
@given(roots=st.lists(st.floats(0.05, 2.95), min_size=1, max_size=5, unique=True),
       cuts=st.lists(st.floats(0.01, 2.99), min_size=1, max_size=8))
def test_a_polynomial_is_rebuilt_and_its_roots_extrema_and_integral_are_exact(roots, cuts):
    """f(t) = prod (t - r_k), cut into pieces anywhere (one cut repeated, as at an event):
    the crossings of 0 are the r_k, the maximum of f is its largest critical or end value,
    and int f dt and int f^2 dt are Gauss-Legendre's on the product form, all to 1e-10."""
    poly = np.polynomial.Polynomial.fromroots(roots)
    t = np.sort(np.r_[0.0, cuts, cuts[0], 3.0])
    d = build(poly, t, exact=("f",))
    grid = np.linspace(0, 3, 1001)
    np.testing.assert_allclose(d.at("f", grid), poly(grid), rtol=0,
                               atol=1e-11 * np.abs(poly(grid)).max())
    found = d.crossings("f", 0.0)
    assert found.size >= len(roots)  # (a root on a cut may be found from both pieces)
    scale = np.abs(poly(grid)).max()
    for r in roots:  # (to rounding of f, divided by its slope there: clustered roots)
        assert np.min(np.abs(found - r)) < 1e-10 + 1e-13 * scale / abs(poly.deriv()(r))
    crit = np.r_[0.0, 3.0, [c.real for c in poly.deriv().roots()
                            if abs(c.imag) < 1e-12 and 0 < c.real < 3]]
    t_max, v_max = d.extremum("f", 1.0)
    assert v_max == pytest.approx(poly(crit).max(), rel=1e-12, abs=1e-12)
    # the reference: 40-point Gauss-Legendre on [0, 3] of the product form (exact for
    # degree 79; the expanded coefficients would cancel to 1e-9)
    g, w = np.polynomial.legendre.leggauss(40)
    tg = 1.5 * (g + 1)
    f = np.prod(tg[:, None] - np.array(roots), axis=1)
    assert d.integral("f") == pytest.approx(1.5 * w @ f, rel=1e-11, abs=1e-12)
    assert d.integral("f", 2) == pytest.approx(1.5 * w @ f**2, rel=1e-11)


def test_a_variable_the_interpolant_misses_is_refused_by_name():
    """sin(300 t) on pieces of length 1 is not a degree-15 polynomial there: reading it
    raises DenseOutputError naming it and the step; a state (exact) raises at once."""
    t = np.linspace(0, 3, 4)
    d = build(lambda s: np.sin(300 * s), t)
    with pytest.raises(DenseOutputError, match=r"f: the dense output over the step \[0, 1\]"):
        d.at("f", 0.5)
    with pytest.raises(DenseOutputError, match="did not take the same steps"):
        build(lambda s: np.sin(300 * s), t, exact=("f",))
    assert NODES > 8  # (twice the largest dense-output degree, 7, plus 2)
