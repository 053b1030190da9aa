# pickplace — one target per stage. `make demo` and `make test` set themselves up from nothing.
PY      := .venv/bin/python
VENV    := .venv/.installed
PYFLAGS ?=

.PHONY: install demo test lint data bench clean

install: $(VENV)

# The stamp is rebuilt only when pyproject.toml changes, so `make test` stays fast after the first run.
$(VENV): pyproject.toml
	python3.11 -m venv .venv
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(VENV)

demo: $(VENV)
	$(PY) -m pickplace.demo $(PYFLAGS)

test: $(VENV)
	$(PY) -m ruff check pickplace tests benchmarks
	$(PY) -m pytest

lint: $(VENV)
	$(PY) -m ruff check pickplace tests benchmarks

# The built-in synthetic workspace, plus a montage and an annotated scene to look at.
data: $(VENV)
	$(PY) -m pickplace.data.synth $(PYFLAGS)
	$(PY) -m pickplace.data.preview root=data/synthetic out=data/synthetic/preview

bench: $(VENV)
	$(PY) benchmarks/synth.py

clean:
	rm -rf data/synthetic experiments/runs outputs multirun .pytest_cache .ruff_cache
