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
"""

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
from .core.events import Event
from .core.symbols import coordinates, inputs, parameters, s, t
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
from .version import __version__ as __version__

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
