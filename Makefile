# Set-up and the two everyday commands. `make demo` runs the main job, `make test` the tests;
# both create the virtual environment and install everything on first use.
VENV ?= .venv
PYTHON ?= python3
PY := $(VENV)/bin/python
# One intra-op thread per process: steadier timings on small CPU machines; pytest-xdist
# runs one worker per core instead.
export OMP_NUM_THREADS ?= 1

.PHONY: setup test test-long demo lint bench clean

setup: $(VENV)/.installed

# pip -qq prints errors only: with one -q it still relays what the build backend prints as
# warnings, such as setuptools' notice on every editable install (nothing to act on).
PIP := $(PY) -m pip install -qq

$(VENV)/.installed: pyproject.toml constraints.txt examples/duffing/pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) --upgrade pip
	# The CPU wheel first, so nothing later can pull a CUDA build of torch.
	$(PIP) -c constraints.txt "torch==2.13.0"
	$(PIP) -c constraints.txt -e ".[jax,dask,dev]"
	# The example third-party plugin, installed as any outside package would be.
	$(PIP) -c constraints.txt -e examples/duffing
	# Chromium for the browser test of the HTML results page (tests/test_html_browser.py),
	# from the system's packages (Debian) when it is missing; sudo only when not root.
	command -v chromium >/dev/null || { SUDO=$$([ "$$(id -u)" -eq 0 ] || echo sudo); \
		$$SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
		$$SUDO env DEBIAN_FRONTEND=noninteractive \
			apt-get install -y -qq --no-install-recommends chromium; }
	touch $@

test: setup
	$(PY) -m pytest -n 2 --durations=25

# The tests marked `long` (end-to-end smoke runs of whole tools), which the default suite
# leaves out to stay short; CI runs them after `make test`.
test-long: setup
	$(PY) -m pytest -n 2 -m long --durations=5

demo: setup
	$(VENV)/bin/phbench list
	$(VENV)/bin/phbench sweep configs/quick.yaml
	$(VENV)/bin/phbench summary results/quick
	$(VENV)/bin/phbench plot results/quick
	$(VENV)/bin/phbench report results/quick

# ruff, then the import contract of pyproject.toml's [tool.importlinter] (from the root:
# examples.duffing is found as a folder here).
lint: setup
	$(VENV)/bin/ruff check phbench plugins tests benchmarks examples
	$(VENV)/bin/ruff format --check phbench plugins tests benchmarks examples
	$(VENV)/bin/lint-imports --no-cache

# The performance suite (benchmarks/suite.py), with torchdyn installed as the peer; writes
# benchmarks/results/<date>-<host>.{csv,md} and one file pair per benchmark.
bench: setup
	$(PIP) -c constraints.txt -e ".[peer]"
	$(PY) -m pip uninstall --quiet --yes torchvision
	$(PY) -m benchmarks.suite

clean:
	rm -rf $(VENV) .pytest_cache
