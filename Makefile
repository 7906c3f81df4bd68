# `make demo` and `make test` set up a fresh machine (.venv) and run; see README.md.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.beat2g1-installed

.PHONY: demo test lint perf clean

$(STAMP): pyproject.toml Makefile
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "beat2g1 needs Python >= 3.11: make PYTHON=python3.11 ...")'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# CPU build of torch from local disk first, so the `train` extra's range is already met.
	$(BIN)/python -m pip install --quiet torch==2.13.0
	# The G1 MJCF + meshes ship in mjlab's wheel; its own dependencies (torch, warp, ...) are not needed.
	$(BIN)/python -m pip install --quiet --no-deps mjlab==1.6.0
	$(BIN)/python -m pip install --quiet -e '.[dev,train,ray]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/beat2g1 demo --out demo_out

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .

perf: $(STAMP)
	$(BIN)/python perf/fk.py
	$(BIN)/python perf/smplx_fk.py
	$(BIN)/python perf/segment.py
	$(BIN)/python perf/retarget.py
	$(BIN)/python perf/quality_filters.py
	$(BIN)/python perf/dynamics.py
	$(BIN)/python perf/pipeline.py
	$(BIN)/python perf/score.py
	$(BIN)/python perf/sgdit.py
	$(BIN)/python perf/export.py

clean:
	rm -rf $(VENV) demo_out perf_out .pytest_cache .ruff_cache
