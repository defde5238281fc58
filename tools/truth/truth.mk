# The independent truth behind the sample sessions (tools/gen_session.py):
# tools/truth/wt_truth.c alone, no firmware source or header (the point of
# it; tests/py/test_truth.py checks the library's symbols).  Needs nothing
# generated, so it can be included by the top Makefile or used alone:
#     make -f tools/truth/truth.mk
BUILD ?= build
CC    ?= cc
CWARN ?= -Wall -Wextra -Wconversion -Werror -std=c11 -pedantic
CFLAGS ?= -O2 -g

TRUTH_LIB := $(BUILD)/lib/libwheeltherm_truth.so
TRUTH_SRC := tools/truth/wt_truth.c

.PHONY: truth sample-session
truth: $(TRUTH_LIB)

$(TRUTH_LIB): $(TRUTH_SRC) tools/truth/wt_truth.h
	@mkdir -p $(@D)
	$(CC) $(CWARN) $(CFLAGS) -fPIC -shared \
	    $(TRUTH_SRC) -lm -o $@

# The bundled session is committed; this regenerates it: the test procedure
# once (four blanking runs, ~16 min), seed 1, default truth.
sample-session: $(TRUTH_LIB)
	.venv/bin/python tools/gen_session.py --seed 1 --force --out data/sample_session.csv
