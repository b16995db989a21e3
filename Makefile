# Two commands on a fresh machine:  `make demo`  and  `make test`.
# Both create .venv if it is missing and install joinjax (editable) with the pinned set in
# constraints.txt; re-running is a no-op unless pyproject.toml or constraints.txt changed.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.joinjax-installed

.PHONY: demo test bench clean-venv

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade "pip>=24"
	$(PY) -m pip install -q -c constraints.txt -e ".[test,vlm]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/joinjax demo

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) experiments/bench_kinematics.py

clean-venv:
	rm -rf $(VENV)
