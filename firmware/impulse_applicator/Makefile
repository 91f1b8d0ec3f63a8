# Impulse applicator firmware: AVR build, host tests, simavr bridge.
#
#   make                 AVR firmware -> build/avr/impulse_applicator.{elf,hex}, prints sizes
#   make test            portable core + protocol host tests (g++, fake clock and pins)
#   make simavr-bridge   host program that runs the real ELF with its UART on a pty
#   make sim             build both, then run the bridge (prints "PTY <path>")
#   make clean
#
# Needs: gcc-avr avr-libc arduino-core-avr (AVR build), g++ (tests),
#        simavr libsimavr-dev libsimavrparts1 libelf-dev (bridge).

NAME        := impulse_applicator
BUILD       := build
ARDUINO_DIR ?= /usr/share/arduino/hardware/arduino/avr
CORE_DIR    := $(ARDUINO_DIR)/cores/arduino
VARIANT_DIR := $(ARDUINO_DIR)/variants/standard
MCU         ?= atmega328p
F_CPU       ?= 16000000UL

AVR_CC      ?= avr-gcc
AVR_CXX     ?= avr-g++
AVR_OBJCOPY ?= avr-objcopy
AVR_SIZE    ?= avr-size
CXX         ?= g++
CC          ?= gcc

AVR_DEFS  := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DARDUINO=10819 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
             -DDECIMAL_DIG=__DECIMAL_DIG__ $(EXTRA_DEFS)
# -fno-tree-switch-conversion: the name tables stay code in flash instead of lookup tables in RAM
AVR_OPT   := -Os -ffunction-sections -fdata-sections -fno-tree-switch-conversion -Wall
AVR_INC   := -I$(CORE_DIR) -I$(VARIANT_DIR) -Isrc
AVR_CFLAGS   := $(AVR_DEFS) $(AVR_OPT) $(AVR_INC) -std=gnu11
AVR_CXXFLAGS := $(AVR_DEFS) $(AVR_OPT) $(AVR_INC) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fno-rtti
AVR_LDFLAGS  := -mmcu=$(MCU) -Os -Wl,--gc-sections

AVR_OUT   := $(BUILD)/avr
CORE_C    := $(wildcard $(CORE_DIR)/*.c)
CORE_CPP  := $(wildcard $(CORE_DIR)/*.cpp)
CORE_S    := $(wildcard $(CORE_DIR)/*.S)
CORE_OBJS := $(patsubst $(CORE_DIR)/%,$(AVR_OUT)/core/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))
APP_SRCS  := src/ia_core.cpp src/ia_protocol.cpp src/ia_hx711.cpp src/ia_latch.cpp
APP_OBJS  := $(patsubst src/%,$(AVR_OUT)/app/%.o,$(APP_SRCS)) $(AVR_OUT)/app/$(NAME).ino.o
HEADERS   := $(wildcard src/*.h)

ELF := $(AVR_OUT)/$(NAME).elf
HEX := $(AVR_OUT)/$(NAME).hex

HOST_OUT  := $(BUILD)/host
HOST_TEST := $(HOST_OUT)/test_core
HOST_CXXFLAGS := -std=c++11 -O1 -g -Wall -Wextra -Werror -fsanitize=undefined -fno-sanitize-recover=undefined -DIA_HOST_TEST=1 -Isrc -Itest
TEST_SRCS := $(wildcard test/*.cpp)

BRIDGE    := $(BUILD)/simavr_bridge
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr simavrparts 2>/dev/null || echo -I/usr/include/simavr -I/usr/include/simavr/parts)
SIMAVR_LIBS   := -lsimavr -lelf -lpthread -lutil

.PHONY: all size test simavr-bridge sim clean
all: $(HEX) size

size: $(ELF)
	$(AVR_SIZE) -C --mcu=$(MCU) $(ELF)

$(HEX): $(ELF)
	$(AVR_OBJCOPY) -O ihex -R .eeprom -R .fuse -R .lock -R .signature $< $@

$(ELF): $(APP_OBJS) $(CORE_OBJS)
	$(AVR_CC) $(AVR_LDFLAGS) -o $@ $(APP_OBJS) $(CORE_OBJS) -lm

$(AVR_OUT)/core/%.c.o: $(CORE_DIR)/%.c
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_CFLAGS) -c $< -o $@

$(AVR_OUT)/core/%.cpp.o: $(CORE_DIR)/%.cpp
	@mkdir -p $(dir $@)
	$(AVR_CXX) $(AVR_CXXFLAGS) -c $< -o $@

$(AVR_OUT)/core/%.S.o: $(CORE_DIR)/%.S
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_DEFS) $(AVR_INC) -x assembler-with-cpp -c $< -o $@

$(AVR_OUT)/app/%.cpp.o: src/%.cpp $(HEADERS)
	@mkdir -p $(dir $@)
	$(AVR_CXX) $(AVR_CXXFLAGS) -Wextra -c $< -o $@

$(AVR_OUT)/app/$(NAME).ino.o: $(NAME).ino $(HEADERS)
	@mkdir -p $(dir $@)
	$(AVR_CXX) $(AVR_CXXFLAGS) -I. -x c++ -include Arduino.h -c $< -o $@

test: $(HOST_TEST)
	./$(HOST_TEST)

$(HOST_TEST): $(APP_SRCS) $(TEST_SRCS) $(HEADERS) $(wildcard test/*.h)
	@mkdir -p $(dir $@)
	$(CXX) $(HOST_CXXFLAGS) -o $@ $(APP_SRCS) $(TEST_SRCS)

simavr-bridge: $(BRIDGE)

$(BRIDGE): sim/simavr_bridge.c
	@mkdir -p $(dir $@)
	$(CC) -std=gnu11 -O2 -Wall -Wextra $(SIMAVR_CFLAGS) -o $@ $< $(SIMAVR_LIBS)

sim: $(HEX) $(BRIDGE)
	./$(BRIDGE) $(ELF)

clean:
	rm -rf $(BUILD)
