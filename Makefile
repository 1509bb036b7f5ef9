# Two commands matter: `make demo` (the main job, on the simulated cell) and `make test`.
SHELL := /bin/bash
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
ENV := source $(ROOT)/scripts/env.sh

.PHONY: setup build test fuzz demo bench clean

setup:
	@bash scripts/setup.sh

build:
	@bash scripts/build.sh

# The suite waits on sim time more than it computes (half the machine idle in one process): two
# workers, a test file each at a time (its module fixtures start once), each its own DDS domain.
# TEST_WORKERS=0 runs it in this process (as on a one-core machine), e.g. with PYTEST_ARGS=--pdb.
TEST_WORKERS ?= $(shell [ "$$(nproc)" -ge 2 ] && echo 2 || echo 0)

test: setup
	@$(ENV) && bash scripts/run_tests.sh -n $(TEST_WORKERS) --dist loadfile $(PYTEST_ARGS)

# The fuzz suite randomized, 2000 examples per interface (make test runs a derandomized share).
fuzz: setup
	@$(ENV) && WAM_FUZZ_PROFILE=fuzz bash scripts/run_tests.sh tests/fuzz $(PYTEST_ARGS)

demo: setup
	@$(ENV) && python -m wam_bringup.demo --out $(ROOT)/results

bench: setup
	@$(ENV) && python benchmarks/run_all.py

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log
