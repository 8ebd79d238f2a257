# Scenario bags (include from the Makefile). Regeneration is deterministic: the bytes of the
# committed bags must not change unless the simulator or the scenarios do.
TRACT ?= tract

.PHONY: bags bags-expected

bags:
	$(TRACT) sim --all --out-dir bags

bags-expected:
	$(TRACT) sim --all --out-dir bags --update-expected

# Bags from an independent simulator, the CommonRoad multi-body model (bags/independent/):
# tools/independent_sim.py writes each bag with its parameter file and truth summary.
INDEPENDENT_PYTHON ?= python

.PHONY: independent-bags

independent-bags:
	$(INDEPENDENT_PYTHON) tools/independent_sim.py --all --out-dir bags/independent
