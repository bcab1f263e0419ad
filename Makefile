# The two commands of the README: `make demo` (the main job) and `make test` (every test).
SHELL := /bin/bash
VENV := .venv
BIN := $(VENV)/bin
CPP_BUILD := build/cpp
OUT ?= out/demo
# One sanitized build (clang, ASan + UBSan, libFuzzer coverage, -O1) for the C++ suite, pdcal_cpp,
# the module _core and the fuzz targets: docs/fuzzing.md.
SAN_BUILD := build/sanitize
FUZZ_SECONDS ?= 300
FUZZ_TEST_SECONDS ?= 15

SUDO := $(shell [ "$$(id -u)" -ne 0 ] && echo sudo)
# Each step of `make test` through scripts/step.sh, which records its wall time.
STEP := bash scripts/step.sh
# pytest on both cores, a file to a worker (a file's module fixtures, such as the one headless
# LinuxCNC run of test_linuxcnc.py, are made once).
PYTEST_PARALLEL := -n 2 --dist loadfile
# The suites' commands, for their own targets and for make test's chains alike.
CTEST_CPP = cd $(CPP_BUILD) && ctest --output-on-failure -j2
# The sanitized C++ suite: all but the install test (CTEST_SAN_ALL, make test-asan); in make test
# also without SAN_HEAVY, the seven tests of the ordinary suite that take over 10 s each under the
# sanitizers (5 to 15 s in the ordinary ctest: larger campaigns and searches over kernels that the
# rest of the sanitized suite runs on smaller ones; 186 s of the sanitized suite's 396). They run
# in make test's ordinary ctest and in make test-asan.
SAN_HEAVY := SecondStage.GravityIsTakenByTheField|SecondStage.IdentificationSurvivesAnOvershootingLinearStep
SAN_HEAVY := $(SAN_HEAVY)|PlanningSearch.FastSearchMatchesExactSearch|PlanningSearch.SffsAtLeastAsGoodAsGreedy
SAN_HEAVY := $(SAN_HEAVY)|PlanCommand.FastSearchMatchesNaiveOnRealBlocks
SAN_HEAVY := $(SAN_HEAVY)|DescribedStudy.TheCovariancePredictsTheVerificationErrorWithinFifteenPercent
SAN_HEAVY := $(SAN_HEAVY)|DescribedStudy.TheIPlanBeatsRandomSetsOfTheSameSize
CTEST_SAN_EXCLUDING = cd $(SAN_BUILD) && ASAN_OPTIONS=detect_leaks=1 ctest --output-on-failure -j2 -E
CTEST_SAN_ALL = $(CTEST_SAN_EXCLUDING) consumer_find_package
CTEST_SAN = $(CTEST_SAN_EXCLUDING) "^(consumer_find_package|$(SAN_HEAVY))$$"
PYTEST = $(BIN)/python -m pytest -q $(PYTEST_PARALLEL) tests/python

.PHONY: demo test setup setup-test cpp test-cpp test-python typecheck bench clean linuxcnc-module
.PHONY: asan test-asan test-asan-cpp test-asan-python fuzz-build fuzz test-fuzz test-ordinary test-sanitized

setup:
	@bash scripts/setup.sh

# The same, with the test tools (pytest, mypy, ...), which `make demo` does without.
setup-test:
	@bash scripts/setup.sh test

demo: setup
	$(BIN)/pdcal demo --out $(OUT)

# build/cpp is the Python package's build tree (scripts/setup.sh): this adds the C++ suite, the
# benchmarks and the C API to it, on the same objects of the engine.
# CPP_BENCH=OFF (make test's tests' build): without the benchmarks, which no test runs (make bench
# builds them into the same tree).
CPP_BENCH ?= ON
cpp: setup
	@cmake -S . -B $(CPP_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DPDCAL_BUILD_TESTS=ON -DPDCAL_BUILD_BENCH=$(CPP_BENCH) >/dev/null
	@MAKEFLAGS= cmake --build $(CPP_BUILD)

test-cpp: cpp
	$(CTEST_CPP)

# LinuxCNC loads kinematics modules from its own directory only: install pdcalkins.so there.
linuxcnc-module: cpp
	@$(SUDO) cmake --install $(CPP_BUILD) --component linuxcnc

test-python: setup-test linuxcnc-module
	$(PYTEST)

typecheck: setup-test
	$(BIN)/python -m mypy

# The engine, pdcal_tests, pdcal_cpp, the C API, the module _core and the fuzz targets, one build.
SAN_CONFIGURE = cmake -S . -B $(SAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE=-O1 \
  -DCMAKE_C_FLAGS_RELEASE=-O1 -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DPDCAL_FUZZ=ON \
  -DPDCAL_BUILD_TESTS=ON -DPDCAL_BUILD_BENCH=OFF -DPDCAL_BUILD_PYTHON=ON -DCMAKE_INTERPROCEDURAL_OPTIMIZATION=OFF \
  -DPython_EXECUTABLE=$(CURDIR)/$(BIN)/python -Dpybind11_DIR="$$($(BIN)/python -m pybind11 --cmakedir)" >/dev/null

# Configure and build all of build/sanitize (make asan; make test calls it without the setup).
SAN_BUILD_ALL = $(SAN_CONFIGURE) && MAKEFLAGS= cmake --build $(SAN_BUILD)

asan: setup
	@$(SAN_BUILD_ALL)

# The C++ suite (but the install test) and the fast Python tests against the sanitized build.
test-asan: test-asan-cpp test-asan-python

test-asan-cpp: asan
	$(CTEST_SAN_ALL)

test-asan-python: setup-test asan
	@bash scripts/asan_pytest.sh

# The fuzz targets of tests/fuzz alone (the same build directory and options).
fuzz-build: setup
	@$(SAN_CONFIGURE)
	@MAKEFLAGS= cmake --build $(SAN_BUILD) --target pdcal_fuzz

# Each fuzz target for FUZZ_SECONDS (default 300 s); test-fuzz: FUZZ_TEST_SECONDS (15 s) each.
fuzz: fuzz-build
	@bash scripts/fuzz.sh $(FUZZ_SECONDS)

test-fuzz: fuzz-build
	@bash scripts/fuzz.sh $(FUZZ_TEST_SECONDS)

# Every test, in two chains side by side once the Debian and Python packages are in: the
# ordinary one (the package build, the tests' build, ctest, pytest, mypy: often waiting on
# LinuxCNC or on subprocesses) beside the sanitized one (its build, its ctest, then its Python
# tests beside the fuzzing). Each chain runs its steps in order; lines of output come whole
# (--output-sync=line); the first failure fails `make test`. The builds' ninja is kept off make's
# jobserver (MAKEFLAGS=): each uses its own parallelism. At the end, passed or failed, the wall
# time of every step (scripts/step.sh).
test:
	@mkdir -p build && rm -f build/test-times.tsv
	@$(STEP) "set-up (Debian and Python packages)" bash scripts/setup.sh test --deps-only && \
	  $(MAKE) --no-print-directory -j2 --output-sync=line test-ordinary test-sanitized; \
	  rc=$$?; $(STEP) --report; exit $$rc

test-ordinary:
	@$(STEP) "ordinary: the package build" bash scripts/setup.sh test && \
	  $(STEP) "ordinary: tests' build (build/cpp)" $(MAKE) --no-print-directory cpp CPP_BENCH=OFF && \
	  $(STEP) "ordinary: ctest" bash -c '$(CTEST_CPP)' && \
	  $(STEP) "ordinary: LinuxCNC module install" $(MAKE) --no-print-directory linuxcnc-module CPP_BENCH=OFF && \
	  $(STEP) "ordinary: pytest (-n 2)" $(PYTEST) && \
	  $(STEP) "ordinary: mypy" $(MAKE) --no-print-directory typecheck

# The sanitized build needs the packages only (not the package build beside it): its configure
# and build are called here without the setup prerequisite. After its C++ suite, its Python
# tests (one core) beside the fuzzing ($(FUZZ_TEST_SECONDS) s a target).
test-sanitized:
	@$(STEP) "sanitized: build" bash -c '$(SAN_BUILD_ALL)' && \
	  $(STEP) "sanitized: ctest" bash -c '$(CTEST_SAN)' && \
	  { $(STEP) "sanitized: pytest" bash scripts/asan_pytest.sh & py=$$!; \
	    $(STEP) "sanitized: fuzzing ($(FUZZ_TEST_SECONDS) s a target)" bash scripts/fuzz.sh $(FUZZ_TEST_SECONDS); \
	    fz=$$?; wait $$py; pr=$$?; [ $$fz -eq 0 ] && [ $$pr -eq 0 ]; }

bench: cpp
	@for b in $(CPP_BUILD)/bench_*; do echo "== $$b"; $$b; done

clean:
	rm -rf build out
