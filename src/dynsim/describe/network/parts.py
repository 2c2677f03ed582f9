"""Parts of a network and the energies, dissipation and work each contributes.

A part names its parameters first, then its nodes; ``name=`` overrides the default name
(its first parameter's). During assembly each part sees node positions x(node) and
velocities v(node) already written in the independent coordinates, and adds

    kinetic energy T, potential energy V, Rayleigh dissipation D, virtual work F . dx,

plus named outputs "<part>.<variable>". Electrical nodes are junctions whose "position"
is the flux linkage (the integral of the node potential); see circuit.py and
electrical.py.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import Input
from ..friction import _friction, _parameters, _stuck
from .unilateral import add_contact, restitution_value

TRANSLATIONAL, ROTATIONAL, ELECTRICAL = "translational", "rotational", "electrical"
GROUND = "ground"


def exact(e):
    """``e`` with every float replaced by the rational it stands for (the shortest decimal
    that rounds to it: 1e-5 is 1/100000), so that a derivation from it is exact.

    A circuit's structure (which capacitor voltages and inductor currents are states, which
    of a mode's quantities depend on which) is decided by exact cancellation; in floats,
    1e9 (z/1e5 + phi) - 1e9 phi leaves a residue whose size depends on the part values, and
    a decision on it would depend on their magnitudes instead of the topology."""
    e = sp.sympify(e)
    floats = e.atoms(sp.Float)
    if not floats:
        return e
    return e.xreplace({f: (sp.Rational(repr(float(f))) if f._prec <= 53 else sp.Rational(f))
                       for f in floats})


def _value(part: str, what: str, value, allow_input=False, signed=False,
           nonzero=False) -> sp.Expr:
    """A parameter value: a number or a symbol, never a node name or a function.

    NaN and infinities are refused here, naming the part: inside the energies they would
    swallow every term (nan*x'^2 is nan) and surface later as a wrong diagnosis. A ratio
    or arm that divides (``nonzero``) must not be the number 0. A float is kept as the
    rational it stands for (:func:`exact`), so that the derivation does not depend on the
    magnitudes of the numbers.
    """
    if isinstance(value, str):
        raise ModelError(
            f"{part}: {what} is the string {value!r}; parameter values come first and nodes "
            f"after, e.g. ds.Spring(K, 'x1', 'ground')"
        )
    try:
        e = sp.sympify(value)
    except (sp.SympifyError, TypeError) as exc:
        raise ModelError(f"{part}: {what} = {value!r} is not a number or a symbol") from exc
    if isinstance(e, Input) and not allow_input:
        raise ModelError(
            f"{part}: {what} is the input {e}; a part's {what} is a parameter, inputs drive "
            "sources (ds.Force, ds.Torque, ds.VoltageSource, ds.Displacement)"
        )
    if isinstance(e, sp.Basic) and e.has(sp.nan, sp.oo, -sp.oo, sp.zoo):
        raise ModelError(
            f"{part}: {what} = {e} is not a finite number; give a finite value or a symbol"
        )
    if not signed and e.is_number and e.is_extended_negative:
        raise ModelError(f"{part}: {what} = {e} is negative; physical values are positive")
    if nonzero and e.is_number and e.is_zero:
        raise ModelError(
            f"{part}: {what} = 0, but the {what} relates the motion of the two ends (one "
            "moves as the other times or divided by it), so it must be nonzero"
        )
    return exact(e)


def _check_node(part: str, port: str, node) -> str:
    """A node name: a string, not a near-miss of 'ground', without '.' (the separator of
    the variables "<node>.v" and "<part>.<variable>")."""
    if not isinstance(node, str):
        raise ModelError(f"{part}: port {port} must be a node name (a string), not {node!r}")
    if node != GROUND and node.strip().lower() == GROUND:
        raise ModelError(
            f"{part}: port {port} is node {node!r}; the reference node is spelled 'ground' "
            f"(lower case): {node!r} would be a new, floating node"
        )
    if not node.strip():
        raise ModelError(f"{part}: port {port} has an empty node name")
    if "." in node:
        raise ModelError(
            f"{part}: node name {node!r} contains '.', which separates a node or part from "
            "its variables ('x1.v' is the velocity of node 'x1'); name the node without dots"
        )
    return node


class Part:
    """A network element: parameters, ports (name -> node) and a domain per port.

    A new part overrides :meth:`contribute` (its T, V, D, virtual work and outputs, through
    the assembly's sink, describe/network/contributions.py) and, where it is one of these,
    the hooks below; the defaults are those of a plain mechanical part:

    - :attr:`driven`: (node, input) for a part that prescribes its node's rate (a velocity
      or current source: q' = input, the reaction whatever it takes), else None;
    - :meth:`branches`: the circuit branches it adds to the normal tree (circuit.py), for
      an electrical two-terminal part; none otherwise;
    - :meth:`links`: ideal-transformer relations that eliminate a node (gears, levers);
    - :attr:`dissipative`: the power its source voltage takes is dissipated, not supplied
      (an ideal diode's forward drop), so the report's power balance books it so;
    - :attr:`joins`: a 0 V branch that joins the capacitors of its loop into one (a closed
      ideal switch), where a voltage source would refuse a loop of capacitors;
    - :attr:`control`: the switching function of a controlled switch (None for every other
      part, a diode among them).
    """

    kind = "part"
    driven: tuple[str, sp.Symbol] | None = None
    dissipative = False
    joins = False
    control = None

    def __init__(self, name: str | None, first_param, ports: dict[str, tuple[str, str]]):
        if isinstance(first_param, str):
            raise ModelError(
                f"{type(self).__name__}: the first argument is the string {first_param!r}; "
                "parameter values come first and nodes after, e.g. ds.Spring(K, 'x1', 'ground')"
            )
        if name is None:
            name = str(first_param) if isinstance(first_param, sp.Basic) and \
                first_param.is_Symbol else type(self).__name__
        if not isinstance(name, str) or not name or "." in name:
            raise ModelError(
                f"{type(self).__name__}: name={name!r} must be a non-empty string without "
                "'.' (the separator of '<part>.<variable>')"
            )
        self.name = name
        self.ports = {}
        for port, (node, domain) in ports.items():
            self.ports[port] = (_check_node(self.name, port, node), domain)

    def nodes(self) -> list[str]:
        return [node for node, _ in self.ports.values()]

    def links(self) -> list:
        """Ideal-transformer relations (dependent node, independent node, map)."""
        return []

    def branches(self) -> list:
        """The circuit branches (circuit.Branch) this part adds; none for a non-electrical
        part."""
        return []

    def contribute(self, a) -> None:  # pragma: no cover - every part overrides
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name}: {', '.join(self.nodes())})"


class _TwoNode(Part):
    domain = TRANSLATIONAL

    def __init__(self, value, a: str, b: str = GROUND, name=None, what="value"):
        super().__init__(name, value, {"a": (a, self.domain), "b": (b, self.domain)})
        self.value = _value(self.name, what, value)
        if a == b:
            raise ModelError(
                f"{self.name}: both ends are node {a!r}; a {type(self).__name__.lower()} "
                "must join two different nodes (use 'ground' for the fixed end)"
            )

    def stretch(self, a):
        return a.x(self.ports["a"][0]) - a.x(self.ports["b"][0])

    def rate(self, a):
        return a.v(self.ports["a"][0]) - a.v(self.ports["b"][0])


# -------------------------------------------------------------------- translational ---
class Mass(Part):
    """A point mass M at a node: T = M v^2/2; with ``gravity=g``, V = -M g x, so gravity
    pulls toward +x (the node's coordinate measured downward); ``gravity=-g`` for a
    coordinate measured upward."""

    domain = TRANSLATIONAL

    def __init__(self, M, node: str, gravity=None, name=None):
        super().__init__(name, M, {"node": (node, self.domain)})
        self.M = _value(self.name, "mass", M)
        self.gravity = None if gravity is None else _value(self.name, "gravity", gravity,
                                                           signed=True)

    def contribute(self, a):
        node = self.ports["node"][0]
        a.T(self.M * a.v(node) ** 2 / 2)
        a.output(self, "momentum", self.M * a.v(node))
        if self.gravity is not None:
            a.V(-self.M * self.gravity * a.x(node))


class Spring(_TwoNode):
    """A spring between nodes a and b: f = K (x_a - x_b), energy K (x_a - x_b)^2/2; or a
    nonlinear ``law(stretch) -> force`` (work done as a generalized force)."""

    def __init__(self, K, a: str, b: str = GROUND, law: Callable | None = None, name=None):
        super().__init__(K, a, b, name, what="stiffness")
        self.law = law

    def contribute(self, a):
        d = self.stretch(a)
        if self.law is None:
            energy = self.value * d**2 / 2  # (formed once: SymPy's powers are not cheap)
            a.V(energy)
            force = self.value * d
            a.output(self, "energy", energy)
        else:
            force = sp.sympify(self.law(d))
            a.work(-force, d)
            s = sp.Dummy("s", real=True)
            a.nonlinear_spring(self, sp.sympify(self.law(s)), s, d)
        a.output(self, "force", force)
        a.output(self, "stretch", d)


class Damper(_TwoNode):
    """A viscous damper: f = B (v_a - v_b), dissipation D = B (v_a - v_b)^2/2."""

    def __init__(self, B, a: str, b: str = GROUND, name=None):
        super().__init__(B, a, b, name, what="damping")

    def contribute(self, a):
        r = self.rate(a)
        power = self.value * r**2
        a.D(power / 2)
        a.output(self, "force", self.value * r)
        a.output(self, "power", power)
        a.dissipation(power)


class Friction(_TwoNode):
    """Dry friction between nodes a and b: a force opposing v = v_a - v_b,

        F = (Fc + (Fs - Fc) exp(-(|v|/vs)^delta)) sign(v) + b v

    on a (and -F on b), i.e. virtual work -F d(x_a - x_b), with the Coulomb level Fc, the
    static (break-away) level ``Fs`` >= Fc, the ``viscous`` coefficient b and the
    ``stribeck_velocity`` vs; without vs, Fs acts at v = 0 only, and without Fs it is
    plain Coulomb friction (exactly :func:`dynsim.friction` of v). At v = 0 the contact
    sticks: the force is whatever holds v = 0 while it stays in [-Fs, Fs] (Filippov).

    Outputs "<name>.force" (F), "<name>.stuck" (1 while v is held at 0, else 0) and
    "<name>.power" (F v >= 0, booked as dissipated). Node b may be a belt driven by
    ``ds.Velocity(v_b, "belt")``: v = v_a - v_b then holds the input v_b itself.
    References: Olsson et al., "Friction models and friction compensation" (1998);
    Modelica.Mechanics.Translational.Components.MassWithStopAndFriction.
    """

    names = ("Fc", "Fs")

    def __init__(self, Fc, a: str, b: str = GROUND, Fs=None, viscous=0,
                 stribeck_velocity=None, delta=2, name=None):
        super().__init__(Fc, a, b, name, what=f"Coulomb level {self.names[0]}")
        self.Fc, self.Fs, self.viscous, self.stribeck_velocity, self.delta = _parameters(
            self.name, Fc, Fs, viscous, stribeck_velocity, delta, self.names)

    def rate(self, a):
        """v_a - v_b, with the velocity of a node driven by a velocity source written as
        its input: the source makes them equal on every motion, and the friction law must
        see the slip in the states and inputs (its switching surface v = 0 lies there)."""
        held = {p.driven[0]: p.driven[1] for p in a.net.parts if p.driven is not None}

        def v(node):
            return held[node] if node in held else a.v(node)

        return v(self.ports["a"][0]) - v(self.ports["b"][0])

    def contribute(self, a):
        r = self.rate(a)
        force = _friction(f"{self.name} (relative velocity of {self.ports['a'][0]!r} and "
                          f"{self.ports['b'][0]!r})", r, self.Fc, self.Fs, self.viscous,
                          self.stribeck_velocity, self.delta, self.names)
        a.work(-force, self.stretch(a))
        a.output(self, "force", force)
        a.output(self, "stuck", _stuck(r))
        a.output(self, "power", force * r)
        a.dissipation(force * r)


class Force(Part):
    """A force F pushing node a (and, if b is given, pulling b back: action and reaction):
    virtual work F d(x_a - x_b), power F (v_a - v_b). Torques and voltage sources are the
    same effort in their domains."""

    domain = TRANSLATIONAL
    what = "force"

    def __init__(self, F, a: str, b: str = GROUND, name=None):
        super().__init__(name, F, {"a": (a, self.domain), "b": (b, self.domain)})
        self.F = _value(self.name, self.what, F, allow_input=True)

    def rate(self, a):
        return a.v(self.ports["a"][0]) - a.v(self.ports["b"][0])

    def contribute(self, a):
        d = a.x(self.ports["a"][0]) - a.x(self.ports["b"][0])
        a.work(self.F, d)
        a.output(self, "power", self.F * self.rate(a))
        a.supply(self.F * self.rate(a))


class Displacement(Part):
    """Prescribed motion: node position = input ``u`` and velocity = input ``velocity``
    (by default a new input named "<u>_dot"); the node is not a state."""

    domain = TRANSLATIONAL

    def __init__(self, u, node: str, velocity=None, name=None):
        super().__init__(name, u, {"node": (node, self.domain)})
        if not isinstance(u, sp.Symbol):
            raise ModelError(f"{self.name}: the prescribed motion must be an input symbol")
        self.u = u
        self.velocity = velocity if velocity is not None else Input(f"{u.name}_dot")

    def contribute(self, a):
        pass


class DrivenSource(Part):
    """A source that fixes the rate of its node to an input: the node's coordinate
    integrates it (q' = input), and the reaction the source exerts is whatever it takes."""

    what = "rate"

    def __init__(self, signal, node: str, name=None):
        super().__init__(name, signal, {"node": (node, self.domain)})
        if not isinstance(signal, sp.Symbol):
            raise ModelError(f"{self.name}: the prescribed {self.what} must be an input symbol")
        self.signal = signal

    @property
    def driven(self):
        return self.ports["node"][0], self.signal

    def contribute(self, a):
        pass


class Velocity(DrivenSource):
    """Prescribed velocity: node velocity = input v; its position integrates from x0."""

    domain = TRANSLATIONAL
    what = "velocity"


# -------------------------------------------------------------------- rotational ------
class Inertia(Mass):
    """A rotor of inertia J at a rotational node: T = J w^2/2."""

    domain = ROTATIONAL

    def __init__(self, J, node: str, name=None):
        super().__init__(J, node, gravity=None, name=name)


class TorsionalSpring(Spring):
    """tau = K (theta_a - theta_b), energy K dtheta^2/2."""

    domain = ROTATIONAL

    def contribute(self, a):
        super().contribute(a)
        a.rename(self, "force", "torque")


class RotationalDamper(Damper):
    """tau = B (w_a - w_b), dissipation B dw^2/2."""

    domain = ROTATIONAL

    def contribute(self, a):
        super().contribute(a)
        a.rename(self, "force", "torque")


class RotationalFriction(Friction):
    """Dry friction torque opposing the relative speed w = w_a - w_b of two rotational
    nodes: T = (Tc + (Ts - Tc) exp(-(|w|/ws)^delta)) sign(w) + b w, sticking at w = 0
    while |T| <= Ts (see :class:`Friction`). Outputs "<name>.torque" (also as
    "<name>.force"), "<name>.stuck" and "<name>.power"."""

    domain = ROTATIONAL
    names = ("Tc", "Ts")

    def __init__(self, Tc, a: str, b: str = GROUND, Ts=None, viscous=0,
                 stribeck_velocity=None, delta=2, name=None):
        super().__init__(Tc, a, b, Fs=Ts, viscous=viscous, stribeck_velocity=stribeck_velocity,
                         delta=delta, name=name)
        self.Tc, self.Ts = self.Fc, self.Fs

    def contribute(self, a):
        super().contribute(a)
        a.output(self, "torque", a.outputs[f"{self.name}.force"])


class Torque(Force):
    """A torque on node a (reacting on b)."""

    domain = ROTATIONAL
    what = "torque"


class Angle(Displacement):
    """Prescribed rotation: node angle = input u, speed = input "<u>_dot"."""

    domain = ROTATIONAL


class Speed(Velocity):
    """Prescribed angular speed: node speed = input w (the angle integrates)."""

    domain = ROTATIONAL


# -------------------------------------------------------------------- transformers ----
class Gear(Part):
    """An ideal gear pair: theta_a = N theta_b (N = teeth of b / teeth of a); torques scale
    by 1/N, so inertia, damping and stiffness reflect by N^2. ``Gear.from_teeth(na, nb, ...)``
    and ``Gear.from_radii(ra, rb, ...)`` give N from the wheels."""

    domain = ROTATIONAL

    def __init__(self, N, a: str, b: str, name=None, backlash=None, restitution=0,
                 stiffness=None):
        super().__init__(name, N, {"a": (a, self.domain), "b": (b, self.domain)})
        self.N = _value(self.name, "ratio", N, nonzero=True)
        if a == b:
            raise ModelError(f"{self.name}: a gear pair needs two different shafts, not {a!r}")
        # With backlash the teeth are free within the play |theta_a/N - theta_b| <= gap/2
        # and touch through stops (impacts with ``restitution``, or a contact spring of
        # ``stiffness`` beyond the play): both shafts keep their own coordinates.
        self.backlash = None if backlash is None else _value(self.name, "backlash", backlash)
        self.restitution = restitution
        self.stiffness = None if stiffness is None else _value(self.name, "stiffness",
                                                               stiffness)
        if self.backlash is None and stiffness is not None:
            raise ModelError(f"{self.name}: stiffness= is the teeth's contact stiffness "
                             "beyond a backlash; give backlash=... too")

    @classmethod
    def from_teeth(cls, teeth_a, teeth_b, a: str, b: str, name=None):
        return cls(sp.sympify(teeth_b) / sp.sympify(teeth_a), a, b, name=name or "gear")

    @classmethod
    def from_radii(cls, radius_a, radius_b, a: str, b: str, name=None):
        return cls(sp.sympify(radius_b) / sp.sympify(radius_a), a, b, name=name or "gear")

    def links(self):
        if self.backlash is not None:
            return []
        return [(self.ports["a"][0], self.ports["b"][0], self.N)]

    def contribute(self, a):
        if self.backlash is None:
            return
        # the play, measured at shaft b: delta = theta_a/N - theta_b in [-gap/2, gap/2]
        delta = a.x(self.ports["a"][0]) / self.N - a.x(self.ports["b"][0])
        half = self.backlash / 2
        a.output(self, "play", delta)
        if self.stiffness is not None:
            # a dead-zone spring: no torque within the play, stiffness beyond it
            torque = self.stiffness * sp.Piecewise((delta - half, delta > half),
                                                   (delta + half, delta < -half), (0, True))
            a.work(-torque, delta)
            a.output(self, "torque", torque)
            return
        e = restitution_value(self.name, self.restitution)
        lam_lo = add_contact(a, self, "lower", delta + half, e)
        lam_hi = add_contact(a, self, "upper", half - delta, e)
        a.output(self, "torque", lam_hi - lam_lo)


class RackPinion(Part):
    """A pinion of radius r on rotational node ``shaft`` driving translational node
    ``rack``: x = r theta (any rotational-translational transformer of ratio r)."""

    def __init__(self, r, shaft: str, rack: str, name=None):
        super().__init__(name, r, {"shaft": (shaft, ROTATIONAL), "rack": (rack, TRANSLATIONAL)})
        self.r = _value(self.name, "radius", r, nonzero=True)

    def links(self):
        return [(self.ports["rack"][0], self.ports["shaft"][0], self.r)]

    def contribute(self, a):
        pass


class Lever(Part):
    """An ideal massless lever pivoted on ground, node a at arm d1 and node b at arm d2:
    x_a = d1 theta, x_b = d2 theta for small angles, so x_b = (d2/d1) x_a and
    f_a d1 = f_b d2. With ``exact=True`` the lever angle is a coordinate
    ("<name>.angle") and x = d sin(theta)."""

    domain = TRANSLATIONAL

    def __init__(self, d1, d2, a: str, b: str, exact: bool = False, name=None):
        super().__init__(name, d1, {"a": (a, self.domain), "b": (b, self.domain)})
        self.d1 = _value(self.name, "arm d1", d1, nonzero=True)
        self.d2 = _value(self.name, "arm d2", d2, nonzero=True)
        self.exact = exact
        if a == b:
            raise ModelError(f"{self.name}: the two ends of a lever must be different nodes")

    def links(self):
        a, b = self.ports["a"][0], self.ports["b"][0]
        if not self.exact:
            return [(b, a, self.d2 / self.d1)]
        angle = f"{self.name}.angle"
        return [(a, angle, lambda th: self.d1 * sp.sin(th)),
                (b, angle, lambda th: self.d2 * sp.sin(th))]

    def contribute(self, a):
        if self.exact:
            a.output(self, "angle", a.x(f"{self.name}.angle"))


class Pulley(Part):
    """An ideal pulley fixed to ground with a massless inextensible cable.

    Taut (the default) the two cable ends move opposite, x_a = -x_b. With ``slack=True`` the
    cable pulls but never pushes: the ends keep their own coordinates and the contact
    x_a + x_b <= 0 holds them with a tension T >= 0 while taut (``restitution`` when it
    snaps taut; the tension is the output ``<name>.tension``)."""

    domain = TRANSLATIONAL

    def __init__(self, a: str, b: str, name=None, slack: bool = False, restitution=0):
        super().__init__(name or "pulley", None, {"a": (a, self.domain), "b": (b, self.domain)})
        # slack=True: the cable pulls but never pushes, x_a + x_b <= 0 (taut at 0, where
        # its tension T >= 0 holds x_a = -x_b); the ends then keep their own coordinates
        self.slack = bool(slack)
        self.restitution = restitution

    def links(self):
        if self.slack:
            return []
        return [(self.ports["a"][0], self.ports["b"][0], sp.Integer(-1))]

    def contribute(self, a):
        if not self.slack:
            return
        gap = -(a.x(self.ports["a"][0]) + a.x(self.ports["b"][0]))
        tension = add_contact(a, self, "taut", gap,
                              restitution_value(self.name, self.restitution))
        a.output(self, "tension", tension)
