#!/bin/sh
# Packages to build the firmware (no downloads beyond apt) and run the host
# tests: AVR toolchain + Arduino core, host C++ compiler, Python 3 with
# PyYAML/NumPy/SciPy (header generation) and simavr (running the .elf).
# Usage: sudo firmware/install-deps.sh   (or as root in CI)
set -eu
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends \
    make gcc-avr avr-libc binutils-avr arduino-core-avr \
    g++ python3 python3-yaml python3-numpy python3-scipy
# simavr: runs build/rwp.elf on a simulated ATmega328P (`make sim`, pytest -m firmware)
$SUDO apt-get install -y --no-install-recommends \
    simavr libsimavr-dev libsimavrparts1 libelf-dev pkg-config gcc libc6-dev
