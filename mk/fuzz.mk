# Long fuzz runs (include from the Makefile; not part of `make test`, which runs a bounded one).
# `make fuzz FUZZ_CASES=100000` runs every target (tests/fuzz/targets.py) for that many cases,
# in one process (one core); `FUZZ_TARGET=bag` (or `bag,cdr`) picks targets, `FUZZ_SEED` the
# random seed (same seed, same cases). Failing inputs are written to build/fuzz/<target>/.

FUZZ_TARGET ?= all
FUZZ_CASES ?= 10000
FUZZ_SEED ?= 1
FUZZ_ARGS ?=

.PHONY: fuzz

fuzz: setup
	$(VENV_PYTHON) -m tests.fuzz --target $(FUZZ_TARGET) --cases $(FUZZ_CASES) \
		--seed $(FUZZ_SEED) $(FUZZ_ARGS)
