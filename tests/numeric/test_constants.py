"""Numbers and functions in the generated C mean exactly what they mean in SymPy.

A C compiler reads ``100000000000000000000`` as a (truncated) 64-bit integer, ``1.0/inf.0``
not at all, and a 15-digit float as another double; libm's ``jn`` is the cylindrical Bessel
function where SymPy's is the spherical one. So every number is printed as the correctly
rounded double literal of its exact value, and only functions whose C meaning is SymPy's
meaning reach the compiler.
"""

from __future__ import annotations

import math
import re
from fractions import Fraction

import pytest
import symengine as se
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.errors import ModelError
from dynsim.numeric import codegen


def phi_source(expr_of_x) -> str:
    """The C body of model_phi for x' = expr_of_x(x)."""
    x = sp.Symbol("x", real=True)
    code = codegen.generate(ds.StateSpace([expr_of_x(x)], [x]))
    return code.source.split("static void model_phi")[1].split("}")[0]


def literals(text: str) -> set[float]:
    return {float(m) for m in re.findall(r"(?<![\w\[.])\d+\.\d*(?:e[+-]?\d+)?|\d+e[+-]?\d+",
                                         text)}


@pytest.mark.parametrize("n", [2**31 + 1, 10**20, 2**70 + 1, 3**50, 602214076 * 10**15])
def test_integers_beyond_int_range_are_correctly_rounded_doubles(n):
    text = phi_source(lambda x: -sp.Integer(n) * x)
    assert float(n) in literals(text), text
    # never as an integer literal, which C truncates to 64 bits
    assert not re.search(rf"(?<![\d.]){n}(?![\d.])", text), text


@pytest.mark.parametrize("p, q", [(1, 10**15 + 1), (10**15 + 1, 3), (1, 2**60), (2**70, 3),
                                  (1, 3), (7, 10**14)])
def test_a_rational_is_its_correctly_rounded_quotient(p, q):
    text = phi_source(lambda x: sp.Rational(p, q) * x)
    values = literals(text)
    exact = float(Fraction(p, q))
    # a literal of the quotient, or p.0/q.0 with both exact (IEEE division rounds correctly)
    assert exact in values or {float(p), float(q)} <= values and q < 2**53, text


def test_a_rational_of_huge_integers_is_its_correctly_rounded_quotient():
    p, q = 10**400 + 1, 3 * 10**399
    text = phi_source(lambda x: sp.Rational(p, q) * x)
    assert "inf" not in text
    assert float(Fraction(p, q)) in literals(text)  # 3.3333333333333335, not 1.0/inf


@pytest.mark.parametrize("value", [sp.Rational(1, 10**400), sp.Integer(10)**400,
                                   -sp.Integer(7)**500])
def test_an_exact_number_beyond_double_range_is_refused_by_name(value):
    with pytest.raises(ModelError, match=r"equation of x'.*beyond the range of double"):
        phi_source(lambda x: value * x)


@settings(max_examples=40, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300)
       .filter(lambda v: v != 0 and abs(v) > 1e-300))
def test_every_float_round_trips_exactly(value):
    text = phi_source(lambda x: sp.Float(value) * x)
    assert abs(value) in literals(text), (value, text)


def test_named_constants_are_printed_as_their_double():
    text = phi_source(lambda x: (sp.pi + sp.E + sp.EulerGamma) * x)
    assert {math.pi, math.e, float(sp.EulerGamma)} <= literals(text), text


def test_a_function_of_numbers_alone_is_evaluated_by_sympy():
    text = phi_source(lambda x: -sp.jn(0, 2) * x)  # spherical j0(2) = sin(2)/2
    assert "jn" not in text
    assert any(math.isclose(v, math.sin(2) / 2, rel_tol=1e-15) for v in literals(text))


@pytest.mark.parametrize("make, name", [
    (lambda x: sp.Function("sin")(x), "sin"),      # a user function named like libm's
    (lambda x: sp.Function("exp")(x), "exp"),
    (lambda x: sp.Function("gamma")(x), "gamma"),  # glibc's gamma() is lgamma
    (lambda x: sp.jn(1, x), "jn"),                 # SymPy's spherical, C's cylindrical
    (lambda x: sp.loggamma(x), "loggamma"),        # C's lgamma is log|Gamma|
    (lambda x: sp.zeta(x), "zeta"),
])
def test_functions_are_matched_by_meaning_never_by_name(make, name):
    with pytest.raises(ModelError, match=rf"{name}\(.*x"):
        phi_source(make)


def test_the_c_functions_kept_are_the_ones_with_sympys_meaning():
    k = ds.parameters("k")  # gamma of a parameter: its Jacobian needs no polygamma
    text = phi_source(lambda x: sp.erf(x) + sp.gamma(k) + sp.sec(x) + sp.atan2(x, x - 1)
                      + sp.acot(x))
    for c_name in ("erf(", "tgamma(", "1/cos(", "atan2(", "atan(1/"):
        assert c_name in text, (c_name, text)


def test_floor_and_ceiling_in_the_dynamics_are_held_integers_not_libm_calls():
    # ceiling(x) = -floor(-x): an integer the simulator holds between its jumps (MEM), so
    # that each jump is located like an event instead of being stepped over
    text = phi_source(lambda x: sp.ceiling(x) + sp.floor(2 * x))
    assert "ceil(" not in text and "floor(" not in text, text
    assert text.count("MEM(") == 2, text


def test_nan_and_infinity_are_refused_before_compiling():
    for bad, word in ((sp.nan, "nan"), (sp.oo, "infinity"), (sp.zoo, "zoo"),
                      (sp.I, "complex number")):
        with pytest.raises(ModelError, match=word):
            phi_source(lambda x, b=bad: b * x + 1)


def test_a_printer_failure_is_a_model_error():
    with pytest.raises(ModelError, match="cannot be written in C"):
        codegen._ccode(se.zoo, "the test expression")


def test_a_piecewise_without_otherwise_is_refused_in_the_users_terms():
    x = sp.Symbol("x", real=True)
    ss = ds.StateSpace([-x], [x], outputs={"half": sp.Piecewise((x, x > 0), (-x, x < -1))})
    with pytest.raises(ModelError, match=r"output half contains a Piecewise without an "
                                         r"'otherwise'.*\(-x, x < -1\)"):
        codegen.generate(ss)
    ss = ds.StateSpace([sp.Piecewise((x, x > 0), (-x, x < -1))], [x])
    with pytest.raises(ModelError, match=r"equation of x' contains a Piecewise.*\(-x, x < -1\)"):
        codegen.generate(ss)
