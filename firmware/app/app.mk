# The portable application (app/): MAVLink on the HIL and ground links around the law.
# Included by firmware/Makefile (CC, PYTHON, BUILD, WARN, CFLAGS, LDLIBS, LAW_HDR, LAW_LIB).
#
# The MAVLink C library is generated at build time by pymavlink's mavgen (MAVLink 2, common
# dialect, the message definitions pymavlink ships) into $(BUILD)/mavlink. It is included
# with -isystem: the generated headers trip -Wconversion, -Wsign-conversion and
# -Waddress-of-packed-member in their own inline code (gcc 12), which is theirs, not ours;
# every file of app/ and boards/ is compiled with all of $(WARN).
#
#   make -C firmware app        build/libquadhil_app.a
#   make -C firmware fuzz       build/fw_fuzz, the link fuzzer (app/tests/fuzz_links.c)
#   make -C firmware fuzz-asan  build/asan/fw_fuzz: the same, law and app included, built
#                               with -fsanitize=address,undefined (any finding is fatal)
#
# mavgen runs on MAVGEN_PYTHON: the project's .venv when there is one (pymavlink is a
# dependency of the Python package), else $(PYTHON).

MAVGEN_PYTHON ?= $(firstword $(wildcard $(abspath ../.venv/bin/python)) $(PYTHON))
MAVLINK_DIR   := $(BUILD)/mavlink
MAVLINK_H     := $(MAVLINK_DIR)/common/mavlink.h
MAVLINK_XML_PY := import os, pymavlink; print(os.path.join(os.path.dirname(pymavlink.__file__), 'dialects', 'v20', 'common.xml'))

APP_MODULES := fw_app fw_hil fw_ground fw_commands fw_params fw_mission fw_telemetry
APP_OBJ     := $(addprefix $(BUILD)/app/,$(addsuffix .o,$(APP_MODULES)))
APP_HDR     := $(wildcard app/*.h) board/board.h
APP_CFLAGS  := $(WARN) $(CFLAGS) -Iapp -Iboard -Ilaw -isystem $(MAVLINK_DIR)
APP_LIB     := $(BUILD)/libquadhil_app.a
FUZZ        := $(BUILD)/fw_fuzz

SAN_FLAGS   := -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all \
               -fno-omit-frame-pointer

.PHONY: app mavlink fuzz fuzz-asan

app: $(APP_LIB)
mavlink: $(MAVLINK_H)

$(MAVLINK_H):
	@mkdir -p $(MAVLINK_DIR)
	$(MAVGEN_PYTHON) -m pymavlink.tools.mavgen --lang=C --wire-protocol=2.0 \
		--output=$(MAVLINK_DIR) "$$($(MAVGEN_PYTHON) -c "$(MAVLINK_XML_PY)")" \
		> $(MAVLINK_DIR)/mavgen.log

$(BUILD)/app/%.o: app/%.c $(APP_HDR) $(LAW_HDR) | $(MAVLINK_H)
	@mkdir -p $(dir $@)
	$(CC) $(APP_CFLAGS) -c $< -o $@

$(APP_LIB): $(APP_OBJ)
	rm -f $@
	$(AR) rcs $@ $^

$(BUILD)/app/tests/%.o: app/tests/%.c $(APP_HDR) $(LAW_HDR) | $(MAVLINK_H)
	@mkdir -p $(dir $@)
	$(CC) $(APP_CFLAGS) -c $< -o $@

fuzz: $(FUZZ)
$(FUZZ): $(BUILD)/app/tests/fuzz_links.o $(APP_LIB) $(LAW_LIB)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $^ $(LDLIBS)

fuzz-asan:
	$(MAKE) --no-print-directory BUILD=$(BUILD)/asan MAVLINK_DIR=$(MAVLINK_DIR) \
		CFLAGS="$(SAN_FLAGS)" \
		LDFLAGS="$(SAN_FLAGS)" fuzz
