"""What a compiled run recorded, in the model's terms: its events and the crossings of its
switching surfaces (an impact on a contact, a relay switching, a diode turning on, the
state starting or ending to slide on a surface), the work done, and a warning for
outputs that overflow while the states are finite.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..core.events import EventRecord
from ..numeric import integrators
from .compiled import _KIND, _surface_names


def _warn_nonfinite_outputs(t, xs, ys, names) -> None:
    """Outputs are never integrated, so an overflow there (exp(800)) cannot stop the run;
    it must not pass unseen either: warn, naming the output and the first time."""
    if ys.size == 0 or np.all(np.isfinite(ys)):
        return
    finite_states = np.all(np.isfinite(xs), axis=1) if xs.size else np.ones(len(t), bool)
    for k, name in enumerate(names):
        bad = np.flatnonzero(~np.isfinite(ys[:, k]) & finite_states)
        if bad.size:
            warnings.warn(f"output {name} is {ys[bad[0], k]} at t = {t[bad[0]]:.10g} (and at "
                          f"{bad.size - 1} later point(s)) while the states are finite: it "
                          "overflows or is undefined there", RuntimeWarning, stacklevel=5)


def _occurrence(idx: int, ng: int, events, kinds, labels, surfaces) -> tuple[bool, object]:
    """(whether it is a switch, its name) of the crossing of function ``idx``: a surface's
    own (0 <= idx < ng), a user event's, or the state starting to slide on (sticking to)
    a surface or leaving it."""
    nev = len(events)
    if idx < ng and kinds[idx] == _KIND.GAP:  # a closing impact on a contact
        return False, f"impact {labels[idx]}"
    if idx < ng and kinds[idx] == _KIND.PLAY:  # a play operator engages or releases
        return True, f"backlash of {labels[idx]}"
    if idx < ng and kinds[idx] == _KIND.HYST:  # a relay switches
        return True, f"relay {labels[idx]}"
    if idx < ng and kinds[idx] == _KIND.DIODE:  # an ideal diode turns on or off
        return True, f"diode {labels[idx]}"
    if idx < ng and kinds[idx] == _KIND.FLOOR:  # a held integer steps
        return True, labels[idx]
    if idx < ng:
        return True, surfaces[idx]
    if idx < ng + nev:
        return False, events[idx - ng]
    if idx < 2 * ng + nev:  # the state starts sliding on (sticking to) a surface
        j = idx - ng - nev
        return False, (f"rest on {labels[j]}" if kinds[j] == _KIND.CONTACT
                       else f"slide on {surfaces[j]} = 0")
    # ... and leaves it (a friction contact breaking away, a contact lifting off)
    j = idx - 2 * ng - nev
    return False, (f"lift off {labels[j]}" if kinds[j] == _KIND.CONTACT
                   else f"leave {surfaces[j]} = 0")


def _event_records(run, prep, model, events) -> tuple[list, list]:
    """(events, switches): the run's occurrences as EventRecords, with the states before
    and after each."""
    nx = len(model.states)
    names = model.state_names
    surfaces = _surface_names(prep, model) if run.n_ev else []
    ev_list, switches = [], []
    if run.n_ev and nx:
        XB = np.ctypeslib.as_array(run.ev_xb, shape=(run.n_ev, nx)).tolist()
        XA = np.ctypeslib.as_array(run.ev_xa, shape=(run.n_ev, nx)).tolist()
    else:
        XB = XA = [[]] * run.n_ev
    TE = np.ctypeslib.as_array(run.ev_t, shape=(run.n_ev,)).tolist() if run.n_ev else []
    IDX = np.ctypeslib.as_array(run.ev_k, shape=(run.n_ev,)).tolist() if run.n_ev else []
    for k in range(run.n_ev):
        before = dict(zip(names, XB[k]))
        after = dict(zip(names, XA[k]))
        switch, name = _occurrence(IDX[k], prep.code.ng, events, prep.code.kinds,
                                   prep.code.labels, surfaces)
        (switches if switch else ev_list).append(EventRecord(TE[k], name, before, after))
    return ev_list, switches


def _run_stats(run) -> dict:
    """The work done: steps, rejected steps, evaluations and decompositions, and which
    method ran (from when, under "auto")."""
    stats = {"steps": run.nsteps, "rejected_steps": run.nrej, "rhs_evaluations": run.nfev,
             "samples": run.n_samples,
             "jacobian_evaluations": run.njev, "lu_decompositions": run.nlu,
             "method": integrators.by_id(run.method_used).name}
    if np.isfinite(run.t_switch):
        stats["switched_to_radau_at"] = run.t_switch
    if run.n_sw:  # auto: which method ran from when
        stats["methods"] = [(float(run.sw_t[k]), integrators.by_id(run.sw_m[k]).name)
                            for k in range(run.n_sw)]
    return stats
