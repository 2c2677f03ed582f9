"""Import time: ``import dynsim`` against ``import sympy`` (issue 26 item 5: <= 1.3x).

Each figure is the median wall time of fresh Python processes (``python -c ...``), in
alternation so that the machine's drift falls on both alike: ``import sympy`` (the anchor),
``import dynsim``, and the first use of its stages (``ds.StateSpace``, which loads the
derivation and analysis stages; ``ds.simulate``, which adds the compiled runner's Python
side, SciPy and NumPy).

Run: .venv/bin/python benchmarks/bench_import.py [runs]   (default 15 runs each)
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

from _common import fmt, machine

CASES = {
    "import sympy (anchor)": "import sympy",
    "import dynsim": "import dynsim",
    "import dynsim; ds.StateSpace": "import dynsim as ds; ds.StateSpace",
    "import dynsim; ds.simulate": "import dynsim as ds; ds.simulate",
    "python alone": "pass",
}
TARGET = 1.3


def wall(code: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - t0


def main(runs: int = 15) -> None:
    times: dict[str, list[float]] = {k: [] for k in CASES}
    for _ in range(runs):
        for name, code in CASES.items():
            times[name].append(wall(code))
    med = {k: statistics.median(v) for k, v in times.items()}
    anchor = med["import sympy (anchor)"]
    print(f"# bench_import.py: {machine()}, median of {runs} fresh processes each")
    print("| what | median | / import sympy | target |")
    print("|---|---|---|---|")
    for name in CASES:
        target = f"<= {TARGET}x" if name == "import dynsim" else "-"
        print(f"| {name} | {fmt(med[name])} | {med[name] / anchor:.2f}x | {target} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 15)
