"""Reading a model file's document (parsed TOML) into a :class:`ModelFile`: every entry
checked, every expression parsed over the names the file declares (through
:mod:`dynsim.core.expressions`, a whitelist), the model's description built by its kind
(energies, Newton's equations, a netlist, a state space, a Hamiltonian, bodies in 3D) with
its parameters, units, [controller], [operating_point], [initial] and [simulate]; every
error names the file, the line and the column.
"""

from __future__ import annotations

import keyword
import math
from pathlib import Path

import sympy as sp

from ..contract.units import unit
from ..control import controllers as _controllers
from ..core.errors import ModelError, ModelFileError
from ..core.expressions import FUNCTIONS, ExpressionError, Where, parse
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
from .model import ModelFile
from .signal_text import signal

KINDS = ("lagrangian", "newton", "network", "state_space", "hamiltonian", "bodies")
PARTS = {name: getattr(_network, name) for name in _network.__all__
         if name not in ("Network", "Part")}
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
_SIMULATE = {"t_end", "t0", "method", "rtol", "atol", "inputs", "t_eval_points"}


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
        """The Lagrangian of [bodies]: its frames and points declared in order, its parts
        and loads, gravity, dissipation and constraints."""
        self.body_frames(sec)
        self.body_points(sec, origin)
        parts = self.body_parts(sec)
        loads = self.body_loads(sec)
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

    def body_frames(self, sec) -> None:
        """[[bodies.frames]]: each turned from another by a sequence and angles, a
        quaternion, or an axis and an angle, and declared."""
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

    def body_points(self, sec, origin) -> None:
        """[[bodies.points]]: each at a vector from another point (default the origin), and
        declared."""
        for key, row in self.items(sec, "points", {"name", "from", "at"}):
            base = self.entity(key, row.get("from", origin.name), Point, "point")
            point = base.locate(self.vector_expr(key, row.get("at")), name=str(row.get("name")))
            self.declare(key, point.name, point)

    def body_parts(self, sec) -> list:
        """[[bodies.parts]]: Particles (mass, point) and RigidBodies (mass, point, frame,
        inertia: principal, 6 entries or a 3 x 3 list); at least one."""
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
        return parts

    def body_loads(self, sec) -> list:
        """[[bodies.loads]]: (point, force) or (frame, torque) pairs."""
        loads = []
        for key, row in self.items(sec, "loads", {"on", "vector"}):
            on = self.names.get(row.get("on")) if isinstance(row.get("on"), str) else None
            if not isinstance(on, Frame | Point):
                self.fail(key, f"a load acts on a point (a force) or a frame (a torque), not "
                          f"{row.get('on')!r}")
            loads.append((on, self.vector_expr(key, row.get("vector"))))
        return loads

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
        try:
            return self.pid(sec, name) if kind == "PID" else self.state_feedback(sec, name)
        except ExpressionError:
            raise
        except ModelError as exc:
            self.fail("controller", str(exc))

    def pid(self, sec, name: str) -> dict:
        """A PID [controller]: its block (gains, Tf, Tt, limits, anti_windup) and its loop
        (plant_input, plant_output, reference, sign)."""
        def gain(key):
            return self.expr(f"controller.{key}", sec[key], self.names)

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
        return {"type": "PID", "name": name, "block": block, "loop": loop}

    def state_feedback(self, sec, name: str) -> dict:
        """A StateFeedback [controller]: K (one row per input), the states and inputs it
        reads and drives, and its design point x0, u0."""
        def words(key):
            value = sec.get(key)
            if value is not None and not (isinstance(value, list) and all(
                    isinstance(v, str) for v in value)):
                self.fail(f"controller.{key}", f"{key} is a list of names")
            return value

        rows = sec.get("K")
        if not (isinstance(rows, list) and rows and all(isinstance(r, list)
                                                        for r in rows)):
            self.fail("controller.K", "K is a list of rows, one per input: "
                      "K = [[k1, k2]]")
        K = [[self.expr("controller.K", e, self.names) for e in r] for r in rows]
        point = {k: {n: self.expr(f"controller.{k}.{n}", v, self.names)
                     for n, v in self.mapping(f"controller.{k}", sec.get(k)).items()}
                 for k in ("x0", "u0")}
        return {"type": "StateFeedback", "name": name, "K": K, "states": words("states"),
                "inputs": words("inputs"), **point}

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

