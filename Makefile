# Two commands for a fresh machine with Python 3.11 and pip:
#   make demo   - set up .venv, then run the thesis step and sine in closed loop
#   make test   - set up .venv, then run the whole test suite
#   make docs   - build the documentation site into docs/_build/html
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export NUMBA_CACHE_DIR := $(CURDIR)/.numba_cache
export MPLBACKEND := Agg

.PHONY: demo test install bench docs clean

install: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/hydraulic-demo --json --plots demo_output --graph
	$(BIN)/hydraulic-demo --close-the-loop valve_null_bias --sigma1 300 --out demo_output/close_the_loop

test: $(STAMP)
	$(BIN)/python -m pytest -q -rR -n 2 --dist loadfile -m "not serial" test
	$(BIN)/python -m pytest -q -rR -m serial test

bench: $(STAMP)
	$(BIN)/hydraulic-bench sim --json

# the documentation site (warnings are errors): open docs/_build/html/index.html
docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html

clean:
	rm -rf $(VENV) .numba_cache build install log demo_output docs/_build
