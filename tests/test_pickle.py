"""Models pickle (issue 12): a saved model, loaded in a new process, has the same
equations, simulates to the same numbers and still checks its parameters' conditions."""

from __future__ import annotations

import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim import examples


def friction_stop_model():
    """A mass with stick-slip friction (Fs >= Fc, a recorded condition), a pulsed force and
    an end stop (a contact: a Held symbol)."""
    m, k, Fc, Fs = ds.parameters("m k Fc Fs")
    u = ds.inputs("u")
    net = ds.Network("belt").add(
        ds.Mass(m, "x", name="block"), ds.Spring(k, "x", name="spring"),
        ds.Friction(Fc, "x", Fs=Fs, name="belt"),
        ds.Force(u, "x", name="push"),
        ds.Stop("x", lower=-0.5, name="wall"))
    return net.state_space(), {m: 1.0, k: 10.0, Fc: 0.3, Fs: 0.5}


def test_models_round_trip_in_the_same_process():
    servo = examples.position_servo()
    for obj in (servo.ss, ds.feedback(servo.ss, ds.PID(kp=20, ki=5, kd=2, Tf=0.01)),
                servo.ss.linearize(params=servo.values), examples.mass_chain(3).net,
                ds.Discrete(ds.PID(kp=1, ki=1), 1e-3)):
        again = pickle.loads(pickle.dumps(obj))
        assert type(again) is type(obj)
    ss2 = pickle.loads(pickle.dumps(servo.ss))
    assert ss2.name == "plant"
    assert sp.simplify(sp.Matrix(ss2.f) - sp.Matrix(servo.ss.f)) == sp.zeros(2, 1)


@pytest.mark.slow
def test_a_saved_model_loads_in_a_new_process_and_keeps_its_conditions(tmp_path):
    ss, values = friction_stop_model()
    x0 = {n: 0.0 for n in ss.state_names}
    opts = dict(x0={**x0, "x": 0.2}, params=values, t_eval=np.linspace(0, 3, 31),
                inputs={"u": ds.signals.pulse(2.0, period=1.0)})
    here = ss.simulate(3.0, **opts)
    path = tmp_path / "model.pkl"
    path.write_bytes(pickle.dumps((ss, opts)))
    script = textwrap.dedent(f"""
        import pickle, numpy as np, dynsim as ds
        ss, opts = pickle.loads(open({str(path)!r}, "rb").read())
        res = ss.simulate(3.0, **opts)
        np.save({str(tmp_path / "x.npy")!r}, res.states)
        bad = dict(opts["params"])
        bad[[p for p in bad if p.name == "Fs"][0]] = 0.1   # below Fc: refused
        try:
            ss.simulate(3.0, **{{**opts, "params": bad}})
            print("accepted")
        except ds.ParameterError as exc:
            print("refused:", exc)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("refused:") and "Fs" in out.stdout
    np.testing.assert_array_equal(np.load(tmp_path / "x.npy"), here.states)
