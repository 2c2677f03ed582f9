"""dynsim: from the physics of an engineering system to its equations of motion and behaviour.

Describe a system by its energies (:class:`Lagrangian`) or by Newton's equations
(:class:`Newton`), derive :class:`EquationsOfMotion`, form a :class:`StateSpace`, find its
equilibria, trim and linearize it into a :class:`LinearModel`. Dry friction with stick/slip
is the force term :func:`friction` (and the network parts :class:`Friction`,
:class:`RotationalFriction`); end stops, cables and gear backlash are unilateral contacts
(:class:`Stop`, :class:`Cable`, ``Gear(..., backlash=)``, ``Pulley(..., slack=True)``);
Simulink-style blocks (:func:`saturation`, :func:`dead_zone`, :func:`quantizer`,
:func:`relay`) work inside any expression. Loops close by signal names
(:func:`interconnect`, :func:`feedback`, :func:`state_feedback`) around controllers that
are models themselves (:func:`PID`, :func:`TransferFunction`, :func:`LinearSystem`,
:func:`observer`, and :mod:`dynsim.control.design`'s LQR and pole placement), continuous or
sampled (:func:`Discrete`, :func:`discrete_update`).

The stages load when first used (PEP 562: :data:`_LAZY` names each public name's module),
so that ``import dynsim`` costs little more than ``import sympy``; the errors and the
symbols (``t``, ``parameters``, ...) load with the package."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .core.errors import (
    CompileError,
    DynsimError,
    DynsimWarning,
    EquilibriumError,
    ModelError,
    ModelWarning,
    ParameterError,
    SimulationError,
    StoreError,
    SweepWarning,
)
from .core.symbols import coordinates, inputs, parameters, s, t
from .version import __version__ as __version__

#: the layers' packages, reachable as attributes too (``ds.analysis.linear``)
_LAYERS = ("core", "contract", "numeric", "analysis", "report", "run", "form", "describe",
           "studies", "control", "files")

#: public name -> (module, attribute; None: the module itself), imported on first use
_LAZY: dict[str, tuple[str, str | None]] = {
    "examples": ("dynsim.examples", None),
    "Equilibria": ("dynsim.analysis", "Equilibria"),
    "LinearModel": ("dynsim.analysis", "LinearModel"),
    "Mode": ("dynsim.analysis", "Mode"),
    "OperatingPoint": ("dynsim.analysis", "OperatingPoint"),
    "describing_function": ("dynsim.analysis", "describing_function"),
    "equilibria": ("dynsim.analysis", "equilibria"),
    "limit_cycles": ("dynsim.analysis", "limit_cycles"),
    "linearize": ("dynsim.analysis", "linearize"),
    "trim": ("dynsim.analysis", "trim"),
    "design": ("dynsim.control.design", None),
    "PID": ("dynsim.control.controllers", "PID"),
    "LinearSystem": ("dynsim.control.controllers", "LinearSystem"),
    "StateFeedback": ("dynsim.control.controllers", "StateFeedback"),
    "TransferFunction": ("dynsim.control.controllers", "TransferFunction"),
    "observer": ("dynsim.control.controllers", "observer"),
    "Static": ("dynsim.control.interconnect", "Static"),
    "feedback": ("dynsim.control.interconnect", "feedback"),
    "interconnect": ("dynsim.control.interconnect", "interconnect"),
    "state_feedback": ("dynsim.control.interconnect", "state_feedback"),
    "Discrete": ("dynsim.control.sampled", "Discrete"),
    "discrete_update": ("dynsim.control.sampled", "discrete_update"),
    "Switched": ("dynsim.control.switched", "Switched"),
    "average": ("dynsim.control.switched", "average"),
    "signals": ("dynsim.core.signals", None),
    "Event": ("dynsim.core.events", "Event"),
    "Lagrangian": ("dynsim.describe", "Lagrangian"),
    "Newton": ("dynsim.describe", "Newton"),
    "backlash": ("dynsim.describe.blocks", "backlash"),
    "dead_zone": ("dynsim.describe.blocks", "dead_zone"),
    "quantizer": ("dynsim.describe.blocks", "quantizer"),
    "relay": ("dynsim.describe.blocks", "relay"),
    "saturation": ("dynsim.describe.blocks", "saturation"),
    "Frame": ("dynsim.describe.bodies", "Frame"),
    "Particle": ("dynsim.describe.bodies", "Particle"),
    "Point": ("dynsim.describe.bodies", "Point"),
    "RigidBody": ("dynsim.describe.bodies", "RigidBody"),
    "friction": ("dynsim.describe.friction", "friction"),
    "Hamiltonian": ("dynsim.describe.hamiltonian", "Hamiltonian"),
    "Angle": ("dynsim.describe.network", "Angle"),
    "Cable": ("dynsim.describe.network", "Cable"),
    "Capacitor": ("dynsim.describe.network", "Capacitor"),
    "CurrentSource": ("dynsim.describe.network", "CurrentSource"),
    "Damper": ("dynsim.describe.network", "Damper"),
    "DCMachine": ("dynsim.describe.network", "DCMachine"),
    "Diode": ("dynsim.describe.network", "Diode"),
    "Displacement": ("dynsim.describe.network", "Displacement"),
    "Force": ("dynsim.describe.network", "Force"),
    "Friction": ("dynsim.describe.network", "Friction"),
    "Gear": ("dynsim.describe.network", "Gear"),
    "Inductor": ("dynsim.describe.network", "Inductor"),
    "Inertia": ("dynsim.describe.network", "Inertia"),
    "Lever": ("dynsim.describe.network", "Lever"),
    "Mass": ("dynsim.describe.network", "Mass"),
    "MutualInductance": ("dynsim.describe.network", "MutualInductance"),
    "Network": ("dynsim.describe.network", "Network"),
    "Pulley": ("dynsim.describe.network", "Pulley"),
    "RackPinion": ("dynsim.describe.network", "RackPinion"),
    "Resistor": ("dynsim.describe.network", "Resistor"),
    "RotationalDamper": ("dynsim.describe.network", "RotationalDamper"),
    "RotationalFriction": ("dynsim.describe.network", "RotationalFriction"),
    "Solenoid": ("dynsim.describe.network", "Solenoid"),
    "Speed": ("dynsim.describe.network", "Speed"),
    "Spring": ("dynsim.describe.network", "Spring"),
    "Stop": ("dynsim.describe.network", "Stop"),
    "Switch": ("dynsim.describe.network", "Switch"),
    "Torque": ("dynsim.describe.network", "Torque"),
    "TorsionalSpring": ("dynsim.describe.network", "TorsionalSpring"),
    "Transformer": ("dynsim.describe.network", "Transformer"),
    "Velocity": ("dynsim.describe.network", "Velocity"),
    "VoltageSource": ("dynsim.describe.network", "VoltageSource"),
    "ModelFile": ("dynsim.files.modelfile", "ModelFile"),
    "load": ("dynsim.files.modelfile", "load"),
    "loads": ("dynsim.files.modelfile", "loads"),
    "EquationsOfMotion": ("dynsim.form.equations", "EquationsOfMotion"),
    "StateSpace": ("dynsim.form.statespace", "StateSpace"),
    "metrics": ("dynsim.run.metrics", None),
    "Trajectory": ("dynsim.run.simulate", "Trajectory"),
    "simulate": ("dynsim.run.simulate", "simulate"),
    "simulate_batch": ("dynsim.run.simulate", "simulate_batch"),
    "sweep": ("dynsim.run.sweep", "sweep"),
    "FitResult": ("dynsim.studies.fit", "FitResult"),
    "fit": ("dynsim.studies.fit", "fit"),
    "sensitivities": ("dynsim.studies.sensitivity", "sensitivities"),
}



def __getattr__(name: str):
    """A public name's object, its module imported on first use (and kept: the next look-up
    is the module's own attribute)."""
    try:
        module, attr = _LAZY[name]
    except KeyError:
        if name not in _LAYERS:
            raise AttributeError(f"module 'dynsim' has no attribute {name!r}") from None
        module, attr = f"dynsim.{name}", None  # (a layer's package: ds.control.design)
    value = importlib.import_module(module)
    if attr is not None:
        value = getattr(value, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # (what IDEs and type checkers read: the same names, imported eagerly)
    from . import examples
    from .analysis import (
        Equilibria,
        LinearModel,
        Mode,
        OperatingPoint,
        describing_function,
        equilibria,
        limit_cycles,
        linearize,
        trim,
    )
    from .control import design
    from .control.controllers import PID, LinearSystem, StateFeedback, TransferFunction, observer
    from .control.interconnect import Static, feedback, interconnect, state_feedback
    from .control.sampled import Discrete, discrete_update
    from .control.switched import Switched, average
    from .core import signals
    from .core.events import Event
    from .describe import Lagrangian, Newton
    from .describe.blocks import backlash, dead_zone, quantizer, relay, saturation
    from .describe.bodies import Frame, Particle, Point, RigidBody
    from .describe.friction import friction
    from .describe.hamiltonian import Hamiltonian
    from .describe.network import (
        Angle,
        Cable,
        Capacitor,
        CurrentSource,
        Damper,
        DCMachine,
        Diode,
        Displacement,
        Force,
        Friction,
        Gear,
        Inductor,
        Inertia,
        Lever,
        Mass,
        MutualInductance,
        Network,
        Pulley,
        RackPinion,
        Resistor,
        RotationalDamper,
        RotationalFriction,
        Solenoid,
        Speed,
        Spring,
        Stop,
        Switch,
        Torque,
        TorsionalSpring,
        Transformer,
        Velocity,
        VoltageSource,
    )
    from .files.modelfile import ModelFile, load, loads
    from .form.equations import EquationsOfMotion
    from .form.statespace import StateSpace
    from .run import metrics
    from .run.simulate import Trajectory, simulate, simulate_batch
    from .run.sweep import sweep
    from .studies.fit import FitResult, fit
    from .studies.sensitivity import sensitivities

__all__ = [
    "t", "s", "coordinates", "parameters", "inputs",
    "Lagrangian", "Newton", "EquationsOfMotion", "StateSpace",
    "equilibria", "trim", "linearize", "describing_function", "limit_cycles",
    "Equilibria", "OperatingPoint", "LinearModel", "Mode",
    "DynsimError", "DynsimWarning",
    "ModelError", "ModelWarning", "ParameterError", "EquilibriumError", "CompileError",
    "signals", "Event", "simulate", "simulate_batch", "Trajectory", "SimulationError",
    "Network", "Mass", "Spring", "Damper", "Force", "Displacement", "Lever", "Pulley",
    "Inertia", "TorsionalSpring", "RotationalDamper", "Torque", "Angle", "Gear", "RackPinion",
    "Resistor", "Inductor", "Capacitor", "VoltageSource", "MutualInductance", "DCMachine",
    "Solenoid", "Velocity", "Speed", "CurrentSource", "Friction", "RotationalFriction",
    "friction", "Stop", "Cable", "saturation", "dead_zone", "quantizer", "relay",
    "backlash", "Switched", "average", "Transformer",
    "Switch", "Diode",
    "interconnect", "feedback", "state_feedback", "Static", "PID", "TransferFunction",
    "LinearSystem", "StateFeedback", "observer", "design", "Discrete", "discrete_update",
    "load", "loads", "ModelFile", "examples",
    "sweep", "metrics", "SweepWarning", "StoreError", "sensitivities", "fit", "FitResult",
    "Hamiltonian",
    "Frame", "Point", "Particle", "RigidBody",
]

