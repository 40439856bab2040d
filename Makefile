PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow install clean bench

$(BIN)/python:
	@command -v $(PY) >/dev/null 2>&1 || { echo "need $(PY) on PATH (or run: make PY=python3 ...)"; exit 2; }
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/neuroarm evolve --protocol thesis-multistep --algo cmaes --evals 100000 --seed 0 --out runs/demo --overwrite
	@echo "report: runs/demo/report.md"

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist worksteal src tests

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist worksteal -m slow tests

bench: $(STAMP)
	$(BIN)/neuroarm bench --workload report-reach --workload thesis-multistep-100k

clean:
	rm -rf $(VENV) runs .pytest_cache
