# Two commands on a fresh machine: `make demo` (main job) and `make test` (test suite).
# Both create the virtual environment on first use.
PYTHON ?= python3.11
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= runs/demo
# Discovery never leaves this machine (tests, demo and benchmarks set it too).
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: venv demo experiment test docs lint bench bench-batch bench-dds bench-replay clean

$(BIN)/usv: requirements/lock.txt setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade "pip>=24"
	$(BIN)/python -m pip install --quiet -r requirements/lock.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $@

venv: $(BIN)/usv

# The main job: every controller in lockstep over DDS, recorded to MCAP, analysed from the bags.
demo: venv
	$(BIN)/usv demo config/scenarios/paper.yaml --out $(OUT)

# The same scenario offline (no DDS), with the ablations.
experiment: venv
	$(BIN)/usv experiment config/scenarios/paper.yaml --out runs/paper

test: venv
	$(BIN)/ruff check usv_control usv_sim usv_msgs_py test bench launch
	$(BIN)/python -m pytest -q test

# docs/nodes.md's parameter tables from the nodes' declarations (the suite checks they are current).
docs: venv
	$(BIN)/python -m usv_control.config.doc_tables docs/nodes.md
	$(BIN)/python -m usv_control.viz.layouts

bench: venv
	$(BIN)/python bench/bench_core.py

bench-batch: venv
	$(BIN)/python bench/bench_batch.py

bench-dds: venv
	$(BIN)/python bench/bench_dds.py

bench-replay: venv
	$(BIN)/python bench/bench_replay.py

clean:
	rm -rf $(VENV) build install log *.egg-info
