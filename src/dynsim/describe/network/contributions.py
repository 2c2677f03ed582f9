"""What a part sees while it contributes to a network: its nodes' motion in the
coordinates, and sinks for T, V, D, virtual work, outputs and power. Finishing forms the
magnetic energy of the (coupled) inductors, phi^T L^-1 phi / 2 with the currents L^-1 phi
of their fluxes, and the currents of sources and tied windings as the reactions of their
fluxes' Lagrange equations.
"""

from __future__ import annotations

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import t
from .parts import GROUND, Part, exact


class _Assembler:
    """What a part sees while contributing: node motion in coordinates, and sinks."""

    def __init__(self, net, pos: dict, vel: dict, coords: list):
        """``net``: the Network being assembled; ``pos``, ``vel``: each node's position
        and velocity in the ``coords``."""
        self.net, self._pos, self._vel, self.coords = net, pos, vel, coords
        # energies as lists of terms, summed once when read: += on a SymPy sum re-sorts
        # every term, quadratic in the number of parts
        self._terms = {"T": [], "V": [], "D": [], "supplied": [], "dissipated": []}
        self._sums: dict[str, sp.Expr] = {}
        self.Q = {q: sp.S.Zero for q in coords}
        self.outputs: dict[str, sp.Expr] = {}
        self.laws: list[tuple[Part, sp.Expr, sp.Symbol, sp.Expr]] = []
        self.kinematic: dict[str, tuple] = {}  # node -> (source, input, force on it)
        self.circuit = None
        self.inductors: list = []
        self.couplings: list = []
        self.candidates: list[str] = []
        self.sources: list = []
        self.currents: list = []
        self.switches: list = []

    def x(self, node: str) -> sp.Expr:
        return sp.S.Zero if node == GROUND else self._pos[node]

    def v(self, node: str) -> sp.Expr:
        return sp.S.Zero if node == GROUND else self._vel[node]

    def _sum(self, key: str) -> sp.Expr:
        if key not in self._sums:
            self._sums[key] = sp.Add(*self._terms[key])
        return self._sums[key]

    def _set(self, key: str, value) -> None:
        self._terms[key] = [sp.sympify(value)]
        self._sums.pop(key, None)

    def _add(self, key: str, e) -> None:
        self._terms[key].append(sp.sympify(e))
        self._sums.pop(key, None)

    T_ = property(lambda self: self._sum("T"), lambda self, v: self._set("T", v))
    V_ = property(lambda self: self._sum("V"), lambda self, v: self._set("V", v))
    D_ = property(lambda self: self._sum("D"), lambda self, v: self._set("D", v))
    supplied = property(lambda self: self._sum("supplied"),
                        lambda self, v: self._set("supplied", v))
    dissipated = property(lambda self: self._sum("dissipated"),
                          lambda self, v: self._set("dissipated", v))

    def T(self, e):
        self._add("T", e)

    def V(self, e):
        self._add("V", e)

    def D(self, e):
        self._add("D", e)

    def work(self, force, displacement):
        """Virtual work force * d(displacement): Q_j += force d(displacement)/dq_j (also
        on the virtual coordinates of tied windings, whose reactions are currents)."""
        virtual = list(self.circuit.virtual.values()) if self.circuit is not None else []
        for q in [*self.coords, *virtual]:
            self.Q[q] = self.Q.get(q, sp.S.Zero) + force * sp.diff(displacement, q)

    def output(self, part: Part, variable: str, expr):
        self.outputs[f"{part.name}.{variable}"] = sp.sympify(expr)

    def rename(self, part: Part, old: str, new: str):
        self.outputs[f"{part.name}.{new}"] = self.outputs.pop(f"{part.name}.{old}")

    def nonlinear_spring(self, part: Part, force, s, deflection):
        """A spring whose force law F(s) enters as virtual work; its stored energy
        int_0^d F(s) ds is formed only when asked for (see Network.energy)."""
        self.laws.append((part, force, s, deflection))

    def supply(self, power):
        self._add("supplied", power)

    def dissipation(self, power):
        self._add("dissipated", power)

    # -- circuits (circuit.py, electrical.py) ---------------------------------------------
    def inductor(self, part: Part, flux) -> None:
        """An inductor's flux; its energy and current are formed in finish(), with its
        couplings."""
        self.inductors.append((part, flux))

    def coupling(self, part: Part, l1: Part, l2: Part, L12) -> None:
        self.couplings.append((part, l1, l2, sp.sympify(L12)))

    def state_candidate(self, part: Part, variable: str) -> None:
        """A physical state of the circuit (a capacitor voltage, an inductor current)."""
        self.candidates.append(f"{part.name}.{variable}")

    def switching(self, part: Part) -> None:
        """A switch or diode: its mode symbol is resolved in the state space."""
        self.switches.append(part)

    def drive(self, part: Part, u) -> None:
        """A voltage source: the flux of its tree branch integrates u."""
        self.sources.append((part, self.circuit.coordinate[part.branches()[0]], u))

    def branch_current(self, part: Part, variable: str, branch, factor=1) -> None:
        """The current through a branch whose flux is tied (a transformer primary): the
        reaction of its virtual coordinate, formed in finish()."""
        self.currents.append((part, variable, branch, factor))

    def _reaction(self, q) -> sp.Expr:
        """-E_q = -(d/dt dT/dq' - dL/dq + dD/dq' - Q_q): the current a branch whose flux
        is q carries from its first node to its second (circuit.py)."""
        qd = q.diff(t)
        L = self.T_ - self.V_
        E = sp.diff(sp.diff(self.T_, qd), t) - sp.diff(L, q) + sp.diff(self.D_, qd)
        return -(E - self.Q.get(q, sp.S.Zero))

    def finish(self) -> None:
        """Energies of the (coupled) inductors, currents of sources and tied windings."""
        mutual = {frozenset((l1.name, l2.name)): (m, L12) for m, l1, l2, L12 in self.couplings}
        for ks in self._coupled_groups():
            self._magnetic_energy([self.inductors[k] for k in ks], mutual)
        self._source_currents()
        self._tied_currents()

    def _coupled_groups(self) -> list[list[int]]:
        """The inductors (by index) in groups joined by mutual inductances."""
        index = {p.name: k for k, (p, _) in enumerate(self.inductors)}
        group = list(range(len(self.inductors)))

        def find(k):
            while group[k] != k:
                k = group[k]
            return k

        for _, l1, l2, _ in self.couplings:
            group[find(index[l1.name])] = find(index[l2.name])
        members: dict[int, list[int]] = {}
        for k in range(len(self.inductors)):
            members.setdefault(find(k), []).append(k)
        return list(members.values())

    def _magnetic_energy(self, inductors: list, mutual: dict) -> None:
        """A group of coupled inductors: energy phi^T L^-1 phi / 2 and currents L^-1 phi,
        with L their inductance matrix (self-inductances and mutual ones)."""
        parts = [p for p, _ in inductors]
        phi = sp.Matrix([flux for _, flux in inductors])
        n = len(parts)
        Lm = sp.zeros(n, n)
        for r in range(n):
            Lm[r, r] = parts[r].value
            for c in range(n):
                if r != c and frozenset((parts[r].name, parts[c].name)) in mutual:
                    Lm[r, c] = mutual[frozenset((parts[r].name, parts[c].name))][1]
        det = sp.factor(Lm.det()) if n > 1 else Lm[0, 0]
        if n > 1 and det.is_zero:
            names = ", ".join(p.name for p in parts)
            raise ModelError(
                f"the inductances of {names} are perfectly coupled (their inductance "
                "matrix is singular, k = 1): the currents are then not determined by the "
                "fluxes; use ds.Transformer for an ideal transformer, or k < 1"
            )
        Gam = Lm.adjugate() / det if n > 1 else sp.Matrix([[1 / det]])
        cur = Gam * phi
        energy = (phi.T * Gam * phi)[0, 0] / 2
        self.V(energy)
        for r, p in enumerate(parts):
            self.output(p, "i", cur[r])
        if n == 1:
            self.output(parts[0], "energy", energy)
        else:
            for m, l1, _, _ in self.couplings:
                if l1 in parts:
                    self.output(m, "energy", energy)

    def _source_currents(self) -> None:
        """Each voltage source's current, the reaction of its flux, and its power."""
        for part, q, u in self.sources:
            i = self._reaction(q).subs(q.diff(t), u)
            self.output(part, "i", i)
            if part.dissipative:  # an ideal diode's forward drop
                self.output(part, "power", u * i)
                self.dissipation(u * i)
            else:
                self.output(part, "power", -u * i)
                self.supply(-u * i)

    def _tied_currents(self) -> None:
        """The currents of tied windings, the reactions of their virtual fluxes, which
        then leave the energies, forces and outputs (each virtual flux is 0)."""
        virtual = self.circuit.virtual if self.circuit is not None else {}
        for part, variable, branch, factor in self.currents:
            self.output(part, variable, factor * self._reaction(virtual[branch]))
        if virtual:
            zero = {e: 0 for e in virtual.values()}
            for e in virtual.values():
                self.Q.pop(e, None)
            self.T_, self.V_, self.D_ = (sp.sympify(x).subs(zero).doit()
                                         for x in (self.T_, self.V_, self.D_))
            self.Q = {q: f.subs(zero).doit() for q, f in self.Q.items()}
            self.outputs = {k: e.subs(zero).doit() for k, e in self.outputs.items()}
            self.supplied = self.supplied.subs(zero).doit()
            self.dissipated = self.dissipated.subs(zero).doit()

    def part(self, name: str, cls: type, by: str) -> Part:
        for p in self.net.parts:
            if p.name == name:
                if not isinstance(p, cls):
                    raise ModelError(f"{by}: part {name!r} is a {type(p).__name__}, not a "
                                     f"{cls.__name__}")
                return p
        raise ModelError(f"{by}: there is no part named {name!r} in the network")


def _exact_numbers(a: _Assembler) -> None:
    """Every number in the assembled circuit exact (see :func:`exact`)."""
    for key, terms in a._terms.items():
        a._terms[key] = [exact(e) for e in terms]
    a._sums.clear()
    a.Q = {q: exact(f) for q, f in a.Q.items()}
    a.outputs = {k: exact(e) for k, e in a.outputs.items()}
    a.sources = [(p, q, exact(u)) for p, q, u in a.sources]
    a.laws = [(p, exact(force), s, exact(d)) for p, force, s, d in a.laws]
