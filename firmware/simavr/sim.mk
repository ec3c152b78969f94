# simavr harness: the compiled firmware on a simulated ATmega328P, lock-step
# with a plant elsewhere (pipeline/vrig/simavr_firmware.py). Included by the
# Makefile; `make sim` builds build/rwp.elf and build/sim/rwp_sim.
SIM_CC     ?= cc
SIM_CFLAGS := -O2 -Wall -Wextra -Werror -std=gnu11 $(shell pkg-config --cflags simavr 2>/dev/null)
SIM_LIBS   := $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr) -lelf -lm

.PHONY: sim
sim: $(B)/rwp.elf $(B)/sim/rwp_sim

$(B)/sim/rwp_sim: simavr/rwp_sim.c
	@mkdir -p $(@D)
	@test -f /usr/include/simavr/sim_avr.h || { echo "make sim: needs simavr and libsimavr-dev (firmware/install-deps.sh)"; exit 1; }
	$(SIM_CC) $(SIM_CFLAGS) -o $@ $< $(SIM_LIBS)
