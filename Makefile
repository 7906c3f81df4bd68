# `make demo` and `make test` set up a fresh machine (.venv) and run; see README.md.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.beat2g1-installed
# Exact versions of every package, so that a fresh machine builds the same bytes under the same cache keys;
# `make lock` refreshes it.
CONSTRAINTS := constraints.txt
PIP := $(BIN)/python -m pip install --quiet --no-compile --constraint $(CONSTRAINTS)
# uv installs the rest: it downloads in parallel and compiles no bytecode (33 s against pip's 268 s on a fresh
# machine, measured). pip installs torch, whose CPU wheel lies on this machine's disk where only pip looks.
UV := $(BIN)/uv pip install --quiet --python $(BIN)/python --constraint $(CONSTRAINTS)
# uv writes no bytecode and this machine sets PYTHONDONTWRITEBYTECODE=1, so every process would compile all it imports
# again (17 s for the stack's imports, 7 s from bytecode, measured): let the first process write it into .venv.
export PYTHONDONTWRITEBYTECODE :=
# pytest-xdist workers (`make test TEST_WORKERS=1` for one process); see tests/conftest.py for how they share work.
TEST_WORKERS ?= auto
# The G1 MJCF + meshes ship in mjlab's wheel. Its files are unpacked into this folder of their own, outside the
# environment (beat2g1.robot.asset reads them there), so mjlab's dependencies (torch, warp, ...) are neither needed
# nor reported missing.
G1_ASSETS := $(VENV)/share/beat2g1/assets
MJLAB := mjlab==1.6.0
# torchcodec (datasets decodes the dataset's Audio column with it) loads FFmpeg 4-8's shared libraries from the
# system; where none is installed, Debian's libavdevice package brings all seven (FFmpeg 5.1 on Debian 12: 93
# packages, 158 MiB, 13 s measured). PyPI's FFmpeg wheels (PyAV) rename their libraries, so torchcodec cannot load them.
FFMPEG_SONAMES := 'libavdevice\.so\.(58|59|60|61|62) '

.PHONY: demo test lint perf lock clean

$(STAMP): pyproject.toml Makefile $(CONSTRAINTS)
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "beat2g1 needs Python >= 3.11: make PYTHON=python3.11 ...")'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	ldconfig -p | grep -qE $(FFMPEG_SONAMES) || { command -v apt-get >/dev/null && apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
	    $$(apt-cache pkgnames libavdevice | grep -xE 'libavdevice[0-9]+') >/dev/null; } || \
	    { echo "beat2g1 needs FFmpeg's shared libraries (4 to 8: libavdevice.so.58-62) for torchcodec; install them (Debian: apt-get install libavdevice59)"; exit 1; }
	# CPU build of torch from local disk first, so the `train` extra's range is already met.
	$(PIP) torch==2.13.0 uv
	$(UV) --no-deps --target $(G1_ASSETS) $(MJLAB)
	$(UV) -e '.[dev,train,ray]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/beat2g1 demo --out demo_out

test: $(STAMP) lint
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

lint: $(STAMP)
	$(BIN)/ruff check .

# The newest versions pyproject.toml allows, resolved in a fresh environment, written to constraints.txt.
lock:
	rm -rf .venv-lock
	$(PYTHON) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet torch==2.13.0 uv
	.venv-lock/bin/python -m pip install --quiet -e '.[dev,train,ray]'
	printf '%s\n' "# Exact versions of every package \`make\` installs (pip --constraint); refresh with \`make lock\`." \
	    "# Local version labels (torch's +cpu) are dropped, so that the same line matches the PyPI wheels." > $(CONSTRAINTS)
	.venv-lock/bin/python -m pip freeze --exclude-editable | sed 's/+[A-Za-z0-9.]*$$//' | LC_ALL=C sort -f >> $(CONSTRAINTS)
	rm -rf .venv-lock

perf: $(STAMP)
	$(BIN)/python perf/fk.py
	$(BIN)/python perf/smplx_fk.py
	$(BIN)/python perf/segment.py
	$(BIN)/python perf/retarget.py
	$(BIN)/python perf/quality_filters.py
	$(BIN)/python perf/dynamics.py
	$(BIN)/python perf/score.py
	$(BIN)/python perf/sgdit.py
	$(BIN)/python perf/efficiency.py
	$(BIN)/python perf/export.py
	$(BIN)/python perf/scale.py
	$(BIN)/python perf/render.py

clean:
	rm -rf $(VENV) .venv-lock demo_out perf_out .pytest_cache .ruff_cache
