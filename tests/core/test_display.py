"""Notebook display (issue 12): every public object renders as a student writes it: words
upright, one letter or a Greek letter in italics, velocities with dot accents on both
sides, the highest derivative first, tables as well-formed HTML."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
import sympy as sp

import dynsim as ds
from dynsim import examples
from dynsim.core.printing import latex, latex_name


@pytest.mark.parametrize("name,expected", [
    ("theta", r"\theta"), ("x", "x"), ("shaft", r"\mathrm{shaft}"),
    ("theta_dot", r"\dot{\theta}"), ("q_ddot", r"\ddot{q}"), ("x12", "x_{12}"),
    ("omega_n", r"\omega_{n}"), ("motor.i", r"\mathrm{motor.i}"),
    ("shaft_dot", r"\dot{\mathrm{shaft}}"), ("lamda", r"\lambda"),
])
def test_names_are_written_as_on_paper(name, expected):
    assert latex_name(name) == expected


def balanced(s: str) -> bool:
    depth = 0
    for ch in s:
        depth += {"{": 1, "}": -1}.get(ch, 0)
        if depth < 0:
            return False
    return depth == 0


def test_an_equation_reads_highest_derivative_first_with_dot_accents():
    x = ds.coordinates("x")
    m, c, k = ds.parameters("m c k")
    F = ds.inputs("F")
    eq = sp.Eq(k * x + c * x.diff(ds.t) + m * x.diff(ds.t, 2), F)
    assert latex(eq) == r"m \ddot{x} + c \dot{x} + k x = F"


def test_a_network_state_space_shows_words_upright_and_one_velocity_notation():
    ex = examples.mass_chain(2)
    net = ex.net
    ss = net.state_space()
    out = ss._repr_latex_()
    assert balanced(out)
    # the node x1 is a coordinate (italic x_1), its velocity dotted; no "x1_{dot}"
    assert r"\dot{x}_{1}" in out or r"\dot{x_{1}}" in out
    assert "_{dot}" not in out and "dot}" not in out.replace(r"\dot{", "")
    servo = examples.position_servo()
    lin = servo.ss.linearize(params=servo.values)
    assert r"x = \left(\theta, \dot{\theta}\right)" in lin._repr_latex_()


def test_a_multi_letter_coordinate_is_upright_not_a_product_of_italics():
    sh = ds.coordinates("shaft")
    J = ds.parameters("J")
    L = ds.Lagrangian(J * sh.diff(ds.t) ** 2 / 2, 0, forces={sh: ds.inputs("tau")})
    for shown in (L._repr_latex_(), L.derivation()._repr_latex_(),
                  L.equations()._repr_latex_(),
                  L.equations().state_space()._repr_latex_()):
        assert balanced(shown)
        assert r"\mathrm{shaft}" in shown and "s h a f t" not in shown
    assert r"Q_{\mathrm{shaft}} &= \tau" in L._repr_latex_()
    assert r"\text{coordinate } \mathrm{shaft}:" in L.derivation()._repr_latex_()


def test_equilibria_show_their_family_and_reasons_as_words():
    servo = examples.position_servo()
    eq = servo.ss.equilibria(inputs={servo.tau: 0})
    shown = eq._repr_latex_()
    assert r"\text{(a family: }\theta\text{ free)}" in shown
    none = servo.ss.equilibria(inputs={servo.tau: 1})
    assert r"\text{no equilibria: " in none._repr_latex_()
    assert " " in none._repr_latex_().split(r"\text{no equilibria: ")[1]


def test_tables_are_well_formed_html_with_their_columns():
    servo = examples.position_servo()
    lin = servo.ss.linearize(params=servo.values)
    modes = lin.modes()
    assert isinstance(modes, list) and len(modes) == 2
    table = ET.fromstring(modes._repr_html_())
    assert [th.text for th in table.iter("th")] == ["eigenvalue", "w_n (rad/s)", "zeta",
                                                   "tau (s)"]
    assert len(list(table.iter("tr"))) == 3
    net = examples.mass_chain(2).net
    table = ET.fromstring(net._repr_html_())
    parts = [tr.find("td").text for tr in table.iter("tr") if tr.find("td") is not None]
    assert parts == [p.name for p in net.parts]
    res = servo.ss.simulate(0.5, x0={"theta": 0, "theta_dot": 0}, params=servo.values,
                            inputs={servo.tau: 1.0})
    table = ET.fromstring(res._repr_html_())
    cells = {tr.findall("td")[0].text: tr.findall("td")[1].text for tr in table.iter("tr")
             if tr.findall("td")}
    assert cells["status"] == "ok" and cells["states"] == "theta, theta_dot"
