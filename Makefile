# agri-uav workspace: every target sets up what is missing first (idempotent, fast when done).
SHELL := /bin/bash
ROOT := $(CURDIR)
VENV_PY := $(ROOT)/.venv/bin/python3
ROS_ENV := source $(ROOT)/catkin_ws/devel/setup.bash
OUT ?= runs/demo

.DEFAULT_GOAL := help
.PHONY: help setup build test unit-test rostest demo clean

help: ## list the targets
	@grep -hE '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-16s %s\n", $$1, $$2}'

setup: ## install Debian ROS packages, create the venv, catkin build (idempotent)
	@bash tools/setup.sh

build: setup ## (re)build the catkin workspace
	@true

test: setup ## run every test: pytest unit tests + rostest integration tests (what CI runs)
	@bash tools/run_tests.sh

unit-test: setup ## pytest unit tests only (no ROS master)
	@$(ROS_ENV) && $(VENV_PY) -m pytest -q

rostest: setup ## rostest integration tests only (ROSTEST_FILTER=name to pick some)
	@PYTEST_ARGS="--co -q" bash tools/run_tests.sh

demo: setup ## fly the simulated Iris headless (takeoff, hover, land) and print what it did
	@$(ROS_ENV) && $(VENV_PY) tools/demo.py --out $(OUT)

clean: ## remove build outputs and run folders (keeps the venv)
	rm -rf catkin_ws/build catkin_ws/devel catkin_ws/logs catkin_ws/.catkin_tools runs
