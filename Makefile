# The two set-up commands of the README. Each creates .venv if needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test check lint typecheck pytest bench docs clean

# the packages by uv (from PyPI, installed by pip into the venv): 14 s from a cold cache
# against pip's 44 s (it downloads and unpacks one package after another), the same
# versions; pip alone where uv cannot be had. Neither byte-compiles the 1.1 GB (pip's doing
# so cost 28 s more); Python compiles what a run imports, once (TEST_ENV below)
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	($(BIN)/python -m pip install --quiet uv && \
	  $(BIN)/uv pip install --quiet --python $(BIN)/python -e '.[test]') || \
	  $(BIN)/python -m pip install --quiet --no-compile -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/odokit demo --force

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks tools examples research
	$(BIN)/ruff format --check src tests benchmarks tools examples research

typecheck: $(STAMP)
	$(BIN)/mypy

# on pytest-xdist's workers, one per core; tests sharing a computation on one worker, in
# the order tests/conftest.py gives (longest first), not xdist's (largest group first)
XDIST := -n auto --dist loadgroup --no-loadscope-reorder
# the tests' environment: one BLAS thread per worker (the workers already take every core,
# and OpenBLAS's threads spin while they wait: 1,137 s of CPU for the suite with them, 684 s
# without); and bytecode written (with PYTHONDONTWRITEBYTECODE set, as on this machine, each
# of the tests' hundreds of processes compiled numpy, scipy and odokit anew: `import numpy`
# 0.56 s instead of 0.14, a small command 0.97 s instead of 0.45)
TEST_ENV := OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONDONTWRITEBYTECODE=
PYTEST := $(TEST_ENV) $(BIN)/python -m pytest $(XDIST)

pytest: $(STAMP)
	$(PYTEST)

# everything, as CI runs it: mypy at the lowest priority beside pytest (it takes the
# moments the tests leave a core idle, and finishes after them at worst), then both
# outcomes; the same for the developer's loop below
BESIDE_MYPY = nice -n 19 $(BIN)/mypy & types=$$!; $(PYTEST)

test: lint $(STAMP)
	$(BESIDE_MYPY); tests=$$?; wait $$types; types=$$?; [ $$tests -eq 0 ] && [ $$types -eq 0 ]

# the developer's loop: lint, types and the tests without the long statistical studies
# (`slow`) and the documents' commands run end to end (`documents`), under 3 minutes
check: lint $(STAMP)
	$(BESIDE_MYPY) -m "not slow and not documents" -q; tests=$$?; wait $$types; \
	  types=$$?; [ $$tests -eq 0 ] && [ $$types -eq 0 ]

docs: $(STAMP)
	$(BIN)/mkdocs build --strict --site-dir site

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	$(BIN)/python benchmarks/bench_dead_reckon.py
	$(BIN)/python benchmarks/bench_engine.py
	$(BIN)/python benchmarks/bench_online.py
	$(BIN)/python benchmarks/bench_filter.py
	$(BIN)/python benchmarks/bench_classical.py
	$(BIN)/python benchmarks/bench_startup.py
	$(BIN)/python benchmarks/bench_montecarlo.py
	$(BIN)/python benchmarks/bench_kelly.py
	$(BIN)/python benchmarks/bench_exact.py
	$(BIN)/python benchmarks/bench_node.py
	$(BIN)/python benchmarks/bench_drives.py

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
