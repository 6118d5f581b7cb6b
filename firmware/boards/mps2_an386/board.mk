# The mps2-an386 board (QEMU's Cortex-M4F): included by firmware/Makefile, or run alone:
#   make -f firmware/boards/mps2_an386/board.mk mps2-selftest
# Images: $(MPS2_BUILD)/selftest.elf (board self-test), $(MPS2_BUILD)/quadhil-fw.elf (the law
# and the application: target mps2, needs firmware/app and firmware/law).
MPS2_DIR   := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
MPS2_FW    := $(abspath $(MPS2_DIR)/../..)
MPS2_BUILD ?= $(MPS2_FW)/build/mps2_an386

MPS2_CC      ?= arm-none-eabi-gcc
MPS2_SIZE    ?= arm-none-eabi-size
MPS2_ARCH    := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
MPS2_WARN    := -Wall -Wextra -Werror -Wdouble-promotion -Wconversion
MPS2_CFLAGS  := $(MPS2_ARCH) -std=c99 -O2 -g $(MPS2_WARN) -ffunction-sections -fdata-sections \
                -fstack-usage -ffreestanding -fno-common
MPS2_LDFLAGS := $(MPS2_ARCH) -T $(MPS2_DIR)/mps2_an386.ld -nostartfiles --specs=nano.specs \
                -Wl,--gc-sections -Wl,--no-warn-rwx-segments
MPS2_LIBS    := -lm -lc -lgcc

MPS2_BOARD_SRCS := startup.c cmsdk_uart.c systick_clock.c board_mps2.c main.c
MPS2_BOARD_C    := $(addprefix $(MPS2_DIR)/,$(MPS2_BOARD_SRCS))
MPS2_BOARD_H    := $(wildcard $(MPS2_DIR)/*.h) $(MPS2_FW)/board/board.h

.PHONY: mps2-selftest

mps2-selftest: $(MPS2_BUILD)/selftest.elf

# One compiler run per image (a few files): simple, and the .su stack-usage files land in the
# image's own directory.
$(MPS2_BUILD)/selftest.elf: $(MPS2_BOARD_C) $(MPS2_BOARD_H) $(MPS2_DIR)/selftest/selftest_app.c \
                            $(MPS2_DIR)/selftest/fw_app.h $(MPS2_DIR)/mps2_an386.ld
	@mkdir -p $(MPS2_BUILD)/selftest
	cd $(MPS2_BUILD)/selftest && $(MPS2_CC) $(MPS2_CFLAGS) -I$(MPS2_DIR) -I$(MPS2_FW)/board \
	  -I$(MPS2_DIR)/selftest $(MPS2_BOARD_C) $(MPS2_DIR)/selftest/selftest_app.c \
	  $(MPS2_LDFLAGS) -Wl,-Map=$@.map $(MPS2_LIBS) -o $@
	$(MPS2_SIZE) $@
