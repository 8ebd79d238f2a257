# Scenario bags (include from the Makefile). Regeneration is deterministic: the bytes of the
# committed bags must not change unless the simulator or the scenarios do.
TRACT ?= tract

.PHONY: bags bags-expected

bags:
	$(TRACT) sim --all --out-dir bags

bags-expected:
	$(TRACT) sim --all --out-dir bags --update-expected
