# Two entry points on a fresh machine: `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench docs clean

# --no-compile: the modules are byte-compiled when first imported (a fraction of the
# installed ones), not all of them one by one at install time
$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --no-compile --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --no-compile -e ".[test,bench,dask,hils,rl,docs]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m workbench demo --out demo_out

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --no-loadscope-reorder --durations=20

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python -m workbench bench

# the documentation site in site/: API reference and the notebooks executed at build time
docs: $(STAMP)
	WORKBENCH_DOCS_EXECUTE=true $(BIN)/mkdocs build --strict

clean:
	rm -rf $(VENV) demo_out site
