"""describe/network/outputs.py: a netlist's outputs= is read by one normaliser for both of
its paths (review F7: the ideal path took names only, the resistive one expressions too),
and a state's weighted copies over the switch modes are the state itself."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import dynsim as ds

R, C = ds.parameters("R C", positive=True)
S, VIN = ds.inputs("s vin")
C1V = sp.Symbol("C1.v", real=True)


def charger(ideal: bool) -> ds.Network:
    """V_in through a switch and R onto C1: ideal (Ron = 0, Roff = inf) or resistive."""
    kw = {} if ideal else dict(Ron=1e-3, Roff=1e6)
    return ds.Network("charger").add(
        ds.VoltageSource(VIN, "in"), ds.Switch(S, "in", "a", name="S1", **kw),
        ds.Resistor(R, "a", "out"), ds.Capacitor(C, "out", name="C1"))


@pytest.mark.parametrize("ideal", [True, False], ids=["ideal", "resistive"])
def test_both_paths_take_names_mappings_and_expressions_alike(ideal):
    """A name, a renamed quantity, an expression of parameters and one of the quantities
    (symbols named like them) are the same outputs on both paths; C1.v is the state itself
    (not s C1.v + (1 - s) C1.v)."""
    net = charger(ideal)
    ss = net.state_space(outputs={"vout": "out.v", "twice": 2 * C, "energy": C * C1V**2 / 2})
    x = ss.states[0]
    assert ss.output_names == ["vout", "twice", "energy"]
    assert ss.outputs["vout"] == x
    assert ss.outputs["twice"] == 2 * C
    assert sp.simplify(ss.outputs["energy"] - C * x**2 / 2) == 0
    listed = net.state_space(outputs=["C1.v", C1V / R])
    assert listed.output_names == ["C1.v", "C1.v/R"]
    assert listed.outputs["C1.v"] == x


def test_the_energy_output_of_an_ideal_charger_is_its_closed_form():
    """Closing at t = 0 onto 5 V: C1.v = 5 (1 - e^(-t/RC)) and the output C C1.v^2 / 2 is
    its energy, at every output time (numbers across the decades of R C)."""
    for r, c in [(1e3, 1e-9), (10.0, 1e-3), (1e-2, 10.0)]:
        tau = r * c
        ss = charger(True).state_space(outputs={"energy": C * C1V**2 / 2})
        t = np.linspace(0, 5 * tau, 11)
        res = ss.simulate(t[-1], x0={"C1.v": 0.0}, inputs={S: 1.0, VIN: 5.0},
                          params={R: r, C: c}, t_eval=t, rtol=1e-10, atol=1e-14)
        v = 5 * (1 - np.exp(-t / tau))
        assert np.allclose(res["C1.v"], v, rtol=1e-8, atol=1e-12)
        assert np.allclose(res["energy"], c * v**2 / 2, rtol=1e-8, atol=1e-20 * c)


def test_a_symbol_no_mode_has_is_refused_by_name():
    """An expression holding a symbol that is no quantity, parameter or input of the ideal
    circuit is refused, naming it (each mode has coordinates of its own)."""
    zz = sp.Symbol("zz", real=True)
    with pytest.raises(ds.ModelError, match=r"output 'bad' = .*zz is not a quantity"):
        charger(True).state_space(outputs={"bad": zz * C1V})
    with pytest.raises(ds.ModelError, match=r"neither a quantity's name"):
        charger(True).state_space(outputs={"bad": object()})
    # a symbol named like a quantity the circuit lacks, on either path
    for ideal in (True, False):
        with pytest.raises(ds.ModelError, match=r"C9.v is not a quantity of the circuit"):
            charger(ideal).state_space(outputs={"bad": sp.Symbol("C9.v") * C})
