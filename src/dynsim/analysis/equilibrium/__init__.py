"""Equilibria and trim: operating points (x_e, u_e) with f(x_e, u_e) = 0.

Because a model is stored as E(x) x' = phi(x, u, t) with E nonsingular, f = 0 exactly where
phi = 0, so equilibria are found without ever inverting the mass matrix. Equilibria are
solved symbolically (all of them, including parametrised families); trim solves numerically
by least squares, with chosen states and inputs held fixed (Stevens & Lewis, Aircraft Control
and Simulation, sec. 3.6).

The modules by job: :mod:`.symbolic` (:func:`equilibria`), :mod:`.exact`, :mod:`.roots`,
:mod:`.angles` and :mod:`.checks` (exact solving), :mod:`.cases` and :mod:`.stuck` (non-smooth
cases, Filippov's equilibria on a surface), :mod:`.surfaces` and :mod:`.contacts` (switching
surfaces, unilateral contacts), :mod:`.trim` and :mod:`.trim_point` (trim),
:mod:`.operating_points` (the trimmed point and the shared residual rule) and :mod:`.budget`
(the time budget).
"""

from .checks import _vanishes as _vanishes
from .checks import real_to_50_digits, sampled_never_real
from .contacts import Contact, contacts_of
from .exact import _missed_at_samples as _missed_at_samples
from .operating_points import (
    OperatingPoint,
    check_tolerance,
    constant_value,
    fractional_power_hint,
    residual_scale,
)
from .stuck import Stuck
from .surfaces import NEAR_SURFACE, surface_scale
from .symbolic import Equilibria, equilibria
from .trim import trim

__all__ = ["Equilibria", "OperatingPoint", "Stuck", "Contact", "equilibria", "trim",
           "NEAR_SURFACE", "check_tolerance", "constant_value", "contacts_of",
           "fractional_power_hint", "real_to_50_digits", "residual_scale",
           "sampled_never_real", "surface_scale"]
