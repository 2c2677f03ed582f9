"""Circuits as junction netlists: node fluxes written on a normal tree.

A node's flux linkage lambda_n is the time integral of its potential against ground, the
electrical analogue of a position. In node fluxes a circuit is a Lagrangian system
(Cherry, "Some general theorems for non-linear systems possessing reactance", 1951;
Devoret, "Quantum fluctuations in electrical circuits", 1997, section 3):

    T = sum_C C (lambda_a' - lambda_b')^2 / 2        (electric co-energy),
    V = sum_L (lambda_a - lambda_b)^2 / (2 L)        (magnetic energy, in fluxes),
    D = sum_R (lambda_a' - lambda_b')^2 / (2 R),     Q: work -i d(lambda_a - lambda_b)
                                                     of a current source i (a -> b),

and Lagrange's equation of lambda_n is Kirchhoff's current law at node n: the currents
leaving n through capacitors, inductors and resistors equal those the sources inject.

The coordinates are not the node fluxes themselves but the fluxes phi_B = lambda_a -
lambda_b of the branches of a *normal tree* (voltage sources and tied transformer windings
first, then capacitors, resistors, the transformers' other windings, inductors; current
sources last), every node flux being the signed sum of the tree branches on its path to ground.
This is a unimodular change of coordinates, so the equations are the node equations
recombined over the tree's cut-sets (each branch's equation is KCL for the cut-set it
defines), with two gains: a voltage source is a branch whose flux integrates the input
(phi' = u), so no equation ever holds the derivative of a source, and the tree finds the
topological defects by name (Chua and Lin, Computer-Aided Analysis of Electronic
Circuits, 1975, ch. 8; Bryant's normal tree):

* a voltage source outside the tree closes a loop of voltage sources;
* a capacitor outside the tree whose loop holds a source: a loop of capacitors and
  voltage sources, which would fix a capacitor voltage to the source and need its
  derivative for the current;
* a current source inside the tree: a cut-set of current sources; an inductor inside the
  tree whose cut-set holds a current source: a cut-set of inductors and current sources.

Loops of capacitors alone and cut-sets of inductors alone are physics, not errors: the
capacitor (inductor) outside the tree (inside it) is then not an independent state.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import sympy as sp

from ...core.errors import ModelError
from ...core.symbols import t
from .parts import GROUND

# the order in which branches enter the normal tree (lower first)
TREE_ORDER = {"source": 0, "tied": 0, "capacitor": 1, "resistor": 2, "winding": 2,
              "inductor": 3, "current": 4}


@dataclass(frozen=True)
class Branch:
    """One two-terminal branch of a part: its flux is lambda_a - lambda_b."""

    part: object
    key: str  # "" for one-branch parts, else the branch's role ("primary", "winding", ...)
    a: str
    b: str
    kind: str

    @property
    def label(self) -> str:
        return self.part.name + (f" ({self.key})" if self.key else "")


class Circuit:
    """The normal tree of a circuit, its branch-flux coordinates and the node fluxes.

    ``coordinate[branch]`` is the generalized coordinate of a tree branch (a voltage
    source's coordinate integrates its input); ``flux(node)`` is the node's flux linkage
    in those coordinates, ``branch_flux(branch)`` lambda_a - lambda_b of any branch.
    """

    def __init__(self, branches: list[Branch], nodes: list[str], ident,
                 open_ends: frozenset = frozenset()):
        self.branches = list(branches)
        self.nodes = list(dict.fromkeys(nodes))
        self.open_ends = open_ends  # nodes an open ideal switch leaves on one part
        self._check_connected()
        self.tree, self.cotree = self._normal_tree()
        # a transformer ties one winding's flux to the other's (the primary's, unless that
        # closes a loop of voltage sources, as a source across the primary does: then the
        # secondary is the tied one, v2 = v1 / n)
        swap = {b.part for b in self.cotree if b.kind == "tied"}
        if swap:
            flip = {"tied": "winding", "winding": "tied"}
            self.branches = [Branch(b.part, b.key, b.a, b.b, flip[b.kind])
                             if b.part in swap else b for b in self.branches]
            self.tree, self.cotree = self._normal_tree()
        self.tie: dict[Branch, tuple[Branch, sp.Expr]] = {}
        for b in self.branches:
            if b.kind == "tied":
                free = next(o for o in self.branches if o.part is b.part and o.kind == "winding")
                n = b.part.ratio
                self.tie[b] = (free, n if b.key == "primary" else 1 / n)
        self._root()
        self._check_topology()
        self.coordinate: dict[Branch, sp.Expr] = {}
        self.virtual: dict[Branch, sp.Expr] = {}
        for br in self.tree:
            if br.kind == "tied":  # a multiple of the other winding's, plus a virtual flux
                self.virtual[br] = sp.Function(f"epsilon_{ident(br.part.name)}")(t)
            else:
                suffix = f"_{br.key}" if br.key else ""
                self.coordinate[br] = sp.Function(f"phi_{ident(br.part.name)}{suffix}",
                                                  real=True)(t)
        self._flux: dict[str, sp.Expr] = {GROUND: sp.S.Zero}
        self._busy: set = set()

    # -- the tree -------------------------------------------------------------------------
    def _check_connected(self) -> None:
        """Every node reaches ground, and no node hangs on a single part."""
        adj: dict[str, set] = {n: set() for n in [*self.nodes, GROUND]}
        parts_at: dict[str, set] = {n: set() for n in self.nodes}
        for br in self.branches:
            adj[br.a].add(br.b)
            adj[br.b].add(br.a)
            for n in (br.a, br.b):
                if n != GROUND:
                    parts_at[n].add(br.part.name)
        for n, names in parts_at.items():
            internal = all(n not in p.nodes() for p in (b.part for b in self.branches
                                                         if n in (b.a, b.b)))
            if len(names) == 1 and not internal and n not in self.open_ends:
                raise ModelError(
                    f"node {n!r} is connected to one part only ({next(iter(names))}): no "
                    "current can flow through a dangling end; connect it to another part "
                    "or to 'ground', or remove it"
                )
        seen, queue = {GROUND}, deque([GROUND])
        while queue:
            for m in adj[queue.popleft()]:
                if m not in seen:
                    seen.add(m)
                    queue.append(m)
        floating = [n for n in self.nodes if n not in seen]
        if floating:
            exc = ModelError(
                f"nodes {', '.join(map(repr, floating))} are connected to 'ground' by no "
                "part, so their potentials are undetermined (SPICE refuses the same); "
                "connect one of them to 'ground' (through a resistor, if it must float)"
            )
            exc.floating = tuple(floating)  # (for a switched circuit's blocking diodes)
            raise exc

    def _normal_tree(self):
        parent = {n: n for n in [*self.nodes, GROUND]}

        def find(n):
            while parent[n] != n:
                parent[n] = parent[parent[n]]
                n = parent[n]
            return n

        tree, cotree = [], []
        for br in sorted(self.branches, key=lambda b: TREE_ORDER[b.kind]):
            ra, rb = find(br.a), find(br.b)
            if ra == rb:
                cotree.append(br)
            else:
                parent[ra] = rb
                tree.append(br)
        return tree, cotree

    def _root(self) -> None:
        """Parent branch and depth of every node, the tree hanging from ground."""
        adj: dict[str, list] = {n: [] for n in [*self.nodes, GROUND]}
        for br in self.tree:
            adj[br.a].append((br.b, br))
            adj[br.b].append((br.a, br))
        self.up: dict[str, tuple] = {GROUND: (None, None)}
        self.depth = {GROUND: 0}
        queue = deque([GROUND])
        while queue:
            n = queue.popleft()
            for m, br in adj[n]:
                if m not in self.up:
                    self.up[m] = (n, br)
                    self.depth[m] = self.depth[n] + 1
                    queue.append(m)

    def loop(self, br: Branch) -> list[Branch]:
        """The fundamental loop of a cotree branch: itself and the tree path between its
        ends."""
        a, b, path = br.a, br.b, []
        while a != b:
            if self.depth[a] >= self.depth[b]:
                a, step = self.up[a]
            else:
                b, step = self.up[b]
            path.append(step)
        return [br, *path]

    def cutset(self, br: Branch) -> list[Branch]:
        """The fundamental cut-set of a tree branch: itself and the cotree branches whose
        loops pass through it."""
        return [br, *[c for c in self.cotree if br in self.loop(c)[1:]]]

    def _check_topology(self) -> None:
        rank = {b: k for k, b in enumerate(self.branches)}

        def listed(branches):
            return ", ".join(b.label for b in sorted(branches, key=rank.get))

        for br in self.cotree:
            names = listed(self.loop(br))
            if br.kind in ("source", "tied"):
                raise ModelError(
                    f"{names} form a loop of voltage sources: their voltages fix each other "
                    "(Kirchhoff's voltage law), so they cannot all be given; remove one, or "
                    "put a resistor in the loop"
                )
            # (a closed ideal switch, 0 V, joins capacitors like a wire: the loop is one
            # of capacitors alone)
            sources = {b for b in self.loop(br)
                       if b.kind == "source" and not b.part.joins}
            if br.kind == "capacitor" and sources:
                exc = ModelError(
                    f"{names} form a loop of capacitors and voltage sources: the capacitor "
                    "voltages are then fixed by the sources and their currents need the "
                    "sources' derivatives; put a resistor in the loop (a source's internal "
                    "resistance), or remove a capacitor"
                )
                # the parts of the loop, for a switched circuit to say which mode needs it
                exc.loop = tuple(b.part for b in sorted(self.loop(br), key=rank.get))
                raise exc
        for br in self.tree:
            kinds = {b.kind for b in self.cutset(br)}
            names = listed(self.cutset(br))
            if br.kind == "current":
                raise ModelError(
                    f"{names} form a cut-set of current sources: Kirchhoff's current law "
                    "fixes their sum, so they cannot all be given; connect a resistor "
                    "across one of them"
                )
            if br.kind == "inductor" and "current" in kinds:
                raise ModelError(
                    f"{names} form a cut-set of inductors and current sources: the inductor "
                    "currents are then fixed by the sources and their voltages need the "
                    "sources' derivatives; put a resistor across a current source, or "
                    "remove an inductor"
                )

    # -- fluxes ---------------------------------------------------------------------------
    def flux(self, node: str) -> sp.Expr:
        """The node's flux linkage: the signed tree-branch fluxes on its path to ground."""
        if node in self._flux:
            return self._flux[node]
        if node in self._busy:
            raise ModelError(
                f"the flux of node {node!r} depends on itself through an ideal transformer "
                "(a winding's ends are tied to the other winding); connect the windings "
                "through other parts"
            )
        self._busy.add(node)
        above, br = self.up[node]
        phi = self._tree_flux(br)
        self._flux[node] = self.flux(above) + (phi if br.a == node else -phi)
        self._busy.discard(node)
        return self._flux[node]

    def _tree_flux(self, br: Branch) -> sp.Expr:
        if br.kind == "tied":
            free, factor = self.tie[br]
            return factor * self.branch_flux(free) + self.virtual[br]
        return self.coordinate[br]

    def branch_flux(self, br: Branch) -> sp.Expr:
        if br.kind == "tied" and br in self.tree:
            return self._tree_flux(br)
        return self.flux(br.a) - self.flux(br.b)
