# pglab: `make setup` once, then `make report` (the main job) or `make test`; `make student` for the labs' student editions.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
SCALE ?= $(or $(PGLAB_SCALE),default)
NOTEBOOKS := $(wildcard labs/*.py replications/*.py)

.PHONY: setup test test-fast report sync lint format bench constraints clean student

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -c constraints.txt -e ".[dev]"
	$(PY) -m ipykernel install --sys-prefix --name pglab --display-name "Python (pglab)" > /dev/null
	@command -v chromium > /dev/null || echo "note: tests/test_browser.py needs Debian's chromium" \
		"(sudo apt-get install -y chromium; .ci/run installs it); without it that test skips"
	touch $@

test: setup
	$(PY) -m pytest

test-fast: setup
	$(PY) -m pytest -m "not slow and not notebook"

report: setup
	$(VENV)/bin/pglab report --scale $(SCALE)

sync: setup
	$(VENV)/bin/jupytext --update --to ipynb $(NOTEBOOKS)

lint: setup
	$(VENV)/bin/ruff check src tests benchmarks labs replications
	$(VENV)/bin/ruff format --check src tests benchmarks

format: setup
	$(VENV)/bin/ruff format src tests benchmarks
	$(VENV)/bin/ruff check --fix src tests benchmarks

bench: setup
	$(PY) benchmarks/reinforce_throughput.py
	$(PY) benchmarks/ppo_speed.py
	$(PY) benchmarks/actor_critic_throughput.py
	$(PY) benchmarks/offpolicy_control_throughput.py

constraints:
	$(PY) -m pip freeze --exclude-editable | grep -v '^pglab' > constraints.txt

clean:
	rm -rf build .pytest_cache

student: setup
	$(PY) -m pglab.student --out build/student $(wildcard labs/*.py)
