# lanepilot firmware build.
#
#   make host-test   build the plain C++ core with g++ -Wall -Wextra -Werror and run its unit tests
#   make avr         build the Uno sketch (atmega328p, 16 MHz) against Debian's Arduino core:
#                    $(BUILD)/avr/lanepilot_fw.elf and .hex, and report flash/RAM use
#   make sim         build the simavr harness $(BUILD)/sim/lp_sim
#   make host-lib    build the core as a shared library with a C API, $(BUILD)/host/liblpcore.so, for
#                    host programs such as the simulator (host/lp_capi.h)
#   make clean       remove $(BUILD)
#
# Variables: BUILD (output folder, default ./build), PROTOCOL=paper (build-time default format),
# ARDUINO_DIR (default /usr/share/arduino), SAN= (turn off the host sanitizers).

BUILD ?= build
PROTOCOL ?= framed

CORE_SRCS := src/lp_protocol.cpp src/lp_pid.cpp src/lp_mixer.cpp src/lp_controller.cpp
CORE_HDRS := $(wildcard src/*.h)
TEST_SRCS := $(wildcard tests/test_*.cpp)
TEST_HDRS := $(wildcard tests/*.h)

ifeq ($(PROTOCOL),paper)
PROTO_DEF := -DLP_PROTOCOL_DEFAULT=LP_PROTO_PAPER
else ifeq ($(PROTOCOL),framed)
PROTO_DEF := -DLP_PROTOCOL_DEFAULT=LP_PROTO_FRAMED
else
$(error PROTOCOL must be paper or framed, not $(PROTOCOL))
endif

# ---- host ---------------------------------------------------------------------------------------
HOST_CXX ?= g++
SAN ?= -fsanitize=address,undefined -fno-sanitize-recover=all
HOST_CXXFLAGS := -std=c++11 -O1 -g -Wall -Wextra -Werror -Isrc -Itests $(SAN)

HOST_DIR := $(BUILD)/host

.PHONY: host-test host-lib avr sim clean all

all: host-test avr

$(HOST_DIR)/lp_tests: $(CORE_SRCS) $(TEST_SRCS) $(CORE_HDRS) $(TEST_HDRS) Makefile
	@mkdir -p $(HOST_DIR)
	$(HOST_CXX) $(HOST_CXXFLAGS) -o $@ $(CORE_SRCS) $(TEST_SRCS)

host-test: $(HOST_DIR)/lp_tests
	$(HOST_DIR)/lp_tests

# No sanitizers here: the library is loaded into other processes (e.g. Python via ctypes).
$(HOST_DIR)/liblpcore.so: $(CORE_SRCS) host/lp_capi.cpp host/lp_capi.h $(CORE_HDRS) Makefile
	@mkdir -p $(HOST_DIR)
	$(HOST_CXX) -std=c++11 -O2 -g -Wall -Wextra -Werror -fPIC -shared -Isrc -Ihost -o $@ $(CORE_SRCS) host/lp_capi.cpp

host-lib: $(HOST_DIR)/liblpcore.so

# ---- AVR (Arduino Uno) ----------------------------------------------------------------------------
ARDUINO_DIR ?= /usr/share/arduino
ARDUINO_CORE := $(ARDUINO_DIR)/hardware/arduino/avr/cores/arduino
ARDUINO_VARIANT := $(ARDUINO_DIR)/hardware/arduino/avr/variants/standard
MCU := atmega328p
F_CPU := 16000000L
# Uno limits (boards.txt: upload.maximum_size / upload.maximum_data_size).
FLASH_MAX := 32256
RAM_MAX := 2048

AVR_CC := avr-gcc
AVR_CXX := avr-g++
AVR_OBJCOPY := avr-objcopy
AVR_SIZE := avr-size

AVR_DEFS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DARDUINO=10807 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
            -DDECIMAL_DIG=9 $(PROTO_DEF)
AVR_COMMON := $(AVR_DEFS) -Os -g -ffunction-sections -fdata-sections -I$(ARDUINO_CORE) -I$(ARDUINO_VARIANT)
AVR_CFLAGS := $(AVR_COMMON) -std=gnu11
AVR_CXXFLAGS := $(AVR_COMMON) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fno-rtti
# Our own code (core + sketch) is held to the same warning bar as on the host.
AVR_OWN_FLAGS := -Wall -Wextra -Werror -I.

AVR_DIR := $(BUILD)/avr
ARDUINO_C := $(wildcard $(ARDUINO_CORE)/*.c)
ARDUINO_CPP := $(wildcard $(ARDUINO_CORE)/*.cpp)
ARDUINO_S := $(wildcard $(ARDUINO_CORE)/*.S)
ARDUINO_OBJS := $(patsubst $(ARDUINO_CORE)/%,$(AVR_DIR)/arduino/%.o,$(ARDUINO_C) $(ARDUINO_CPP) $(ARDUINO_S))
OWN_OBJS := $(patsubst src/%.cpp,$(AVR_DIR)/src/%.o,$(CORE_SRCS)) $(AVR_DIR)/lanepilot_fw.ino.o
ELF := $(AVR_DIR)/lanepilot_fw.elf
HEX := $(AVR_DIR)/lanepilot_fw.hex

avr: $(HEX) $(AVR_DIR)/size.txt
	@cat $(AVR_DIR)/size.txt

$(AVR_DIR)/arduino/%.c.o: $(ARDUINO_CORE)/%.c
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_CFLAGS) -c $< -o $@

$(AVR_DIR)/arduino/%.cpp.o: $(ARDUINO_CORE)/%.cpp
	@mkdir -p $(dir $@)
	$(AVR_CXX) $(AVR_CXXFLAGS) -c $< -o $@

$(AVR_DIR)/arduino/%.S.o: $(ARDUINO_CORE)/%.S
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_COMMON) -x assembler-with-cpp -c $< -o $@

$(AVR_DIR)/core.a: $(ARDUINO_OBJS)
	@rm -f $@
	avr-ar rcs $@ $^

$(AVR_DIR)/src/%.o: src/%.cpp $(CORE_HDRS) Makefile
	@mkdir -p $(dir $@)
	$(AVR_CXX) $(AVR_CXXFLAGS) $(AVR_OWN_FLAGS) -c $< -o $@

# The .ino is C++ with Arduino.h implied, exactly as the IDE compiles it.
$(AVR_DIR)/lanepilot_fw.ino.o: lanepilot_fw/lanepilot_fw.ino $(CORE_HDRS) Makefile
	@mkdir -p $(dir $@)
	$(AVR_CXX) $(AVR_CXXFLAGS) $(AVR_OWN_FLAGS) -x c++ -include Arduino.h -c $< -o $@

$(ELF): $(OWN_OBJS) $(AVR_DIR)/core.a
	$(AVR_CC) -mmcu=$(MCU) -Os -Wl,--gc-sections -o $@ $(OWN_OBJS) $(AVR_DIR)/core.a -lm

$(HEX): $(ELF)
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

# flash = .text + .data, RAM = .data + .bss + .noinit (static; the stack comes on top).
$(AVR_DIR)/size.txt: $(ELF)
	@$(AVR_SIZE) -A $< | awk -v fmax=$(FLASH_MAX) -v rmax=$(RAM_MAX) ' \
	  $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{n=$$2} \
	  END { f=t+d; r=d+b+n; \
	        printf "flash=%d flash_max=%d ram=%d ram_max=%d\n", f, fmax, r, rmax > "$@"; \
	        if (f > fmax || r > rmax) { printf "firmware too large: flash %d/%d, RAM %d/%d\n", f, fmax, r, rmax > "/dev/stderr"; exit 1 } }' \
	  || { rm -f $@; exit 1; }

# ---- simavr harness --------------------------------------------------------------------------------
SIM_DIR := $(BUILD)/sim
SIM_CC ?= gcc
SIM_CFLAGS := -std=gnu11 -O2 -g -Wall -Wextra -Werror -Isrc $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
SIM_LIBS := $(shell pkg-config --libs simavr 2>/dev/null || echo -lsimavr) -lelf -lutil

$(SIM_DIR)/lp_sim: sim/lp_sim.c src/lp_config.h Makefile
	@mkdir -p $(SIM_DIR)
	$(SIM_CC) $(SIM_CFLAGS) -o $@ $< $(SIM_LIBS)

sim: $(SIM_DIR)/lp_sim

clean:
	rm -rf $(BUILD)
