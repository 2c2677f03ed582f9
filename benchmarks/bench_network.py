"""A chain of N masses as a netlist, to its first result, against the same equations in
plain SymPy (issue 26 item 4).

dynsim: ``examples.mass_chain(N)`` (m = 1, k = 100, c = 0.5, F = 1 on the last mass),
netlist -> state_space -> first ``simulate`` (10 s, RK45, rtol 1e-6, atol 1e-9) in a fresh
process whose model cache holds only the shared runtime (built once per installation).
The anchor, in a fresh process too: the same equations written per mass with SymPy
symbols, ``lambdify`` and SciPy's ``solve_ivp`` (RK45, same tolerances). Both final
positions are compared with DOP853 at rtol 1e-12 on the sparse matrix. Targets: dynsim
faster than the anchor at every N, and its time growing at most as N^1.1.

Run: .venv/bin/python benchmarks/bench_network.py [N ...]   (default 100 1000)
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from _common import ROOT, fmt, machine

_DYNSIM = """
import json, sys, time
import numpy as np
from dynsim import examples
n = int(sys.argv[1])
t0 = time.perf_counter()
ex = examples.mass_chain(n)
ss = ex.net.state_space()
t1 = time.perf_counter()
res = ss.simulate(10.0, x0={x: 0.0 for x in ss.state_names}, params=ex.values,
                  inputs={ss.inputs[0]: 1.0}, method="RK45", rtol=1e-6, atol=1e-9,
                  t_eval=[10.0])
t2 = time.perf_counter()
names = list(ss.state_names)
final = [float(res.states[-1][names.index(f"x{i}")]) for i in range(1, n + 1)]
print(json.dumps({"derive": t1 - t0, "simulate": t2 - t1, "total": t2 - t0, "x": final}))
"""
_SYMPY = """
import json, sys, time
import numpy as np
import scipy.sparse as sps
import sympy as sp
from scipy.integrate import solve_ivp
n = int(sys.argv[1])
t0 = time.perf_counter()
x = sp.symbols(f"x1:{n + 1}")
v = sp.symbols(f"v1:{n + 1}")
m, k, c, F = sp.symbols("m k c F", positive=True)
rhs = list(v)
for i in range(n):
    xl, vl = (x[i - 1], v[i - 1]) if i > 0 else (0, 0)
    f = -k * (x[i] - xl) - c * (v[i] - vl)
    f += k * (x[i + 1] - x[i]) + c * (v[i + 1] - v[i]) if i < n - 1 else F
    rhs.append(f / m)
fn = sp.lambdify([x + v, (m, k, c, F)], rhs, "numpy")
sol = solve_ivp(lambda t, y: np.array(fn(y, (1.0, 100.0, 0.5, 1.0))), (0, 10), np.zeros(2 * n),
                method="RK45", rtol=1e-6, atol=1e-9, t_eval=[10.0])
total = time.perf_counter() - t0
main = np.r_[np.full(n - 1, 2.0), 1.0]
T = sps.diags([main, -np.ones(n - 1), -np.ones(n - 1)], [0, -1, 1], format="csr")
A = sps.bmat([[None, sps.identity(n)], [-100.0 * T, -0.5 * T]], format="csr")
b = np.zeros(2 * n)
b[-1] = 1.0
ref = solve_ivp(lambda t, y: A @ y + b, (0, 10), np.zeros(2 * n), method="DOP853",
                rtol=1e-12, atol=1e-14, t_eval=[10.0]).y[:n, -1]
print(json.dumps({"total": total, "x": sol.y[:n, -1].tolist(), "ref": ref.tolist()}))
"""


def _run(code: str, n: int, env: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", code, str(n)], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(sizes=(100, 1000)) -> None:
    installed = Path(tempfile.mkdtemp(prefix="dynsim-bench-net-"))
    env = {**os.environ, "DYNSIM_CACHE": str(installed), "PYTHONPATH": str(ROOT / "src")}
    _run(_DYNSIM, 2, env)  # the shared runtime, once per installation
    rows = []
    try:
        for n in sizes:
            fresh = Path(tempfile.mkdtemp(prefix="dynsim-bench-net-"))
            for f in installed.glob("runtime_*"):
                shutil.copy2(f, fresh / f.name)
            ours = _run(_DYNSIM, n, {**env, "DYNSIM_CACHE": str(fresh)})
            shutil.rmtree(fresh, ignore_errors=True)
            anchor = _run(_SYMPY, n, env)
            err = max(abs(a - r) for a, r in zip(ours["x"], anchor["ref"], strict=True))
            err_a = max(abs(a - r) for a, r in zip(anchor["x"], anchor["ref"], strict=True))
            rows.append((n, ours, anchor, err, err_a))
    finally:
        shutil.rmtree(installed, ignore_errors=True)
    print(f"# bench_network.py: {machine()}, a fresh process per run")
    print("| N | dynsim: derive | simulate (generate, compile, run) | total | plain SymPy + "
          "lambdify + solve_ivp | dynsim / SymPy | growth of dynsim's total | max error "
          "(dynsim, SymPy) |")
    print("|---|---|---|---|---|---|---|---|")
    for i, (n, ours, anchor, err, err_a) in enumerate(rows):
        growth = "-"
        if i:
            prev_n, prev = rows[i - 1][0], rows[i - 1][1]["total"]
            growth = f"N^{math.log(ours['total'] / prev) / math.log(n / prev_n):.2f}"
        print(f"| {n} | {fmt(ours['derive'])} | {fmt(ours['simulate'])} | {fmt(ours['total'])} "
              f"| {fmt(anchor['total'])} | {ours['total'] / anchor['total']:.2f}x | {growth} | "
              f"{err:.1e}, {err_a:.1e} |")


if __name__ == "__main__":
    main(tuple(int(a) for a in sys.argv[1:]) or (100, 1000))
