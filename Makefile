# Two commands on a fresh machine:  `make demo`  and  `make test`.
# Both create .venv if it is missing and install joinjax (editable) with the pinned set in
# constraints.txt; re-running is a no-op unless pyproject.toml or constraints.txt changed.
# The `test` extra brings every optional extra the tests check against (reference: Pinocchio,
# report: matplotlib, viz: the Stretch URDF meshes, robots: the JACO2 / TIAGo URDFs); `vlm` the Gemini client.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.joinjax-installed

.PHONY: demo test bench lint wheel clean-venv

$(STAMP): pyproject.toml constraints.txt setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade "pip>=24"
	$(PY) -m pip install -q -c constraints.txt -e ".[test,vlm]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/joinjax demo

# two pytest-xdist workers, one test file each at a time (module fixtures stay in one process),
# the longest files first (tests/conftest.py's RUN_FIRST: --no-loadscope-reorder keeps that order);
# they share the session's compilation cache (tests/conftest.py). TEST_WORKERS=0: one process.
TEST_WORKERS ?= 2
test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder

bench: $(STAMP)
	$(VENV)/bin/joinjax bench-kinematics

# ruff, configured in pyproject.toml ([tool.ruff]); the `dev` extra pins its minor version
lint: $(STAMP)
	$(PY) -m pip install -q "ruff>=0.16,<0.17"
	$(VENV)/bin/ruff check .

# the wheel (configs/, assets/ and the experiments/ scripts ride along as package data)
wheel: $(STAMP)
	$(PY) -m pip wheel --no-deps -w dist .

clean-venv:
	rm -rf $(VENV)
