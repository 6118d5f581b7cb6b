# The host board: quadhil-fw, the firmware as a POSIX program (software in the loop).
# Included by firmware/Makefile after app/app.mk.
#
#   make -C firmware host      build/host/quadhil-fw

HOST_MODULES := main board_host host_link
HOST_OBJ     := $(addprefix $(BUILD)/host/,$(addsuffix .o,$(HOST_MODULES)))
HOST_CFLAGS  := $(APP_CFLAGS) -D_GNU_SOURCE -Iboards/host
HOST_FW      := $(BUILD)/host/quadhil-fw

.PHONY: host
all: host
host: $(HOST_FW)

$(BUILD)/host/%.o: boards/host/%.c $(wildcard boards/host/*.h) $(APP_HDR) $(LAW_HDR) | $(MAVLINK_H)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) -c $< -o $@

$(HOST_FW): $(HOST_OBJ) $(APP_LIB) $(LAW_LIB)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $^ $(LDLIBS)
