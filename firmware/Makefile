# Build the rig firmware for the Arduino Uno with Debian's gcc-avr, avr-libc
# and arduino-core-avr (no downloads), and run the host tests of the logic.
#
#   make            build/rwp.hex, build/rwp.elf, and the flash/RAM report
#   make test       host tests (g++ -Wall -Wextra -Werror) + golden + parity
#   make clean
#
# generated_params.h is regenerated from $(PARAMS) when python3 (with
# PyYAML, SciPy and Numba: the pipeline's estimator gains) and that file are
# available; otherwise the committed copy is used.

ARDUINO_DIR ?= /usr/share/arduino/hardware/arduino/avr
CORE_DIR    := $(ARDUINO_DIR)/cores/arduino
VARIANT_DIR := $(ARDUINO_DIR)/variants/standard
PARAMS      ?= ../params.yaml
PYTHON      ?= python3
HEADER_GEN  := ../pipeline/rig/firmware_header.py
B           := build

MCU   := atmega328p
F_CPU := 16000000L
FLASH_MAX := 32256
RAM_MAX   := 2048

CC      := avr-gcc
CXX     := avr-g++
OBJCOPY := avr-objcopy
SIZE    := avr-size

DEFS   := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DARDUINO=10807 -DARDUINO_AVR_UNO \
          -DARDUINO_ARCH_AVR -DDECIMAL_DIG=__DECIMAL_DIG__ $(RIG_CFLAGS)
INCS   := -I$(CORE_DIR) -I$(VARIANT_DIR) -Irwp
OPT    := -Os -g -ffunction-sections -fdata-sections -flto
CFLAGS_CORE   := $(DEFS) $(INCS) $(OPT) -std=gnu11
CXXFLAGS_CORE := $(DEFS) $(INCS) $(OPT) -std=gnu++11 -fno-exceptions \
                 -fno-threadsafe-statics -fpermissive -w
# Our own code: warnings are errors here too, on the 16-bit-int target.
CXXFLAGS_RWP  := $(DEFS) $(INCS) $(OPT) -std=gnu++11 -fno-exceptions \
                 -fno-threadsafe-statics -Wall -Wextra -Werror
LDFLAGS := -mmcu=$(MCU) -Os -flto -fuse-linker-plugin -Wl,--gc-sections

CORE_C   := $(wildcard $(CORE_DIR)/*.c)
CORE_CPP := $(wildcard $(CORE_DIR)/*.cpp)
CORE_S   := $(wildcard $(CORE_DIR)/*.S)
CORE_OBJ := $(patsubst $(CORE_DIR)/%,$(B)/core/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))

LOGIC_SRC := $(wildcard rwp/src/*.cpp)
LOGIC_HDR := $(wildcard rwp/src/*.h) rwp/rig_config.h rwp/generated_params.h
RWP_OBJ   := $(patsubst rwp/src/%.cpp,$(B)/rwp/%.o,$(LOGIC_SRC)) $(B)/rwp/rwp.ino.o

.PHONY: all size test clean header
all: $(B)/rwp.hex size

# ---- generated header -------------------------------------------------------
HAVE_PY := $(shell PYTHONPATH=.. $(PYTHON) -c "import yaml, scipy, numba" >/dev/null 2>&1 && echo yes)
ifneq ($(and $(HAVE_PY),$(wildcard $(PARAMS))),)
rwp/generated_params.h: $(PARAMS) $(HEADER_GEN) $(wildcard ../pipeline/estimate/*.py)
	PYTHONPATH=.. $(PYTHON) $(HEADER_GEN) $(PARAMS) $@
	@touch $@
endif
header: rwp/generated_params.h

# ---- Arduino core -----------------------------------------------------------
$(B)/core/%.c.o: $(CORE_DIR)/%.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_CORE) -c $< -o $@
$(B)/core/%.cpp.o: $(CORE_DIR)/%.cpp
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS_CORE) -c $< -o $@
$(B)/core/%.S.o: $(CORE_DIR)/%.S
	@mkdir -p $(@D)
	$(CC) $(DEFS) $(INCS) -x assembler-with-cpp -c $< -o $@
$(B)/core.a: $(CORE_OBJ)
	rm -f $@
	avr-gcc-ar rcs $@ $^

# ---- sketch -----------------------------------------------------------------
$(B)/rwp/%.o: rwp/src/%.cpp $(LOGIC_HDR)
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS_RWP) -c $< -o $@
$(B)/rwp/rwp.ino.o: rwp/rwp.ino $(LOGIC_HDR)
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS_RWP) -x c++ -include Arduino.h -c $< -o $@

$(B)/rwp.elf: $(RWP_OBJ) $(B)/core.a
	$(CC) $(LDFLAGS) -o $@ $(RWP_OBJ) $(B)/core.a -lm
$(B)/rwp.hex: $(B)/rwp.elf
	$(OBJCOPY) -O ihex -R .eeprom $< $@

size: $(B)/rwp.elf
	@$(SIZE) -C --mcu=$(MCU) $<
	@$(SIZE) -A $< | awk -v fmax=$(FLASH_MAX) -v rmax=$(RAM_MAX) ' \
	  $$1==".text"||$$1==".data" {flash+=$$2} $$1==".data"||$$1==".bss"||$$1==".noinit" {ram+=$$2} \
	  END { printf "flash: %d / %d bytes (%.1f%%)\nRAM (static): %d / %d bytes (%.1f%%)\n", \
	        flash, fmax, 100*flash/fmax, ram, rmax, 100*ram/rmax; \
	        if (flash > 0.75*fmax || ram > 0.75*rmax) { print "ERROR: above 75% budget"; exit 1 } }'

-include tests/tests.mk
-include simavr/sim.mk

clean:
	rm -rf $(B)
