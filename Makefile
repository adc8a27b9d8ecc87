# Two commands on a fresh machine: `make demo` (main job) and `make test` (test suite).
# Both create the virtual environment on first use.
PYTHON ?= python3.11
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= runs/paper

.PHONY: venv demo experiment test lint bench clean

$(BIN)/usv: requirements/lock.txt setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade "pip>=24"
	$(BIN)/python -m pip install --quiet -r requirements/lock.txt
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $@

venv: $(BIN)/usv

demo: venv
	$(BIN)/usv experiment config/scenarios/paper.yaml --out $(OUT)

experiment: demo

test: venv
	$(BIN)/ruff check usv_control usv_sim usv_msgs_py test bench launch
	$(BIN)/python -m pytest -q test

bench: venv
	$(BIN)/python bench/bench_core.py

clean:
	rm -rf $(VENV) build install log *.egg-info
