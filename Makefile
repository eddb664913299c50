# drivelab: `make demo` and `make test` set up .venv from nothing, then run.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= out/demo

.PHONY: setup demo test test-slow bench wheel-check clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# The constraints file pins the CPU build of torch on this kind of machine.
	$(PY) -m pip install --quiet -c constraints.txt -e ".[dev,bench,ray,human,udacity]"
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m drivelab.cli tracks --style circuit --track-seed 1000 --out $(OUT)/track.png
	$(PY) -m drivelab.cli drive expert --style circuit --track-seed 1000 --steps 2000 \
		--video $(OUT)/expert_circuit.mp4 --plot $(OUT)/expert_circuit.png
	# every method on the same circuits and suite (resumes if interrupted; a finished run is kept)
	$(PY) -m drivelab.cli study configs/studies/quick.yaml --out $(OUT)/quick
	@echo "demo outputs in $(OUT)/; the comparison report: $(OUT)/quick/report.html"

test: $(STAMP)
	# the report test opens report.html in headless Chromium: install it where we may (else it skips)
	command -v chromium >/dev/null || (test "$$(id -u)" = 0 && command -v apt-get >/dev/null && \
		{ apt-get update -qq >/dev/null 2>&1; DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
		--no-install-recommends chromium >/dev/null; }) || \
		echo "chromium not installed: the browser check of the study report will be skipped"
	# one worker per core: most of a test's time is one-threaded (start-up, pictures, small rollouts)
	$(PY) -m pytest -q -n auto

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

# The wheel alone: build it, install it into a fresh virtualenv (no checkout on its path)
# and run a drive and a shipped study's plan from it.
WHEEL := build/wheel-check
wheel-check: $(STAMP)
	rm -rf $(WHEEL) && mkdir -p $(WHEEL)
	$(PY) -m pip wheel --quiet --no-deps -w $(WHEEL) .
	$(PYTHON) -m venv $(WHEEL)/venv
	$(WHEEL)/venv/bin/pip install --quiet -c constraints.txt $(WHEEL)/drivelab-*.whl
	cd $(WHEEL) && venv/bin/python -c "import drivelab, sys; assert 'site-packages' in drivelab.__file__, drivelab.__file__"
	cd $(WHEEL) && venv/bin/drivelab drive expert --steps 40 --json > drive.json
	cd $(WHEEL) && venv/bin/drivelab study quick --out quick --dry-run > /dev/null
	@echo "wheel-check: the wheel installs alone, drives, and finds its shipped studies"

bench: $(STAMP)
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_bank.py
	$(PY) benchmarks/bench_population.py
	$(PY) benchmarks/bench_bc.py
	$(PY) benchmarks/bench_serve.py
	$(PY) benchmarks/bench_ddqn.py
	$(PY) benchmarks/bench_ddqn.py --workload camera --threads 2
	$(PY) benchmarks/bench_neat.py
	$(PY) benchmarks/bench_agbc.py
	$(PY) benchmarks/bench_seed002_calibration.py

clean:
	rm -rf $(VENV) out .pytest_cache
