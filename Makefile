# drivelab: `make demo` and `make test` set up .venv from nothing, then run.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= out/demo

.PHONY: setup demo test test-slow bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# The constraints file pins the CPU build of torch on this kind of machine.
	$(PY) -m pip install --quiet -c constraints.txt -e ".[dev,bench,ray,human,udacity]"
	touch $(STAMP)

demo: $(STAMP)
	@echo "removing the previous demo run $(OUT)/es_rays (if any), to train it afresh"
	rm -rf $(OUT)/es_rays
	$(PY) -m drivelab.cli tracks --style road --track-seed 2000 --out $(OUT)/track.png
	$(PY) -m drivelab.cli drive expert --style road --track-seed 2000 --steps 3000 \
		--video $(OUT)/expert_road.mp4 --plot $(OUT)/expert_road.png
	$(PY) -m drivelab.cli eval expert --suite seed001 --out $(OUT)/eval_expert_seed001
	$(PY) -m drivelab.cli train es --preset rays --budget-steps 1000000 --out $(OUT)/es_rays --eval-videos
	@echo "demo outputs in $(OUT)/"

test: $(STAMP)
	$(PY) -m pytest -q

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

bench: $(STAMP)
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_bank.py
	$(PY) benchmarks/bench_population.py
	$(PY) benchmarks/bench_bc.py
	$(PY) benchmarks/bench_serve.py
	$(PY) benchmarks/bench_ddqn.py
	$(PY) benchmarks/bench_seed002_calibration.py

clean:
	rm -rf $(VENV) out .pytest_cache
