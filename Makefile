# The two commands of the README: `make demo` (the main job) and `make test` (every test).
SHELL := /bin/bash
VENV := .venv
BIN := $(VENV)/bin
CPP_BUILD := build/cpp
OUT ?= out/demo

SUDO := $(shell [ "$$(id -u)" -ne 0 ] && echo sudo)

.PHONY: demo test setup cpp test-cpp test-python typecheck bench clean linuxcnc-module

setup:
	@bash scripts/setup.sh

demo: setup
	$(BIN)/pdcal demo --out $(OUT)

cpp: setup
	@cmake -S . -B $(CPP_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DPDCAL_BUILD_TESTS=ON >/dev/null
	@cmake --build $(CPP_BUILD)

test-cpp: cpp
	cd $(CPP_BUILD) && ctest --output-on-failure -j2

# LinuxCNC loads kinematics modules from its own directory only: install pdcalkins.so there.
linuxcnc-module: cpp
	@$(SUDO) cmake --install $(CPP_BUILD) --component linuxcnc

test-python: setup linuxcnc-module
	$(BIN)/python -m pytest -q tests/python

typecheck: setup
	$(BIN)/python -m mypy

test: test-cpp test-python typecheck

bench: cpp
	@for b in $(CPP_BUILD)/bench_*; do echo "== $$b"; $$b; done

clean:
	rm -rf build out
