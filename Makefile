# The two set-up commands of the README. Each creates .venv on a fresh machine.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python

.PHONY: demo test test-slow lint bench clean screenshots

$(VENV)/.base:
	$(PYTHON) -m venv $(VENV)
	touch $@

$(VENV)/.installed: pyproject.toml $(VENV)/.base
	$(PY) -m pip install -q -e ".[plot]"
	touch $@

$(VENV)/.installed-dev: pyproject.toml $(VENV)/.base
	$(PY) -m pip install -q -e ".[dev,control,plot]"
	touch $@ $(VENV)/.installed

demo: $(VENV)/.installed
	$(PY) -m dynsim.demo
	$(PY) -m dynsim report examples/pendulum.toml -o report.html

# the report and the example notebook, executed (nbconvert), rendered in headless Chromium;
# Debian's chromium and libjs-mathjax (MathJax 2.7, for the notebook's LaTeX offline) are
# installed when missing
MATHJAX := /usr/share/javascript/mathjax/MathJax.js
CHROME  := chromium --headless --no-sandbox --disable-gpu --allow-file-access-from-files
screenshots: $(VENV)/.installed
	$(PY) -m pip install -q -e ".[plot,screenshots]"
	command -v chromium >/dev/null 2>&1 || apt-get install -y -q chromium >/dev/null
	test -f $(MATHJAX) || apt-get install -y -q libjs-mathjax >/dev/null
	mkdir -p build
	$(PY) -m dynsim report examples/pendulum.toml -o build/report.html
	$(CHROME) --window-size=1100,4000 --screenshot=build/report.png build/report.html
	$(PY) -m jupyter nbconvert --to html --execute examples/notebook.ipynb --output-dir build \
	  --HTMLExporter.mathjax_url="file://$(MATHJAX)?config=TeX-AMS_CHTML"
	$(CHROME) --window-size=1000,5200 --virtual-time-budget=20000 \
	  --screenshot=build/notebook.png build/notebook.html
	@echo "screenshots: build/report.png build/notebook.png"

lint: $(VENV)/.installed-dev
	$(PY) -m ruff check src tests benchmarks examples

# the suite in parallel (pytest-xdist); the reference runs marked slow
# (long simulations, subprocess builds, whole review reproducers) are `make test-slow`,
# which CI (.ci/run) runs after it
# one worker a core and one more: a worker waiting on its C compiler's start or on the
# disk leaves its core to the extra one (on 2 cores: 227 s with 3 workers, 235-279 s with 2)
WORKERS := $(shell $(PYTHON) -c "import os; print((os.cpu_count() or 1) + 1)")

test: $(VENV)/.installed-dev lint
	$(PY) -m pytest -q -n $(WORKERS) -m "not slow"

test-slow: $(VENV)/.installed-dev
	$(PY) -m pytest -q -n $(WORKERS) -m slow || test $$? -eq 5  # 5: no test is marked slow

bench: $(VENV)/.installed-dev
	$(PY) -m pip install -q -e ".[dev,control,bench]"
	$(PY) benchmarks/bench_import.py
	$(PY) benchmarks/bench_derive.py
	$(PY) benchmarks/bench_linearize.py
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_overhead.py
	$(PY) benchmarks/bench_network.py 100 1000
	$(PY) benchmarks/bench_stiff.py
	$(PY) benchmarks/bench_auto.py
	$(PY) benchmarks/bench_hybrid.py
	$(PY) benchmarks/bench_scale.py 10 100 200 400 1000
	$(PY) benchmarks/bench_scale.py --ladder 100 200 500
	$(PY) benchmarks/bench_scale.py --stiff 100 1000
	$(PY) benchmarks/bench_scale.py --expm 10 100 1000
	$(PY) benchmarks/bench_scale.py --star 100 1000
	$(PY) benchmarks/bench_control.py
	$(PY) benchmarks/bench_pendulum.py 10 20 30 40
	$(PY) benchmarks/bench_sweep.py
	$(PY) benchmarks/bench_cluster.py
	$(PY) benchmarks/bench_cluster.py --store
	$(PY) benchmarks/bench_fit.py
	$(PY) benchmarks/bench_symplectic.py
	$(PY) benchmarks/bench_bodies.py
	command -v ngspice >/dev/null 2>&1 || apt-get install -y -q ngspice >/dev/null 2>&1 \
		|| echo "ngspice could not be installed: bench_converter prints dynsim alone"
	$(PY) benchmarks/bench_converter.py
	$(PY) benchmarks/bench_first.py

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
