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


#: The model descriptor (``DynModel``): everything the shared runtime reads of a model, its
#: sizes, its structure tables and its functions, as (name, C type, what it is). Each model's
#: library exports one (``dynsim_model()``); the runtime's entry points take it first.
MODEL_FIELDS: tuple[tuple[str, str, str], ...] = (
    ("nx", "int", "states"), ("nu", "int", "inputs"), ("np", "int", "parameters"),
    ("ny", "int", "outputs"), ("ng", "int", "switching surfaces"),
    ("nev", "int", "user events"), ("nb", "int", "rows of the mass-matrix block E_BB"),
    ("eb_diagonal", "int", "E_BB is diagonal"),
    ("eb_nblk", "int", "E_BB's diagonal blocks (1: one block)"),
    ("eblk", "const int *", "their first rows"),
    ("have_jacobian", "int", "0: forward differences"),
    ("jband", "int", "Radau's Newton matrices by their structure"),
    ("jsparse", "int", "... as a sparse LU (else a band)"),
    ("jkl", "int", "lower bandwidth"), ("jku", "int", "upper bandwidth"),
    ("jred", "int", "rows x_p' = x_v folded out"), ("snnz", "int", "the sparse LU's entries"),
    ("njqp", "int", "couplings of the folded rows"),
    ("jperm", "const int *", "band order (new -> old)"),
    ("srp", "const int *", "sparse rows' starts"), ("sci", "const int *", "their columns"),
    ("sdiag", "const int *", "their diagonals"), ("rpos", "const int *", "folded positions"),
    ("rvel", "const int *", "their velocities"),
    ("rpos_of", "const int *", "per kept state: its position, or -1"),
    ("jqp_r", "const int *", ""), ("jqp_s", "const int *", ""), ("jqp_c", "const int *", ""),
    ("bidx", "const int *", "the rows of E_BB"),
    ("ev_start", "const int *", "events that also fire at the start"),
    ("surf_u", "int", "the surfaces depend on the inputs"),
    ("skind", "const int *", "each surface's SurfaceKind"),
    ("snest", "const int *", "a surface with modes inside it"),
    ("any_nested", "int", ""), ("slink", "const int *", "each surface's linked surface"),
    ("minit", "const double *", "initial modes"),
    ("nsample", "int", "sampled updates"), ("sample_dt", "double", "their period"),
    ("phi", "model_phi_fn", "E(x) x' = phi(x, u, t): phi and E_BB"),
    ("outputs", "model_outputs_fn", "y = h(x, u, t)"),
    ("orate", "model_orate_fn", "y' along the flow"),
    ("jrhs", "model_jrhs_fn", "dphi/dx - dE/dx f (NULL: none)"),
    ("events", "model_events_fn", "the surfaces and events g"),
    ("restitution", "model_const_fn", "a surface's constant (restitution, play width)"),
    ("memory0", "model_const_fn", "a held value's start"),
    ("saxis", "model_saxis_fn", "a surface that is one state"),
    ("srate", "model_srate_fn", "the surfaces' rates"),
    ("reset", "model_reset_fn", "an event's reset"),
    ("sample", "model_sample_fn", "the sampled update"),
    ("inputs", "model_inputs_fn", "the input signals"),
)

_MODEL_FUNCTION_TYPES = """\
typedef void (*model_phi_fn)(double t, const double *x, const double *u, const double *p, \
const double *m, double *phi, double *Eb);
typedef void (*model_outputs_fn)(double t, const double *x, const double *u, const double *p, \
const double *m, double *y);
typedef void (*model_orate_fn)(double t, const double *x, const double *u, const double *du, \
const double *p, const double *m, const double *f, double *yr);
typedef void (*model_jrhs_fn)(double t, const double *x, const double *u, const double *p, \
const double *m, const double *f, double *J);
typedef void (*model_events_fn)(double t, const double *x, const double *u, const double *p, \
const double *m, double *g);
typedef double (*model_const_fn)(int k, const double *p);
typedef int (*model_saxis_fn)(int k, const double *p, double *coef);
typedef void (*model_srate_fn)(double t, const double *x, const double *u, const double *du, \
const double *p, const double *m, const double *f, double *r);
typedef void (*model_reset_fn)(int k, double t, double *x, const double *u, const double *p, \
const double *m);
typedef void (*model_sample_fn)(double t, const double *x, const double *u, const double *p, \
const double *m, double *xn);
typedef void (*model_inputs_fn)(double t, double ts, const double *sp, double *u, input_cb cb);
"""


def model_descriptor_source() -> str:
    """C of a model's descriptor and ``dynsim_model()``, after the model's functions: each
    size and table is the model unit's own constant of the field's name in capitals, each
    function its ``model_<field>`` (the Jacobian's NULL in a library without one)."""
    inits = []
    for name, c, _why in MODEL_FIELDS:
        if c.endswith("_fn"):
            value = f"model_{name}"
            if name == "jrhs":
                value = "JRHS_FN"
        else:
            value = name.upper()
        inits.append(f"    .{name} = {value},")
    return "\n".join([
        "#include <stddef.h>",
        "#if HAVE_JACOBIAN\n#define JRHS_FN model_jrhs\n#else\n#define JRHS_FN NULL\n#endif",
        "static const DynModel dynsim_descriptor = {", *inits, "};",
        "const DynModel *dynsim_model(void) { return &dynsim_descriptor; }", ""])


def model_layout_source() -> str:
    """C that reports ``sizeof(DynModel)`` and each field's offset, in MODEL_FIELDS' order:
    the runtime and a model's library must agree on every byte of the descriptor."""
    rows = "\n".join(f"    out[{i + 2}] = (long)offsetof(DynModel, {name});"
                     for i, (name, _c, _why) in enumerate(MODEL_FIELDS))
    return ("\n#include <stddef.h>\nvoid dynsim_model_layout(long *out) {\n"
            f"    out[0] = {len(MODEL_FIELDS)}; out[1] = (long)sizeof(DynModel);\n{rows}\n}}\n")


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
    model_fields = "\n".join(
        f"    {c} {name};" + (f"  /* {why} */" if why else "")
        for name, c, why in MODEL_FIELDS)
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
        "/* A model as the shared runtime reads it (see MODEL_FIELDS). */",
        _MODEL_FUNCTION_TYPES.replace("\\\n", ""),
        "typedef struct {", model_fields, "} DynModel;",
        "",
    ])
