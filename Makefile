# Build, check and demonstrate tract_estimator in a self-contained Python 3.11 environment.
#
# `make setup` creates .venv from requirements.txt, builds the interface package msg_defs/
# (tract_estimator_msgs) into it with CMake, and installs this package into it in editable
# mode. Stamp files in .venv record each step, so a run with nothing changed does nothing.

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:
MAKEFLAGS += --no-builtin-rules

PYTHON ?= python3.11
VENV := $(CURDIR)/.venv
VENV_PYTHON := $(VENV)/bin/python
MSG_BUILD_DIR := $(CURDIR)/build/msg_defs

# Every recipe talks ROS 2 on this machine only, through Fast DDS, in its own domain:
# `make test ROS_DOMAIN_ID=12` picks another one. A ROS installation sourced in the calling
# shell must not leak into the venv, hence the prefix paths and the unexported variables
# (the wheels' bootstrapper sets LD_LIBRARY_PATH itself when Python starts).
ROS_DOMAIN_ID := 57
export ROS_DOMAIN_ID
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export RMW_IMPLEMENTATION := rmw_fastrtps_cpp
export AMENT_PREFIX_PATH := $(VENV)
export CMAKE_PREFIX_PATH := $(VENV)
export PATH := $(VENV)/bin:$(PATH)
unexport PYTHONPATH LD_LIBRARY_PATH _ROS_WHEELS_BOOTSTRAP_COMPLETE

REQUIREMENTS_STAMP := $(VENV)/.stamp-requirements
MSGS_STAMP := $(VENV)/.stamp-msgs
PACKAGE_STAMP := $(VENV)/.stamp-package
# Folders are listed too: removing a file changes its folder's time and so triggers a rebuild.
MSG_SOURCES := $(shell find msg_defs)
PACKAGE_SOURCES := package.xml setup.py setup.cfg pyproject.toml resource/tract_estimator \
	$(wildcard config launch)
AMENT_PACKAGES := $(VENV)/share/ament_index/resource_index/packages
# The hot path compiled in place with mypyc (tract_estimator/compiled.py lists the modules);
# its manifest records the sources compiled. `make setup NATIVE=0` leaves it pure Python.
NATIVE ?= 1
COMPILED_MANIFEST := tract_estimator/compiled.json
COMPILED_SOURCES := $(patsubst %,%.py,$(subst .,/,$(shell sed -n \
	"s/^    '\(tract_estimator\.[a-z_.]*\)',$$/\1/p" tract_estimator/compiled.py)))

.PHONY: help setup demo test lint typecheck pytest clean distclean

# `make bags` and `make bags-expected` regenerate the scenario bags with this venv's tract,
# `make independent-bags` those of bags/independent/ with this venv's Python.
TRACT := $(VENV)/bin/tract
INDEPENDENT_PYTHON := $(VENV_PYTHON)
include mk/bags.mk
bags bags-expected independent-bags: setup

# The demonstration: a scenario with wheelspin replayed through the live node process.
DEMO_BAG := bags/rwd_wet_open.mcap
DEMO_PARAMS := bags/gillespie_rwd_wet.yaml

help:
	@echo 'make setup      create .venv, build tract_estimator_msgs into it, install this package,'
	@echo '                compile the hot path with mypyc (NATIVE=0: pure Python)'
	@echo 'make demo       replay $(DEMO_BAG) through the live node: out/demo.mcap, out/demo.png'
	@echo 'make test       setup, then ruff, mypy and pytest'
	@echo 'make bags       regenerate the scenario bags in bags/ (byte-identical)'
	@echo 'make soak       the node at 1 kHz for SOAK_S s (default 3600) with faults injected'
	@echo 'make independent-bags  regenerate bags/independent/ (CommonRoad multi-body model)'
	@echo 'make fuzz       a long fuzz run: FUZZ_CASES=100000 FUZZ_TARGET=bag|cdr|node-input|repair|params|all'
	@echo 'make clean      remove build/, out/ and the compiled modules'
	@echo 'make distclean  remove build/, out/ and .venv/'

setup: $(PACKAGE_STAMP) $(MSGS_STAMP) $(if $(filter 1,$(NATIVE)),$(COMPILED_MANIFEST),native-off)

$(VENV_PYTHON):
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11) and \
		"$(PYTHON) is Python " + sys.version.split()[0] + "; the ROS 2 wheels need 3.11: " \
		"make setup PYTHON=/path/to/python3.11")'
	$(PYTHON) -m venv $(VENV)

# --no-deps and pip check: the environment is exactly requirements.txt, and complete. Where
# pip is configured with local package folders it warns once per package not in them: hidden.
PIP_LOCAL_INDEX_NOISE := is ignored: it is neither a file nor a directory
$(REQUIREMENTS_STAMP): requirements.txt tools/patch_wheel_cmake.py | $(VENV_PYTHON)
	$(VENV_PYTHON) -m pip install --quiet --no-deps --requirement requirements.txt \
		2> >(grep -v "$(PIP_LOCAL_INDEX_NOISE)" >&2)
	$(VENV_PYTHON) -m pip check
	$(VENV_PYTHON) tools/patch_wheel_cmake.py $(VENV)
	touch $@

# A clean build, after removing the files of the previous install: rosidl leaves the code it
# generated for a removed message in the build folder, and the install would copy it again.
# Ninja runs its own jobs; under `make -j` it would fail to join make's jobserver, whose file
# descriptors make keeps from recipes, hence the empty MAKEFLAGS.
$(MSGS_STAMP): $(MSG_SOURCES) $(REQUIREMENTS_STAMP)
	if [ -f $(MSG_BUILD_DIR)/install_manifest.txt ]; then \
		tr '\n' '\0' < $(MSG_BUILD_DIR)/install_manifest.txt | xargs -0 rm -f; fi
	rm -rf $(MSG_BUILD_DIR)
	cmake -G Ninja -S msg_defs -B $(MSG_BUILD_DIR) --log-level=WARNING \
		-DCMAKE_PREFIX_PATH=$(VENV) -DCMAKE_INSTALL_PREFIX=$(VENV) \
		-DPython3_EXECUTABLE=$(VENV_PYTHON) -DBUILD_TESTING=OFF
	MAKEFLAGS= cmake --build $(MSG_BUILD_DIR) -- --quiet
	cmake --install $(MSG_BUILD_DIR) > /dev/null
	$(VENV_PYTHON) -c 'import tract_estimator_msgs.msg'
	@echo 'tract_estimator_msgs installed into $(VENV)'
	touch $@

# Editable installs skip data_files (setuptools issue 3399): link them into the venv as
# `colcon build --symlink-install` would, so that the venv is this package's ament prefix too.
$(PACKAGE_STAMP): $(PACKAGE_SOURCES) Makefile $(REQUIREMENTS_STAMP)
	$(VENV_PYTHON) -m pip install --quiet --no-deps --no-build-isolation --editable .
	mkdir -p $(AMENT_PACKAGES) $(VENV)/share/tract_estimator $(VENV)/lib/tract_estimator
	ln -sfn $(CURDIR)/resource/tract_estimator $(AMENT_PACKAGES)/tract_estimator
	ln -sfn $(CURDIR)/package.xml $(VENV)/share/tract_estimator/package.xml
	for dir in config launch; do \
		if [ -d $$dir ]; then ln -sfn $(CURDIR)/$$dir $(VENV)/share/tract_estimator/$$dir; fi; done
	for script in tract tract_estimator_node tract_can_bridge; do \
		ln -sfn ../../bin/$$script $(VENV)/lib/tract_estimator/$$script; done
	touch $@

# mypyc type-checks and compiles the listed modules into one group (C code under build/native);
# a failed build removes every extension module, so the package is never half compiled.
$(COMPILED_MANIFEST): $(COMPILED_SOURCES) tract_estimator/compiled.py tools/build_native.py \
		$(REQUIREMENTS_STAMP)
	$(VENV_PYTHON) tools/build_native.py

.PHONY: native-off
native-off: $(REQUIREMENTS_STAMP)
	$(VENV_PYTHON) tools/build_native.py --remove

demo: setup
	@mkdir -p out
	@echo 'Replaying $(DEMO_BAG) through the tract_estimator node process over DDS' \
		'(ROS_DOMAIN_ID $(ROS_DOMAIN_ID), discovery $(ROS_AUTOMATIC_DISCOVERY_RANGE)):'
	$(TRACT) replay $(DEMO_BAG) --params $(DEMO_PARAMS) --live --diagnostics \
		--out out/demo.mcap --plot out/demo.png
	@echo 'Wrote out/demo.mcap (inputs, truth and the node outputs) and out/demo.png.'

lint: setup
	$(VENV)/bin/ruff check .

typecheck: setup
	$(VENV)/bin/mypy

pytest: setup
	$(VENV_PYTHON) -m pytest

test: setup lint typecheck pytest

clean:
	rm -rf build out
	find tract_estimator -name '*.so' -delete
	rm -f $(COMPILED_MANIFEST)

distclean: clean
	rm -rf $(VENV)
include mk/bench.mk
include mk/soak.mk
include mk/fuzz.mk
