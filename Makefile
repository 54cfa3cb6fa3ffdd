# rftc-fem: every entry point runs the (idempotent, cached) set-up first.
VENV ?= $(if $(RFTC_VENV),$(RFTC_VENV),$(CURDIR)/.venv)
PY := $(VENV)/bin/python
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
export PRTE_MCA_rmaps_default_mapping_policy := :oversubscribe

.PHONY: setup demo test test-debian13 bench paper paper-quick clean

setup:
	@bash tools/setup.sh

# the richest scene that runs in a few minutes: hub + array in sunlight, RFTC (Sec. 7.1.1)
demo: setup
	$(PY) scripts/satellite_array.py --out results/demo --t-end 40 --overwrite

test: setup
	$(PY) -m pytest -q tests

# the same suite in a Debian 13 root (DOLFINx 0.9, Python 3.13), built once into .cache/
test-debian13:
	bash tools/debian13.sh make test

# every example of Secs. 6-7 at full length, the paper's figures and claims (docs/paper.md)
paper: setup
	$(PY) scripts/paper.py --docs

# the same pipeline on each script's --quick run (CI): every figure drawn, every claim evaluated
paper-quick: setup
	$(PY) scripts/paper.py --quick --out results/paper-quick

bench: setup
	$(PY) scripts/bench/bench_plate.py

clean:
	rm -rf results .pytest_cache
