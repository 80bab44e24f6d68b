# A Crazyflie-style firmware build that uses the installed DTPPO runtime: plain
# make and arm-none-eabi-gcc, no CMake. The image runs on qemu's netduinoplus2
# (STM32F405, Cortex-M4F), steps the linked policy and exits through semihosting.
#
#   cmake --preset cortex-m4 && cmake --build --preset cortex-m4
#   cmake --install build/cortex-m4 --prefix /opt/dtppo-m4 --component runtime
#   dtppo convert CHECKPOINT --emit c -o /tmp/policy/dtppo_policy.c
#   make -C examples/consumer-make DTPPO_PREFIX=/opt/dtppo-m4 POLICY_C=/tmp/policy/dtppo_policy.c O=/tmp/consumer-m4
#   make -C examples/consumer-make ... run
#
# DTPPO_PREFIX  the install prefix of the cortex-m4 build (lib/, include/)
# POLICY_C      the .c of `dtppo convert --emit c` (default symbol dtppo_policy_blob); its .h next to it,
#               named dtppo_policy.h here (so: -o .../dtppo_policy.c)
# O             output directory (out of the source tree)

DTPPO_PREFIX ?= /opt/dtppo-m4
POLICY_C ?= dtppo_policy.c
O ?= build

CC := arm-none-eabi-gcc
CPU := -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb
CFLAGS := $(CPU) -std=c11 -Os -Wall -Wextra -Werror -ffunction-sections -fdata-sections \
          -I$(DTPPO_PREFIX)/include -I$(dir $(POLICY_C))
LDFLAGS := $(CPU) -nostartfiles -T stm32f405.ld -Wl,--gc-sections -Wl,-Map=$(O)/consumer.map
# libc for memcpy/memset, libgcc for 64-bit division; the runtime needs no libm and no libstdc++.
LDLIBS := -L$(DTPPO_PREFIX)/lib -ldtppo_runtime -ldtppo_formats -lc -lgcc

# The libraries must be the cortex-m4 build (the package says what it was built for).
PKG_TARGET := $(shell sed -n 's/^target=//p' $(DTPPO_PREFIX)/lib/pkgconfig/dtppo.pc 2>/dev/null)
ifneq ($(PKG_TARGET),cortex-m4)
$(error $(DTPPO_PREFIX) holds no cortex-m4 dtppo install (dtppo.pc target '$(PKG_TARGET)'))
endif

QEMU := qemu-system-arm -M netduinoplus2 -nographic -monitor none -serial null \
        -semihosting-config enable=on,target=native

all: $(O)/consumer.elf

$(O)/%.o: %.c | $(O)
	$(CC) $(CFLAGS) -c $< -o $@
$(O)/policy.o: $(POLICY_C) | $(O)
	$(CC) $(CFLAGS) -c $< -o $@
$(O)/consumer.elf: $(O)/main.o $(O)/startup.o $(O)/policy.o stm32f405.ld $(DTPPO_PREFIX)/lib/libdtppo_runtime.a
	$(CC) $(LDFLAGS) $(O)/main.o $(O)/startup.o $(O)/policy.o $(LDLIBS) -o $@
	arm-none-eabi-size $@
$(O):
	mkdir -p $@

run: $(O)/consumer.elf
	timeout 120 $(QEMU) -kernel $<

clean:
	rm -rf $(O)

.PHONY: all run clean
