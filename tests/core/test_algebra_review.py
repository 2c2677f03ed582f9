"""Review findings on the SymPy <-> SymEngine bridge (round 2)."""

import pytest
import sympy as sp

import dynsim as ds
from dynsim.core.algebra import NeedsSymPy, rewrite_nonsmooth

t = ds.t
x = sp.Symbol("x", real=True)


def test_ite_is_rewritten_as_and_or():
    # ITE(a, b, c) = (a & b) | (~a & c): equal on all 8 truth assignments
    a, b, c = sp.symbols("a b c")
    ite = sp.ITE(a, b, c)
    out = rewrite_nonsmooth(sp.Piecewise((2, ite), (1, True))).args[0][1]
    assert not out.has(sp.ITE)
    for va in (True, False):
        for vb in (True, False):
            for vc in (True, False):
                vals = {a: va, b: vb, c: vc}
                assert bool(out.subs(vals)) == bool(ite.subs(vals))


def test_a_piecewise_with_ite_simulates():
    # x' = 2 while (x < 0.3 and t < 0.2) or (x >= 0.3 and t > 0.1), else 1; from x = 0:
    # x < 0.3 until t = 0.15 (x' = 2), then x >= 0.3 and t > 0.1: x' = 2 on; x(1) = 2
    rhs = sp.Piecewise((2, sp.ITE(x < sp.Rational(3, 10), t < sp.Rational(1, 5),
                                  t > sp.Rational(1, 10))), (1, True))
    r = ds.StateSpace([rhs], [x]).simulate(1.0, x0={x: 0.0}, t_eval=[1.0], rtol=1e-10,
                                           atol=1e-12)
    assert float(r["x"][-1]) == pytest.approx(2.0, rel=1e-8)


def test_an_opaque_function_in_an_output_is_named_with_why_and_what_to_do():
    with pytest.raises(NeedsSymPy, match=r"output y contains sinc\(x\).*opaque function.*"
                                         r"sin\(x\)/x"):
        ds.StateSpace([sp.Integer(0) * x], [x], outputs={"y": sp.sinc(x)})
    with pytest.raises(NeedsSymPy, match=r"output y contains polygamma\(0, x\)"):
        ds.StateSpace([sp.Integer(0) * x], [x], outputs={"y": sp.polygamma(0, x)})


@pytest.mark.slow
def test_an_energy_with_no_closed_form_is_named_as_an_integral():
    # k d exp(-d^2) cos(d) has no elementary antiderivative: S.energy stays an Integral
    m, k, b = ds.parameters("m k b")
    net = ds.Network().add(
        ds.Mass(m, "x"),
        ds.Spring(k, "x", law=lambda d: k * d * sp.exp(-d**2) * sp.cos(d), name="S"),
        ds.Damper(b, "x"))
    with pytest.raises(NeedsSymPy, match=r"output S.energy contains Integral\(.*closed form"):
        net.state_space(outputs=["S.energy"])
