# firmware/: the paper's controller in C99 (law/) and the programs built on it.
#
#   make -C firmware            the law as a static library and as the host shared library
#   make -C firmware test       ... and its C unit tests (law/tests/), run
#   make -C firmware params     regenerate law/parameters.[ch] from controller/core/parameters.py
#
# Every warning is an error; none is left off for the law. -fPIC so the same objects go into
# the host shared library (libquadhil_law.so, loaded in-process by the MIL-vs-SIL tests and
# `quadhil bench`). The other parts of the firmware add their targets in their own files,
# included below when present (app/app.mk, boards/host/host.mk, boards/mps2_an386/board.mk).

CC      ?= cc
PYTHON  ?= python3
BUILD   ?= build
WARN    := -std=c99 -Wall -Wextra -Werror -Wdouble-promotion -Wconversion
CFLAGS  ?= -O2
LAW_CFLAGS := $(WARN) $(CFLAGS) -fPIC -Ilaw
LDLIBS  := -lm

LAW_MODULES := quat estimator trajectory baseline projection mrac params allocation hedging \
               height events sequencer param_table parameters flight_core
LAW_SRC := $(addprefix law/,$(addsuffix .c,$(LAW_MODULES)))
LAW_OBJ := $(addprefix $(BUILD)/law/,$(addsuffix .o,$(LAW_MODULES)))
LAW_HDR := $(wildcard law/*.h)
LAW_LIB := $(BUILD)/libquadhil_law.a
LAW_SO  := $(BUILD)/libquadhil_law.so
LAW_TEST := $(BUILD)/law_tests

.PHONY: all law test params clean
all: law
law: $(LAW_LIB) $(LAW_SO)

$(BUILD)/law/%.o: law/%.c $(LAW_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(LAW_CFLAGS) -c $< -o $@

$(LAW_LIB): $(LAW_OBJ)
	rm -f $@
	$(AR) rcs $@ $^

$(LAW_SO): $(LAW_OBJ)
	$(CC) -shared -o $@ $^ $(LDLIBS)

$(LAW_TEST): $(wildcard law/tests/*.c) $(wildcard law/tests/*.h) $(LAW_LIB)
	$(CC) $(LAW_CFLAGS) -Ilaw/tests $(wildcard law/tests/*.c) -o $@ $(LAW_LIB) $(LDLIBS)

test: law $(LAW_TEST)
	./$(LAW_TEST)

params:
	$(PYTHON) tools/gen_params.py

clean:
	rm -rf $(BUILD)

-include app/app.mk boards/host/host.mk boards/mps2_an386/board.mk
