"""The model a file describes (:class:`ModelFile`): its description, parameters and
settings, and what they give: the state space (with the loop a [controller] closes around
it), the equations of motion, a run with the file's settings, the operating point
(trimmed where the file leaves states out), the units of its signals, and the document
written back.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..contract.units import signal_units
from ..control import controllers as _controllers
from ..control.interconnect import feedback, state_feedback
from ..core.errors import ModelError, ModelFileError
from ..core.printing import text as _text
from ..describe import network as _network
from ..describe.hamiltonian import Hamiltonian
from ..form.statespace import StateSpace
from .writing import dumps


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



def _close_loop(spec: dict, plant: StateSpace) -> StateSpace:
    """The loop of a [controller] around ``plant`` (see
    :meth:`dynsim.files.reader._Reader.controller`)."""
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

