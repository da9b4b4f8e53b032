# Fresh machine: only python3.11 and make are needed. Each target sets up what it needs.
PYTHON ?= python3.11
UV_VERSION := 0.13.8
BOOT := .bootstrap
UV := $(BOOT)/bin/uv
VENV := .venv
export UV_PYTHON_DOWNLOADS := never
export UV_PROJECT_ENVIRONMENT := $(VENV)

.PHONY: demo test test-long test-fast lint bench env clean

$(UV):
	$(PYTHON) -m venv $(BOOT)
	$(BOOT)/bin/pip install --quiet uv==$(UV_VERSION)

$(VENV)/.synced: uv.lock pyproject.toml | $(UV)
	$(UV) sync --frozen --python $(PYTHON)
	$(VENV)/bin/cyclebench warmup || echo "cyclebench warmup failed: the kernels compile on first use"  # compile the numba kernels once (cached in __pycache__)
	@touch $@

env: $(VENV)/.synced

demo: env
	$(VENV)/bin/cyclebench demo

test: env  # three workers on two cores: the end-to-end tests wait on subprocesses and servers
	$(VENV)/bin/python -m pytest -n 3 --dist loadgroup --durations=25

test-long: env  # the suite and the long end-to-end tests (CYCLEBENCH_LONG_TESTS=1)
	CYCLEBENCH_LONG_TESTS=1 $(VENV)/bin/python -m pytest -n 3 --dist loadgroup --durations=25

test-fast: env  # the science tests alone (tests/pipelines) and the layout's import contracts
	$(VENV)/bin/python -m pytest -n 2 --dist loadgroup tests/pipelines tests/test_layout.py

lint: env
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports --no-logo
	$(VENV)/bin/python scripts/typecheck.py

bench: env  # on demand, not part of the tests; figures go to docs/benchmarks.md by hand
	$(VENV)/bin/python benchmarks/bench_gearshift.py
	$(VENV)/bin/python benchmarks/bench_captures.py
	$(VENV)/bin/python benchmarks/bench_heat_release.py
	$(VENV)/bin/python benchmarks/bench_demo.py
	$(VENV)/bin/python benchmarks/bench_sql.py

clean:
	rm -rf $(VENV) $(BOOT) warehouse/*/ warehouse/*.duckdb
