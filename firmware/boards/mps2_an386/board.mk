# The mps2-an386 board (QEMU's Cortex-M4F, arm-none-eabi-gcc and newlib from Debian).
# Included by firmware/Makefile (which defines the law's and the application's sources), or
# run alone for the board self-test:
#
#   make -C firmware mps2            $(MPS2_BUILD)/quadhil-fw.elf: law + application + board
#   make -C firmware mps2-selftest   $(MPS2_BUILD)/selftest.elf: the board alone
#   make -f firmware/boards/mps2_an386/board.mk mps2-selftest
#
# MPS2_CONFIG is the C file of mps2_configure() (the design model a mission compiles in;
# default_config.c keeps the application's defaults). Every file is compiled with all of the
# firmware's warnings as errors; the generated MAVLink headers are -isystem as in app/app.mk.
MPS2_DIR    := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
MPS2_FW     := $(abspath $(MPS2_DIR)/../..)
MPS2_BUILD  ?= $(MPS2_FW)/build/mps2_an386
MPS2_CONFIG ?= $(MPS2_DIR)/default_config.c

MPS2_CC      ?= arm-none-eabi-gcc
MPS2_SIZE    ?= arm-none-eabi-size
MPS2_ARCH    := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
MPS2_WARN    := -std=c99 -Wall -Wextra -Werror -Wdouble-promotion -Wconversion
MPS2_CFLAGS  := $(MPS2_ARCH) -O2 -g $(MPS2_WARN) -ffunction-sections -fdata-sections \
                -fstack-usage -fno-common
MPS2_LDFLAGS := $(MPS2_ARCH) -T $(MPS2_DIR)/mps2_an386.ld -nostartfiles --specs=nano.specs \
                -Wl,--gc-sections -Wl,--no-warn-rwx-segments
MPS2_LIBS    := -lm -lc -lgcc

MPS2_BOARD_C := $(addprefix $(MPS2_DIR)/,startup.c cmsdk_uart.c systick_clock.c board_mps2.c main.c)
MPS2_BOARD_H := $(wildcard $(MPS2_DIR)/*.h) $(MPS2_FW)/board/board.h

# One compiler run per image (some 25 files): the .su stack-usage files land beside it
# (IMAGE-MODULE.su).
define mps2_link
	@mkdir -p $(dir $@)
	$(MPS2_CC) $(MPS2_CFLAGS) $(1) $(2) $(MPS2_LDFLAGS) -Wl,-Map=$@.map $(MPS2_LIBS) -o $@
	$(MPS2_SIZE) $@
endef

.PHONY: mps2-selftest mps2

mps2-selftest: $(MPS2_BUILD)/selftest.elf

MPS2_SELFTEST_C := $(MPS2_DIR)/selftest/selftest_app.c $(MPS2_DIR)/selftest/selftest_config.c
$(MPS2_BUILD)/selftest.elf: $(MPS2_BOARD_C) $(MPS2_BOARD_H) $(MPS2_SELFTEST_C) \
                            $(MPS2_DIR)/selftest/fw_app.h $(MPS2_DIR)/mps2_an386.ld
	$(call mps2_link,-I$(MPS2_DIR) -I$(MPS2_FW)/board -I$(MPS2_DIR)/selftest,\
	  $(MPS2_BOARD_C) $(MPS2_SELFTEST_C))

ifdef APP_MODULES
MPS2_FW_C := $(MPS2_BOARD_C) $(MPS2_CONFIG) $(addprefix $(MPS2_FW)/,$(LAW_SRC)) \
             $(addprefix $(MPS2_FW)/app/,$(addsuffix .c,$(APP_MODULES)))
MPS2_FW_INC := -I$(MPS2_DIR) -I$(MPS2_FW)/board -I$(MPS2_FW)/app -I$(MPS2_FW)/law \
               -isystem $(abspath $(MAVLINK_DIR))

mps2: $(MPS2_BUILD)/quadhil-fw.elf

$(MPS2_BUILD)/quadhil-fw.elf: $(MPS2_FW_C) $(MPS2_BOARD_H) $(APP_HDR) $(LAW_HDR) \
                              $(MPS2_DIR)/mps2_an386.ld | $(MAVLINK_H)
	$(call mps2_link,$(MPS2_FW_INC),$(MPS2_FW_C))
else
mps2:
	@echo "mps2: build it with make -C firmware mps2 (the law and the application)"; exit 1
endif
