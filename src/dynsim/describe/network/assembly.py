"""Network: parts between named nodes, assembled into energies for Lagrange's equations.

Assembly, in order:
1. every node gets its domain (translational, rotational, electrical) from its parts;
2. ideal transformers (gears, levers, rack and pinion, pulleys) tie node positions
   together; each group of tied nodes is written in one independent coordinate (its first
   node, or ground, or a prescribed input), and a loop of ratios must close consistently;
3. the remaining free nodes are the generalized coordinates (a node measured relative to
   another adds that node's position); prescribed nodes are inputs, not states;
4. each part adds T, V, D and virtual work in those coordinates (contributions.py), and
   Lagrange's method (dynsim.describe.lagrangian) derives the equations: one derivation
   path for every description. Junctions without inertia become first-order or
   algebraic states there.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from functools import cached_property

import sympy as sp

from ...contract.model import state_name
from ...core.errors import ModelError
from ...core.printing import html_table
from ...core.sparse import SparseRows
from ...core.symbols import t
from ...form.equations import EquationsOfMotion
from ..lagrangian import Lagrangian
from . import modes
from .circuit import Circuit
from .contributions import _Assembler, _exact_numbers
from .electrical import Diode
from .joined import resolve_modes
from .outputs import output_pairs, resolved
from .parts import ELECTRICAL, GROUND, Displacement, Friction, Part, exact


class Parts(tuple):
    """The parts of a network: a tuple, whose list-like mutators say how to add a part."""

    def _refuse(self, *args, **kwargs):
        raise TypeError("a network's parts are fixed once added, so that its derived "
                        "equations cannot go stale: add parts with net.add(part, ...), or "
                        "build a new ds.Network")

    append = extend = insert = remove = pop = clear = _refuse


class Network:
    """A netlist of parts between named nodes; ``"ground"`` is every domain's reference."""

    def __init__(self, name: str = "network", *, open_ends: frozenset = frozenset()):
        """``open_ends``: nodes that may hang on one part (an open ideal switch's, in the
        netlist of one mode: Network.in_mode)."""
        self.name = name
        self._parts: tuple[Part, ...] = Parts()
        self._relative: dict[str, str] = {}
        self._open_ends = frozenset(open_ends)

    @property
    def parts(self) -> tuple[Part, ...]:
        """The parts, in the order added: a tuple, so that the description changes only
        through :meth:`add`, which forgets the equations derived from the old one."""
        return self._parts

    @parts.setter
    def parts(self, value) -> None:
        raise AttributeError(
            f"{self.name}: Network.parts cannot be assigned; add parts with net.add(...) "
            "(which re-derives the equations), or build a new ds.Network()"
        )

    # -- description ----------------------------------------------------------------------
    def add(self, *parts: Part) -> Network:
        """Add parts (returns the network, so calls chain)."""
        new = list(self._parts)
        names = {q.name for q in new}  # (a set: a chain added part by part is O(N), not N^2)
        for p in parts:
            if not isinstance(p, Part):
                raise ModelError(f"{self.name}: {p!r} is not a part (ds.Mass, ds.Spring, ...)")
            if p.name in names:
                raise ModelError(
                    f"{self.name}: two parts are named {p.name!r}; give one a name= of its own"
                )
            new.append(p)
            names.add(p.name)
        self._parts = Parts(new)
        self._forget()
        return self

    def measure(self, node: str, relative_to: str) -> Network:
        """Measure ``node``'s coordinate relative to node ``relative_to`` (a non-inertial
        coordinate: its absolute position is the sum of the two)."""
        self._relative[node] = relative_to
        self._forget()
        return self

    @property
    def measured(self) -> dict[str, str]:
        """The nodes measured relative to another (node -> reference), see :meth:`measure`."""
        return dict(self._relative)

    def _forget(self) -> None:
        """Drop what was assembled, after the description changed."""
        for cached in ("_assembled", "_lagrangian", "_reactions", "_equations", "_stored"):
            self.__dict__.pop(cached, None)

    # -- assembly -------------------------------------------------------------------------
    def _domains(self) -> dict[str, str]:
        domain, seen_by = {}, {}
        for p in self.parts:
            for node, dom in p.ports.values():
                if node == GROUND:
                    continue
                if node in domain and domain[node] != dom:
                    raise ModelError(
                        f"node {node!r} is {domain[node]} for {seen_by[node]} but {dom} for "
                        f"{p.name}: a node belongs to one domain; join domains with a "
                        "transformer (ds.RackPinion, ds.DCMachine, ...)"
                    )
                domain.setdefault(node, dom)
                seen_by.setdefault(node, p.name)
            for dep, indep, _ in p.links():
                for n in (dep, indep):
                    if n != GROUND and n not in domain:
                        domain[n] = "rotational" if n.endswith(".angle") else "translational"
                        seen_by[n] = p.name
        for node, ref in self._relative.items():
            for n in (node, ref):
                if domain.get(n) == ELECTRICAL:
                    raise ModelError(
                        f"measure({node!r}, relative_to={ref!r}): node {n!r} is electrical; "
                        "node potentials are always against ground, and a voltage between "
                        f"two nodes is the output '{node}.v' minus '{ref}.v'")
                if n != GROUND and n not in domain:
                    raise ModelError(
                        f"measure({node!r}, relative_to={ref!r}): node {n!r} is connected to "
                        "nothing in the network"
                    )
        self._check_names(domain, seen_by)
        return domain

    def _check_names(self, domain: dict, seen_by: dict) -> None:
        """Names that would make two variables one: a part named like a node ("<name>.v"
        is then both the node's velocity and the part's voltage), and node names that map
        to the same coordinate identifier ('x-1' and 'x_1' are both x_1(t))."""
        for p in self._parts:
            if p.name in domain or p.name == GROUND:
                raise ModelError(
                    f"{self.name}: part {p.name!r} has the name of a node, so "
                    f"'{p.name}.v' and the other variables would mean both; give the part "
                    "another name=, or rename the node"
                )
        ident: dict[str, str] = {}
        for n in domain:
            key = _identifier(n)
            if key in ident:
                raise ModelError(
                    f"{self.name}: node names {ident[key]!r} (used by {seen_by[ident[key]]}) "
                    f"and {n!r} (used by {seen_by[n]}) both become the coordinate {key}; "
                    "rename one of them"
                )
            ident[key] = n

    @cached_property
    def _assembled(self):
        if not self.parts:
            raise ModelError(f"{self.name}: the network has no parts")
        self._refuse_ideal_elements()
        domain = self._domains()
        order = list(domain)
        mechanical = [n for n in order if domain[n] != ELECTRICAL]
        prescribed = {p.ports["node"][0]: p for p in self.parts if isinstance(p, Displacement)}
        placeholder = sp.Dummy("r")
        base = self._tie_groups(mechanical, prescribed, placeholder)
        coords, coord_of = _free_coordinates(mechanical, base, prescribed)
        circuit = self._circuit([n for n in order if domain[n] == ELECTRICAL])
        if circuit is not None:
            coords += list(circuit.coordinate.values())
        if not coords:
            raise ModelError(
                f"{self.name}: the network has no states: every node is ground, prescribed or "
                "tied to one of those"
            )
        pos, vel = self._motion(mechanical, base, coord_of, prescribed, placeholder)
        if circuit is not None:
            for n in circuit.nodes:  # junctions: the flux linkage is the "position"
                pos[n] = circuit.flux(n)
                vel[n] = pos[n].diff(t)
        a = self._contributed(pos, vel, coords, circuit, order)
        coords = self._kinematic(a, coords, coord_of)
        coords = self._idle_sources(a, coords)
        stored = a.T_ + a.V_ + a.D_
        present = stored.atoms(sp.core.function.AppliedUndef)
        self._refuse_unattached(coords, mechanical, coord_of, present)
        self._refuse_friction_without_mass(a, vel, coord_of)
        self._refuse_capacitor_source_loops(a)
        self._refuse_open_branches(a, coords, present)
        return coords, coord_of, a

    def _refuse_ideal_elements(self) -> None:
        """Ideal switches and diodes make one netlist per mode (modes.py), not one."""
        ideal = modes.ideal_elements(self)
        if ideal:
            names = ", ".join(p.name for p in ideal)
            what = ("is an ideal switching element" if len(ideal) == 1
                    else "are ideal switching elements")
            raise ModelError(
                f"{self.name}: {names} {what} (Ron = 0 or Roff = inf), so the circuit's "
                "equations differ per mode: "
                "net.state_space() gives the switched model, net.in_mode(...) the netlist "
                f"of one mode (e.g. net.in_mode({modes.example_assignment(ideal)}))")

    def _contributed(self, pos: dict, vel: dict, coords: list, circuit, order: list):
        """Every part's contribution, with each node's position and velocity as outputs."""
        a = _Assembler(self, pos, vel, coords)
        a.circuit = circuit
        for p in self.parts:
            p.contribute(a)
        for n in order:  # before finish(), which removes the tied windings' virtual fluxes
            a.outputs.setdefault(n, pos[n])
            a.outputs.setdefault(f"{n}.v", vel[n])
        a.finish()
        if circuit is not None:
            _exact_numbers(a)
        return a

    def _refuse_unattached(self, coords: list, mechanical: list, coord_of: dict,
                           present: set) -> None:
        """A node's coordinate must appear in some energy or dissipation."""
        for q, n in zip(coords, [n for n in mechanical if n in coord_of], strict=False):
            if q not in present:
                attached = [p.name for p in self.parts if n in p.nodes()]
                raise ModelError(
                    f"node {n!r} is connected to nothing that gives it inertia, stiffness or "
                    f"damping (attached: {', '.join(attached) or 'no part'}); add a mass, "
                    "spring or damper there, or tie it to ground"
                )

    def _refuse_capacitor_source_loops(self, a: _Assembler) -> None:
        """A voltage source whose flux rate enters the kinetic (electric) energy: a loop of
        capacitors and sources closed through a transformer."""
        for src, q, _ in a.sources:
            # (a closed switch's 0 V has no rate: the capacitors it joins are one)
            if a.T_.has(q.diff(t)) and not src.joins:  # through a
                # transformer, which the tree's loop check
                caps = [p.name for p in self.parts  # does not see
                        if f"{p.name}.q" in a.outputs and a.outputs[f"{p.name}.q"].has(q)]
                raise ModelError(
                    f"{', '.join(caps) or 'a capacitor'} and {src.name} form a loop of "
                    "capacitors and voltage sources through a transformer: the capacitor "
                    "voltage is fixed by the source and its current needs the source's "
                    "derivative; put a resistor in the loop")

    def _refuse_open_branches(self, a: _Assembler, coords: list, present: set) -> None:
        """A tree branch whose flux appears nowhere carries no current: the circuit is
        open around it."""
        circuit = a.circuit
        driven = {q for _, q, _ in a.sources}
        for br, q in (circuit.coordinate.items() if circuit is not None else ()):
            if q not in driven and q in coords and q not in present:
                raise ModelError(
                    f"{br.label}: no current can flow through it (the flux of its branch "
                    f"{br.a}-{br.b} appears in no energy or dissipation: the parts around it "
                    "leave it open); connect the circuit around it"
                )

    def _circuit(self, nodes: list[str]) -> Circuit | None:
        """The normal tree of the electrical parts (circuit.py), or None without any."""
        branches = [br for p in self.parts for br in p.branches()]
        if not branches:
            return None
        inner = [n for br in branches for n in (br.a, br.b) if n != GROUND]
        return Circuit(branches, [*nodes, *inner], _identifier, self._open_ends)

    def _refuse_friction_without_mass(self, a, vel, coord_of) -> None:
        """Dry friction on a node without inertia is refused by name: the node's force
        balance 0 = F - k x - Fc sign(x') does not determine its velocity (the friction
        force would have to be solved for the rate it switches on)."""
        for p in self.parts:
            if not isinstance(p, Friction) or p.Fc == 0:
                continue
            for n in p.nodes():
                if n not in coord_of or n not in vel:
                    continue  # ground, or a node the inputs prescribe
                rates = vel[n].atoms(sp.Derivative)
                if rates and not any(a.T_.has(r) for r in rates):
                    raise ModelError(
                        f"{p.name}: the friction acts on node {n!r}, which has no mass (no "
                        "inertia reaches it), so its velocity, on which the friction force "
                        f"switches, is not determined; add a ds.Mass at {n!r} (or move the "
                        "friction to a node with inertia)")

    def _kinematic(self, a: _Assembler, coords: list, coord_of: dict) -> list:
        """Drop the nodes that only follow a velocity source (a belt under a friction
        contact): driven (q' = u) and holding no energy, nor appearing in any generalized
        force, so nothing in the dynamics needs their position. They are not states: their
        velocity is the input (the friction parts already write it so), their reaction is
        -Q_j, and coord_of forgets them. Returns the remaining coordinates."""
        stored = a.T_ + a.V_ + a.D_
        for p in self.parts:
            node, signal = p.driven or (None, None)
            q = coord_of.get(node)
            if q is None or stored.has(q) or any(Q.has(q) for Q in a.Q.values()):
                continue
            if not any(node in o.nodes() for o in self.parts if o is not p):
                continue  # a source driving nothing (a misspelt node?): refused below
            follow = {q.diff(t): signal}
            a.kinematic[node] = (p, signal, a.Q.pop(q).subs(follow))
            del coord_of[node]
            a.outputs.pop(node, None)
            a.outputs = {k: e.subs(follow) for k, e in a.outputs.items()}
        coords = [q for q in coords if q in a.Q]
        if not coords:
            raise ModelError(
                f"{self.name}: the network has no states: every node is ground, prescribed, "
                "driven by a source or tied to one of those"
            )
        return coords

    def _idle_sources(self, a: _Assembler, coords: list) -> list:
        """Drop the coordinates of voltage sources whose flux appears in no energy and no
        generalized force: nothing draws current from them (in one mode of a switched
        circuit, a source facing an open switch). Their current is 0 (already formed),
        their voltage is the input; outputs holding their flux itself (a node's flux
        linkage, the integral of the input) are left out."""
        stored = a.T_ + a.V_ + a.D_
        idle = [(p, q, u) for p, q, u in a.sources
                if not stored.has(q) and not any(Q.has(q) for Q in a.Q.values())]
        if not idle:
            return coords
        for p, q, u in idle:
            a.sources.remove((p, q, u))
            a.Q.pop(q, None)
            a.outputs = {k: e.subs(q.diff(t), u) for k, e in a.outputs.items()}
            a.outputs = {k: e for k, e in a.outputs.items() if not e.has(q)}
        gone = {q for _, q, _ in idle}
        return [q for q in coords if q not in gone]

    def _tie_groups(self, order, prescribed, placeholder) -> dict[str, tuple]:
        """node -> (root, position as a function of the root's, in ``placeholder``).

        Groups of nodes tied by ideal transformers are walked breadth-first from their root:
        ground first, then a prescribed node, then a lever angle, else the first node met.
        Reaching a node twice checks that the ratios around the loop agree.
        """
        adj: dict[str, list] = {n: [] for n in [*order, GROUND]}
        owner = {}
        for p in self.parts:
            for dep, indep, m in p.links():
                adj[indep].append((dep, m, True))
                if not callable(m):
                    adj[dep].append((indep, m, False))
                owner[(dep, indep)] = owner[(indep, dep)] = p.name
        base: dict[str, tuple] = {}
        for start in [GROUND, *prescribed, *[n for n in order if n.endswith(".angle")], *order]:
            if start in base:
                continue
            base[start] = (start, placeholder)
            queue = deque([start])
            while queue:
                n = queue.popleft()
                root, expr = base[n]
                for other, m, forward in adj[n]:
                    if callable(m):
                        new = sp.sympify(m(expr))
                    else:
                        new = m * expr if forward else expr / m
                    if other in base:
                        if base[other][0] != root or sp.simplify(base[other][1] - new) != 0:
                            was = base[other][1].subs(placeholder, sp.Symbol(base[other][0]))
                            raise ModelError(
                                f"a loop of ideal transformers with inconsistent ratios: node "
                                f"{other!r} is reached as {was}"
                                f" and as {new.subs(placeholder, sp.Symbol(root))} (through "
                                f"{owner.get((n, other), '?')}); the gear or lever ratios "
                                "around the loop must multiply to 1"
                            )
                        continue
                    if other in prescribed and root != other:
                        raise ModelError(
                            f"node {other!r} has prescribed motion ({prescribed[other].name}) "
                            f"but is also tied to {root!r} by ideal transformers; prescribe "
                            "one node of the group only"
                        )
                    base[other] = (root, new)
                    queue.append(other)
        return base

    def _motion(self, order, base, coord_of, prescribed, placeholder):
        """Absolute position and velocity of every node in the coordinates and inputs.

        x_n = h(x_root) with x_root a coordinate (plus the reference node's position when
        measured relative to one), an input, or 0; v_n = h'(x_root) v_root.
        """
        root_pos, root_vel = {GROUND: sp.S.Zero}, {GROUND: sp.S.Zero}
        for n, p in prescribed.items():
            root_pos[n], root_vel[n] = p.u, p.velocity
        pos, vel = {}, {}

        def resolve(n, stack=()):
            if n == GROUND:
                return sp.S.Zero, sp.S.Zero
            if n in pos:
                return pos[n], vel[n]
            if n in stack:
                raise ModelError(f"relative measurements form a loop through node {n!r}")
            root, expr = base[n]
            if root in coord_of:
                rp, rv = coord_of[root], coord_of[root].diff(t)
                if root in self._relative:
                    ap, av = resolve(self._relative[root], (*stack, n))
                    rp, rv = rp + ap, rv + av
            else:
                rp, rv = root_pos[root], root_vel[root]
            if expr == placeholder:
                pos[n], vel[n] = rp, rv
            else:
                pos[n] = expr.subs(placeholder, rp)
                vel[n] = sp.diff(expr, placeholder).subs(placeholder, rp) * rv
            return pos[n], vel[n]

        for n in order:
            resolve(n)
        return pos, vel

    # -- results --------------------------------------------------------------------------
    @cached_property
    def _lagrangian(self) -> Lagrangian:
        coords, _, a = self._assembled
        return Lagrangian(a.T_, a.V_, a.D_, forces=a.Q, coordinates=coords)

    def lagrangian(self) -> Lagrangian:
        """The Lagrangian description the network assembles to (T, V, D, Q)."""
        self._assembled  # noqa: B018 - assembly errors first, in network terms
        return self._lagrangian

    def equations(self):
        """The equations of motion in the independent coordinates.

        A node driven by a velocity or current source keeps its coordinate, but its
        Lagrange equation (which would hold the source's unknown reaction) is replaced by
        the kinematic one, q' = input; a driven node that holds no energy (a belt under a
        friction contact) is no state at all, its velocity is the input.
        """
        return self._equations

    @cached_property
    def _equations(self):
        eom = self.lagrangian().equations()
        _, coord_of, a = self._assembled
        driven = []
        for p in self.parts:
            if p.driven is not None and p.driven[0] not in a.kinematic:
                node, signal = p.driven
                if node not in coord_of:
                    raise ModelError(
                        f"node {node!r} is driven by a source but is not free (it is ground, "
                        "prescribed, or tied to another node by a transformer)")
                driven.append((coord_of[node], signal, f"node {node!r}"))
        driven += [(q, u, f"voltage source {p.name}") for p, q, u in a.sources]
        return _drive(eom, driven) if driven else eom

    def coordinate(self, node: str) -> sp.Expr:
        """The generalized coordinate behind a node."""
        coords, coord_of, a = self._assembled
        if node in coord_of:
            return coord_of[node]
        if node in a.kinematic:
            raise ModelError(
                f"node {node!r} has no coordinate: it only follows its velocity source "
                f"{a.kinematic[node][0].name} (velocity {a.kinematic[node][1]}) and carries no "
                "energy, so its position is not a state; use net.velocity(node)"
            )
        circuit = a.circuit
        if circuit is not None:
            for br, q in circuit.coordinate.items():
                if node == br.part.name and (not br.key or len(br.part.branches()) == 1):
                    return q
            if node in circuit.nodes:
                tree = ", ".join(f"{br.label}: {q}" for br, q in circuit.coordinate.items())
                raise ModelError(
                    f"node {node!r} is a junction: its flux linkage net.position({node!r}) = "
                    f"{a.outputs[node]} is a sum of branch fluxes, the circuit's coordinates "
                    f"({tree}); net.coordinate(part) gives a tree branch's, and a circuit's "
                    "states are named after its parts ('C1.v', 'L1.i') or nodes ('a.v')")
        if node in a.outputs and "." not in node:
            raise ModelError(
                f"node {node!r} has no coordinate of its own: it moves as {a.outputs[node]} "
                "(tied by an ideal transformer, or prescribed); use net.position(node)"
            )
        raise ModelError(f"{self.name}: there is no node {node!r}; nodes are "
                         f"{', '.join(n for n in a.outputs if '.' not in n)}")

    def position(self, node: str) -> sp.Expr:
        return self._named(node)

    def velocity(self, node: str) -> sp.Expr:
        return self._named(f"{node}.v")

    @property
    def outputs(self) -> dict[str, sp.Expr]:
        """Every named variable: nodes ("x1", "x1.v") and parts ("K1.force", ...)."""
        return {**self._assembled[2].outputs, **self._reactions[0], **self._stored[0]}

    @cached_property
    def _reactions(self) -> tuple[dict, sp.Expr]:
        """What velocity and current sources exert, and the power they supply.

        The source's effort is the generalized force its node's Lagrange equation needs,
        M_j q'' - F_j; on a node without inertia that is -F_j, known from the state.
        (On a node with inertia it would need the input's derivative, and is left out.)
        """
        driven = [p for p in self.parts if p.driven is not None]
        if not driven:
            return {}, sp.S.Zero
        eom = self.lagrangian().equations()
        coord_of, follow = self._assembled[1], self._assembled[2].kinematic
        outs, power = {}, sp.S.Zero
        for p in driven:
            node, signal = p.driven
            if node in follow:  # no energy there: the source balances the forces, -Q_j
                effort = -follow[node][2]
            else:
                j = eom.coordinates.index(coord_of[node])
                if any(eom.mass_matrix[j, k] != 0 for k in range(len(eom.coordinates))):
                    continue
                effort = -eom.forcing[j]
            label = {"current": "v", "velocity": "force"}.get(p.what, "effort")
            if p.domain == "rotational":
                label = "torque"
            outs[f"{p.name}.{label}"] = effort
            outs[f"{p.name}.power"] = effort * signal
            power += effort * signal
        return outs, power

    def _quantity(self, name: str) -> sp.Expr | None:
        """The quantity called ``name``, None if the netlist has none."""
        try:
            return self._named(name)
        except (KeyError, ModelError):
            return None

    def _named(self, name: str) -> sp.Expr:
        # nearest first: a nonlinear spring's stored energy costs a symbolic integral, so
        # it is formed only for a name found nowhere else (the key sets are disjoint)
        for outs in (lambda: self._assembled[2].outputs, lambda: self._reactions[0],
                     lambda: self._stored[0]):
            if name in outs():
                return outs()[name]
        raise ModelError(
            f"{self.name}: {name!r} is not a node or part variable; available: "
            f"{', '.join(sorted(self.outputs))}"
        )

    def state_space(self, outputs: Sequence | Mapping | None = None, states=None):
        """The state-space model; outputs by name ("K1.force", "x2", "x2.v") or expression.

        ``states`` are the model's own states (a subset, reordered), or any independent
        variables by name ("C1.v", "L1.i", "a.v") or expression, the model rewritten in
        them (:meth:`StateSpace.in_states`). A circuit's default states are physical: the
        mechanical coordinates and velocities, then every capacitor voltage and inductor
        (armature, winding) current that is independent of those before it, so that a
        capacitor in a loop of capacitors or an inductor in a cut-set of inductors is
        left out and the branch fluxes (integrators of the voltages) are never states.
        """
        pairs = output_pairs(outputs)
        if modes.ideal_elements(self):
            return modes.switched_model(self, outputs, states)
        if outputs is not None:
            outputs = {n: self._named(source) if isinstance(source, str)
                       else resolved(n, source, self._quantity) for n, source in pairs}
        _, coord_of, a = self._assembled
        if a.switches:
            return self._switched_state_space(a, outputs, states)
        return self._state_space(outputs, states)

    def in_mode(self, modes_: Mapping | None = None, **by_name) -> Network:
        """The netlist of one mode of the ideal switching elements, by part name:
        ``net.in_mode(S1="closed", D1="blocking")`` (True/False also mean on/off). A closed
        switch or conducting diode becomes a source of its forward voltage (0 or Vf, in
        series with Ron if Ron > 0), an open one a resistor Roff, or nothing (Roff = inf);
        the parts keep their names, so "S1.i" is the switch's current in that mode."""
        return modes.mode_network(self, {**dict(modes_ or {}), **by_name})

    def physical_states(self) -> list[str]:
        """The circuit's state candidates by name, in the parts' order: every capacitor
        voltage and inductor (armature, winding) current, dependent ones included (the
        default states keep the independent ones, see :meth:`state_space`)."""
        return list(self._assembled[2].candidates)

    def _switched_state_space(self, a: _Assembler, outputs, states):
        """The model with each switch's and diode's mode resolved (joined.resolve_modes):
        derived once with the modes as symbols, then specialized per mode."""
        keep = None if outputs is None else list(outputs)
        ext = dict(outputs or {})
        diodes = []
        for p in a.switches:
            if isinstance(p, Diode):
                key = f"{p.name}.v"
                ext.setdefault(key, a.outputs[key])
                diodes.append((p.mode, key, exact(p.Vf)))
        model = self._state_space(ext, states)
        switches = [(p.mode, p.control) for p in a.switches if not isinstance(p, Diode)]
        return resolve_modes(model, switches, diodes, keep)

    def _state_space(self, outputs, states):
        _, coord_of, a = self._assembled
        try:
            full = self.equations().state_space(outputs=outputs)
        except ModelError as exc:
            smooth = [p.name for p in self.parts if isinstance(p, Diode) and p.Is is not None]
            if smooth and "not linear in the velocity" in str(exc):
                raise ModelError(
                    f"{self.name}: the voltage of the Shockley diode(s) {', '.join(smooth)} "
                    "is the root of a transcendental equation where no capacitance sets "
                    "its rate (nothing stores energy across it); add a capacitor across "
                    "the diode (its junction capacitance, SPICE's CJO), or use the ideal "
                    "or piecewise-linear diode (no Is)") from exc
            raise
        drop = False
        if states is None:
            if a.circuit is None:
                return full
            mech = set(coord_of.values())
            states = [x for x in full.states
                      if x in mech or (isinstance(x, sp.Derivative) and x.expr in mech)]
            states += a.candidates
            drop = True
        own = set(full.state_names) | set(full.states)
        spec = []
        for k in states:
            if isinstance(k, tuple):
                spec.append((k[0], self._named(k[1]) if isinstance(k[1], str) else k[1]))
            elif k in own:
                atom = full.states[full.contract.state_index(k)]
                spec.append((state_name(atom), atom))
            elif isinstance(k, str):
                spec.append((k, self._named(k)))
            else:
                spec.append(k)
        return full.in_states(spec, drop_dependent=drop)

    def energy(self) -> sp.Expr:
        """Stored energy E = T + V (kinetic, potential, magnetic and electric), with the
        energy int_0^d F(s) ds of every nonlinear spring (``Spring(law=F)``, deflection d),
        so that dE/dt = supplied - dissipated holds for them too."""
        a = self._assembled[2]
        return a.T_ + a.V_ + self._stored[1]

    @cached_property
    def _stored(self) -> tuple[dict, sp.Expr]:
        """The energy of each nonlinear spring, W(d) = int_0^d F(s) ds (a restoring law
        F(s) = K s gives K d^2/2). A law SymPy cannot integrate in closed form stays an
        unevaluated Integral, which is still exact (and differentiates to F(d) d')."""
        outs, total = {}, sp.S.Zero
        for part, force, s, d in self._assembled[2].laws:
            upper = sp.Dummy("d", real=True)
            try:
                W = sp.integrate(force, (s, 0, upper))
            except Exception:  # noqa: BLE001 - SymPy's integrators raise many kinds
                W = sp.Integral(force, (s, 0, upper))
            W = W.subs(upper, d)
            outs[f"{part.name}.energy"] = W
            total += W
        return outs, total

    def power(self) -> dict[str, sp.Expr]:
        """Power balance terms: "supplied" by sources and "dissipated" by dampers and
        resistors, with dE/dt = supplied - dissipated along every motion.

        A ds.Force is a source whatever its value: a friction force -k sign(v) is booked
        as supplied power F v = -k |v| (negative), which keeps the balance exact; write
        friction as a damper to have it under "dissipated"."""
        a = self._assembled[2]
        return {"supplied": a.supplied + self._reactions[1], "dissipated": a.dissipated}

    def __repr__(self) -> str:
        return f"<Network {self.name}: {len(self.parts)} parts>"

    def _repr_html_(self) -> str:
        """A table of the parts: name, kind, nodes and parameters."""
        rows = []
        for p in self.parts:
            values = [f"{k} = {v}" for k, v in vars(p).items()
                      if isinstance(v, sp.Basic) and k not in ("name",)]
            rows.append((p.name, type(p).__name__, ", ".join(p.nodes()), "; ".join(values)))
        nodes = sorted({n for p in self.parts for n in p.nodes()})
        return html_table(["part", "kind", "nodes", "parameters"], rows,
                          caption=f"network {self.name}: {len(self.parts)} parts, nodes "
                                  f"{', '.join(nodes)}")


def _drive(eom, driven):
    """Replace the Lagrange equation of each driven coordinate (whose reaction is the
    source's unknown effort) by the kinematic one, q' = input."""
    table = eom.table
    M = [dict(row.items()) for row in eom.backend_mass]  # column -> nonzero entry
    F = list(eom.backend_forcing)
    lhs, rhs = list(eom._lhs), list(eom._rhs)
    user = list(eom.equations)
    for q, signal, label in driven:
        j = eom.coordinates.index(q)
        if sp.sympify(signal).is_number:  # q'' = 0: its inertia couples to nothing (a
            for i in range(len(M)):       # closed switch joining capacitors)
                if i != j:
                    M[i].pop(j, None)
        for i in range(len(M)):
            if i != j and j in M[i]:
                raise ModelError(
                    f"{label} is driven by a source, but the inertia of "
                    f"{eom.coordinates[i]} couples to its acceleration (a coordinate measured "
                    "relative to it?), which the source does not fix; measure from ground"
                )
        u = table.to_backend(signal)
        M[j] = {}
        F[j] = u - table.v[j]
        lhs[j], rhs[j] = table.v[j], u
        user[j] = sp.Eq(q.diff(t), signal)
    return EquationsOfMotion(table, eom.coordinates, SparseRows(M, len(M), table.sympify(0)),
                             F, lhs=lhs, rhs=rhs, energies=eom._energies, method="Network",
                             user_equations=user)


def _free_coordinates(mechanical: list, base: dict, prescribed: dict) -> tuple[list, dict]:
    """One coordinate per root of a group of tied nodes that is not prescribed."""
    coords, coord_of = [], {}
    for n in mechanical:
        if base[n][0] == n and n not in prescribed:
            coord_of[n] = sp.Function(_identifier(n), real=True)(t)
            coords.append(coord_of[n])
    return coords, coord_of


def _identifier(node: str) -> str:
    out = "".join(c if c.isalnum() or c == "_" else "_" for c in node)
    return out if out[:1].isalpha() else f"n_{out}"
