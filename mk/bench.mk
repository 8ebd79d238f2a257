# Benchmarks (include from the Makefile): one table of ratios against baselines of the same run.
# `make bench BENCH_ARGS=--quick` runs tiny configurations; `BENCH_ARGS=--sections=core,replay`
# a subset. Synthetic bags are cached in build/bench/ (keyed by the generator's version).

BENCH_ARGS ?=

.PHONY: bench

bench: setup
	$(VENV_PYTHON) -m bench $(BENCH_ARGS)
