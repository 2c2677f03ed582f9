"""The tables the compiled runner and Python share, written once, here: the C side is
generated from them (:func:`c_header`), never kept in step by hand.

- the run's exit codes (``enum Status``, from :class:`dynsim.numeric.status.Status`);
- the integrators (``enum MethodId``, the adaptive methods' ``METHODS`` rows and the
  fixed-step schemes' ``enum FixedScheme``, from :mod:`dynsim.numeric.integrators`);
- the kinds of switching surface (``enum SurfaceKind``, :class:`SurfaceKind`);
- the ``Run`` struct through which one run's options go in and its results come out
  (:data:`RUN_FIELDS`: each field's name, C type and ctypes type; :class:`Run` is the
  ctypes mirror built from the same rows).

Each model's C source is this header, then csrc/solvers.c (which defines none of these),
then the model's functions. build.load still compares the compiled ``offsetof`` of every
``Run`` field with :class:`Run`'s before it runs anything (the compiler's padding is the
one thing a table cannot fix).
"""

from __future__ import annotations

import ctypes
from enum import IntEnum

from . import integrators
from .status import Status


class SurfaceKind(IntEnum):
    """The kinds of switching surface, which codegen prints per surface (SKIND) and the
    integrators read."""

    PLAIN = 0    # Filippov: crossed, or slid on where both sides push back
    HYST = 1     # a relay with hysteresis: its surface moves with its mode
    CONTACT = 2  # a contact's gap rate: slid on while resting, never crossed
    GAP = 3      # a contact's gap: closing crossings are impacts
    PLAY = 4     # the play operator (backlash of a signal)
    AUX = 5      # the input of a play operator or a held integer, never an event
    FLOOR = 6    # floor(z) as a held integer
    DIODE = 7    # an ideal diode's held conduction: its current on, its voltage off


_VP, _D, _I, _L = ctypes.c_void_p, ctypes.c_double, ctypes.c_int, ctypes.c_long
_PD, _PI = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)

#: The fields of ``Run`` in order: (name, C type, ctypes type, what it holds). Inputs are
#: plain addresses (numpy's .ctypes.data: cheap to set per call); outputs the runner grows
#: are pointers Python reads and frees with dynsim_free.
RUN_FIELDS: tuple[tuple[str, str, object, str], ...] = (
    # in
    ("method", "int", _I, "MethodId"),
    ("rtol", "double", _D, "relative tolerance"),
    ("atol", "const double *", _VP, "absolute tolerance per state"),
    ("h0", "double", _D, "first step (0: Hairer's rule)"),
    ("hmax", "double", _D, "largest step"),
    ("max_steps", "long", _L, "steps before ST_MAX_STEPS"),
    ("t_eval", "const double *", _VP, "output times (n_eval)"),
    ("n_eval", "long", _L, ""),
    ("x_eval", "double *", _VP, "the states at t_eval (n_eval x NX)"),
    ("breaks", "const double *", _VP, "the input signals' breakpoints"),
    ("n_breaks", "long", _L, ""),
    ("p", "const double *", _VP, "the parameters"),
    ("sp", "const double *", _VP, "the signals' numbers"),
    ("cb", "input_cb", _VP, "a Python input callback, or NULL"),
    ("ev_dir", "const int *", _VP, "each event's direction"),
    ("ev_terminal", "const int *", _VP, "each event stops the run"),
    ("record_steps", "int", _I, "record every accepted step"),
    # out
    ("n_eval_done", "long", _L, "t_eval points filled"),
    ("ts", "double *", _PD, "recorded times (n_rec; grown)"),
    ("xs", "double *", _PD, "recorded states (n_rec x NX; grown)"),
    ("n_rec", "long", _L, ""),
    ("cap_rec", "long", _L, ""),
    ("ev_t", "double *", _PD, "event times (n_ev; grown)"),
    ("ev_k", "int *", _PI, "which surface or event"),
    ("ev_xb", "double *", _PD, "the state before each event"),
    ("ev_xa", "double *", _PD, "... and after it"),
    ("n_ev", "long", _L, ""),
    ("cap_ev", "long", _L, ""),
    ("nsteps", "long", _L, "accepted steps"),
    ("nrej", "long", _L, "rejected steps"),
    ("nfev", "long", _L, "right-hand-side evaluations"),
    ("njev", "long", _L, "Jacobian evaluations"),
    ("nlu", "long", _L, "LU decompositions"),
    ("status", "int", _I, "Status"),
    ("t_fail", "double", _D, "where a failed run stopped"),
    ("x_fail", "double *", _VP, "... and its state there (NX)"),
    ("method_used", "int", _I, "the MethodId that ran last (-1 - FixedScheme: fixed)"),
    ("t_switch", "double", _D, "auto: when it first handed over to Radau"),
    ("saw_nonfinite", "int", _I, "bit 1: the right-hand side gave NaN/Inf, bit 2: the "
                                 "Jacobian"),
    ("stop", "const volatile int *", _VP, "in, polled every step: nonzero stops the run "
                                          "with ST_INTERRUPTED (Ctrl-C)"),
    ("ms", "double *", _PD, "out: the modes at each recorded point (NW per surface; grown)"),
    ("m_eval", "double *", _VP, "in: NULL or n_eval x NW NG, filled at the t_eval points"),
    ("n_samples", "long", _L, "out: the sample instants at which model_sample updated x"),
    ("t_now", "volatile double", _D, "out, after every accepted step: the time reached, "
                                     "which a progress display reads (display only)"),
    ("sw_t", "double *", _PD, "out (auto): from sw_t[k] on, method sw_m[k] ran"),
    ("sw_m", "int *", _PI, ""),
    ("n_sw", "long", _L, "entries, the first at t0"),
    ("cap_sw", "long", _L, ""),
)


class Run(ctypes.Structure):
    """The ctypes mirror of ``Run`` (:data:`RUN_FIELDS`, the same rows the C is printed
    from)."""

    _fields_ = [(name, ctype) for name, _c, ctype, _why in RUN_FIELDS]


def _enum(name: str, prefix: str, members) -> str:
    body = ", ".join(f"{prefix}{k} = {int(v)}" for k, v in members)
    return f"enum {name} {{ {body} }};"


def c_header() -> str:
    """The C declarations of every shared table, as csrc/solvers.c reads them."""
    methods = integrators.INTEGRATORS
    rows = "\n".join(
        f"    [M_{m.name.upper()}] = {{\"{m.name}\", {m.order}, {m.error_order}, {m.stages}, "
        f"{m.dense_order}, {int(m.implicit)}}}," for m in methods)
    fields = "\n".join(
        f"    {c} {name};" + (f"  /* {why} */" if why else "")
        for name, c, _t, why in RUN_FIELDS)
    return "\n".join([
        "/* generated by dynsim.numeric.abi: the tables Python and C share */",
        "/* The kinds of switching surface (SKIND[k], printed by codegen). */",
        _enum("SurfaceKind", "SK_", ((k.name, k) for k in SurfaceKind)),
        "/* How a run ended (negative: it failed); dynsim/numeric/status.py has the words. */",
        _enum("Status", "ST_", ((s.name, s) for s in Status)),
        "/* The adaptive integrators: order of the solution, of the embedded error estimate "
        "(the step-size exponent is -1/(error_order + 1)), evaluations per step, order of "
        "the continuous output, stiff. */",
        _enum("MethodId", "M_", ((m.name.upper(), m.id) for m in methods)),
        "typedef struct { const char *name; int order, error_order, stages, dense_order, "
        "implicit; } Method;",
        "static const Method METHODS[] = {", rows, "};",
        "/* The fixed-step schemes of dynsim_fixed. */",
        _enum("FixedScheme", "FS_", ((m.name.upper(), m.id) for m in integrators.FIXED)),
        "typedef double (*input_cb)(int k, double t);",
        "/* One run's options in, its results out (see RUN_FIELDS). */",
        "typedef struct {", fields, "} Run;",
        "",
    ])
