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

import stat
import tomllib
from pathlib import Path

from ..core.errors import ModelFileError
from .model import ModelFile
from .reader import KINDS, MODEL_FUNCTIONS, PARTS, _Reader
from .signal_text import SIGNALS, parse_number, signal
from .writing import dumps

MAX_BYTES = 8 * 2**20  # far above any model (a 50 MB file reads in 2 s; /dev/zero never ends)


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



__all__ = ["KINDS", "MAX_BYTES", "MODEL_FUNCTIONS", "PARTS", "SIGNALS", "ModelFile",
           "ModelFileError", "dumps", "load", "loads", "parse_number", "signal"]
