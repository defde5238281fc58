# tests.mk - C unit tests (cmocka).  Included by the top Makefile; `make test-c` builds and runs them all.
#
#   tests/c/test_core_*.c  built twice: the reference build (-DWT_REFERENCE_DOUBLE,
#                          $(CORE_SRC)) and the fixed build ($(CORE_SRC) and the
#                          generated parameter table); both run.  Both link -lm:
#                          a test may compute its expected values in double.
#                          They share tests/c/core_test.h: the conversions
#                          between the model's types and double in either
#                          build, the fixture, check_near().  Every
#                          tests/c/*.h is a dependency of every test.
#   tests/c/test_params_*.c the parameter compiler (reference build only);
#                          run from the repository root (they read tests/data).
#   tests/c/test_num.c     the fixed-point layer, wt_num.h alone.
#   other tests/c/test_*.c the fixed firmware without a port: core, app, the
#                          generated CAN code and parameter table.  The test
#                          defines wt_port_send() itself; the generated CAN code
#                          packs and unpacks every message, so a test plays the
#                          rest of the bus with it.

TEST_DIR      := $(BUILD)/tests
TEST_C_SRC    := $(wildcard tests/c/test_*.c)
TEST_C_HDR    := $(wildcard tests/c/*.h)
TEST_CORE_SRC := $(filter tests/c/test_core_%.c,$(TEST_C_SRC))
TEST_PREF_SRC := $(filter tests/c/test_params_%.c,$(TEST_C_SRC))
TEST_NUM_SRC  := $(filter tests/c/test_num.c,$(TEST_C_SRC))
TEST_APP_SRC  := $(filter-out $(TEST_CORE_SRC) $(TEST_PREF_SRC) $(TEST_NUM_SRC),$(TEST_C_SRC))
TEST_CORE_REF := $(patsubst tests/c/%.c,$(TEST_DIR)/%_ref,$(TEST_CORE_SRC))
TEST_CORE_FIX := $(patsubst tests/c/%.c,$(TEST_DIR)/%_fix,$(TEST_CORE_SRC))
TEST_APP_BIN  := $(patsubst tests/c/%.c,$(TEST_DIR)/%,$(TEST_APP_SRC))
TEST_PREF_BIN := $(patsubst tests/c/%.c,$(TEST_DIR)/%,$(TEST_PREF_SRC))
TEST_NUM_BIN  := $(patsubst tests/c/%.c,$(TEST_DIR)/%,$(TEST_NUM_SRC))
TEST_C_BINS   := $(TEST_CORE_REF) $(TEST_CORE_FIX) $(TEST_PREF_BIN) $(TEST_NUM_BIN) $(TEST_APP_BIN)
TEST_INC      := -Ifirmware/core -Ifirmware/app -I$(GEN) -Itests/c
# Undefined behaviour (signed overflow above all) fails a test instead of
# passing unseen: the fixed-point code promises to saturate, never to wrap.
TEST_SAN      := -fsanitize=undefined -fno-sanitize-recover=undefined

$(TEST_CORE_REF): $(TEST_DIR)/%_ref: tests/c/%.c $(CORE_SRC) firmware/core/*.h $(TEST_C_HDR)
	@mkdir -p $(@D)
	$(CC) $(CWARN) $(CFLAGS) $(TEST_SAN) -DWT_REFERENCE_DOUBLE $(TEST_INC) $< $(CORE_SRC) -lcmocka -lm -o $@

$(TEST_CORE_FIX): $(TEST_DIR)/%_fix: tests/c/%.c $(CORE_SRC) firmware/core/*.h $(TEST_C_HDR) $(GEN)/wt_params_table.c
	@mkdir -p $(@D)
	$(CC) $(CWARN) $(CFLAGS) $(TEST_SAN) $(TEST_INC) $< $(CORE_SRC) $(GEN)/wt_params_table.c -lcmocka -lm -o $@

# tests/c/test_params_*.c: the parameter compiler, which only the reference build has.
$(TEST_PREF_BIN): $(TEST_DIR)/%: tests/c/%.c $(CORE_SRC) firmware/core/*.h $(TEST_C_HDR) tests/data/*.toml
	@mkdir -p $(@D)
	$(CC) $(CWARN) $(CFLAGS) $(TEST_SAN) -DWT_REFERENCE_DOUBLE $(TEST_INC) $< $(CORE_SRC) -lcmocka -lm -o $@

# tests/c/test_num.c: the fixed-point header alone.
$(TEST_NUM_BIN): $(TEST_DIR)/%: tests/c/%.c firmware/core/wt_num.h $(TEST_C_HDR)
	@mkdir -p $(@D)
	$(CC) $(CWARN) $(CFLAGS) $(TEST_SAN) $(TEST_INC) $< -lcmocka -lm -o $@

$(TEST_APP_BIN): $(TEST_DIR)/%: tests/c/%.c $(CORE_SRC) $(APP_SRC) firmware/core/*.h $(APP_HDR) $(TEST_C_HDR) \
                 $(CAN_GEN) $(GEN)/wt_can_scale.h $(GEN)/wt_params_table.c
	@mkdir -p $(@D)
	$(CC) $(CWARN) $(CFLAGS) $(TEST_SAN) $(TEST_INC) $< $(CORE_SRC) $(APP_SRC) $(GEN)/wheeltherm_can.c \
	    $(GEN)/wt_params_table.c -lcmocka -o $@

# Run every test, report each failure, fail at the end if any failed.  The
# template port runs too: a simulated second through the whole port contract.
test-c: $(TEST_C_BINS) $(BUILD)/bin/wt-port-template
	@fail=0; for t in $(TEST_C_BINS) $(BUILD)/bin/wt-port-template; do echo "== $$t"; "$$t" || { echo "FAILED: $$t"; fail=1; }; done; exit $$fail
