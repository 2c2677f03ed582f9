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
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp
from sympy.core.function import AppliedUndef

from ..errors import ModelError
from ..symbols import t

_AXES = {"x": 0, "y": 1, "z": 2}


def _axis_rotation(k: int, angle) -> sp.Matrix:
    """parent_C_child of a rotation by ``angle`` about the k-th axis (child = parent
    turned by +angle, right-handed)."""
    c, s = sp.cos(angle), sp.sin(angle)
    if k == 0:
        return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if k == 1:
        return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


class Vector:
    """A vector by its components in the root (inertial) frame of a frame tree."""

    __slots__ = ("root", "c")

    def __init__(self, root: Frame, components):
        self.root = root
        self.c = sp.Matrix(components).reshape(3, 1)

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
        return Vector(self.root, self.c + other.c)

    __radd__ = __add__

    def __sub__(self, other):
        self._same(other)
        return Vector(self.root, self.c - other.c)

    def __neg__(self):
        return Vector(self.root, -self.c)

    def __mul__(self, k):
        if isinstance(k, Vector):
            raise ModelError("use a.dot(b) or a.cross(b) between vectors")
        return Vector(self.root, self.c * sp.sympify(k))

    __rmul__ = __mul__

    def __truediv__(self, k):
        return Vector(self.root, self.c / sp.sympify(k))

    def dot(self, other: Vector) -> sp.Expr:
        self._same(other)
        return (self.c.T * other.c)[0, 0]

    def cross(self, other: Vector) -> Vector:
        self._same(other)
        return Vector(self.root, self.c.cross(other.c))

    def express(self, frame: Frame) -> sp.Matrix:
        """The components in ``frame``."""
        if frame.root is not self.root:
            raise ModelError(f"frame {frame.name} is not in this vector's frame tree")
        return frame.R.T * self.c

    def dt(self) -> Vector:
        """The time derivative in the root (inertial) frame."""
        return Vector(self.root, self.c.diff(t))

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
        self.R = sp.eye(3) if _parent is None else _parent.R * _R  # root_C_self
        self.w_own = sp.zeros(3, 1) if _parent is None else _w  # angular velocity, own axes

    # unit vectors
    @property
    def x(self) -> Vector:
        return Vector(self.root, self.R[:, 0])

    @property
    def y(self) -> Vector:
        return Vector(self.root, self.R[:, 1])

    @property
    def z(self) -> Vector:
        return Vector(self.root, self.R[:, 2])

    def vector(self, a=0, b=0, c=0) -> Vector:
        """a x + b y + c z in this frame's axes."""
        return Vector(self.root, self.R * sp.Matrix([a, b, c]))

    @property
    def angular_velocity(self) -> Vector:
        """The angular velocity of this frame in the root frame, as a vector."""
        return Vector(self.root, self.R * self.w_own)

    # rotations
    def rotate_axis(self, axis, angle, name: str) -> Frame:
        """A frame turned by ``angle`` about ``axis``: "x", "y", "z" (this frame's) or a
        vector fixed in this frame (normalized here)."""
        if isinstance(axis, str):
            k = _AXES.get(axis.lower())
            if k is None:
                raise ModelError(f"rotate_axis: axis {axis!r} is one of 'x', 'y', 'z' or a "
                                 "vector")
            R = _axis_rotation(k, angle)
            a = sp.Matrix([1 if i == k else 0 for i in range(3)])
        else:
            if not isinstance(axis, Vector) or axis.root is not self.root:
                raise ModelError("rotate_axis: give the axis as 'x', 'y', 'z' or a vector of "
                                 "this frame tree")
            a = axis.express(self)
            if any(e.has(t) for e in a):
                raise ModelError("rotate_axis: the axis must be fixed in the frame rotated "
                                 "from (its components may not change with time)")
            a = a / sp.sqrt((a.T * a)[0, 0])
            K = sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            R = sp.eye(3) + sp.sin(angle) * K + (1 - sp.cos(angle)) * K * K  # Rodrigues
        w = R.T * self.w_own + sp.diff(angle, t) * a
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
        q0, q1, q2, q3 = (sp.sympify(e) for e in q)
        R = sp.Matrix([
            [q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
            [2 * (q1 * q2 + q0 * q3), q0**2 - q1**2 + q2**2 - q3**2, 2 * (q2 * q3 - q0 * q1)],
            [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0**2 - q1**2 - q2**2 + q3**2]])
        G = sp.Matrix([[-q1, q0, q3, -q2], [-q2, -q3, q0, q1], [-q3, q2, -q1, q0]])
        w = R.T * self.w_own + 2 * G * sp.Matrix([e.diff(t) for e in (q0, q1, q2, q3)])
        return Frame(name, _parent=self, _R=R, _w=w)

    def __repr__(self) -> str:
        return f"Frame({self.name})"


class Point:
    """A point: ``Point("O")`` is the root point (at rest in the inertial frame);
    ``O.locate(r, name)`` the point at r from O."""

    def __init__(self, name: str, *, _position: Vector | None = None):
        self.name = str(name)
        self.position = _position  # from the root point; None for the root itself

    def locate(self, r: Vector, name: str) -> Point:
        if not isinstance(r, Vector):
            raise ModelError(f"locate: {r!r} is not a vector (write it with a frame's unit "
                             "vectors, e.g. l * B.z)")
        if self.position is not None:
            r = self.position + r
        return Point(name, _position=r)

    def velocity(self, frame: Frame) -> Vector:
        """The velocity in ``frame``, which must be the inertial root of its tree: the
        time derivative of the position's root components."""
        if self.position is None:
            return Vector(frame.root, sp.zeros(3, 1))
        if frame is not self.position.root:
            raise ModelError(
                f"the velocity of {self.name} in {frame.name} cannot be found: dynsim "
                f"differentiates positions in the inertial frame "
                f"{self.position.root.name}, the root of the frame tree; ask for "
                f"{self.name}.velocity({self.position.root.name})")
        return self.position.dt()

    def __repr__(self) -> str:
        return f"Point({self.name})"


class Particle:
    """A point mass m at a point."""

    def __init__(self, mass, point: Point, name: str | None = None):
        if not isinstance(point, Point):
            raise ModelError(f"Particle: {point!r} is not a ds.Point")
        self.mass, self.point = sp.sympify(mass), point
        self.name = name or point.name

    def kinetic_energy(self, frame: Frame) -> sp.Expr:
        v = self.point.velocity(frame)
        return self.mass * v.dot(v) / 2


class RigidBody:
    """A rigid body: mass m, centre of mass ``center``, body frame ``frame`` and central
    inertia in that frame: (I1, I2, I3) principal, (Ixx, Iyy, Izz, Ixy, Iyz, Izx), or a
    symmetric 3 x 3 matrix."""

    def __init__(self, mass, center: Point, frame: Frame, inertia, name: str | None = None):
        if not isinstance(center, Point) or not isinstance(frame, Frame):
            raise ModelError("RigidBody(mass, center: ds.Point, frame: ds.Frame, inertia)")
        self.mass, self.center, self.frame = sp.sympify(mass), center, frame
        self.name = name or frame.name
        self.inertia = _inertia(inertia, self.name)

    def kinetic_energy(self, frame: Frame) -> sp.Expr:
        v = self.center.velocity(frame)
        w = self.frame.w_own
        return self.mass * v.dot(v) / 2 + (w.T * self.inertia * w)[0, 0] / 2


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
    if any(sp.simplify(matrix[i, j] - matrix[j, i]) != 0 for i in range(3) for j in range(i)):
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
    T = sum((from_mechanics(b.kinetic_energy(frame)) for b in bodies), sp.S.Zero)
    V = sp.S.Zero
    for b in bodies:
        if getattr(b, "potential_energy", 0) != 0:
            V += from_mechanics(b.potential_energy)
        elif gravity is not None:
            if origin is None:
                raise ModelError("from_bodies: with sympy.physics.mechanics bodies and gravity"
                                 ", give origin= (a me.Point at rest) to measure heights from")
            point = b.masscenter if isinstance(b, me.RigidBody) else b.point
            V -= from_mechanics(b.mass * gravity.dot(point.pos_from(origin)))
    forces = {q: sp.S.Zero for q in coordinates}
    for where, vec in loads:
        rate = (where.vel(frame) if isinstance(where, me.Point) else where.ang_vel_in(frame))
        v = from_mechanics(rate.to_matrix(frame))
        F = from_mechanics(vec.to_matrix(frame))
        for q in coordinates:
            forces[q] += (F.T * v.diff(q.diff(t)))[0, 0]
    return T, V, forces


def _is_mechanics(obj) -> bool:
    return type(obj).__module__.startswith("sympy.physics")


def energies(bodies: Sequence, frame: Frame, gravity: Vector | None = None,
             loads: Sequence = (), coordinates: Sequence = (), origin=None) -> tuple:
    """(T, V, forces) of ``bodies`` (Particles and RigidBodies) in the inertial ``frame``:
    V from gravity, the generalized forces of ``loads`` — (point, force vector) or (frame,
    torque vector) pairs — on each coordinate by its partial velocities."""
    if any(_is_mechanics(b) for b in bodies) or _is_mechanics(frame):
        if not all(_is_mechanics(b) for b in bodies) or not _is_mechanics(frame):
            raise ModelError("from_bodies: give either dynsim bodies and frames or "
                             "sympy.physics.mechanics ones (with its ReferenceFrame as "
                             "frame=), not a mix")
        return _mechanics_energies(bodies, frame, gravity, loads, coordinates, origin)
    T = sp.S.Zero
    V = sp.S.Zero
    for b in bodies:
        if not isinstance(b, Particle | RigidBody):
            raise ModelError(f"{b!r} is not a ds.Particle or ds.RigidBody")
        T += b.kinetic_energy(frame)
        if gravity is not None:
            point = b.point if isinstance(b, Particle) else b.center
            if point.position is not None:
                V -= b.mass * gravity.dot(point.position)
    forces = {q: sp.S.Zero for q in coordinates}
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
            partial = Vector(frame.root, rate.c.diff(q.diff(t)))
            forces[q] += vec.dot(partial)
    return T, V, forces


__all__ = ["Frame", "Point", "Vector", "Particle", "RigidBody", "energies", "from_mechanics"]
