"""Electrical and electromechanical parts between junctions (node fluxes, circuit.py).

Every part sits between two nodes, and its current flows from its first node to its second
(SPICE's convention: a source "delivering" power carries a negative current). A branch's
flux is phi = lambda_a - lambda_b and its voltage phi' = v_a - v_b. In these coordinates

* a capacitor stores the co-energy C phi'^2/2 (kinetic in the analogy), q = C v;
* an inductor stores phi^2/(2 L) (potential), i = phi/L; coupled inductors store
  phi^T L^-1 phi / 2 with the inductance matrix L of the group (its size is the group's);
* a resistor dissipates D = phi'^2/(2 R), i = v/R;
* a current source does the work -i d(phi); a voltage source is a branch whose flux
  integrates its input (phi' = u), and its current is the reaction that needs;
* a DC machine is the series R, L and back emf K_b w, written with an internal node: the
  flux of its L branch is L i + K_b theta, so the torque K_b i comes out of Lagrange's
  equations (and K_m - K_b, if not zero, is supplied); a solenoid stores phi^2/(2 L(x)),
  whose force -dV/dx is i^2/2 dL/dx, the co-energy force (Woodson and Melcher,
  Electromechanical Dynamics I, ch. 3);
* an ideal transformer ties its primary flux to n times its secondary's (or, with a source
  across the primary, the secondary's to 1/n times the primary's): v1 = n v2 and, from
  the free winding's equation, i2 = -n i1.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import Input, t
from .circuit import Branch
from .parts import ELECTRICAL, GROUND, ROTATIONAL, TRANSLATIONAL, Part, _TwoNode, _value


class _Electrical(_TwoNode):
    domain = ELECTRICAL
    kind = "resistor"

    def branches(self) -> list[Branch]:
        return [Branch(self, "", self.ports["a"][0], self.ports["b"][0], self.kind)]

    def flux(self, a):
        return self.stretch(a)

    def voltage(self, a):
        return self.rate(a)


class Resistor(_Electrical):
    """i = v/R; dissipation D = v^2/(2 R), power v^2/R."""

    def __init__(self, R, a: str, b: str = GROUND, name=None):
        super().__init__(R, a, b, name, what="resistance")
        if self.value.is_number and self.value.is_zero:
            raise ModelError(f"{self.name}: a resistance of 0 is a wire; connect the parts to "
                             "the same node instead")

    def contribute(self, a):
        v = self.voltage(a)
        a.D(v**2 / (2 * self.value))
        a.output(self, "i", v / self.value)
        a.output(self, "v", v)
        a.output(self, "power", v**2 / self.value)
        a.dissipation(v**2 / self.value)


class Inductor(_Electrical):
    """v = L di/dt: magnetic energy phi^2/(2 L) with phi its flux, i = phi/L."""

    kind = "inductor"

    def __init__(self, L, a: str, b: str = GROUND, name=None):
        super().__init__(L, a, b, name, what="inductance")
        if self.value.is_number and self.value.is_zero:
            raise ModelError(f"{self.name}: an inductance of 0 is a wire; connect the parts "
                             "to the same node instead")

    def contribute(self, a):
        a.inductor(self, self.flux(a))  # its energy and current depend on couplings
        a.output(self, "flux", self.flux(a))
        a.output(self, "v", self.voltage(a))
        a.state_candidate(self, "i")


class Capacitor(_Electrical):
    """i = C dv/dt: electric co-energy C v^2/2, charge q = C v."""

    kind = "capacitor"

    def __init__(self, C, a: str, b: str = GROUND, name=None):
        super().__init__(C, a, b, name, what="capacitance")
        if self.value.is_number and self.value.is_zero:
            raise ModelError(f"{self.name}: a capacitance of 0 is an open circuit; remove "
                             "the part")

    def contribute(self, a):
        v = self.voltage(a)
        a.T(self.value * v**2 / 2)
        a.output(self, "v", v)
        a.output(self, "q", self.value * v)
        a.output(self, "i", self.value * v.diff(t))
        a.output(self, "energy", self.value * v**2 / 2)
        a.state_candidate(self, "v")


class _Source(_Electrical):
    """A source between two nodes; its value may be an input, a parameter or a number of
    either sign."""

    what = "value"

    def __init__(self, value, a: str, b: str = GROUND, name=None):
        Part.__init__(self, name, value, {"a": (a, ELECTRICAL), "b": (b, ELECTRICAL)})
        self.value = _value(self.name, self.what, value, allow_input=True, signed=True)
        if a == b:
            raise ModelError(f"{self.name}: both ends are node {a!r}; a {self.what} source "
                             "joins two different nodes")


class VoltageSource(_Source):
    """v_a - v_b = u: a tree branch whose flux integrates the input, phi' = u. Outputs:
    "<name>.i", the current through it from a to b (negative while it delivers power),
    and "<name>.power", the power it supplies, -u i."""

    kind = "source"
    what = "voltage"

    def contribute(self, a):
        a.drive(self, self.value)
        a.output(self, "v", self.voltage(a))


class CurrentSource(_Source):
    """A current i through the part from a to b (it draws i out of node a and drives it
    into b: ``CurrentSource(I, 'ground', 'a')`` feeds node a); work -i d(phi). Outputs
    "<name>.v" (v_a - v_b) and "<name>.power", the power it supplies, -v i."""

    kind = "current"
    what = "current"

    def contribute(self, a):
        v, i = self.voltage(a), self.value
        a.work(-i, self.flux(a))
        a.output(self, "v", v)
        a.output(self, "i", i)
        a.output(self, "power", -v * i)
        a.supply(-v * i)


class MutualInductance(Part):
    """Magnetic coupling of two inductors (parts of the network, by name), L12 given or
    L12 = k sqrt(L1 L2) from a coupling coefficient 0 <= k < 1. With ``node=``, L12 is a
    function of that node's position (a rotor angle: windings whose mutual inductance
    turns with the rotor), and the torque i1 i2 dL12/dtheta follows. The group's energy is
    phi^T L^-1 phi / 2 (module docstring); k = 1 is refused (use ds.Transformer)."""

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
                                                                     "inductance", L12,
                                                                     signed=True)
        self.k = None if k is None else _value(self.name, "coupling coefficient", k)
        if self.k is not None and self.k.is_number and self.k >= 1:
            raise ModelError(f"{self.name}: k = {self.k}, but a coupling coefficient is below "
                             "1 (k = 1 is an ideal transformer: use ds.Transformer)")

    def contribute(self, a):
        l1, l2 = (a.part(n, Inductor, self.name) for n in self.pair)
        if callable(self.L12):
            L12 = sp.sympify(self.L12(a.x(self.ports["node"][0])))
        elif self.L12 is not None:
            L12 = self.L12
        else:
            L12 = self.k * sp.sqrt(l1.value * l2.value)
        a.coupling(self, l1, l2, L12)
        a.output(self, "L12", L12)


class Transformer(Part):
    """An ideal transformer of turns ratio n = N1/N2: v1 = n v2 and i2 = -n i1 (currents
    into the dotted ends p1, p2), storing and dissipating nothing. Outputs "<name>.v1",
    ".v2", ".i1", ".i2"."""

    def __init__(self, n, p1: str, n1: str, p2: str, n2: str = GROUND, name=None):
        super().__init__(name, n, {"p1": (p1, ELECTRICAL), "n1": (n1, ELECTRICAL),
                                   "p2": (p2, ELECTRICAL), "n2": (n2, ELECTRICAL)})
        self.ratio = _value(self.name, "turns ratio", n, nonzero=True, signed=True)
        if p1 == n1 or p2 == n2:
            raise ModelError(f"{self.name}: a winding's two ends are the same node")
    def branches(self) -> list[Branch]:
        p1, n1, p2, n2 = (self.ports[k][0] for k in ("p1", "n1", "p2", "n2"))
        return [Branch(self, "primary", p1, n1, "tied"),
                Branch(self, "secondary", p2, n2, "winding")]

    def contribute(self, a):
        p1, n1, p2, n2 = (self.ports[k][0] for k in ("p1", "n1", "p2", "n2"))
        a.output(self, "v1", a.v(p1) - a.v(n1))
        a.output(self, "v2", a.v(p2) - a.v(n2))
        # the tied winding's current is its virtual flux's reaction; power balance
        # v1 i1 + v2 i2 = 0 gives the other's
        tied = next(b for b in a.circuit.tie if b.part is self)
        _, factor = a.circuit.tie[tied]
        mine, other = ("i1", "i2") if tied.key == "primary" else ("i2", "i1")
        a.branch_current(self, mine, tied)
        a.branch_current(self, other, tied, factor=-factor)


class DCMachine(Part):
    """A DC machine with constant field between nodes p and n and a shaft node:
    v_pn = R i + L di/dt + K_b w and torque K_m i on the shaft; a motor or a generator.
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
        if self.R.is_zero and self.L.is_zero:
            raise ModelError(f"{self.name}: R = L = 0 leaves the armature current undetermined")
        self.inner = f"{self.name}:armature"  # between R and L; no user node has ':'

    def branches(self) -> list[Branch]:
        p, n = self.ports["p"][0], self.ports["n"][0]
        if self.L.is_zero:
            return [Branch(self, "armature", p, n, "resistor")]
        if self.R.is_zero:
            return [Branch(self, "armature", p, n, "inductor")]
        return [Branch(self, "R", p, self.inner, "resistor"),
                Branch(self, "L", self.inner, n, "inductor")]

    def contribute(self, a):
        p, n, shaft = (self.ports[k][0] for k in ("p", "n", "shaft"))
        th, w = a.x(shaft), a.v(shaft)
        if self.L.is_zero:
            i = (a.v(p) - a.v(n) - self.Kb * w) / self.R
            a.D(self.R * i**2 / 2)
        else:
            m = p if self.R.is_zero else self.inner
            i = (a.x(m) - a.x(n) - self.Kb * th) / self.L
            a.V(self.L * i**2 / 2)
            if not self.R.is_zero:
                a.D((a.v(p) - a.v(m)) ** 2 / (2 * self.R))
            a.state_candidate(self, "i")
        a.dissipation(self.R * i**2)
        # the back emf's torque K_b i comes from the energy; K_m - K_b is work done on it
        a.work((self.Km - self.Kb) * i, th)
        a.supply((self.Km - self.Kb) * i * w)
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


class Solenoid(Part):
    """A magnetic actuator: a winding between nodes a and b whose inductance L(x) depends
    on the position of a translational node; its energy phi^2/(2 L(x)) gives the force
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
        if a == b:
            raise ModelError(f"{self.name}: both ends of the winding are node {a!r}")

    def branches(self) -> list[Branch]:
        return [Branch(self, "", self.ports["a"][0], self.ports["b"][0], "inductor")]

    def contribute(self, a):
        x = a.x(self.ports["node"][0])
        phi = a.x(self.ports["a"][0]) - a.x(self.ports["b"][0])
        X = sp.Dummy("x")
        LX = sp.sympify(self.L(X))
        if any(isinstance(s, Input) for s in LX.free_symbols):
            raise ModelError(f"{self.name}: the inductance depends on an input")
        L = LX.subs(X, x)
        i = phi / L
        a.V(phi**2 / (2 * L))
        a.output(self, "i", i)
        a.output(self, "inductance", L)
        a.output(self, "force", i**2 / 2 * sp.diff(LX, X).subs(X, x))
        a.output(self, "flux", phi)
        a.output(self, "energy", phi**2 / (2 * L))
        a.state_candidate(self, "i")


def _resistance(part: str, what: str, value) -> sp.Expr:
    """Ron (>= 0) or Roff (> 0, or inf) of a switching element. Ron = 0 or Roff = inf make
    the element ideal: its modes are then netlists of their own (modes.py)."""
    e = sp.sympify(value)
    if what == "Roff" and e == sp.oo:
        return e
    if what == "Ron" and e.is_number and e.is_zero:
        return sp.S.Zero
    if e.is_number and not e.is_finite:
        raise ModelError(f"{part}: {what} = {e}; give a finite resistance"
                         + (" (Roff = inf is an ideal open element)" if what == "Roff" else ""))
    return _value(part, what, e)


class _Switching(_Electrical):
    """A switching element between a and b with two modes (on: closed, conducting).

    Resistive (0 < Ron, Roff < inf): one netlist with a mode symbol (1: on), resolved in
    the state space (joined.resolve_modes). Ideal (Ron = 0 or Roff = inf): each mode is
    a netlist of its own, given by :meth:`in_mode` (modes.py)."""

    modes = ("on", "off")

    def __init__(self, a: str, b: str, Ron, Roff, name: str, mode: str):
        Part.__init__(self, name, None, {"a": (a, ELECTRICAL), "b": (b, ELECTRICAL)})
        self.Ron = _resistance(self.name, "Ron", Ron)
        self.Roff = _resistance(self.name, "Roff", Roff)
        if (self.Ron - self.Roff).is_number and self.Roff != sp.oo and self.Ron >= self.Roff:
            raise ModelError(f"{self.name}: Ron = {self.Ron} is not below Roff = {self.Roff}; "
                             "the element conducts better when on")
        self.mode = sp.Dummy(f"{self.name}_{mode}")
        if a == b:
            raise ModelError(f"{self.name}: both ends are node {a!r}")

    @property
    def ideal(self) -> bool:
        """True when a mode changes the circuit's topology (Ron = 0 or Roff = inf)."""
        return self.Ron == 0 or self.Roff == sp.oo

    @property
    def forward(self) -> sp.Expr:
        """The voltage across the element while on (a diode's Vf; 0 for a switch)."""
        return sp.S.Zero

    def in_mode(self, on: bool) -> list[Part]:
        """The part this element is in one mode, under its name: on, a source of its
        forward voltage (Ron = 0) or the resistor i = (v - Vf)/Ron; off, the resistor
        Roff, or an open end (Roff = inf) whose current is 0."""
        a, b = self.ports["a"][0], self.ports["b"][0]
        if on and self.Ron == 0:
            if self.control is not None:  # a closed switch: 0 V
                return [_Closed(sp.S.Zero, a, b, name=self.name)]
            return [_Drop(self.forward, a, b, name=self.name)]
        if on or self.Roff != sp.oo:
            return [_Conducting(self, on)]
        return [_Open(self)]

    def mode_current_voltage(self, on: bool, outputs: dict) -> tuple:
        """(i, v) of the element in one mode, from the outputs of that mode's netlist (v
        None across an open element whose node that netlist does not hold)."""
        return outputs[f"{self.name}.i"], outputs.get(f"{self.name}.v")

    def contribute(self, a):
        if self.ideal:  # the network derives it per mode (Network.in_mode)
            raise ModelError(f"{self.name} is an ideal switching element: its modes are "
                             "netlists of their own (net.in_mode(...))")
        self._contribute(a)


class Switch(_Switching):
    """A controlled switch between a and b, closed while ``control > 0``, open otherwise.
    Ideal by default (Ron = 0, Roff = inf: closed, v = 0; open, i = 0); with finite
    0 < Ron < Roff a conductance 1/Ron closed and 1/Roff open. ``control`` is an input (a
    0/1 switching function such as ds.signals.pulse, given at simulation) or an expression
    of inputs, t and the circuit's states by name (a controller: ``5 - Symbol("C1.v",
    real=True)`` closes it while C1 is below 5 V). The model's laws are s f_closed +
    (1 - s) f_open for an input s, exact for s in {0, 1} and affine in s, so ds.average
    applies. Outputs "<name>.i", ".v",
    ".power" (dissipated)."""

    def __init__(self, control, a: str, b: str = GROUND, Ron=0, Roff=sp.oo, name=None):
        super().__init__(a, b, Ron, Roff, name or "S", "closed")
        try:
            c = sp.sympify(control)
        except (sp.SympifyError, TypeError) as exc:
            raise ModelError(f"{self.name}: control = {control!r} is not an input or an "
                             "expression; give an input (ds.inputs('s')) whose signal is "
                             "given at simulation, or an expression of inputs and t") from exc
        if not isinstance(c, sp.Expr) or c.is_number:
            raise ModelError(f"{self.name}: control = {control!r} is not a signal: give an "
                             "input (ds.inputs('s'), its signal at simulation: "
                             "inputs={s: ds.signals.pulse(...)}) or an expression of "
                             "inputs and t that is > 0 while the switch is closed")
        self.control = c

    modes = ("closed", "open")

    def _contribute(self, a):
        v = self.voltage(a)
        G = self.mode / self.Ron + (1 - self.mode) / self.Roff
        a.D(G * v**2 / 2)
        _switching_outputs(a, self, G * v, v)


#: kT/q at 300 K, Shockley's thermal voltage (V)
THERMAL_VOLTAGE = sp.Rational(2585, 100000)


class Diode(_Switching):
    """A diode from anode to cathode. Ideal by default (Ron = 0, Roff = inf): conducting,
    v = Vf and i >= 0; blocking, i = 0 and v <= Vf (complementarity; the modes are
    netlists of their own, see modes.py). With finite 0 < Ron < Roff it is the
    piecewise-linear resistor i = v/Roff + max(v - Vf, 0)/Ron (continuous at v = Vf),
    whose conducting diodes are those for which the circuit's solution is consistent
    (each conducting diode at v > Vf, each blocking one at v <= Vf), unique for a passive
    circuit. With ``Is=`` (saturation current) it is Shockley's smooth diode instead,
    i = Is (exp(v / (n Vt)) - 1) (emission coefficient ``n``, thermal voltage ``Vt``, 25.85
    mV at 300 K), a nonlinear resistor with dissipation function Is (n Vt (e^(v/(n Vt)) -
    1) - v); its voltage is then a state only through a capacitance across it (a junction
    capacitance, SPICE's CJO, or the circuit's). Outputs "<name>.i", ".v", ".power"
    (dissipated)."""

    def __init__(self, anode: str, cathode: str = GROUND, Vf=0, Ron=0, Roff=sp.oo,
                 name=None, Is=None, n=1, Vt=None):
        super().__init__(anode, cathode, Ron, Roff, name or "D", "conducting")
        self.Vf = _value(self.name, "forward voltage Vf", Vf)
        self.Is = None if Is is None else _value(self.name, "saturation current Is", Is)
        if self.Is is not None:
            if not (self.Ron == 0 and self.Roff == sp.oo):
                raise ModelError(
                    f"{self.name}: Is (Shockley's exponential diode) and Ron/Roff (the "
                    "piecewise-linear diode) are two models of the diode: give one of them "
                    "(a series resistance is a ds.Resistor beside the Shockley diode)")
            self.n = _value(self.name, "emission coefficient n", n)
            self.Vt = _value(self.name, "thermal voltage Vt", THERMAL_VOLTAGE if Vt is None
                             else Vt)
            for what, e in (("emission coefficient n", self.n), ("thermal voltage Vt",
                                                                  self.Vt)):
                if e.is_number and not e.is_positive:
                    raise ModelError(f"{self.name}: the {what} = {e} must be positive (the "
                                     "current is Is (exp(v/(n Vt)) - 1))")

    modes = ("conducting", "blocking")

    @property
    def ideal(self) -> bool:
        return self.Is is None and super().ideal

    @property
    def forward(self) -> sp.Expr:
        return self.Vf

    def _contribute(self, a):
        if self.Is is not None:  # Shockley: smooth, no modes
            v, nvt = self.voltage(a), self.n * self.Vt
            i = self.Is * (sp.exp(v / nvt) - 1)
            a.D(self.Is * (nvt * (sp.exp(v / nvt) - 1) - v))
            a.dissipation(i * v)
            a.output(self, "i", i)
            a.output(self, "v", v)
            a.output(self, "power", i * v)
            return
        v = self.voltage(a)
        i = v / self.Roff + self.mode * (v - self.Vf) / self.Ron
        a.D((1 / self.Roff + self.mode / self.Ron) * v**2 / 2)
        a.work(self.mode * self.Vf / self.Ron, self.flux(a))
        _switching_outputs(a, self, i, v)


class _Drop(VoltageSource):
    """An ideal element while on: the fixed voltage Vf (0 for a switch) from a to b; the
    power Vf i it takes is dissipated, not supplied."""

    dissipative = True


class _Closed(_Drop):
    """A closed ideal switch: a branch of 0 V. A loop it closes with capacitors alone
    joins them (their voltages are one: a loop of capacitors, circuit.py), where a source
    of its own voltage would refuse the loop."""

    joins = True


class _Conducting(_Electrical):
    """A resistive element in one mode: i = (v - Vf)/Ron on, v/Roff off."""

    def __init__(self, element: _Switching, on: bool):
        a, b = element.ports["a"][0], element.ports["b"][0]
        Part.__init__(self, element.name, None, {"a": (a, ELECTRICAL), "b": (b, ELECTRICAL)})
        self.R = element.Ron if on else element.Roff
        self.offset = element.forward if on else sp.S.Zero

    def contribute(self, a):
        v = self.voltage(a)
        a.D((v - self.offset) ** 2 / (2 * self.R))
        i = (v - self.offset) / self.R
        a.output(self, "i", i)
        a.output(self, "v", v)
        a.output(self, "power", i * v)
        a.dissipation(i * v)


class _Open(Part):
    """An ideal element while off: no branch (so no port either: its nodes may leave the
    netlist), current 0, and the voltage between its nodes where the netlist has both."""

    domain = ELECTRICAL

    def __init__(self, element: _Switching):
        Part.__init__(self, element.name, None, {})
        self.ends = (element.ports["a"][0], element.ports["b"][0])

    def contribute(self, a):
        a.output(self, "i", 0)
        try:
            v = a.v(self.ends[0]) - a.v(self.ends[1])
        except KeyError:  # a node only open elements reach: it has no potential
            return
        a.output(self, "v", v)
        a.output(self, "power", 0)


def _switching_outputs(a, part: Part, i, v) -> None:
    """A switching element's current, voltage and dissipated power, and its mode."""
    a.dissipation(i * v)
    a.output(part, "i", i)
    a.output(part, "v", v)
    a.output(part, "power", i * v)
    a.switching(part)
