"""Electrical and electromechanical parts, by Lagrange's method for circuits.

Nodes of the electrical domain are loop (mesh) charges q; an element between loops a and
b carries q = q_a - q_b and i = q_a' - q_b' (to "ground": the element is on loop a only).
Inductors are kinetic energy L i^2/2 (mutual terms L12 i1 i2), capacitors potential
q^2/(2C), resistors dissipation R i^2/2, sources generalized forces (their work u dq).
A DC machine adds armature R and L and the couplings torque = K_m i, emf = K_b w as
generalized forces; a magnetic actuator stores the co-energy L(x) i^2/2, so its force
i^2/2 dL/dx comes out of Lagrange's equations (Woodson & Melcher, Electromechanical
Dynamics I, ch. 3).
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from ...errors import ModelError
from .parts import (
    ELECTRICAL,
    GROUND,
    ROTATIONAL,
    TRANSLATIONAL,
    DrivenSource,
    Force,
    Part,
    _TwoNode,
    _value,
)


class _Electrical(_TwoNode):
    domain = ELECTRICAL

    def charge(self, a):
        return self.stretch(a)

    def current(self, a):
        return self.rate(a)


class Resistor(_Electrical):
    """v = R i; dissipation D = R i^2/2 (power R i^2)."""

    def __init__(self, R, a: str, b: str = GROUND, name=None):
        super().__init__(R, a, b, name, what="resistance")

    def contribute(self, a):
        i = self.current(a)
        a.D(self.value * i**2 / 2)
        a.output(self, "i", i)
        a.output(self, "v", self.value * i)
        a.output(self, "power", self.value * i**2)
        a.dissipation(self.value * i**2)


class Inductor(_Electrical):
    """v = L di/dt; magnetic energy L i^2/2 (kinetic in the analogy); flux = L i."""

    def __init__(self, L, a: str, b: str = GROUND, name=None):
        super().__init__(L, a, b, name, what="inductance")

    def contribute(self, a):
        i = self.current(a)
        a.T(self.value * i**2 / 2)
        a.output(self, "i", i)
        a.output(self, "flux", self.value * i)
        a.output(self, "energy", self.value * i**2 / 2)


class Capacitor(_Electrical):
    """v = q/C; electric energy q^2/(2C) (potential in the analogy)."""

    def __init__(self, C, a: str, b: str = GROUND, name=None):
        super().__init__(C, a, b, name, what="capacitance")

    def contribute(self, a):
        q = self.charge(a)
        a.V(q**2 / (2 * self.value))
        a.output(self, "q", q)
        a.output(self, "v", q / self.value)
        a.output(self, "energy", q**2 / (2 * self.value))


class VoltageSource(Force):
    """An emf u driving loop a (against loop b): work u d(q_a - q_b); power u i."""

    domain = ELECTRICAL
    what = "voltage"

    def __init__(self, u, a: str, b: str = GROUND, name=None):
        super().__init__(u, a, b, name=name)
        self.u = self.F

    def contribute(self, a):
        super().contribute(a)
        a.output(self, "i", self.rate(a))


class CurrentSource(DrivenSource):
    """A current source fixing the current of loop ``node`` to input i (the loop charge
    integrates it); the voltage across it is whatever it takes."""

    domain = ELECTRICAL
    what = "current"


class MutualInductance(Part):
    """Magnetic coupling of two inductors (parts of the network, by name): energy
    L12 i1 i2 with L12 given, or L12 = k sqrt(L1 L2) from a coupling coefficient k.
    With ``node=`` L12 is a function of that node's position (a rotor angle: windings whose
    mutual inductance turns with the rotor), and the torque i1 i2 dL12/dtheta follows."""

    domain = ELECTRICAL

    def __init__(self, inductor1: str, inductor2: str, L12=None, k=None, node: str | None = None,
                 name=None):
        ports = {} if node is None else {"node": (node, ROTATIONAL)}
        super().__init__(name or f"M_{inductor1}_{inductor2}", None, ports)
        if (L12 is None) == (k is None):
            raise ModelError(f"{self.name}: give exactly one of L12= or k=")
        if callable(L12) and node is None:
            raise ModelError(f"{self.name}: L12 is a function, so give node= (its argument)")
        self.pair = (inductor1, inductor2)
        self.L12 = L12 if L12 is None or callable(L12) else _value(self.name, "mutual "
                                                                     "inductance", L12)
        self.k = None if k is None else _value(self.name, "coupling coefficient", k)

    def contribute(self, a):
        l1, l2 = (a.part(n, Inductor, self.name) for n in self.pair)
        if callable(self.L12):
            L12 = sp.sympify(self.L12(a.x(self.ports["node"][0])))
        elif self.L12 is not None:
            L12 = self.L12
        else:
            L12 = self.k * sp.sqrt(l1.value * l2.value)
        a.T(L12 * l1.current(a) * l2.current(a))
        a.output(self, "L12", L12)


class DCMachine(Part):
    """A DC machine with constant field between loops p and n and a shaft node:
    L di/dt + R i + K_b w = v_pn and torque K_m i on the shaft; a motor or a generator.
    Optional rotor inertia J and viscous friction B act on the shaft."""

    def __init__(self, R, L, Km, Kb, p: str, n: str = GROUND, shaft: str = "shaft", J=None,
                 B=None, name=None):
        # named, as every part, after its first parameter (R) unless name= is given
        super().__init__(name, R, {"p": (p, ELECTRICAL), "n": (n, ELECTRICAL),
                                                 "shaft": (shaft, ROTATIONAL)})
        self.R = _value(self.name, "armature resistance", R)
        self.L = _value(self.name, "armature inductance", L)
        self.Km = _value(self.name, "torque constant", Km)
        self.Kb = _value(self.name, "back-emf constant", Kb)
        self.J = None if J is None else _value(self.name, "rotor inertia", J)
        self.B = None if B is None else _value(self.name, "rotor friction", B)
        if p == n:
            raise ModelError(f"{self.name}: the armature ends p and n are both {p!r}")

    def contribute(self, a):
        p, n, shaft = (self.ports[k][0] for k in ("p", "n", "shaft"))
        q = a.x(p) - a.x(n)
        i = a.v(p) - a.v(n)
        w = a.v(shaft)
        a.T(self.L * i**2 / 2)
        a.D(self.R * i**2 / 2)
        a.dissipation(self.R * i**2)
        a.work(-self.Kb * w, q)          # the back emf opposes the current
        a.work(self.Km * i, a.x(shaft))  # the torque drives the shaft
        if self.J is not None:
            a.T(self.J * w**2 / 2)
        if self.B is not None:
            a.D(self.B * w**2 / 2)
            a.dissipation(self.B * w**2)
        a.output(self, "i", i)
        a.output(self, "torque", self.Km * i)
        a.output(self, "emf", self.Kb * w)
        a.output(self, "electrical_power", self.Kb * w * i)
        a.output(self, "mechanical_power", self.Km * i * w)
        # an ideal machine (K_m = K_b) converts power without loss; otherwise the difference
        # is power supplied to (or drawn from) the network
        a.supply((self.Km - self.Kb) * i * w)


class Solenoid(Part):
    """A magnetic actuator: a winding between loops a and b whose inductance L(x) depends
    on the position of a translational node; co-energy L(x) i^2/2 gives the force
    i^2/2 dL/dx. ``inductance`` is a function of the position expression, or an
    expression in a symbol passed as ``variable``."""

    def __init__(self, inductance: Callable | sp.Expr, node: str, a: str, b: str = GROUND,
                 variable: sp.Symbol | None = None, name=None):
        super().__init__(name or "solenoid", None, {"node": (node, TRANSLATIONAL),
                                                    "a": (a, ELECTRICAL), "b": (b, ELECTRICAL)})
        if callable(inductance):
            self.L = inductance
        elif variable is not None:
            self.L = lambda x: sp.sympify(inductance).subs(variable, x)
        else:
            raise ModelError(f"{self.name}: give L(x) as a function, or variable= with an "
                             "expression")

    def contribute(self, a):
        x = a.x(self.ports["node"][0])
        i = a.v(self.ports["a"][0]) - a.v(self.ports["b"][0])
        X = sp.Dummy("x")
        LX = sp.sympify(self.L(X))
        L = LX.subs(X, x)
        a.T(L * i**2 / 2)
        a.output(self, "i", i)
        a.output(self, "inductance", L)
        a.output(self, "force", i**2 / 2 * sp.diff(LX, X).subs(X, x))
        a.output(self, "flux", L * i)
