# `make soak` (include from the Makefile): the node process at 1 kHz for SOAK_S seconds (default
# an hour) with faults injected at random; reports memory growth, callback errors and OK outputs
# that are not finite (bench/soak.py). Not part of `make test`. On a shared machine keep it on
# one core: `taskset -c 1 make soak SOAK_S=600`.

SOAK_S ?= 3600
SOAK_ARGS ?=

.PHONY: soak

soak: setup
	$(VENV_PYTHON) -m bench.soak --duration-s $(SOAK_S) $(SOAK_ARGS)
