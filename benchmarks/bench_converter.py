"""Boost converter against ngspice: 400 switching periods at 20 kHz (issue 9).

The circuit: Vin = 12 V, L = 1 mH, C = 100 uF, R = 10 Ohm, a switch of Ron = 1 mOhm and
Roff = 1 MOhm driven at D = 0.5, a near-ideal diode (ngspice: Is = 1e-9 A, N = 0.05,
Rs = 1 mOhm, about 34 mV at 4.8 A; dynsim: the netlist of dynsim.examples.boost with a
piecewise-linear diode matching that drop), 20 ms from rest. Both
sides report the average output and its ripple over the last period; dynsim is timed end
to end (model compiled once, as ngspice's parse is in its time) and as the compiled loop.
ngspice is a Debian package (apt-get install ngspice); without it the row says so.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import dynsim as ds
from dynsim import examples

VIN, LH, CF, RL, RON, ROFF, F, D = 12.0, 1e-3, 100e-6, 10.0, 1e-3, 1e6, 20e3, 0.5
T = 1 / F
PERIODS = 400
T_END = PERIODS * T

NETLIST = f"""* boost converter, {F / 1e3:g} kHz, D = {D}
V1 in 0 DC {VIN}
L1 in sw {LH} IC=0
S1 sw 0 ctrl 0 SWMOD
.model SWMOD SW(Ron={RON} Roff={ROFF} Vt=0.5 Vh=0)
Vc ctrl 0 PULSE(0 1 0 1n 1n {D * T - 2e-9} {T})
D1 sw out DMOD
.model DMOD D(Is=1e-9 N=0.05 Rs=1m)
C1 out 0 {CF} IC=0
R1 out 0 {RL}
.tran {T / 500} {T_END} 0 {T / 100} UIC
.control
run
wrdata {{out}} v(out)
.endc
.end
"""


def last_period(t, v):
    """Average and peak-to-peak of v over the last switching period (trapezoid rule)."""
    k = t >= t[-1] - T
    tt, vv = t[k], v[k]
    return np.trapezoid(vv, tt) / (tt[-1] - tt[0]), float(np.ptp(vv))


def ngspice():
    exe = shutil.which("ngspice")
    if exe is None:
        return None
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "out.txt"
        cir = Path(d) / "boost.cir"
        cir.write_text(NETLIST.replace("{out}", str(out)))
        t0 = time.perf_counter()
        subprocess.run([exe, "-b", str(cir)], capture_output=True, timeout=120)
        wall = time.perf_counter() - t0
        data = np.loadtxt(out)
    return wall, data[:, 0], data[:, 1]


def dynsim_model():
    """The same netlist in dynsim: the switch with ngspice's Ron and Roff, the diode
    piecewise linear (Vf = 28.8 mV and Ron = 1 mOhm: ngspice's diode, N Vt ln(I/Is) + Rs I,
    at the operating current of 4.8 A)."""
    ex = examples.boost(Ron=RON, Roff=ROFF, Vf=0.0288)
    values = {p: {"L": LH, "C": CF, "R": RL, "V_in": VIN}[p.name] for p in ex.values}
    return ex.net.state_space(outputs=["out.v"]), ex.s, values


def ideal_model():
    """The same with ideal open elements (Roff = inf: a netlist per mode, modes.py), the
    conducting ones as above."""
    ex = examples.boost(Ron=RON, Vf=0.0288)
    values = {p: {"L": LH, "C": CF, "R": RL, "V_in": VIN}[p.name] for p in ex.values}
    return ex.net.state_space(outputs=["out.v"]), ex.s, values


def timed(model, s, values):
    opts = dict(x0={"L.i": 0.0, "C.v": 0.0}, rtol=1e-8, atol=1e-10, params=values,
                inputs={s: ds.signals.pulse(1.0, period=T, duty=D)})
    model.simulate(T_END, **opts)  # compile (or load) once
    best, loop, res = np.inf, np.inf, None
    for _ in range(5):
        t0 = time.perf_counter()
        res = model.simulate(T_END, **opts)
        best = min(best, time.perf_counter() - t0)
        loop = min(loop, res.stats["integration_time"])
    return best, loop, res


def main() -> None:
    print("boost converter against ngspice: 400 periods at 20 kHz, D = 0.5, 20 ms")
    best, loop, res = timed(*dynsim_model())
    best_i, _, res_i = timed(*ideal_model())
    avg, rip = last_period(res.t, res["out.v"])
    avg_i, rip_i = last_period(res_i.t, res_i["out.v"])
    print(f"{'path':34} | {'time':>9} | {'avg v_out':>10} | {'ripple':>8} | ngspice / this")
    print("-" * 82)
    ng = ngspice()
    if ng is None:
        print("ngspice: not available (apt-get install ngspice)")
        print(f"{'dynsim simulate() end to end':34} | {best * 1e3:7.1f} ms | {avg:10.5f} | "
              f"{rip:8.5f} |")
        return
    wall, tn, vn = ng
    avg_n, rip_n = last_period(tn, vn)
    print(f"{'ngspice -b (tran, SW + D models)':34} | {wall * 1e3:7.1f} ms | {avg_n:10.5f} | "
          f"{rip_n:8.5f} | 1.0x")
    print(f"{'dynsim simulate() end to end':34} | {best * 1e3:7.1f} ms | {avg:10.5f} | "
          f"{rip:8.5f} | {wall / best:.1f}x  (target >= 10x)")
    print(f"{'dynsim, compiled loop alone':34} | {loop * 1e3:7.1f} ms | {'':10} | {'':8} | "
          f"{wall / loop:.1f}x")
    print(f"{'dynsim, ideal open elements':34} | {best_i * 1e3:7.1f} ms | {avg_i:10.5f} | "
          f"{rip_i:8.5f} | {wall / best_i:.1f}x")
    print(f"ideal open elements: average differs by {abs(avg_i - avg_n) / avg_n:.2%}, ripple "
          f"by {abs(rip_i - rip_n) / rip_n:.2%}")
    print(f"average output differs by {abs(avg - avg_n) / avg_n:.2%}, ripple by "
          f"{abs(rip - rip_n) / rip_n:.2%} (target 0.5 %); anchor: ngspice 0.31-0.45 s for "
          f"20 ms at 20 kHz; dynsim {res.stats['steps']} steps, {len(res.switches)} switches")


if __name__ == "__main__":
    main()
