# Quick start: `make demo` (install + run on the bundled pair), `make test` (install + tests).
VENV ?= .venv
TEST_JOBS ?= 2
SUDO := $(shell [ "$$(id -u)" -eq 0 ] || echo sudo)

.PHONY: setup demo test bench

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	@python3 -c 'import ctypes.util, sys; sys.exit(0 if ctypes.util.find_library("usb-1.0") else 1)' \
	  || ($(SUDO) apt-get update -q && $(SUDO) apt-get install -y -q libusb-1.0-0)
	@[ -x /usr/bin/chromium ] \
	  || ($(SUDO) apt-get update -q && $(SUDO) apt-get install -y -q chromium)   # report.html tests
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $@

# Python may cache bytecode (and pytest its rewritten tests) under __pycache__/, even where the
# environment sets PYTHONDONTWRITEBYTECODE, as this machine does: without the cache every process
# compiles twoview's sources again (~0.2 s each) and every test worker rewrites every test
# module (~3 s).  bench/README.md, bench_startup.py.
unexport PYTHONDONTWRITEBYTECODE

demo: setup
	$(VENV)/bin/twoview run samples/fountain-P11/0004.jpg samples/fountain-P11/0005.jpg \
	  --calib calib/fountain-P11.yaml --out out/fountain-0004__0005

# Two workers (-n 2: the machine's two cores; -n auto takes every core elsewhere), one BLAS
# thread each so the workers do not oversubscribe the cores.  The schedule (--dist loadgroup in
# pyproject's addopts; the longest tests first, module-fixture users together) is in
# tests/conftest.py.
test: setup
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(VENV)/bin/python -m pytest -q -p no:dash -n $(TEST_JOBS)

bench: setup
	$(VENV)/bin/pip install -q -e '.[bench]'     # PoseLib, the peer (bench only)
	OMP_NUM_THREADS=1 $(VENV)/bin/python bench/bench_motion.py
	$(VENV)/bin/python bench/bench_fountain.py
	$(VENV)/bin/python bench/bench_peers.py
	$(VENV)/bin/python bench/bench_correspondences.py
	$(VENV)/bin/python bench/bench_flow_errors.py
	$(VENV)/bin/python bench/bench_planar.py
	$(VENV)/bin/python bench/bench_planar_real.py
	OMP_NUM_THREADS=1 $(VENV)/bin/python bench/bench_planar_synthetic.py
	$(VENV)/bin/python bench/bench_gt_floor.py
	$(VENV)/bin/python bench/bench_calibration_coverage.py
	$(VENV)/bin/python bench/bench_startup.py
	$(VENV)/bin/python bench/bench_batch.py
	$(VENV)/bin/python bench/bench_simulate.py
	$(VENV)/bin/python bench/bench_html.py
