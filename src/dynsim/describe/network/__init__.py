"""Systems assembled from parts: mechanical, rotational, electrical, electromechanical."""

from .assembly import Network
from .contacts import Cable, Stop
from .electrical import (
    Capacitor,
    CurrentSource,
    DCMachine,
    Diode,
    Inductor,
    MutualInductance,
    Resistor,
    Solenoid,
    Switch,
    Transformer,
    VoltageSource,
)
from .parts import (
    Angle,
    Damper,
    Displacement,
    Force,
    Friction,
    Gear,
    Inertia,
    Lever,
    Mass,
    Part,
    Pulley,
    RackPinion,
    RotationalDamper,
    RotationalFriction,
    Speed,
    Spring,
    Torque,
    TorsionalSpring,
    Velocity,
)

__all__ = [
    "Network", "Part", "Mass", "Spring", "Damper", "Force", "Displacement", "Lever", "Pulley",
    "Inertia", "TorsionalSpring", "RotationalDamper", "Torque", "Angle", "Gear", "RackPinion",
    "Resistor", "Inductor", "Capacitor", "VoltageSource", "MutualInductance", "DCMachine",
    "Solenoid", "Velocity", "Speed", "CurrentSource", "Friction", "RotationalFriction",
    "Stop", "Cable", "Transformer", "Switch", "Diode",
]
