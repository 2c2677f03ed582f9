"""Unilateral contacts: end stops, cables (tension only) and gear backlash.

A contact keeps a gap g(q) >= 0. While the gap is open its force is 0 (free flight, a
slack cable, the teeth apart); when it closes with rate g' < 0 the velocities jump by
Newton's restitution law, g'+ = -e g'- (0 <= e <= 1), with the impulse along the contact's
own force direction (the reduced mass follows from the mass matrix); when the bounces of
an e < 1 contact accumulate (a Zeno sequence: a ball dropped on the floor bounces ever
lower, at times converging to t1 (1 + e)/(1 - e)) it comes to rest, and resting on it the
force lambda is whatever holds g = 0 (like a constraint multiplier) while lambda >= 0; it
lifts off when lambda would pull. The force enters the equations as virtual work
lambda dg, through a symbol the simulator holds (:class:`dynsim.core.symbols.Held`), which
analysis treats like a parameter (an equilibrium found with it is conditional on it).
References: Brogliato, Nonsmooth Mechanics (2016), ch. 4; Modelica's
Translational.Components.MassWithStopAndFriction; Simulink's Hard Stop.
"""

from __future__ import annotations

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import require
from .parts import GROUND, ROTATIONAL, TRANSLATIONAL, Part, _value
from .unilateral import add_contact, restitution_value

__all__ = ["Stop", "Cable"]


class Stop(Part):
    """End stops on a node: lower <= x <= upper (either may be omitted), with Newton's
    restitution ``restitution`` (0 plastic ... 1 elastic) at an impact and resting contact
    afterwards (see the module). Works on translational and rotational nodes alike.

    Outputs "<name>.force": the force the stops exert on the node (+ from the lower
    stop, - from the upper one; 0 while free and at impacts, which are impulsive), and
    "<name>.gap_lower", "<name>.gap_upper".
    """

    def __init__(self, node: str, lower=None, upper=None, restitution=0, domain=None,
                 name=None):
        domain = domain or TRANSLATIONAL
        if domain not in (TRANSLATIONAL, ROTATIONAL):
            raise ModelError(f"Stop: domain = {domain!r} must be 'translational' or "
                             "'rotational'")
        self.domain = domain
        super().__init__(name or "stop", 0, {"node": (node, domain)})
        if node == GROUND:
            raise ModelError(f"{self.name}: a stop on 'ground' stops nothing; give the "
                             "node that hits it")
        if lower is None and upper is None:
            raise ModelError(f"{self.name}: give lower=..., upper=... or both")
        self.lower = None if lower is None else _value(self.name, "lower", lower, signed=True)
        self.upper = None if upper is None else _value(self.name, "upper", upper, signed=True)
        if self.lower is not None and self.upper is not None \
                and sp.simplify(self.upper - self.lower).is_negative:
            raise ModelError(f"{self.name}: lower = {self.lower} exceeds upper = "
                             f"{self.upper}; give lower <= upper")
        if self.lower is not None and self.upper is not None:
            require(self.upper - self.lower, f"{self.name}: lower = {self.lower} exceeds "
                    f"upper = {self.upper}; give lower <= upper")
        self.restitution = restitution_value(self.name, restitution)

    def contribute(self, a):
        x = a.x(self.ports["node"][0])
        force = sp.S.Zero
        if self.lower is not None:
            gap = x - self.lower
            force += add_contact(a, self, "lower", gap, self.restitution)
            a.output(self, "gap_lower", gap)
        if self.upper is not None:
            gap = self.upper - x
            force -= add_contact(a, self, "upper", gap, self.restitution)
            a.output(self, "gap_upper", gap)
        a.output(self, "force", force)


class Cable(Part):
    """A cable (rope) of length L between nodes a and b that pulls but never pushes: the
    stretch x_a - x_b (as for a spring) may not exceed L. Slack (x_a - x_b < L) it exerts
    no force; taut it is a constraint whose tension T >= 0 holds x_a - x_b = L, until T
    would have to push. Becoming taut is an impact of restitution ``restitution`` (0: an
    inextensible rope that jerks tight and stays so).

    Outputs "<name>.tension" (T) and "<name>.slack" (L - (x_a - x_b), >= 0).
    """

    domain = TRANSLATIONAL

    def __init__(self, length, a: str, b: str = GROUND, restitution=0, name=None):
        super().__init__(name, length, {"a": (a, self.domain), "b": (b, self.domain)})
        if a == b:
            raise ModelError(f"{self.name}: both ends are node {a!r}; a cable joins two "
                             "different nodes (use 'ground' for the fixed end)")
        self.length = _value(self.name, "length", length)
        self.restitution = restitution_value(self.name, restitution)

    def contribute(self, a):
        stretch = a.x(self.ports["a"][0]) - a.x(self.ports["b"][0])
        slack = self.length - stretch
        tension = add_contact(a, self, "taut", slack, self.restitution)
        a.output(self, "tension", tension)
        a.output(self, "slack", slack)
