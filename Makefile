# Entry points of the project; every target but clean first brings the set-up up to date
# (scripts/setup.sh is a fast no-op when nothing changed).
SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
ENV := source scripts/env.sh

.PHONY: setup demo test bench clean

setup:
	bash scripts/setup.sh

demo: setup
	$(ENV) && rcm demo

test: setup
	$(ENV) && python -m pytest tests -q -ra

bench: setup
	$(ENV) && rcm bench

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log
