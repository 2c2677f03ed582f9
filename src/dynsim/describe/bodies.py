"""Kinematics of bodies in 3D, to the energies and generalized forces of a Lagrangian.

Frames form a tree whose root is the inertial frame (``ds.Frame("N")``). A child frame is
rotated from its parent: about one of its axes or any fixed axis (``rotate_axis``), by a
sequence of body-fixed rotations (``rotate("ZXZ", angles)``, Euler or Tait-Bryan), or by a
quaternion (``rotate_quaternion``). Each frame holds

- its direction cosine matrix to the root, R (columns: its unit vectors in root components),
  the product of the rotations along the tree, so a vector is stored by its root components;
- its angular velocity in its own components, composed along the tree without differentiating
  R: for a child rotated by R_rel from its parent, w_child = R_rel^T w_parent + w_rel, with
  w_rel = theta' a for a rotation theta about an axis a (the axis is the same in both
  frames), the sum of such terms for a sequence, and 2 G(q) q' for a unit quaternion
  (Kane & Levinson, *Dynamics: Theory and Applications*, ch. 1-2; Shuster, "A survey of
  attitude representations", 1993).

A point's position is a vector from the root point (``Point.locate``), its velocity in the
root frame the time derivative of the root components. A particle of mass m at P has
T = m |v_P|^2 / 2; a rigid body of mass m with centre of mass C and central inertia I in its
frame B has T = m |v_C|^2 / 2 + w_B^T I w_B / 2 (Koenig). Gravity g (a vector) gives
V = -sum m g . r. A force F at a point P and a torque M on a body's frame B give the
generalized forces Q_i = F . dv_P/dq_i' + M . dw_B/dq_i' (the partial velocities).

The algebra runs in SymEngine: each user atom (a coordinate q(t), its velocity, a parameter,
t) that enters a frame, a point or a body becomes one :class:`~dynsim.core.algebra.BackendAtom`,
rotations, positions and energies are SymEngine matrices over them, and a time derivative
is the chain rule d/dt e = de/dt + sum_i de/dq_i q_i'. What a user reads (``R``, ``w_own``,
a vector's components, ``dot``, ``kinetic_energy``) converts to SymPy when asked; the
energies go to :meth:`Lagrangian.from_bodies` as they are, which adopts them into its own
table without a SymPy tree (:meth:`dynsim.core.algebra.SymbolTable.adopt`).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence

import symengine as se
import sympy as sp
from sympy.core.function import AppliedUndef

from ..core.algebra import BackendAtom, user_expression
from ..core.compat import PyFunction
from ..core.errors import ModelError
from ..core.symbols import t

_AXES = {"x": 0, "y": 1, "z": 2}
_ZERO, _ONE = se.Integer(0), se.Integer(1)


class _Atoms:
    """The SymEngine twin of every user atom met in kinematics (one per atom, shared by all
    frame trees), and the velocity twin of each coordinate (for the chain rule)."""

    def __init__(self):
        self.of: dict = {}  # user atom -> BackendAtom
        self.rate: dict = {}  # coordinate twin -> velocity twin
        self.velocities: set = set()
        self.quaternions: list = []  # (frame name, its four coordinates)
        self.time = self._twin(t)

    def _twin(self, user) -> BackendAtom:
        twin = self.of.get(user)
        if twin is None:
            twin = self.of[user] = BackendAtom(f"_k{len(self.of)}", user)
        return twin

    def coordinate(self, q) -> BackendAtom:
        twin = self.of.get(q)
        if twin is None:
            twin = self._twin(q)
            v = self._twin(sp.Derivative(q, t))
            self.rate[twin] = v
            self.velocities.add(v)
        return twin

    def velocity(self, q) -> BackendAtom:
        return self.rate[self.coordinate(q)]

    def symbol(self, s) -> BackendAtom:
        return self._twin(s)


_ATOMS = _Atoms()

#: SymPy expressions handed to the user (a vector's dot product) by id, with the SymEngine
#: expression they came from: a rolling condition given back as nonholonomic= is not
#: converted again. Bounded; an entry is used only for the very object it was made for.
_GIVEN: OrderedDict = OrderedDict()
_GIVEN_SIZE = 4096


def _to_user(e):
    """A SymEngine expression of kinematics as the user's SymPy expression (remembered)."""
    out = user_expression(e, {})
    _GIVEN[id(out)] = (out, e)
    if len(_GIVEN) > _GIVEN_SIZE:
        _GIVEN.popitem(last=False)
    return out


def quaternion_hint(coordinates) -> str:
    """What to do when a unit quaternion's four coordinates carry no inertia along q
    (their norm is not yet a constraint): named by its frame and coordinates, or ""."""
    held = set(coordinates)
    for frame, q in _ATOMS.quaternions:
        if set(q) <= held:
            names = [f.func.__name__ for f in q]
            return (f"{', '.join(names)} are the unit quaternion of frame {frame}: give their "
                    f"norm as a constraint, constraints=[{' + '.join(n + '**2' for n in names)}"
                    " - 1], and reduce to the angular velocity with equations()."
                    f"state_space(speeds={{'w1': {frame}.w_own[0], ...}})")
    return ""


def given_kinematics(expr):
    """The SymEngine expression a SymPy expression handed out here (a dot product) was
    converted from, or None: only for that very object."""
    held = _GIVEN.get(id(expr))
    return held[1] if held is not None and held[0] is expr else None


def _matrix_to_user(m) -> sp.Matrix:
    memo: dict = {}
    return sp.Matrix(m.rows, m.cols, [user_expression(m[i, j], memo) for i in range(m.rows)
                                      for j in range(m.cols)])


def kinematic(value, what: str = "a value"):
    """A user value (a number, a SymPy expression in coordinates q(t), their first
    derivatives, parameters and t) as a SymEngine expression over the kinematic atoms;
    a SymEngine expression made here (or a dot product given out) is returned as it is."""
    if isinstance(value, se.Basic):
        return value
    if isinstance(value, bool) or not isinstance(value, int | float | sp.Basic):
        try:
            value = sp.sympify(value)
        except (sp.SympifyError, TypeError) as exc:
            raise ModelError(f"{what} is {value!r}, not a number or an expression") from exc
    if isinstance(value, int):
        return se.Integer(value)
    if isinstance(value, float):
        if value != value or value in (float("inf"), float("-inf")):
            raise ModelError(f"{what} is {value}: give a finite number")
        return se.RealDouble(value)
    given = given_kinematics(value)
    if given is not None:
        return given
    if not isinstance(value, sp.Expr):
        raise ModelError(f"{what} is {value!r}, not an expression")
    if value.has(sp.nan, sp.zoo, sp.oo, sp.S.NegativeInfinity):
        raise ModelError(f"{what} is {value}: give finite values")
    rep = {}
    for d in value.atoms(sp.Derivative):
        f = d.expr
        if not (isinstance(f, AppliedUndef) and f.args == (t,)
                and tuple(d.variable_count) == ((t, 1),)):
            raise ModelError(f"{what} holds {d}: kinematics may hold coordinates, their "
                             "first derivatives, parameters and t")
        rep[d] = _ATOMS.velocity(f)
    for f in value.atoms(AppliedUndef):
        if f.args != (t,):
            raise ModelError(f"{what} holds {f}, a function that is not a coordinate q(t) "
                             "(make coordinates with ds.coordinates)")
        rep.setdefault(f, _ATOMS.coordinate(f))
    for s in value.free_symbols:
        rep.setdefault(s, _ATOMS.symbol(s))
    plain = value.xreplace({a: sp.Symbol(twin.name) for a, twin in rep.items()})
    try:
        out = se.sympify(plain)
    except Exception as exc:  # noqa: BLE001 - SymEngine raises several kinds
        raise ModelError(f"{what} = {value} holds a function the kinematics cannot "
                         "differentiate; write it with elementary functions") from exc
    out = out.xreplace({se.Symbol(twin.name): twin for twin in rep.values()})
    opaque = out.atoms(PyFunction)
    if opaque:
        raise ModelError(f"{what} = {value} holds {', '.join(map(str, opaque))}, which the "
                         "kinematics cannot differentiate; write it with elementary "
                         "functions")
    return out


def time_derivative(e):
    """d/dt e = de/dt + sum_i de/dq_i q_i' over the kinematic atoms (the chain rule)."""
    held = e.free_symbols
    out = se.diff(e, _ATOMS.time) if _ATOMS.time in held else _ZERO
    for s in held:
        v = _ATOMS.rate.get(s)
        if v is not None:
            out += se.diff(e, s) * v
    return out


def _moving(e) -> bool:
    held = e.free_symbols
    return bool(held & (set(_ATOMS.rate) | _ATOMS.velocities)) or _ATOMS.time in held


def _axis_rotation(k: int, angle):
    """parent_C_child of a rotation by ``angle`` about the k-th axis (child = parent
    turned by +angle, right-handed)."""
    c, s = se.cos(angle), se.sin(angle)
    if k == 0:
        return se.DenseMatrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if k == 1:
        return se.DenseMatrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return se.DenseMatrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _column(entries):
    return se.DenseMatrix(3, 1, list(entries))


class Vector:
    """A vector by its components in the root (inertial) frame of a frame tree."""

    __slots__ = ("root", "_c")

    def __init__(self, root: Frame, components):
        self.root = root
        if isinstance(components, se.DenseMatrix):
            self._c = components
        else:
            items = list(components) if not isinstance(components, sp.MatrixBase) else \
                list(components)
            if len(items) != 3:
                raise ModelError(f"a vector has 3 components, not {len(items)}")
            self._c = _column(kinematic(e, "a vector component") for e in items)

    @property
    def c(self) -> sp.Matrix:
        """The components in the root frame (SymPy)."""
        return _matrix_to_user(self._c)

    def _same(self, other: Vector) -> None:
        if not isinstance(other, Vector):
            raise ModelError(f"{other!r} is not a vector (make vectors from a frame's unit "
                             "vectors: r * B.x + h * N.z)")
        if other.root is not self.root:
            raise ModelError("the two vectors belong to frames of different trees: rotate "
                             "every frame from one inertial frame")

    def __add__(self, other):
        if isinstance(other, int | float) and other == 0:
            return self
        self._same(other)
        return Vector(self.root, self._c + other._c)

    __radd__ = __add__

    def __sub__(self, other):
        self._same(other)
        return Vector(self.root, self._c - other._c)

    def __neg__(self):
        return Vector(self.root, -self._c)

    def __mul__(self, k):
        if isinstance(k, Vector):
            raise ModelError("use a.dot(b) or a.cross(b) between vectors")
        return Vector(self.root, self._c * kinematic(k, "a vector's factor"))

    __rmul__ = __mul__

    def __truediv__(self, k):
        return Vector(self.root, self._c / kinematic(k, "a vector's divisor"))

    def _dot(self, other: Vector):
        self._same(other)
        a, b = self._c, other._c
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    def dot(self, other: Vector) -> sp.Expr:
        return _to_user(self._dot(other))

    def cross(self, other: Vector) -> Vector:
        self._same(other)
        (a0, a1, a2), (b0, b1, b2) = list(self._c), list(other._c)
        return Vector(self.root, _column((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2,
                                          a0 * b1 - a1 * b0)))

    def _express(self, frame: Frame):
        if frame.root is not self.root:
            raise ModelError(f"frame {frame.name} is not in this vector's frame tree")
        return frame._R.T * self._c

    def express(self, frame: Frame) -> sp.Matrix:
        """The components in ``frame``."""
        return _matrix_to_user(self._express(frame))

    def dt(self) -> Vector:
        """The time derivative in the root (inertial) frame."""
        return Vector(self.root, _column(time_derivative(e) for e in self._c))

    def magnitude(self) -> sp.Expr:
        return sp.sqrt(self.dot(self))

    def __repr__(self) -> str:
        return f"Vector({list(self.c)} in {self.root.name})"


class Frame:
    """A reference frame: ``Frame("N")`` is an inertial root; rotated frames come from
    ``rotate_axis``, ``rotate`` and ``rotate_quaternion``."""

    def __init__(self, name: str, *, _parent: Frame | None = None, _R=None, _w=None):
        self.name = str(name)
        self.parent = _parent
        self.root = self if _parent is None else _parent.root
        self._R = se.eye(3) if _parent is None else _parent._R * _R  # root_C_self
        self._w = se.zeros(3, 1) if _parent is None else _w  # angular velocity, own axes

    @property
    def R(self) -> sp.Matrix:
        """root_C_self: the columns are this frame's unit vectors in root components."""
        return _matrix_to_user(self._R)

    @property
    def w_own(self) -> sp.Matrix:
        """The angular velocity in this frame's own components."""
        return _matrix_to_user(self._w)

    # unit vectors
    @property
    def x(self) -> Vector:
        return Vector(self.root, self._R[:, 0])

    @property
    def y(self) -> Vector:
        return Vector(self.root, self._R[:, 1])

    @property
    def z(self) -> Vector:
        return Vector(self.root, self._R[:, 2])

    def vector(self, a=0, b=0, c=0) -> Vector:
        """a x + b y + c z in this frame's axes."""
        return Vector(self.root, self._R * _column(kinematic(e, "a vector component")
                                                   for e in (a, b, c)))

    @property
    def angular_velocity(self) -> Vector:
        """The angular velocity of this frame in the root frame, as a vector."""
        return Vector(self.root, self._R * self._w)

    # rotations
    def rotate_axis(self, axis, angle, name: str) -> Frame:
        """A frame turned by ``angle`` about ``axis``: "x", "y", "z" (this frame's) or a
        vector fixed in this frame (normalized here)."""
        angle = kinematic(angle, f"the angle of frame {name}")
        if isinstance(axis, str):
            k = _AXES.get(axis.lower())
            if k is None:
                raise ModelError(f"rotate_axis: axis {axis!r} is one of 'x', 'y', 'z' or a "
                                 "vector")
            R = _axis_rotation(k, angle)
            a = _column(_ONE if i == k else _ZERO for i in range(3))
        else:
            if not isinstance(axis, Vector) or axis.root is not self.root:
                raise ModelError("rotate_axis: give the axis as 'x', 'y', 'z' or a vector of "
                                 "this frame tree")
            a = axis._express(self)
            if any(_moving(e) for e in a):
                raise ModelError("rotate_axis: the axis must be fixed in the frame rotated "
                                 "from (its components may not change with time)")
            a = a / se.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
            K = se.DenseMatrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            R = se.eye(3) + se.sin(angle) * K + (1 - se.cos(angle)) * K * K  # Rodrigues
        w = R.T * self._w + a * time_derivative(angle)
        return Frame(name, _parent=self, _R=R, _w=w)

    def rotate(self, sequence: str, angles: Sequence, name: str) -> Frame:
        """Body-fixed successive rotations: "ZXZ" (Euler), "ZYX" (Tait-Bryan yaw, pitch,
        roll), ... about the axes of the frame as it turns."""
        seq = str(sequence).lower()
        angles = list(angles)
        if len(seq) != 3 or any(a not in _AXES for a in seq) or len(angles) != 3:
            raise ModelError(f"rotate: a sequence of three axes ('zxz', 'zyx', ...) and three "
                             f"angles, not {sequence!r} with {len(angles)} angles")
        if any(seq[i] == seq[i + 1] for i in range(2)):
            raise ModelError(f"rotate: {sequence!r} turns twice in a row about one axis; "
                             "consecutive axes must differ")
        frame = self
        for k, (axis, angle) in enumerate(zip(seq, angles)):
            frame = frame.rotate_axis(axis, angle, name if k == 2 else f"{name}'{k}")
        frame.parent = self
        return frame

    def rotate_quaternion(self, q: Sequence, name: str) -> Frame:
        """The frame of the unit quaternion q = (q0, q1, q2, q3) (q0 the scalar part; the
        model should keep q0^2 + q1^2 + q2^2 + q3^2 = 1, e.g. as a constraint)."""
        q = list(q)
        if len(q) != 4:
            raise ModelError(f"rotate_quaternion: frame {name} needs four components "
                             f"(q0, q1, q2, q3), not {len(q)}")
        if all(isinstance(e, AppliedUndef) for e in q):
            _ATOMS.quaternions.append((str(name), tuple(q)))
        q0, q1, q2, q3 = (kinematic(e, f"a quaternion component of frame {name}") for e in q)
        R = se.DenseMatrix([
            [q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
            [2 * (q1 * q2 + q0 * q3), q0**2 - q1**2 + q2**2 - q3**2, 2 * (q2 * q3 - q0 * q1)],
            [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0**2 - q1**2 - q2**2 + q3**2]])
        G = se.DenseMatrix([[-q1, q0, q3, -q2], [-q2, -q3, q0, q1], [-q3, q2, -q1, q0]])
        rates = se.DenseMatrix(4, 1, [time_derivative(e) for e in (q0, q1, q2, q3)])
        w = R.T * self._w + (G * rates) * 2
        return Frame(name, _parent=self, _R=R, _w=w)

    def __repr__(self) -> str:
        return f"Frame({self.name})"


class Point:
    """A point: ``Point("O")`` is the root point (at rest in the inertial frame);
    ``O.locate(r, name)`` the point at r from O."""

    def __init__(self, name: str, *, _position: Vector | None = None):
        self.name = str(name)
        self.position = _position  # from the root point; None for the root itself
        self._velocity = None

    def locate(self, r: Vector, name: str) -> Point:
        if not isinstance(r, Vector):
            raise ModelError(f"locate: {r!r} is not a vector (write it with a frame's unit "
                             "vectors, e.g. l * B.z)")
        if any(e.free_symbols & _ATOMS.velocities for e in r._c):
            raise ModelError(f"locate: the position of {name} holds a velocity; a position "
                             "depends on the coordinates and t only")
        if self.position is not None:
            r = self.position + r
        return Point(name, _position=r)

    def velocity(self, frame: Frame) -> Vector:
        """The velocity in ``frame``, which must be the inertial root of its tree: the
        time derivative of the position's root components."""
        if self.position is None:
            return Vector(frame.root, se.zeros(3, 1))
        if frame is not self.position.root:
            raise ModelError(
                f"the velocity of {self.name} in {frame.name} cannot be found: dynsim "
                f"differentiates positions in the inertial frame "
                f"{self.position.root.name}, the root of the frame tree; ask for "
                f"{self.name}.velocity({self.position.root.name})")
        if self._velocity is None:
            self._velocity = self.position.dt()
        return self._velocity

    def __repr__(self) -> str:
        return f"Point({self.name})"


def _check_mass(mass, what: str) -> None:
    """Refuse a mass that is negative or not real (a number, or a symbol whose assumptions
    make it so): the kinetic energy would not be positive, and the mass matrix indefinite
    or singular, which would be reported later in terms of the coordinates. (A massless
    body or point, mass 0, is allowed.)"""
    if mass.is_negative or (mass.is_number and mass.is_real is False):
        raise ModelError(f"{what} has mass {mass}: a mass must not be negative; give its "
                         "mass (a positive number or parameter)")


class Particle:
    """A point mass m at a point."""

    def __init__(self, mass, point: Point, name: str | None = None):
        if not isinstance(point, Point):
            raise ModelError(f"Particle: {point!r} is not a ds.Point")
        self.mass, self.point = sp.sympify(mass), point
        self.name = name or point.name
        _check_mass(self.mass, f"the particle {self.name}")
        self._m = kinematic(mass, "a particle's mass")

    def _kinetic_energy(self, frame: Frame):
        v = self.point.velocity(frame)
        return self._m * v._dot(v) / 2

    def kinetic_energy(self, frame: Frame) -> sp.Expr:
        return _to_user(self._kinetic_energy(frame))


class RigidBody:
    """A rigid body: mass m, centre of mass ``center``, body frame ``frame`` and central
    inertia in that frame: (I1, I2, I3) principal, (Ixx, Iyy, Izz, Ixy, Iyz, Izx), or a
    symmetric 3 x 3 matrix."""

    def __init__(self, mass, center: Point, frame: Frame, inertia, name: str | None = None):
        if not isinstance(center, Point) or not isinstance(frame, Frame):
            raise ModelError("RigidBody(mass, center: ds.Point, frame: ds.Frame, inertia)")
        self.mass, self.center, self.frame = sp.sympify(mass), center, frame
        self.name = name or frame.name
        _check_mass(self.mass, f"the rigid body {self.name}")
        self._m = kinematic(mass, "a body's mass")
        self.inertia = _inertia(inertia, self.name)
        self._I = se.DenseMatrix(3, 3, [kinematic(e, f"the inertia of {self.name}")
                                        for e in self.inertia])

    def _kinetic_energy(self, frame: Frame):
        v = self.center.velocity(frame)
        w = self.frame._w
        Iw = self._I * w
        return self._m * v._dot(v) / 2 + (w[0] * Iw[0] + w[1] * Iw[1] + w[2] * Iw[2]) / 2

    def kinetic_energy(self, frame: Frame) -> sp.Expr:
        return _to_user(self._kinetic_energy(frame))


def _inertia(spec, name: str) -> sp.Matrix:
    if isinstance(spec, sp.MatrixBase) or (isinstance(spec, Sequence) and spec
                                           and isinstance(spec[0], Sequence)):
        matrix = sp.Matrix(spec)
        if matrix.shape != (3, 3):
            raise ModelError(f"the inertia of {name} must be 3 x 3, not {matrix.shape}")
    else:
        values = [sp.sympify(v) for v in spec]
        if len(values) == 3:
            matrix = sp.diag(*values)
        elif len(values) == 6:
            xx, yy, zz, xy, yz, zx = values
            matrix = sp.Matrix([[xx, xy, zx], [xy, yy, yz], [zx, yz, zz]])
        else:
            raise ModelError(f"the inertia of {name}: give (I1, I2, I3), (Ixx, Iyy, Izz, Ixy, "
                             f"Iyz, Izx) or a 3 x 3 matrix, not {len(values)} values")
    if any((d := matrix[i, j] - matrix[j, i]) != 0 and sp.simplify(d) != 0
           for i in range(3) for j in range(i)):
        raise ModelError(f"the inertia of {name} is not symmetric: I[i, j] must equal I[j, i]")
    if all(e.is_number for e in matrix):
        eig = [complex(e) for e in matrix.evalf().eigenvals()]
        if any(e.real <= 0 for e in eig):
            raise ModelError(f"the inertia of {name} is not positive definite (eigenvalues "
                             f"{', '.join(f'{e.real:g}' for e in eig)})")
        d = [float(matrix[i, i]) for i in range(3)]
        if any(d[i] > d[(i + 1) % 3] + d[(i + 2) % 3] + 1e-12 * max(d) for i in range(3)):
            raise ModelError(f"the principal moments of {name} break the triangle inequality "
                             "(I1 <= I2 + I3, ...): no rigid body has them")
    else:
        for i in range(3):
            if matrix[i, i].is_positive is False or matrix[i, i].is_zero:
                raise ModelError(f"the inertia of {name} has the diagonal entry "
                                 f"{matrix[i, i]}, which is not positive")
    return matrix


def from_mechanics(expr):
    """An expression of sympy.physics.mechanics (its dynamicsymbols are functions of
    ``Symbol('t')``) in dynsim's terms: each q(t) becomes the coordinate q of dynsim's real
    t, its derivatives the coordinate's, and t dynsim's t."""
    t_me = sp.Symbol("t")
    expr = sp.sympify(expr)
    rep = {}
    for d in expr.atoms(sp.Derivative):
        f = d.expr
        if isinstance(f, AppliedUndef) and f.args == (t_me,) and set(d.variables) == {t_me}:
            rep[d] = sp.Function(f.func.__name__, real=True)(t).diff(t, len(d.variables))
    expr = expr.xreplace(rep)
    funcs = {f: sp.Function(f.func.__name__, real=True)(t) for f in expr.atoms(AppliedUndef)
             if f.args == (t_me,)}
    return expr.xreplace(funcs).xreplace({t_me: t})


def _mechanics_energies(bodies, frame, gravity, loads, coordinates, origin):
    """(T, V, forces) of sympy.physics.mechanics Particles and RigidBodies in its frame."""
    import sympy.physics.mechanics as me  # (only for a user who already has its objects)
    T = sp.S.Zero
    for b in bodies:
        T += from_mechanics(_asked(lambda b=b: b.kinetic_energy(frame), b, frame))
    V = sp.S.Zero
    for b in bodies:
        if getattr(b, "potential_energy", 0) != 0:
            V += from_mechanics(b.potential_energy)
        elif gravity is not None:
            if origin is None:
                raise ModelError("from_bodies: with sympy.physics.mechanics bodies and gravity"
                                 ", give origin= (a me.Point at rest) to measure heights from")
            point = b.masscenter if isinstance(b, me.RigidBody) else b.point
            V -= from_mechanics(b.mass * gravity.dot(
                _asked(lambda p=point: p.pos_from(origin), b, frame)))
    forces = {q: sp.S.Zero for q in coordinates}
    for where, vec in loads:
        rate = _asked(lambda w=where: w.vel(frame) if isinstance(w, me.Point)
                      else w.ang_vel_in(frame), where, frame)
        v = from_mechanics(_asked(lambda r=rate: r.to_matrix(frame), where, frame))
        F = from_mechanics(_asked(lambda f=vec: f.to_matrix(frame), where, frame))
        for q in coordinates:
            forces[q] += (F.T * v.diff(q.diff(t)))[0, 0]
    return T, V, forces


def _asked(compute, what, frame):
    """``compute()`` of sympy.physics.mechanics objects, its ValueError (a frame never
    oriented relative to the inertial one, a point whose velocity or position was never
    set) in the user's terms: which object, and what to set."""
    try:
        return compute()
    except ValueError as exc:
        said = str(exc).strip()
        name = getattr(what, "name", repr(what))
        if "angular velocity" in said or "orientation" in said or "dcm" in said.lower():
            own = getattr(getattr(what, "frame", what), "name", "B")
            todo = (f"orient {own} relative to {frame.name} before use (e.g. "
                    f"{own}.orient_axis({frame.name}, q, {frame.name}.z), or make it by "
                    f"{frame.name}.orientnew(...))")
        elif "Velocity of point" in said:
            todo = (f"set the point's velocity in {frame.name} (P.set_vel({frame.name}, ...)"
                    f" or P.v2pt_theory(O, {frame.name}, B)), or locate it from a point at "
                    "rest with locatenew")
        else:
            todo = ("locate every point from the origin (locatenew) and orient every frame "
                    f"from {frame.name}")
        raise ModelError(f"from_bodies: {name} cannot be used in {frame.name}: {said} "
                         f"(sympy.physics.mechanics); {todo}") from None


def _is_mechanics(obj) -> bool:
    return type(obj).__module__.startswith("sympy.physics")


def energies(bodies: Sequence, frame: Frame, gravity: Vector | None = None,
             loads: Sequence = (), coordinates: Sequence = (), origin=None) -> tuple:
    """(T, V, forces) of ``bodies`` (Particles and RigidBodies) in the inertial ``frame``:
    V from gravity, the generalized forces of ``loads`` — (point, force vector) or (frame,
    torque vector) pairs — on each coordinate by its partial velocities. For dynsim's own
    bodies these are SymEngine expressions over the kinematic atoms (for
    :meth:`SymbolTable.adopt`); for sympy.physics.mechanics bodies, SymPy expressions."""
    if any(_is_mechanics(b) for b in bodies) or _is_mechanics(frame):
        if not all(_is_mechanics(b) for b in bodies) or not _is_mechanics(frame):
            raise ModelError("from_bodies: give either dynsim bodies and frames or "
                             "sympy.physics.mechanics ones (with its ReferenceFrame as "
                             "frame=), not a mix")
        return _mechanics_energies(bodies, frame, gravity, loads, coordinates, origin)
    T, V = _ZERO, _ZERO
    for b in bodies:
        if not isinstance(b, Particle | RigidBody):
            raise ModelError(f"{b!r} is not a ds.Particle or ds.RigidBody")
        T += b._kinetic_energy(frame)
        if gravity is not None:
            point = b.point if isinstance(b, Particle) else b.center
            if point.position is not None:
                V -= b._m * gravity._dot(point.position)
    forces = {q: _ZERO for q in coordinates}
    for load in loads:
        if not (isinstance(load, tuple) and len(load) == 2 and isinstance(load[1], Vector)):
            raise ModelError("a load is (point, force vector) or (frame, torque vector)")
        where, vec = load
        if isinstance(where, Point):
            rate = where.velocity(frame)
        elif isinstance(where, Frame):
            rate = where.angular_velocity
        else:
            raise ModelError(f"a load acts at a ds.Point or on a ds.Frame, not {where!r}")
        for q in coordinates:
            v = _ATOMS.velocity(q)
            forces[q] += sum((vec._c[i] * se.diff(rate._c[i], v) for i in range(3)), _ZERO)
    return T, V, forces


__all__ = ["Frame", "Point", "Vector", "Particle", "RigidBody", "energies", "from_mechanics",
           "quaternion_hint"]
