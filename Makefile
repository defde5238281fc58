# wheeltherm: `make demo` and `make test` do all the set-up on a fresh machine.
SHELL   := /bin/bash
BUILD   := build
GEN     := $(BUILD)/gen
VENV    := .venv
PY      := $(VENV)/bin/python
CC      ?= cc
CWARN   := -Wall -Wextra -Wconversion -Werror -std=c11 -pedantic
CFLAGS  ?= -O2 -g
CAR     ?= data/car.toml
PARAMS  ?= data/params.toml
SESSION ?= data/sample_session.csv

CORE_SRC := firmware/core/wt_model.c firmware/core/wt_params.c

.PHONY: all setup build test test-c test-py demo bench clean
all: build

setup: $(VENV)/.wheeltherm-installed
$(VENV)/.wheeltherm-installed: tools/setup.sh host/pyproject.toml
	tools/setup.sh

# --- the host libraries (reference and fixed): firmware/firmware.mk

# --- the parameter table the fixed firmware links, from TOML through the reference library
# (and its effect set, which the Cortex-M4 images fix at compile time: tools/arm/arm.mk)
$(GEN)/wt_params_table.c $(GEN)/wt_params_effects.h &: $(CAR) $(PARAMS) tools/paramgen.py $(BUILD)/lib/libwheeltherm_ref.so | setup
	@mkdir -p $(GEN)
	$(PY) tools/paramgen.py --car $(CAR) --params $(PARAMS) -o $(GEN)/wt_params_table.c \
	    --effects-header $(GEN)/wt_params_effects.h

include firmware/firmware.mk
include tools/truth/truth.mk
include tests/c/tests.mk
include tests/vcan.mk
include tools/arm/arm.mk
include tests/fuzz/fuzz.mk

build: setup $(BUILD)/bin/wheeltherm-ecu $(BUILD)/lib/libwheeltherm_ref.so $(BUILD)/lib/libwheeltherm_fix.so $(TRUTH_LIB)

# The host tests and the vcan micro-VM side by side: each keeps about one core
# busy (the guest's pytest is one emulated thread; most host tests run on one core).
test: build test-c
	$(MAKE) --no-print-directory -j2 --output-sync=target test-py test-vcan
	$(MAKE) --no-print-directory test-fuzz static-analysis

test-py: build
	$(PY) -m pytest -q -m "not vcan" tests/py

# --- the main job: replay the bundled session through the firmware binary
# (a new output folder each run: earlier results are never overwritten)
demo: build
	$(VENV)/bin/wheeltherm replay $(SESSION) --out out/demo-$$(date +%Y%m%d-%H%M%S)

# --- benchmark: figures printed and written to bench.json
# $(BUILD)/bench/bench_core: firmware/firmware.mk
bench: build $(BUILD)/bench/bench_core
	$(PY) tools/bench.py

# --- mutation score (issue 13): universalmutator over firmware/core and
# firmware/app against the C tests, mutmut over the host log readers; a seeded
# sample per file (tools/mutate.py --help).  Writes build/mutation/results.json.
.PHONY: mutate
mutate: build $(VENV)/.mutate-installed
	nice -n 19 $(PY) tools/mutate.py --host $(MUTATE_ARGS)
$(VENV)/.mutate-installed: host/pyproject.toml | setup
	$(VENV)/bin/pip install -q -e "host[mutate]" && touch $@

clean:
	rm -rf $(BUILD)
