"""Model files: a model stated in TOML (by its energies, Newton's equations, a netlist, a
state space, a Hamiltonian or bodies in 3D) with its parameters (values, units,
descriptions), inputs, initial state and simulation settings; ``load`` reads one,
``ModelFile.save`` writes it back.

Every expression goes through :mod:`dynsim.core.expressions` (a whitelist over Python's own
grammar: nothing in a file is evaluated as code), and every error names the file, the line
and the column. The format::

    name = "pendulum"
    kind = "lagrangian"          # or "newton", "network", "state_space", "hamiltonian",
                                 # "bodies"
    coordinates = ["theta"]
    inputs = ["tau"]

    [parameters]
    m = { value = 1.0, unit = "kg", description = "bob mass" }
    g = 9.81

    [lagrangian]
    T = "m*l**2*theta'**2/2"
    V = "-m*g*l*cos(theta)"
    D = "b*theta'**2/2"            # optional; also forces = { theta = "tau" }

    [newton]                       # kind = "newton"
    equations = ["m*x'' = -k*x + F"]

    [[network.parts]]              # kind = "network": one table per part
    type = "Spring"
    args = ["k", "x1", "ground"]   # a declared name or an expression is a value; any
    name = "K1"                    # other plain word is a node

    [state_space]                  # kind = "state_space"
    states = ["x", "v"]
    f = ["v", "(F - k*x)/m"]
    outputs = { y = "x" }

    [hamiltonian]                  # kind = "hamiltonian": H over coordinates, momenta
    momenta = ["p"]
    H = "p**2/(2*m) + k*x**2/2"    # also forces = { x = "..." }

    [bodies]                       # kind = "bodies" (dynsim.describe.bodies); N is the
    gravity = "-g*N.z"             # inertial frame, O its fixed origin (frame =, origin =)
    nonholonomic = ["dot(velocity(C) - cross(angular_velocity(R), r*L.z), N.x)"]
    # also D (dissipation), constraints (holonomic, phi(q, t) = 0)
    [[bodies.frames]]              # turned from another: axis ("x", "y", "z" or a vector)
    name = "B"                     # and angle; sequence ("ZXZ") and angles; or
    from = "N"                     # quaternion = [q0, q1, q2, q3]
    sequence = "ZXZ"
    angles = ["psi", "theta", "phi"]
    [[bodies.points]]              # at a vector from another point (default O)
    name = "C"
    at = "l*B.z"
    [[bodies.parts]]               # "Particle" (mass, point) or "RigidBody"
    type = "RigidBody"
    mass = "m"
    point = "C"
    frame = "B"
    inertia = ["I1", "I1", "I3"]   # principal, 6 entries or a 3 x 3 list
    [[bodies.loads]]               # a force at a point, or a torque on a frame
    on = "C"
    vector = "F*N.x"

    [controller]                   # optional: the loop closed around the model
    type = "PID"                   # kp, ki, kd, Tf, limits = [lo, hi], anti_windup, Tt;
    kp = 2.0                       # plant_output (fed back), plant_input, reference
    plant_output = "theta"         # (the loop's input, default r), sign
    # or type = "StateFeedback", K = [["k1", "k2"]] (a row per input); states, inputs,
    # x0, u0 (the design point); the loop's states keep the plant's names

    [initial]
    theta = 0.2

    [operating_point]              # optional: where equilibria, linearize and the report
    inputs = { tau = 0.5 }         # work; states = { ... } held, solve = ["tau"] inputs
                                   # trimmed instead; states left out are trimmed

    [simulate]
    t_end = 5.0
    method = "auto"
    inputs = { tau = "0.5 + step(1.0, at=0.5)" }   # signals, numbers, their sums

Vectors in [bodies] are written with the frames' unit vectors (``B.x``, ``B.y``,
``B.z``: the one attribute access a file may make) and dot, cross, velocity(P),
angular_velocity(F). A file is a regular file of UTF-8 text of at most
:data:`MAX_BYTES` bytes.
"""

from __future__ import annotations

import ast
import keyword
import math
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

from ..contract.units import signal_units, unit
from ..control import controllers as _controllers
from ..control.interconnect import feedback, state_feedback
from ..core import signals as _signals
from ..core.errors import ModelError, ModelFileError
from ..core.expressions import FUNCTIONS, ExpressionError, Where, parse
from ..core.printing import text as _text
from ..core.symbols import Input, t
from ..core.symbols import coordinates as _coordinates
from ..core.symbols import inputs as _inputs
from ..describe import Lagrangian, Newton
from ..describe import network as _network
from ..describe.blocks import dead_zone, quantizer, saturation
from ..describe.bodies import Frame, Particle, Point, RigidBody, Vector
from ..describe.friction import friction
from ..describe.hamiltonian import Hamiltonian
from ..form.statespace import StateSpace

KINDS = ("lagrangian", "newton", "network", "state_space", "hamiltonian", "bodies")
PARTS = {name: getattr(_network, name) for name in _network.__all__
         if name not in ("Network", "Part")}
SIGNALS = {"constant": _signals.constant, "step": _signals.step, "ramp": _signals.ramp,
           "sine": _signals.sine, "pulse": _signals.pulse}
_TOP = {"name", "kind", "description", "coordinates", "inputs", "parameters", "lagrangian",
        "newton", "network", "state_space", "hamiltonian", "bodies", "controller", "initial",
        "operating_point", "simulate", "units"}
_BODIES = {"frame", "origin", "frames", "points", "parts", "gravity", "loads", "D",
           "constraints", "nonholonomic"}
_CONTROLLERS = {
    "PID": {"kp", "ki", "kd", "Tf", "limits", "anti_windup", "Tt", "plant_input",
            "plant_output", "reference", "sign"},
    "StateFeedback": {"K", "states", "inputs", "x0", "u0"}}
_VECTORS = {Frame: {"x", "y", "z"}}  # the only attributes a file may name: unit vectors


def _reported(fn):
    """``fn`` with its ModelError raised as a ValueError, which the expression parser
    reports with the file, line and expression."""
    def call(*args):
        try:
            return fn(*args)
        except ModelError as exc:
            raise ValueError(str(exc)) from None
    call.__name__ = fn.__name__
    return call


#: The functions of a model file's expressions: the parser's, and the non-smooth forces
#: and blocks of dynsim.describe (positional arguments: friction(v_rel, Fc, Fs, viscous,
#: stribeck_velocity), saturation(x, lower, upper), dead_zone(x, lower, upper),
#: quantizer(x, step)).
MODEL_FUNCTIONS = {**FUNCTIONS, **{f.__name__: _reported(f) for f in (
    friction, saturation, dead_zone, quantizer)}}
MAX_BYTES = 8 * 2**20  # far above any model (a 50 MB file reads in 2 s; /dev/zero never ends)
_SIMULATE = {"t_end", "t0", "method", "rtol", "atol", "inputs", "t_eval_points"}


@dataclass
class ModelFile:
    """A model read from a file: its description, parameters and settings."""

    name: str
    kind: str
    description: object            # a Lagrangian, Newton, Network or StateSpace
    parameters: dict               # symbol -> value (number)
    units: dict                    # name -> unit text ("" when none)
    notes: dict                    # name -> description text
    initial: dict                  # state name -> value
    simulation: dict               # t_end, method, rtol, ... and inputs (signals)
    document: dict = field(repr=False)  # the file's content, for save()
    path: str = "<string>"
    controller: dict | None = None     # the [controller] table, read: type, block, options
    operating: dict | None = None      # the [operating_point] table: inputs, states, solve

    def state_space(self) -> StateSpace:
        """The model's StateSpace (derived once): with a [controller], the closed loop
        (:func:`dynsim.control.interconnect.feedback` for a PID, :func:`state_feedback` for a
        StateFeedback), its signals named "<name>.x" for the plant's, "<block>.u" for the
        controller's."""
        ss = self.__dict__.get("_ss")
        if ss is None:
            ss = self.plant()
            if self.controller is not None:
                ss = _close_loop(self.controller, ss.named(self.name))
            self.__dict__["_ss"] = ss
        return ss

    def plant(self) -> StateSpace:
        """The model's own StateSpace, without its [controller] (derived once)."""
        ss = self.__dict__.get("_plant")
        if ss is None:
            d = self.description
            if isinstance(d, StateSpace):
                ss = d
            elif isinstance(d, Hamiltonian):
                ss = d.state_space()
            elif isinstance(d, _network.Network):
                ss = d.state_space()
            else:
                ss = d.equations().state_space()
            self.__dict__["_plant"] = ss
        return ss

    def equations(self):
        """The equations of motion (Lagrangian and Newton models, networks)."""
        d = self.description
        if isinstance(d, StateSpace):
            raise ModelError(f"{self.path}: a state-space model has no equations of motion; "
                             "use .state_space()")
        if isinstance(d, Hamiltonian):
            raise ModelError(f"{self.path}: a Hamiltonian model's equations are Hamilton's "
                             "first-order ones: use .state_space() (or .description."
                             "equations() for the list)")
        return d.equations()

    def simulate(self, **overrides):
        """Simulate with the file's parameters, initial state and [simulate] settings;
        keyword arguments override them (t_end=, x0=, params=, inputs=, method=, ...)."""
        ss = self.state_space()
        sim = dict(self.simulation)
        t_end = overrides.pop("t_end", sim.pop("t_end", None))
        t0 = sim.pop("t0", 0.0)
        if t_end is None:
            raise ModelError(f"{self.path}: give t_end (in [simulate] or as t_end=)")
        x0 = {n: 0.0 for n in ss.state_names}
        for name, value in self.initial.items():
            # under a [controller], the plant's states are "<name>.x" in the loop
            loop_name = f"{self.name}.{name}"
            x0[loop_name if name not in x0 and loop_name in x0 else name] = value
        x0.update(overrides.pop("x0", {}))
        params = {**self.parameters, **overrides.pop("params", {})}
        inputs = {**sim.pop("inputs", {}), **overrides.pop("inputs", {})}
        points = sim.pop("t_eval_points", None)
        options = {**sim, **overrides}
        if points and "t_eval" not in options:
            options["t_eval"] = np.linspace(t0, t_end, int(points))
        res = ss.simulate((t0, t_end), x0=x0, params=params, inputs=inputs, **options)
        res.units = self.units_of(ss)
        return res

    def operating_inputs(self) -> tuple[dict, str]:
        """The input values of the operating point, by input, and a note of where each came
        from: [operating_point]'s ``inputs``, else the [simulate] signal's value at its t0
        (a trim value plus a later step is the trim value), else 0."""
        ss = self.state_space()
        given = (self.operating or {}).get("inputs", {})
        signals = self.simulation.get("inputs", {})
        t0 = float(self.simulation.get("t0", 0.0))
        u0, said = {}, []
        for u in ss.inputs:
            if u.name in given:
                value, source = given[u.name], "[operating_point]"
            elif u.name in signals:
                sig = signals[u.name]
                value = float(sig) if isinstance(sig, int | float) else float(
                    np.asarray(sig(t0)))
                source = f"[simulate] at t = {t0:g}"
            else:
                value, source = 0.0, "not given"
            u0[u] = value
            said.append(f"{u.name} = {value:.6g} ({source})")
        return u0, ("inputs " + ", ".join(said)) if said else "no inputs"

    def operating_point(self, params: Mapping | None = None) -> tuple[dict, dict, str]:
        """(x0, u0, note): where equilibria, linearize and the report work. With an
        [operating_point] table, its ``states`` and ``inputs`` are held, the inputs in
        ``solve`` and the states it does not give are found by :meth:`StateSpace.trim`
        from [initial] as the guess; without one, the [initial] state and the inputs of
        :meth:`operating_inputs`. The note says which values were used and where from."""
        ss = self.state_space()
        params = {**self.parameters, **(params or {})}
        u0, said = self.operating_inputs()
        if self.operating is None:
            return dict(self.initial), u0, f"at the [initial] state, {said}"
        states, solve = self.operating.get("states", {}), self.operating.get("solve", [])
        unknown = sorted(set(solve) - {u.name for u in ss.inputs})
        if unknown:
            raise ModelFileError(f"{self.path}: [operating_point] solve = {unknown[0]!r}, "
                                 "which is not an input of the model")
        if set(states) >= set(ss.state_names) and not solve:
            return dict(states), u0, f"at [operating_point]'s state, {said}"
        fixed = {**{u: v for u, v in u0.items() if u.name not in solve}, **states}
        guess = {**{k: v for k, v in self.initial.items() if k not in states},
                 **{u: v for u, v in u0.items() if u.name in solve}}
        point = ss.trim(fixed=fixed, guess=guess, params=params)
        held = ", ".join(sorted(str(k) for k in states))
        found = ", ".join(f"{_text(k)} = {float(v):.6g}" for k, v in
                          {**point.x0, **point.u0}.items())
        return point.x0, point.u0, (f"at the trimmed point {found} ({said}; held: "
                                    f"{held or 'the inputs'}; residual {point.residual:.1e})")

    def units_of(self, ss) -> dict:
        """The unit of each state, input and output of ``ss`` that the file implies: a
        coordinate's own, its velocity's per second, an output's from its expression; ""
        where the file says nothing (see :func:`dynsim.contract.units.signal_units`)."""
        return signal_units(ss.state_names, [u.name for u in ss.inputs], ss.outputs,
                            {k: v for k, v in self.units.items() if v})

    def check_units(self):
        """The dimension check of the derived equations (:meth:`EquationsOfMotion.check_units`)
        with the file's units: its parameters' and its [units] table's (coordinates, inputs)."""
        known = {k: v for k, v in self.units.items() if v}
        eom = self.equations()
        if not hasattr(eom, "check_units"):
            raise ModelError(f"{self.path}: the units of a {type(eom).__name__} model are "
                             "not checked yet")
        return eom.check_units(known)

    def save(self, path) -> None:
        """Write the model back as TOML (the same document it was read from, or built)."""
        Path(path).write_text(dumps(self.document))


def load(path) -> ModelFile:
    """Read a model file (see the module docstring): a regular file of at most
    :data:`MAX_BYTES` bytes of UTF-8 TOML text. A device, FIFO or directory is refused
    before it is read (``/dev/zero`` would never end), and so is a larger file."""
    path = Path(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise ModelFileError(f"{path}: not a model file: it is not a regular file (a "
                                 "directory, device or pipe); model files are UTF-8 TOML "
                                 "text files")
        with path.open("rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot read the model file ({exc.strerror})") from None
    if len(data) > MAX_BYTES:
        raise ModelFileError(f"{path}: not a model file: it is larger than "
                             f"{MAX_BYTES // 2**20} MiB (model files are UTF-8 TOML text)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(
            f"{path}: not a model file: byte {exc.start} (0x{data[exc.start]:02x}) is not "
            "UTF-8; model files are UTF-8 TOML text (save it as UTF-8; a pickle or other "
            "binary file cannot be loaded)") from None
    return loads(text, str(path))


def loads(text: str, path: str = "<string>") -> ModelFile:
    """A model file's text (see the module docstring)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{path}: not valid TOML: {exc}") from None
    return _Reader(doc, text, path).read()


class _Reader:
    def __init__(self, doc: dict, text: str, path: str):
        self.doc, self.text, self.path = doc, text, path
        self.lines = text.splitlines()

    # -- positions ------------------------------------------------------------------------
    def where(self, key: str, value=None) -> Where:
        """The line and column of the key (and of its value's text when it is a string),
        looked for from the header of its table on (``simulate.inputs.q`` under
        ``[simulate]``, ``network.parts[2]`` under the third ``[[network.parts]]``), the
        value's text before the key's name (a name recurs in other tables: [units])."""
        leaf = key.split(".")[-1].split("[")[0]
        first = self.section_start(key)
        for start in dict.fromkeys((first, 0)):
            rows = list(enumerate(self.lines, 1))[start:]
            if isinstance(value, str) and value:
                for n, line in rows:
                    if value in line:
                        return Where(self.path, key, n, line.index(value) + 1)
            for n, line in rows:
                stripped = line.lstrip()
                if stripped.startswith(leaf) and "=" in stripped:
                    return Where(self.path, key, n, len(line) - len(stripped) + 1)
        return Where(self.path, key)

    def section_start(self, key: str) -> int:
        """The index of the line after the header of the table that holds ``key`` (the
        longest header that is a prefix of it; 0 when there is none)."""
        path, index = [], {}
        for part in key.split("."):
            name, _, rest = part.partition("[")
            path.append(name)
            if rest[:-1].isdigit():
                index[len(path)] = int(rest[:-1])
        best, best_len = 0, 0
        for depth in range(len(path), 0, -1):
            header = ".".join(path[:depth])
            seen = 0
            for n, line in enumerate(self.lines):
                text = line.strip().replace(" ", "")
                if text in (f"[{header}]", f"[[{header}]]"):
                    if text.startswith("[[") and seen < index.get(depth, 0):
                        seen += 1
                        continue
                    best, best_len = n + 1, depth
                    break
            if best_len:
                break
        return best

    def fail(self, key: str, message: str, value=None):
        raise ModelFileError(f"{self.where(key, value).at()}: {message}")

    def mapping(self, key: str, value) -> dict:
        """A table entry (absent: empty), refused by name when it is not a table."""
        if value is None:
            return {}
        if not isinstance(value, dict):
            self.fail(key, f"{key} must be a table, {{ name = value, ... }}, not "
                      f"{type(value).__name__}")
        return value

    def listing(self, key: str, value) -> list:
        """A list entry (absent: empty), refused by name when it is not a list."""
        if value is None:
            return []
        if not isinstance(value, list):
            self.fail(key, f"{key} must be a list, [...], not {type(value).__name__}")
        return value

    def expr(self, key: str, value, names) -> sp.Expr:
        return parse(value, names, self.where(key, value), functions=MODEL_FUNCTIONS)

    # -- the document ---------------------------------------------------------------------
    def read(self) -> ModelFile:
        doc = self.doc
        unknown = sorted(set(doc) - _TOP)
        if unknown:
            self.fail(unknown[0], f"unknown entry {unknown[0]!r}; a model file has "
                      f"{', '.join(sorted(_TOP))}")
        kind = doc.get("kind")
        if kind not in KINDS:
            self.fail("kind", f"kind must be one of {', '.join(KINDS)}, not {kind!r}")
        self.names: dict[str, object] = {"t": t}
        params, units, notes = self.parameters()
        coords = self.word_list("coordinates")
        for c in coords:
            self.declare("coordinates", c, _coordinates(c))
        for u in self.word_list("inputs"):
            # s is the Laplace variable, but an input (an Input symbol, as in Python's
            # ds.inputs("s"), a converter's switching signal) cannot be mistaken for it
            self.declare("inputs", u, _inputs(u), laplace_ok=True)
        builder = getattr(self, f"_{kind}")
        description = builder(doc.get(kind), [self.names[c] for c in coords])
        for name, text_unit in self.mapping("units", doc.get("units")).items():
            if name not in self.names:
                self.fail(f"units.{name}", f"[units] gives {name!r}, which the file does not "
                          "declare (a coordinate, input or state)")
            units[name] = str(text_unit)
        for name, text_unit in units.items():
            if text_unit:
                try:
                    unit(text_unit, self.where(f"units.{name}", text_unit))
                except ModelError as exc:
                    raise ModelFileError(f"the unit of {name}: {exc}") from None
        initial = self.initial()
        simulation = self.simulation()
        return ModelFile(name=str(doc.get("name", Path(self.path).stem)), kind=kind,
                         description=description, parameters=params, units=units,
                         notes=notes, initial=initial, simulation=simulation,
                         document=doc, path=self.path, controller=self.controller(),
                         operating=self.operating())

    def declare(self, where: str, name: str, obj, laplace_ok: bool = False) -> None:
        if not name.isidentifier() or name.startswith("_"):
            self.fail(where, f"{name!r} is not a usable name (a letter, then letters, "
                      "digits or _)")
        if keyword.iskeyword(name):
            # the expressions are read by Python's grammar, where a keyword is no name
            self.fail(where, f"{name} is a Python keyword, which an expression cannot "
                      f"use as a name: call it something else (e.g. {name}_)")
        if name in self.names or (name == "s" and not laplace_ok):
            self.fail(where, f"{name} is declared twice (or is t or s, which are taken)")
        self.names[name] = obj

    def word_list(self, key: str) -> list[str]:
        value = self.doc.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.fail(key, f"{key} must be a list of names, e.g. {key} = [\"x\", \"y\"]")
        return value

    def parameters(self):
        table = self.doc.get("parameters", {})
        if not isinstance(table, dict):
            self.fail("parameters", "[parameters] must be a table: name = value")
        values, units, notes = {}, {}, {}
        for name, spec in table.items():
            key = f"parameters.{name}"
            if isinstance(spec, dict):
                extra = sorted(set(spec) - {"value", "unit", "description", "sign"})
                if extra:
                    self.fail(key, f"unknown field {extra[0]!r}; a parameter has value, "
                              "unit, description, sign")
                value, unit = spec.get("value"), spec.get("unit", "")
                note, sign = spec.get("description", ""), spec.get("sign", "positive")
            else:
                value, unit, note, sign = spec, "", "", "positive"
            assumptions = {"positive": {"positive": True}, "real": {"real": True},
                           "negative": {"negative": True}}.get(sign)
            if assumptions is None:
                self.fail(key, f"sign is positive, negative or real, not {sign!r}")
            if value is not None and (isinstance(value, bool) or not isinstance(
                    value, int | float) or not math.isfinite(value)):
                self.fail(key, f"the value of {name} must be a finite number, not {value!r}")
            sym = sp.Symbol(name, **assumptions)
            self.declare(key, name, sym)
            if value is not None:
                values[sym] = float(value)
            units[name] = str(unit)
            notes[name] = str(note)
        return values, units, notes

    def table(self, kind, section):
        if not isinstance(section, dict):
            self.fail(kind, f"a {kind} model needs its [{kind}] table")
        return section

    def _lagrangian(self, section, coords):
        sec = self.table("lagrangian", section)
        extra = sorted(set(sec) - {"T", "V", "D", "forces", "constraints"})
        if extra:
            self.fail(f"lagrangian.{extra[0]}", f"unknown entry {extra[0]!r} in [lagrangian]")
        if "T" not in sec:
            self.fail("lagrangian", "[lagrangian] needs T, the kinetic energy")
        T, V, D = (self.expr(f"lagrangian.{k}", sec.get(k, 0), self.names) for k in "TVD")
        forces = {}
        for q, e in self.mapping("lagrangian.forces", sec.get("forces")).items():
            if q not in self.names:
                self.fail(f"lagrangian.forces.{q}", f"{q} is not a coordinate")
            forces[self.names[q]] = self.expr(f"lagrangian.forces.{q}", e, self.names)
        cons = [self.expr("lagrangian.constraints", c, self.names)
                for c in self.listing("lagrangian.constraints", sec.get("constraints"))]
        return Lagrangian(T, V, D, forces=forces, coordinates=coords or None,
                          constraints=cons or None)

    def _newton(self, section, coords):
        sec = self.table("newton", section)
        eqs = []
        for k, text in enumerate(self.listing("newton.equations", sec.get("equations"))):
            key = f"newton.equations[{k}]"
            if not isinstance(text, str) or text.count("=") != 1:
                self.fail(key, f"equation {k + 1} must read 'lhs = rhs'", text)
            lhs, rhs = text.split("=")
            eqs.append(sp.Eq(self.expr(key, lhs, self.names), self.expr(key, rhs, self.names)))
        if not eqs:
            self.fail("newton", "[newton] needs equations = [\"lhs = rhs\", ...]")
        return Newton(eqs, coords)

    def _network(self, section, coords):
        sec = self.table("network", section)
        net = _network.Network(str(self.doc.get("name", "network")))
        for k, part in enumerate(self.listing("network.parts", sec.get("parts"))):
            key = f"network.parts[{k}]"
            if not isinstance(part, dict):
                self.fail(key, "each part is a table: type = ..., args = [...]")
            kind = part.get("type")
            if not isinstance(kind, str) or kind not in PARTS:
                self.fail(key, f"part type {kind!r} is not known; the parts are "
                          f"{', '.join(sorted(PARTS))}", kind)
            extra = sorted(set(part) - {"type", "args", "name", "options"})
            if extra:
                self.fail(key, f"unknown field {extra[0]!r} of a part (type, args, name, "
                          "options)")
            args = [self.part_arg(key, a) for a in self.listing(f"{key}.args",
                                                                part.get("args"))]
            options = {o: self.part_arg(key, v) for o, v in self.mapping(
                f"{key}.options", part.get("options")).items()}
            try:
                net.add(PARTS[kind](*args, name=part.get("name"), **options))
            except TypeError as exc:
                self.fail(key, f"{kind}: {exc}", kind)
        return net

    def part_arg(self, key, value):
        """A part's argument: a number, a node (a plain word that is not declared), or an
        expression in the declared names."""
        if isinstance(value, bool):
            return value
        if isinstance(value, int | float):
            return value
        if isinstance(value, str) and value.isidentifier() and value not in self.names:
            return value  # a node
        return self.expr(key, value, self.names)

    def _hamiltonian(self, section, coords):
        sec = self.table("hamiltonian", section)
        extra = sorted(set(sec) - {"H", "momenta", "forces"})
        if extra:
            self.fail(f"hamiltonian.{extra[0]}", f"unknown entry {extra[0]!r} in "
                      "[hamiltonian] (H, momenta, forces)")
        if "H" not in sec:
            self.fail("hamiltonian", "[hamiltonian] needs H, the Hamiltonian H(q, p, t)")
        momenta = sec.get("momenta", [])
        if not isinstance(momenta, list) or not all(isinstance(p, str) for p in momenta):
            self.fail("hamiltonian.momenta", "momenta must be a list of names, one per "
                      "coordinate")
        for p in momenta:
            self.declare("hamiltonian.momenta", p, _coordinates(p))
        H = self.expr("hamiltonian.H", sec["H"], self.names)
        forces = {}
        for q, e in self.mapping("hamiltonian.forces", sec.get("forces")).items():
            if q not in self.names:
                self.fail(f"hamiltonian.forces.{q}", f"{q} is not a coordinate")
            forces[self.names[q]] = self.expr(f"hamiltonian.forces.{q}", e, self.names)
        try:
            return Hamiltonian(H, coords, [self.names[p] for p in momenta], forces=forces)
        except ModelError as exc:
            self.fail("hamiltonian", str(exc))

    # -- bodies: frames, points, particles and rigid bodies in 3D ---------------------------
    def vector_expr(self, key: str, value, want=Vector):
        """An expression over the declared names, frames (their unit vectors ``B.z``) and
        points, with dot, cross, velocity(P) and angular_velocity(F); it must give a
        vector (``want=Vector``) or a scalar (``want=sp.Expr``)."""
        out = parse(value, self.names, self.where(key, value),
                    functions={**MODEL_FUNCTIONS, **_vector_functions(self.root)},
                    attributes=_VECTORS)
        if want is Vector and not isinstance(out, Vector):
            self.fail(key, f"{value!r} is not a vector: write it with the frames' unit "
                      "vectors, e.g. \"l*B.z\" or \"x*N.x + r*L.z\"", value)
        if want is not Vector and not isinstance(out, sp.Expr):
            self.fail(key, f"{value!r} must be a number, not a {type(out).__name__} "
                      "(dot(a, b) makes one of two vectors)", value)
        return out

    def entity(self, key: str, name, kind, what: str):
        obj = self.names.get(name) if isinstance(name, str) else None
        if not isinstance(obj, kind):
            self.fail(key, f"{name!r} is not a {what} of the file (the {what}s are "
                      f"{', '.join(n for n, o in self.names.items() if isinstance(o, kind))})",
                      name if isinstance(name, str) else None)
        return obj

    def items(self, sec, entry: str, fields: set):
        rows = sec.get(entry, [])
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            self.fail(f"bodies.{entry}", f"[[bodies.{entry}]] is an array of tables")
        for k, row in enumerate(rows):
            key = f"bodies.{entry}[{k}]"
            extra = sorted(set(row) - fields)
            if extra:
                self.fail(key, f"unknown field {extra[0]!r} of bodies.{entry} (it has "
                          f"{', '.join(sorted(fields))})")
            if "name" in fields and entry != "parts" and not (
                    isinstance(row.get("name"), str)):
                self.fail(key, f"each of bodies.{entry} needs a name = \"...\"")
            yield key, row

    def _bodies(self, section, coords):
        sec = self.table("bodies", section)
        extra = sorted(set(sec) - _BODIES)
        if extra:
            self.fail(f"bodies.{extra[0]}", f"unknown entry {extra[0]!r} in [bodies] (it has "
                      f"{', '.join(sorted(_BODIES))})")
        self.root = Frame(str(sec.get("frame", "N")))
        self.declare("bodies.frame", self.root.name, self.root)
        origin = Point(str(sec.get("origin", "O")))
        self.declare("bodies.origin", origin.name, origin)
        try:
            return self.bodies_model(sec, coords, origin)
        except ExpressionError:
            raise
        except ModelError as exc:
            raise ModelFileError(f"{self.path}: [bodies]: {exc}") from None

    def bodies_model(self, sec, coords, origin):
        for key, row in self.items(sec, "frames", {"name", "from", "axis", "angle",
                                                   "sequence", "angles", "quaternion"}):
            name = row.get("name")
            parent = self.entity(key, row.get("from", self.root.name), Frame, "frame")
            if "sequence" in row:
                angles = [self.expr(key, a, self.names) for a in self.listing(f"{key}.angles",
                                                                row.get("angles"))]
                frame = parent.rotate(str(row["sequence"]), angles, name=str(name))
            elif "quaternion" in row:
                q = [self.expr(key, a, self.names)
                     for a in self.listing(f"{key}.quaternion", row["quaternion"])]
                frame = parent.rotate_quaternion(q, name=str(name))
            elif "axis" in row and "angle" in row:
                axis = row["axis"]
                if not (isinstance(axis, str) and axis.lower() in ("x", "y", "z")):
                    axis = self.vector_expr(key, axis)
                frame = parent.rotate_axis(axis, self.expr(key, row["angle"], self.names),
                                           name=str(name))
            else:
                self.fail(key, "a frame is turned from another by axis and angle, by a "
                          "sequence (\"ZXZ\") and angles, or by a quaternion")
            self.declare(key, str(name), frame)
        for key, row in self.items(sec, "points", {"name", "from", "at"}):
            base = self.entity(key, row.get("from", origin.name), Point, "point")
            point = base.locate(self.vector_expr(key, row.get("at")), name=str(row.get("name")))
            self.declare(key, point.name, point)
        parts = []
        for key, row in self.items(sec, "parts", {"type", "name", "mass", "point", "frame",
                                                  "inertia"}):
            mass = self.expr(key, row.get("mass"), self.names)
            point = self.entity(key, row.get("point"), Point, "point")
            if row.get("type") == "Particle":
                parts.append(Particle(mass, point, name=row.get("name")))
            elif row.get("type") == "RigidBody":
                frame = self.entity(key, row.get("frame"), Frame, "frame")
                spec = self.listing(f"{key}.inertia", row.get("inertia"))
                inertia = ([[self.expr(key, e, self.names) for e in self.listing(
                    f"{key}.inertia", r)] for r in spec]
                           if spec and isinstance(spec[0], list) else
                           [self.expr(key, e, self.names) for e in spec])
                parts.append(RigidBody(mass, point, frame, inertia=tuple(inertia),
                                       name=row.get("name")))
            else:
                self.fail(key, f"a part of [bodies] is a Particle or a RigidBody, not "
                          f"{row.get('type')!r}", row.get("type"))
        if not parts:
            self.fail("bodies", "[bodies] needs parts: [[bodies.parts]] with type = "
                      "\"Particle\" or \"RigidBody\"")
        loads = []
        for key, row in self.items(sec, "loads", {"on", "vector"}):
            on = self.names.get(row.get("on")) if isinstance(row.get("on"), str) else None
            if not isinstance(on, Frame | Point):
                self.fail(key, f"a load acts on a point (a force) or a frame (a torque), not "
                          f"{row.get('on')!r}")
            loads.append((on, self.vector_expr(key, row.get("vector"))))
        gravity = sec.get("gravity")
        return Lagrangian.from_bodies(
            parts, gravity=None if gravity is None else self.vector_expr("bodies.gravity",
                                                                         gravity),
            loads=loads, coordinates=coords or None,
            D=self.expr("bodies.D", sec.get("D", 0), self.names),
            constraints=[self.vector_expr("bodies.constraints", c, sp.Expr)
                         for c in self.listing("bodies.constraints",
                                               sec.get("constraints"))] or None,
            nonholonomic=[self.vector_expr("bodies.nonholonomic", c, sp.Expr)
                          for c in self.listing("bodies.nonholonomic",
                                                sec.get("nonholonomic"))] or None)

    def _state_space(self, section, coords):
        sec = self.table("state_space", section)
        states = self.listing("state_space.states", sec.get("states"))
        if not all(isinstance(n, str) for n in states):
            self.fail("state_space.states", "states is a list of names")
        for name in states:
            self.declare("state_space.states", name, sp.Symbol(name, real=True))
        f = [self.expr(f"state_space.f[{k}]", e, self.names)
             for k, e in enumerate(self.listing("state_space.f", sec.get("f")))]
        outs = {n: self.expr(f"state_space.outputs.{n}", e, self.names)
                for n, e in self.mapping("state_space.outputs",
                                                            sec.get("outputs")).items()}
        ins = [self.names[u] for u in self.word_list("inputs")]
        return StateSpace(f, [self.names[s] for s in states], inputs=ins,
                          outputs=outs or None)

    # -- a controller closing the loop around the model -----------------------------------
    def controller(self) -> dict | None:
        """The [controller] table: type PID (gains, Tf, limits, anti_windup; the loop by
        plant_input, plant_output, reference, sign) or StateFeedback (K, one row per input;
        states, inputs, x0, u0). Gains are numbers or expressions in the parameters. The
        block is built here, so that its errors name the file; the loop is closed when the
        state space is formed."""
        sec = self.doc.get("controller")
        if sec is None:
            return None
        if not isinstance(sec, dict) or not isinstance(sec.get("type"), str) or \
                sec["type"] not in _CONTROLLERS:
            self.fail("controller", "[controller] has type = \"PID\" or \"StateFeedback\"")
        kind, name = sec["type"], str(sec.get("name", "pid" if sec["type"] == "PID" else "K"))
        extra = sorted(set(sec) - _CONTROLLERS[kind] - {"type", "name"})
        if extra:
            self.fail(f"controller.{extra[0]}", f"unknown entry {extra[0]!r} of a {kind} "
                      f"(it has {', '.join(sorted(_CONTROLLERS[kind]))})")

        def gain(key):
            return self.expr(f"controller.{key}", sec[key], self.names)

        def words(key):
            value = sec.get(key)
            if value is not None and not (isinstance(value, list) and all(
                    isinstance(v, str) for v in value)):
                self.fail(f"controller.{key}", f"{key} is a list of names")
            return value

        try:
            if kind == "PID":
                opts = {k: gain(k) for k in ("kp", "ki", "kd", "Tf", "Tt") if k in sec}
                if "limits" in sec:
                    lim = sec["limits"]
                    if not (isinstance(lim, list) and len(lim) == 2):
                        self.fail("controller.limits", "limits = [low, high]")
                    opts["limits"] = tuple(self.expr("controller.limits", v, self.names)
                                           for v in lim)
                block = _controllers.PID(**opts, anti_windup=sec.get("anti_windup"),
                                         name=name)
                loop = {k: sec[k] for k in ("plant_input", "plant_output", "reference",
                                            "sign") if k in sec}
                return {"type": kind, "name": name, "block": block, "loop": loop}
            else:
                rows = sec.get("K")
                if not (isinstance(rows, list) and rows and all(isinstance(r, list)
                                                                for r in rows)):
                    self.fail("controller.K", "K is a list of rows, one per input: "
                              "K = [[k1, k2]]")
                K = [[self.expr("controller.K", e, self.names) for e in r] for r in rows]
                point = {k: {n: self.expr(f"controller.{k}.{n}", v, self.names)
                             for n, v in self.mapping(f"controller.{k}", sec.get(k)).items()}
                         for k in ("x0", "u0")}
                return {"type": kind, "name": name, "K": K, "states": words("states"),
                        "inputs": words("inputs"), **point}
        except ExpressionError:
            raise
        except ModelError as exc:
            self.fail("controller", str(exc))

    def operating(self) -> dict | None:
        """The [operating_point] table: ``inputs`` and ``states`` (name = number) held
        there, ``solve`` (input names) found by trim instead of held."""
        sec = self.doc.get("operating_point")
        if sec is None:
            return None
        if not isinstance(sec, dict):
            self.fail("operating_point", "[operating_point] is a table")
        extra = sorted(set(sec) - {"inputs", "states", "solve"})
        if extra:
            self.fail(f"operating_point.{extra[0]}", f"unknown entry {extra[0]!r} of "
                      "[operating_point] (it has inputs, states, solve)")
        out = {}
        inputs = {u.name for u in self.names.values() if isinstance(u, Input)}
        for part in ("inputs", "states"):
            values = sec.get(part, {})
            if not isinstance(values, dict):
                self.fail(f"operating_point.{part}", f"{part} = {{ name = value, ... }}")
            for name, v in values.items():
                key = f"operating_point.{part}.{name}"
                if part == "inputs" and name not in inputs:
                    self.fail(key, f"{name} is not an input of the file (its inputs are "
                              f"{', '.join(sorted(inputs)) or 'none'})")
                if isinstance(v, bool) or not isinstance(v, int | float) or \
                        not math.isfinite(v):
                    self.fail(key, f"the value of {name} must be a number")
            out[part] = {k: float(v) for k, v in values.items()}
        solve = sec.get("solve", [])
        if not (isinstance(solve, list) and all(isinstance(v, str) for v in solve)):
            self.fail("operating_point.solve", "solve is a list of input names")
        out["solve"] = list(solve)
        return out

    def initial(self) -> dict:
        out = {}
        for name, v in self.mapping("initial", self.doc.get("initial")).items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                self.fail(f"initial.{name}", f"the initial value of {name} must be a number")
            out[name] = float(v)
        return out

    def simulation(self) -> dict:
        sec = dict(self.mapping("simulate", self.doc.get("simulate")))
        extra = sorted(set(sec) - _SIMULATE)
        if extra and extra[0] in ("x0", "initial"):
            self.fail(f"simulate.{extra[0]}", "the initial state is a table of its own, "
                      "[initial], one line per state: e.g. [initial] then theta = 0.2 "
                      "(states not given start at 0)")
        if extra:
            self.fail(f"simulate.{extra[0]}", f"unknown setting {extra[0]!r}; [simulate] has "
                      f"{', '.join(sorted(_SIMULATE))}")
        out = {k: v for k, v in sec.items() if k != "inputs"}
        sigs = {}
        for name, spec in self.mapping("simulate.inputs", sec.get("inputs")).items():
            key = f"simulate.inputs.{name}"
            sigs[name] = spec if isinstance(spec, int | float) and not isinstance(
                spec, bool) else signal(spec, self.where(key, spec))
        out["inputs"] = sigs
        return out


def _close_loop(spec: dict, plant: StateSpace) -> StateSpace:
    """The loop of a [controller] around ``plant`` (see :meth:`_Reader.controller`)."""
    try:
        if spec["type"] == "PID":
            return feedback(plant, spec["block"], **spec["loop"])
        gain = _controllers.StateFeedback(
            spec["K"], spec["states"] or plant.state_names,
            spec["inputs"] or [u.name for u in plant.inputs], x0=spec["x0"], u0=spec["u0"],
            name=spec["name"])
        return state_feedback(plant, gain)
    except ModelError as exc:
        raise ModelFileError(f"[controller]: {exc}") from None


def _vector_functions(root: Frame) -> dict:
    """The vector functions of a [bodies] expression; each refuses what is not its kind
    with a TypeError, which the expression parser reports at the call."""
    def vectors(name, *args):
        if not all(isinstance(a, Vector) for a in args):
            raise TypeError(f"{name} takes vectors (made of the frames' unit vectors)")
        return args

    def velocity(P):
        if not isinstance(P, Point):
            raise TypeError("velocity takes a point of the file")
        return P.velocity(root)

    def angular_velocity(F):
        if not isinstance(F, Frame):
            raise TypeError("angular_velocity takes a frame of the file")
        return F.angular_velocity

    return {"dot": lambda a, b: vectors("dot", a, b)[0].dot(b),
            "cross": lambda a, b: vectors("cross", a, b)[0].cross(b),
            "velocity": velocity, "angular_velocity": angular_velocity}


def signal(text, where: Where | None = None):
    """A signal of ``dynsim.core.signals`` from its text: calls of :data:`SIGNALS` with numeric
    arguments (``step(1.0, at=0.5)``), numbers, and their sums, differences, products and
    quotients by a number (``0.00024 + step(5e-5, at=50)``, ``2*sine(1, frequency=5)``),
    as in Python. Nothing is evaluated: the tree is walked over this whitelist."""
    where = where or Where()
    if not isinstance(text, str) or len(text) > 500:
        raise ExpressionError(f"{where.at()}: a signal is a number or a call such as "
                              "\"step(1.0, at=0.5)\"")
    try:
        node = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        raise ExpressionError(f"{where.at((exc.offset or 1) - 1)}: cannot read the signal "
                              f"{text!r}: {exc.msg}") from None

    def refuse(a, what):
        raise ExpressionError(f"{where.at(getattr(a, 'col_offset', 0))}: {what} (in "
                              f"{text!r}); a signal is one of {', '.join(SIGNALS)} called "
                              "with numbers, numbers, and their sums and products")

    def number(a):
        v = parse_number(a)
        if v is None:
            refuse(a, "the signal's arguments must be numbers")
        return v

    def walk(a, depth=0):
        if depth > 60:
            refuse(a, "the signal is nested too deeply")
        v = parse_number(a)
        if v is not None:
            return v
        if isinstance(a, ast.UnaryOp) and isinstance(a.op, ast.USub | ast.UAdd):
            inner = walk(a.operand, depth + 1)
            return -inner if isinstance(a.op, ast.USub) else inner
        if isinstance(a, ast.BinOp) and isinstance(a.op, ast.Add | ast.Sub | ast.Mult):
            left, right = walk(a.left, depth + 1), walk(a.right, depth + 1)
            if isinstance(a.op, ast.Add):
                return left + right
            return left - right if isinstance(a.op, ast.Sub) else left * right
        if isinstance(a, ast.BinOp) and isinstance(a.op, ast.Div):
            divisor = parse_number(a.right)
            if not divisor:
                refuse(a, "a signal may be divided only by a nonzero number")
            return walk(a.left, depth + 1) * (1.0 / divisor)
        if not (isinstance(a, ast.Call) and isinstance(a.func, ast.Name)
                and a.func.id in SIGNALS):
            refuse(a, f"{ast.get_source_segment(text.strip(), a) or text!r} is not one of "
                      "the signals")
        args = [number(x) for x in a.args]
        kwargs = {k.arg: number(k.value) for k in a.keywords if k.arg}
        try:
            return SIGNALS[a.func.id](*args, **kwargs)
        except (TypeError, ValueError) as exc:
            raise ExpressionError(f"{where.at()}: {exc}") from None

    return walk(node)


def parse_number(node):
    """The number of a numeric literal node (with a sign), else None."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        v = parse_number(node.operand)
        return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float) and not \
            isinstance(node.value, bool):
        return float(node.value)
    return None


# -- writing ---------------------------------------------------------------------------------
def dumps(doc: Mapping) -> str:
    """TOML of a model document (tables, arrays of tables, strings, numbers, lists)."""
    lines: list[str] = []
    scalars = {k: v for k, v in doc.items() if not isinstance(v, dict | list) or
               (isinstance(v, list) and not any(isinstance(x, dict) for x in v))}
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in doc.items():
        if k in scalars:
            continue
        _table(lines, [k], v)
    return "\n".join(lines) + "\n"


def _table(lines, path, value):
    if isinstance(value, list):  # an array of tables
        for item in value:
            lines.append("")
            lines.append(f"[[{'.'.join(map(_key, path))}]]")
            for k, v in item.items():
                lines.append(f"{_key(k)} = {_value(v)}")
        return
    simple = {k: v for k, v in value.items() if not (isinstance(v, list) and any(
        isinstance(x, dict) for x in v)) and not (isinstance(v, dict) and any(
            isinstance(x, dict | list) for x in v.values()) and k != "inputs")}
    lines.append("")
    lines.append(f"[{'.'.join(map(_key, path))}]")
    for k, v in simple.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in value.items():
        if k not in simple:
            _table(lines, [*path, k], v)


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _string(k)


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf") \
            if not math.isnan(v) else "nan"
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise ModelError(f"cannot write {v!r} to a model file")

