# fuzz.mk - libFuzzer harnesses (clang, ASan + UBSan), included by the top Makefile.
#
#   make test-fuzz   each harness FUZZ_TEST_S seconds (about 60 s in all, three harnesses), from
#                    the corpus in tests/fuzz/corpus, after replaying every
#                    reproducer in tests/fuzz/crashes; part of `make test`
#   make fuzz        the same, FUZZ_S seconds each (longer runs)
#
# New corpus entries go to build/fuzz/corpus-* (copy the useful ones into
# tests/fuzz/corpus); a crash is written to build/fuzz/crash-<harness>-*:
# fix it and add the file to tests/fuzz/crashes, where every later run
# replays it.

FUZZ_CC     ?= clang
FUZZ_DIR    := $(BUILD)/fuzz
FUZZ_FLAGS  := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
               -fno-omit-frame-pointer -std=c11 -Wall -Wextra -Werror
FUZZ_TEST_S ?= 20
FUZZ_S      ?= 600
FUZZ_NAMES  := app candump stdio
FUZZ_BINS   := $(patsubst %,$(FUZZ_DIR)/fuzz_%,$(FUZZ_NAMES))

$(FUZZ_DIR)/fuzz_app: tests/fuzz/fuzz_app.c $(CORE_SRC) $(APP_SRC) firmware/core/*.h $(APP_HDR) \
                      $(CAN_GEN) $(GEN)/wt_can_scale.h $(GEN)/wt_params_table.c
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_FLAGS) -Ifirmware/core -Ifirmware/app -I$(GEN) $< $(CORE_SRC) $(APP_SRC) \
	    $(GEN)/wheeltherm_can.c $(GEN)/wt_params_table.c -o $@

$(FUZZ_DIR)/fuzz_candump: tests/fuzz/fuzz_candump.c firmware/ports/linux/wt_candump.c firmware/ports/linux/wt_candump.h
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_FLAGS) -Ifirmware/ports/linux $< firmware/ports/linux/wt_candump.c -o $@

STDIO_SRC := firmware/ports/linux/wt_stdio.c firmware/ports/linux/wt_candump.c
$(FUZZ_DIR)/fuzz_stdio: tests/fuzz/fuzz_stdio.c $(STDIO_SRC) firmware/ports/linux/*.h $(CORE_SRC) $(APP_SRC) \
                        firmware/core/*.h $(APP_HDR) $(CAN_GEN) $(GEN)/wt_can_scale.h $(GEN)/wt_params_table.c
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_FLAGS) -Ifirmware/core -Ifirmware/app -Ifirmware/ports/linux -I$(GEN) $< $(STDIO_SRC) \
	    $(CORE_SRC) $(APP_SRC) $(GEN)/wheeltherm_can.c $(GEN)/wt_params_table.c -o $@

# $(1): harness name, $(2): seconds
define fuzz_run
	@mkdir -p $(FUZZ_DIR)/corpus-$(1)
	@set -e; for r in tests/fuzz/crashes/$(1)-*; do [ -e "$$r" ] || continue; \
	    echo "== reproducer $$r"; $(FUZZ_DIR)/fuzz_$(1) "$$r"; done
	$(FUZZ_DIR)/fuzz_$(1) -max_total_time=$(2) -timeout=10 -rss_limit_mb=1024 -print_final_stats=1 \
	    -artifact_prefix=$(FUZZ_DIR)/crash-$(1)- $(FUZZ_DIR)/corpus-$(1) tests/fuzz/corpus/$(1) \
	    2> $(FUZZ_DIR)/$(1).log || { tail -40 $(FUZZ_DIR)/$(1).log; exit 1; }
	@grep -E "^stat::(number_of_executed_units|average_exec_per_sec)|cov:" $(FUZZ_DIR)/$(1).log | tail -3
endef

.PHONY: test-fuzz fuzz
test-fuzz: $(FUZZ_BINS)
	$(call fuzz_run,app,$(FUZZ_TEST_S))
	$(call fuzz_run,candump,$(FUZZ_TEST_S))
	$(call fuzz_run,stdio,$(FUZZ_TEST_S))

fuzz: $(FUZZ_BINS)
	$(call fuzz_run,app,$(FUZZ_S))
	$(call fuzz_run,candump,$(FUZZ_S))
	$(call fuzz_run,stdio,$(FUZZ_S))
