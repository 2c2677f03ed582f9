"""Dry friction as a force term: Coulomb, static (stiction), Stribeck and viscous friction.

:func:`friction` returns the force that opposes a relative velocity v, written in the one
representation of non-smooth terms that derivation, analysis and the simulator share:

    with a Stribeck velocity vs:   sign(v) (Fc + (Fs - Fc) exp(-(|v|/vs)^delta)) + b v
    static + Coulomb (no vs):      sign(v) Piecewise((Fs, Eq(v, 0)), (Fc, True)) + b v
    plain Coulomb (Fs = Fc):       Fc sign(v) + b v

The expression is a force *opposing* v: a mass sliding with x' = v feels -friction(v), so
one writes ``m x'' = F - k x - friction(x', Fc)`` or ``forces={x: F - friction(x', Fc)}``.
At v = 0 the law is set-valued (Filippov's convex extension of sign at 0 is [-1, 1]): the
contact sticks, and the force is whatever keeps v = 0, anywhere in the stick band
[-Fs, Fs]; it breaks away when the holding force would exceed Fs. The simulator treats
sign(v) as a held mode and Eq(v, 0) as true exactly while the state is held on the surface
v = 0 (see docs/ARCHITECTURE.md); SymPy alone evaluates sign(0) = 0.

References: H. Olsson, K. J. Astrom, C. Canudas de Wit, M. Gafvert, P. Lischinsky,
"Friction models and friction compensation", European Journal of Control 4 (1998) 176-195
(the Coulomb, static, viscous and Stribeck laws, eq. (4)-(8)); Modelica Standard Library,
Modelica.Mechanics.Translational.Components.MassWithStopAndFriction (the same law with
stuck/forward/backward modes); A. F. Filippov, "Differential equations with discontinuous
right-hand sides" (1988).
"""

from __future__ import annotations

import sympy as sp

from ..core.errors import ModelError
from ..core.printing import text
from ..core.symbols import is_coordinate, require, t

__all__ = ["friction", "stuck"]


def _relative_velocity(who: str, v_rel) -> sp.Expr:
    """Check that v_rel is a real expression affine in the velocities q_j'(t).

    Affine: v = c_0 + sum_j c_j q_j' with c_j free of velocities (they may hold positions,
    parameters, inputs and t), i.e. the Hessian of v in the velocities is zero and at least
    one c_j is not. The simulator's switching surface v = 0 is then a surface in the state
    whose normal it can compute, and sticking (v held at 0) is a linear constraint on the
    accelerations, as a constraint multiplier needs.
    """
    if isinstance(v_rel, str):
        raise ModelError(
            f"{who}: the relative velocity is the string {v_rel!r}; give a SymPy expression "
            "in the velocities, e.g. x.diff(t) or x.diff(t) - v_belt"
        )
    try:
        v = sp.sympify(v_rel, strict=True)
    except (sp.SympifyError, TypeError) as exc:
        raise ModelError(f"{who}: the relative velocity {v_rel!r} is not an expression") from exc
    if not isinstance(v, sp.Expr):
        raise ModelError(
            f"{who}: the relative velocity {text(v)} is not an expression (an equation or a "
            "matrix?); give one expression in the velocities, e.g. x.diff(t) - y.diff(t)"
        )
    if v.has(sp.nan, sp.oo, -sp.oo, sp.zoo):
        raise ModelError(
            f"{who}: the relative velocity {text(v)} is not finite (it holds nan or oo)"
        )
    if v.has(sp.I) or v.is_extended_real is False:
        raise ModelError(f"{who}: the relative velocity {text(v)} is not real")
    velocities = []
    for d in sorted(v.atoms(sp.Derivative), key=sp.default_sort_key):
        if is_coordinate(d.expr) and d.variables == (t,):
            velocities.append(d)
        elif is_coordinate(d.expr) and set(d.variables) == {t}:
            raise ModelError(
                f"{who}: the relative velocity {text(v)} holds the acceleration {text(d)}; "
                "friction opposes a velocity, so v_rel may hold velocities (first "
                "derivatives) only"
            )
        else:
            raise ModelError(
                f"{who}: the relative velocity {text(v)} holds the derivative {text(d)}, which "
                "is not the velocity of a coordinate (a function of t made with "
                "ds.coordinates)"
            )
    if not velocities:
        raise ModelError(
            f"{who}: the relative velocity {text(v)} holds no velocity; friction opposes the "
            "motion of a contact, so v_rel must hold the velocity of a coordinate, such as "
            "x.diff(t) or x.diff(t) - v_belt"
        )
    w = [sp.Dummy(f"{d.expr.func.__name__}_dot", real=True) for d in velocities]
    affine = v.subs(dict(zip(velocities, w, strict=True)))
    for i, wi in enumerate(w):
        for j in range(i, len(w)):
            if not _vanishes(sp.diff(affine, wi, w[j])):
                which = (text(velocities[i]) if i == j
                         else f"{text(velocities[i])} and {text(velocities[j])}")
                raise ModelError(
                    f"{who}: the relative velocity {text(v)} is not linear in the velocities (its "
                    f"second derivative with respect to {which} is not zero); v_rel must be "
                    "a sum of velocities times coefficients free of velocities, e.g. "
                    "r*theta' - x' or x' - v_belt"
                )
    if all(_vanishes(sp.diff(affine, wi)) for wi in w):
        raise ModelError(
            f"{who}: the relative velocity {text(v)} does not depend on any velocity (its "
            "velocity terms cancel); friction needs the velocity of the contact"
        )
    return v


def _vanishes(e: sp.Expr) -> bool:
    """e is identically zero: structurally, or after simplification (which is skipped when
    SymPy already knows e is nonzero, the common case of a constant coefficient)."""
    return e == 0 or (e.is_zero is not False and sp.simplify(e) == 0)


def _show(e) -> str:
    """A value as the user wrote it: 0.5, not 0.500000000000000."""
    return repr(float(e)) if isinstance(e, sp.Float) else text(e)


def _level(who: str, what: str, value, positive=False) -> sp.Expr:
    """A friction parameter: a finite real number >= 0 (> 0 if ``positive``) or an
    expression free of velocities (a parameter symbol, an input, a normal force ...)."""
    if isinstance(value, str):
        raise ModelError(
            f"{who}: {what} is the string {value!r}; give a number or a symbol "
            "(ds.parameters('F_c'))"
        )
    try:
        e = sp.sympify(value, strict=True)
    except (sp.SympifyError, TypeError) as exc:
        raise ModelError(f"{who}: {what} = {value!r} is not a number or a symbol") from exc
    if not isinstance(e, sp.Expr):
        raise ModelError(f"{who}: {what} = {_show(e)} is not a number or an expression")
    if e.has(sp.nan, sp.oo, -sp.oo, sp.zoo):
        raise ModelError(f"{who}: {what} = {_show(e)} is not a finite number")
    if e.has(sp.I) or e.is_extended_real is False:
        raise ModelError(f"{who}: {what} = {_show(e)} is not real")
    if e.has(sp.Derivative):
        raise ModelError(
            f"{who}: {what} = {_show(e)} depends on a velocity or acceleration; the friction "
            "levels are constants (or depend on positions and inputs): put the dependence on the "
            "sliding speed in viscous= or the Stribeck curve (Fs, stribeck_velocity=)"
        )
    if positive and e.is_extended_nonpositive:
        raise ModelError(f"{who}: {what} = {_show(e)} must be positive (> 0)")
    if not positive and e.is_extended_negative:
        raise ModelError(
            f"{who}: {what} = {_show(e)} is negative; friction levels and coefficients are >= 0 "
            "(the sign of the force comes from the velocity)"
        )
    return e


def _parameters(who, Fc, Fs, viscous, vs, delta, names=("Fc", "Fs")):
    """The checked (Fc, Fs, b, vs, delta); Fs = Fc when omitted, vs None when omitted."""
    c, s = names
    if vs is not None and Fs is None:
        raise ModelError(
            f"{who}: stribeck_velocity is given but the static level {s} is not; the Stribeck "
            f"curve falls from {s} at rest to {c} while sliding, so give {s} (or omit "
            "stribeck_velocity for plain Coulomb friction)"
        )
    Fc = _level(who, f"the Coulomb level {c}", Fc)
    Fs = Fc if Fs is None else _level(who, f"the static level {s}", Fs)
    if (Fs - Fc).is_extended_negative:
        raise ModelError(
            f"{who}: the static (break-away) level {s} = {_show(Fs)} is below the Coulomb level "
            f"{c} = {_show(Fc)}; stiction holds at least the sliding force, so {s} >= {c} (omit "
            f"{s} for plain Coulomb friction)"
        )
    require(Fs - Fc, f"{who}: the static level {s} is below the Coulomb level {c}; "
            f"give {s} >= {c}")
    b = _level(who, "viscous", viscous)
    delta = _level(who, "delta", delta, positive=True)
    if vs is not None:
        vs = _level(who, "stribeck_velocity", vs, positive=True)
    return Fc, Fs, b, vs, delta


def _law(v, Fc, Fs, b, vs, delta) -> sp.Expr:
    """The agreed expression (module docstring) from checked values."""
    if vs is not None:
        return sp.sign(v) * (Fc + (Fs - Fc) * sp.exp(-(sp.Abs(v) / vs) ** delta)) + b * v
    if sp.expand(Fs - Fc) == 0:
        return Fc * sp.sign(v) + b * v
    return sp.sign(v) * sp.Piecewise((Fs, sp.Eq(v, 0)), (Fc, True)) + b * v


def _friction(who, v_rel, Fc, Fs=None, viscous=0, stribeck_velocity=None, delta=2,
              names=("Fc", "Fs")) -> sp.Expr:
    v = _relative_velocity(who, v_rel)
    return _law(v, *_parameters(who, Fc, Fs, viscous, stribeck_velocity, delta, names))


def friction(v_rel, Fc, Fs=None, viscous=0, stribeck_velocity=None, delta=2) -> sp.Expr:
    """The friction force opposing the relative velocity ``v_rel``.

    Slip (v != 0), with Coulomb level Fc, static level Fs >= Fc, viscous coefficient b and
    Stribeck velocity vs (Olsson et al. 1998, eq. (8))::

        F(v) = (Fc + (Fs - Fc) exp(-(|v|/vs)^delta)) sign(v) + b v

    ``delta=2`` is the Gaussian Stribeck curve; ``delta=1`` is the notes'
    ``(k1 - k2 exp(-k3 |v|)) sgn v`` with k1 = Fc, k2 = Fc - Fs, k3 = 1/vs. Without vs,
    ``Fs`` is a pure break-away level: F = Fc sign(v) + b v while sliding, Fs at v = 0
    (returned as ``sign(v) Piecewise((Fs, Eq(v, 0)), (Fc, True)) + b v``). Without Fs (or
    with Fs = Fc) it is plain Coulomb friction, ``Fc sign(v) + b v``.

    Stick (v = 0): the law is Filippov's set-valued extension, F in [-Fs, Fs]. The simulator
    holds v = 0 and takes the force that keeps it there (like a constraint multiplier) as
    long as its magnitude stays at or below Fs; it breaks away when it would exceed Fs.
    SymPy's sign(0) = 0, so evaluating this expression at v = 0 gives 0 + b*0, not the
    holding force: an analysis at rest must treat sign(v) there as the interval [-1, 1].

    ``v_rel`` is any real expression linear (affine) in the velocities, with coefficients
    that may hold positions, parameters, inputs and t: ``x.diff(t)``, ``x.diff(t) - v_belt``
    for a belt moving at the input speed v_belt, ``r*theta.diff(t) - x.diff(t)`` for a
    rolling contact. Fc, Fs, viscous >= 0 and stribeck_velocity, delta > 0 are numbers or
    symbols (``ds.parameters``). Raises :class:`~dynsim.core.errors.ModelError` naming the
    expression or parameter at fault.

    References: Olsson, Astrom, Canudas de Wit, Gafvert, Lischinsky, "Friction models and
    friction compensation", Eur. J. Control 4 (1998); Modelica Standard Library,
    Modelica.Mechanics.Translational.Components.MassWithStopAndFriction.
    """
    return _friction("friction", v_rel, Fc, Fs, viscous, stribeck_velocity, delta)


def stuck(v_rel) -> sp.Expr:
    """The stuck indicator of a contact with relative velocity v: 1 while it is held at
    v = 0 (sticking), else 0, as ``Piecewise((1, Eq(v, 0)), (0, True))``.

    The simulator makes Eq(v, 0) true exactly while the state is held on the surface
    v = 0 (a Filippov sliding mode), so this reads 1 over the whole stick phase."""
    return _stuck(_relative_velocity("stuck", v_rel))


def _stuck(v: sp.Expr) -> sp.Expr:
    return sp.Piecewise((1, sp.Eq(v, 0)), (0, True))
