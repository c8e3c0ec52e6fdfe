# The README's commands. `make demo` and `make test` each install what is missing first.
# Everything Python runs in a virtual environment ($(VENV)), made from Debian's own interpreter
# where there is one: that interpreter is externally managed (PEP 668), so pip may not install
# into it, and a venv keeps the project's packages apart from the system's on any machine.
PYTHON  ?= $(shell [ -x /usr/bin/python3 ] && echo /usr/bin/python3 || echo python3)
VENV    ?= .venv
PY      := $(abspath $(VENV))/bin/python
BUILD   ?= build
JOBS    ?= 2
APT_PKGS = libsundials-dev libeigen3-dev libsuitesparse-dev python3 python3-dev python3-venv python3-pip
PIP_PKGS = "scikit-build-core>=0.9" "pybind11>=2.11" "numpy>=1.22" "scipy>=1.9" pytest hypothesis \
           matplotlib "dask[distributed]>=2023.1"
SUDO    := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: deps build ctest install pytest test test-sanitize demo bench clean docs mutation

# System libraries (Debian 12) and the Python tools the build and the tests use.
deps:
	@missing=""; for p in $(APT_PKGS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	command -v cmake >/dev/null 2>&1 || missing="$$missing cmake"; \
	command -v g++ >/dev/null 2>&1 || missing="$$missing g++"; \
	if [ -n "$$missing" ]; then echo "apt-get install$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; fi
	@[ -x $(PY) ] || { echo "creating the virtual environment $(VENV) from $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	@$(PY) -c "import scikit_build_core, pybind11, numpy, scipy, pytest, hypothesis, matplotlib, distributed" 2>/dev/null || \
	  { $(PY) -m pip install -q --upgrade pip && $(PY) -m pip install -q $(PIP_PKGS); }

# Plain CMake route: core library, ctest executables, and the extension next to a copy of the
# Python sources in $(BUILD)/python (PYTHONPATH=$(BUILD)/python python -c "import pcsim").
build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DPCSIM_PYTHON=ON \
	  -DPython_EXECUTABLE=$$($(PY) -c "import sys; print(sys.executable)") >/dev/null
	cmake --build $(BUILD) -j $(JOBS)

ctest: build
	cd $(BUILD) && ctest --output-on-failure

# The Python package through scikit-build-core (pip), as a user installs it.
install: deps
	$(PY) -m pip install -q --no-build-isolation .

# One BLAS thread: the tests' matrices are small (the reference models' 100 x 100 solves), where
# OpenBLAS's threads only contend with the test's own work on a 2-core machine (measured 2.5x
# slower on the car-on-girders reference).
TEST_ENV = OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
pytest: install build
	$(TEST_ENV) PCSIM_BUILD_DIR=$(abspath $(BUILD)) $(PY) -m pytest -q -m "not slow" tests/python

test: ctest pytest

# Sanitizer build: the core, the ctest executables and the extension module compiled with
# AddressSanitizer + UndefinedBehaviorSanitizer (PCSIM_SANITIZE=ON, RelWithDebInfo) in
# $(SAN_BUILD); ctest with LeakSanitizer on, then the pytest suite importing the sanitized
# module from the build tree. The Python interpreter is not built with ASan, so gcc's
# libasan is preloaded, together with libstdc++ (Python does not link it, and ASan's
# __cxa_throw interceptor must find it when it starts, or the first C++ exception aborts),
# and leak detection is off for the interpreter: Python's own allocations, never freed at
# exit, are not pcsim's (pcsim's are leak-checked by ctest and by the 1000-run test).
# No suppressions are needed. Any ASan or UBSan report aborts the process: a failed test.
SAN_BUILD ?= build-asan
SAN_COMMON = strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1
SAN_ENV = UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 PCSIM_SANITIZE=1 $(TEST_ENV)
test-sanitize: deps
	cmake -S . -B $(SAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPCSIM_SANITIZE=ON \
	  -DPCSIM_PYTHON=ON -DPython_EXECUTABLE=$$($(PY) -c "import sys; print(sys.executable)") >/dev/null
	cmake --build $(SAN_BUILD) -j $(JOBS)
	cd $(SAN_BUILD) && $(SAN_ENV) ASAN_OPTIONS=detect_leaks=1:$(SAN_COMMON) ctest --output-on-failure
	$(SAN_ENV) ASAN_OPTIONS=detect_leaks=0:$(SAN_COMMON) \
	  LD_PRELOAD="$$(g++ -print-file-name=libasan.so) $$(g++ -print-file-name=libstdc++.so)" \
	  PYTHONPATH=$(abspath $(SAN_BUILD))/python $(PY) -m pytest -q -m "not slow" \
	  -p no:cacheprovider tests/python

# The main job: the paper's four-speed study (8 speed x model combinations, 5 irregularity
# seeds each) into out/four_speeds (summary.csv, report.md, plots/, one results file per case).
demo: install
	$(PY) -m pcsim study examples/four_speeds.toml --out out/four_speeds

# The mutation campaign (slow, not part of `make test`): each curated physical mutation of
# tests/mutation/mutants.toml applied to a scratch copy (the C++ ones rebuilt in
# out/mutation/work/build), the tests marked `independent` that must catch it run; prints
# each mutant and the test that killed it, report in out/mutation/report.md (about 15 min on
# 2 cores). Then mutmut's generic mutants on the Python physics modules MUTMUT_MODULES
# (flexible: about 530 mutants, 1.5 h; also pantograph, vehicle), out/mutation/mutmut_*.txt.
MUTMUT_MODULES ?= flexible
mutation: build
	$(TEST_ENV) PCSIM_BUILD_DIR=$(abspath $(BUILD)) $(PY) tests/mutation/run.py \
	  --build-dir $(BUILD) --out out/mutation
	@$(PY) -c "import mutmut" 2>/dev/null || $(PY) -m pip install -q "mutmut==2.5.1"
	$(TEST_ENV) $(PY) tests/mutation/tool.py --build-dir $(BUILD) --out out/mutation \
	  --module $(MUTMUT_MODULES)

bench: install
	$(PY) benchmarks/bench_busbar.py
	$(PY) benchmarks/bench_study.py
	$(PY) benchmarks/bench_sweep.py

docs: install
	$(PY) -m pcsim.config docs/config.md

clean:
	rm -rf $(BUILD) out
