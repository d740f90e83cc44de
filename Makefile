# Entry points of the project; every target but clean first brings the set-up up to date
# (scripts/setup.sh is a fast no-op when nothing changed).
SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
ENV := source scripts/env.sh

.PHONY: setup demo lint test bench clean

setup:
	bash scripts/setup.sh

demo: setup
	$(ENV) && rcm demo

# ruff's rules and format, and the size limits (scripts/check_sizes.py): all three run, so one
# run reports every breach; fails if any does.
lint: setup
	$(ENV) && failed=0 \
	  && { ruff check . || failed=1; } \
	  && { ruff format --check . || failed=1; } \
	  && { python scripts/check_sizes.py || failed=1; } \
	  && exit $$failed

# Two pytest-xdist workers (TEST_WORKERS=N for more, at most 8), each in a ROS domain of its own
# (tests/conftest.py); a module's tests stay on one worker, so its fixtures start once.
TEST_WORKERS ?= 2
test: lint
	$(ENV) && python -m pytest tests -q -ra --durations=15 -n $(TEST_WORKERS) --dist loadscope

bench: setup
	$(ENV) && rcm bench

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
