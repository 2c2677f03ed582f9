"""dynsim: from the physics of an engineering system to its equations of motion and behaviour.

Describe a system by its energies (:class:`Lagrangian`) or by Newton's equations
(:class:`Newton`), derive :class:`EquationsOfMotion`, form a :class:`StateSpace`, find its
equilibria, trim and linearize it into a :class:`LinearModel`.
"""

from . import signals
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
from .describe import Lagrangian, Newton
from .describe.network import (
    Angle,
    Capacitor,
    CurrentSource,
    Damper,
    DCMachine,
    Displacement,
    Force,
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
    Solenoid,
    Speed,
    Spring,
    Torque,
    TorsionalSpring,
    Velocity,
    VoltageSource,
)
from .equations import EquationsOfMotion
from .errors import CompileError, EquilibriumError, ModelError, ParameterError
from .events import Event
from .simulate import SimulationError, Trajectory
from .statespace import StateSpace
from .symbols import coordinates, inputs, parameters, s, t

__all__ = [
    "t", "s", "coordinates", "parameters", "inputs",
    "Lagrangian", "Newton", "EquationsOfMotion", "StateSpace",
    "equilibria", "trim", "linearize", "describing_function", "limit_cycles",
    "Equilibria", "OperatingPoint", "LinearModel", "Mode",
    "ModelError", "ParameterError", "EquilibriumError", "CompileError",
    "signals", "Event", "Trajectory", "SimulationError",
    "Network", "Mass", "Spring", "Damper", "Force", "Displacement", "Lever", "Pulley",
    "Inertia", "TorsionalSpring", "RotationalDamper", "Torque", "Angle", "Gear", "RackPinion",
    "Resistor", "Inductor", "Capacitor", "VoltageSource", "MutualInductance", "DCMachine",
    "Solenoid", "Velocity", "Speed", "CurrentSource",
]

__version__ = "0.1.0"
