/**
 * impulse_applicator.ino - pin layer of the sawbench impulse applicator.
 *
 * Board: ATmega328P at 16 MHz (Arduino Uno or Nano). All decisions live in the
 * portable core (src/ia_core.*) and protocol (src/ia_protocol.*); this file
 * only binds them to pins, Timer1, the UART and the watchdog.
 *
 * Timer1 runs in CTC mode at 1 kHz (16 MHz / 64 / 250): its compare interrupt
 * samples the inputs, runs Core::tick() and switches the magnet channels, so a
 * pull lasts exactly the requested number of 1 ms ticks. now_us() reads
 * TCNT1 (4 us resolution) to time the MCU's own output edges (on the same
 * resonator, so it cannot see the clock's error; see README "Timing").
 * The drains of both MOSFETs are read back on A0/A1 every tick.
 *
 * Wiring table and safety reasoning: README.md.
 */
#include <Arduino.h>
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/wdt.h>
#include <avr/boot.h>
#include <avr/eeprom.h>
#include <avr/pgmspace.h>
#include "src/ia_core.h"
#include "src/ia_latch.h"
#include "src/ia_protocol.h"
#include "src/ia_hx711.h"

// ---- pin map (Uno/Nano numbering) ----
static const uint8_t PIN_ESTOP = 2;    // NC e-stop contact to GND, pull-up: HIGH = stop
static const uint8_t PIN_FIRE = 3;     // NO push button to GND, pull-up: LOW = pressed
static const uint8_t PIN_KEY = 4;      // key switch to GND, pull-up: LOW = key ON
static const uint8_t PIN_HX_DOUT = 5;  // HX711 DOUT (pull-up: reads "not ready" if absent)
static const uint8_t PIN_HX_SCK = 6;   // HX711 PD_SCK
static const uint8_t PIN_HOLD = 7;     // HOLD channel driver = PD7
static const uint8_t PIN_COUPLE = 8;   // COUPLE channel driver = PB0
static const uint8_t PIN_BUZZER = 9;   // active buzzer via transistor
static const uint8_t PIN_LED = 13;     // status LED (on-board, plus panel LED)
// A0 = PC0: HOLD MOSFET drain through a divider; A1 = PC1: COUPLE drain (HIGH = coil supply present, MOSFET off)

#ifndef IA_OUTPUT_ACTIVE_LOW
#define IA_OUTPUT_ACTIVE_LOW 0         // 1 for relay boards that energise on LOW
#endif

// ---- reset cause, captured before the C runtime and the bootloader's WDT state ----
// Optiboot 8 and later pass the reset cause in r2 (they clear MCUSR); the
// Optiboot 4.4 shipped on the Uno passes nothing, so r2 is then garbage and the
// cause is reported as UNKNOWN. The bootloader's version word is the last word
// of flash (0xFFFF = erased: no bootloader, MCUSR is intact).
static const uint32_t kSelftestMagic = 0x57445431UL;  // "WDT1"
extern "C" {
uint8_t g_mcusr __attribute__((section(".noinit")));
uint8_t g_r2 __attribute__((section(".noinit")));
uint32_t g_selftest_magic __attribute__((section(".noinit")));  // set just before the self-test stops the watchdog
uint16_t g_boot_counter __attribute__((section(".noinit")));
uint16_t g_boot_counter_check __attribute__((section(".noinit")));
// RAM that survived the reset (watchdog, external, DTR) carries this pair; after a
// power-up it is random, and the chance of it matching is 2^-64.
uint32_t g_warm __attribute__((section(".noinit")));
uint32_t g_warm_check __attribute__((section(".noinit")));
// The ESTOP/FAULT latch and the restart interlock, updated every tick (README "Latches and resets").
volatile ia::RamLatch g_ram_latch __attribute__((section(".noinit")));
}
static const uint32_t kWarmMagic = 0x5741524DUL;  // "WARM"
void ia_early_init(void) __attribute__((naked, used, section(".init3")));
void ia_early_init(void) {
  asm volatile("sts g_r2, r2");
  g_mcusr = MCUSR;
  MCUSR = 0;
  wdt_disable();  // a watchdog reset leaves the WDT running at 16 ms
}

static uint8_t bootloader_major() { return pgm_read_byte((uint16_t)(FLASHEND)); }

static ia::Boot boot_cause(uint8_t m);

static ia::Boot trusted_boot_cause() {
  if (g_selftest_magic == kSelftestMagic) {  // the watchdog self-test reset us: proven
    g_selftest_magic = 0;
    return ia::B_WATCHDOG;
  }
  uint8_t major = bootloader_major();
  if (major == 0xFF) return boot_cause(g_mcusr);                  // no bootloader
  if (major >= 8 && major < 0x80) return boot_cause(g_r2 | g_mcusr);  // Optiboot >= 8 passes r2
  return g_mcusr ? boot_cause(g_mcusr) : ia::B_UNKNOWN;           // old bootloader: do not trust r2
}

/** Per-boot nonce: a counter kept in .noinit (random after power-up), never 0. */
static uint16_t next_boot_id() {
  uint16_t c = g_boot_counter;
  if ((uint16_t)~c != g_boot_counter_check) c = (uint16_t)(TCNT0 * 257u + g_r2 + 0x5A5Au);
  ++c;
  if (!c) ++c;
  g_boot_counter = c;
  g_boot_counter_check = (uint16_t)~c;
  return c;
}

// The fuses this firmware expects: README "Fuses" (extended 0xFC, brown-out at 4.3 V).
// They are deliberately not declared with FUSES: the Arduino IDE would copy that section
// (address 0x820000) into the .hex, which must hold flash only.

/** Brown-out level from the extended fuse (BODLEVEL2:0), mV; 0 = disabled. */
static uint16_t bod_mv_from_fuse() {
  uint8_t efuse = boot_lock_fuse_bits_get(GET_EXTENDED_FUSE_BITS) & 0x07;
  switch (efuse) {
    case 0x04: return 4300;
    case 0x05: return 2700;
    case 0x06: return 1800;
    default: return 0;
  }
}

static volatile uint32_t g_ticks = 0;
static volatile bool g_selftest = false;

static inline void write_channel_pins(bool hold, bool couple) {
  hold = hold != (IA_OUTPUT_ACTIVE_LOW != 0);
  couple = couple != (IA_OUTPUT_ACTIVE_LOW != 0);
  uint8_t sreg = SREG;
  cli();
  if (hold) PORTD |= _BV(PD7); else PORTD &= (uint8_t)~_BV(PD7);
  if (couple) PORTB |= _BV(PB0); else PORTB &= (uint8_t)~_BV(PB0);
  SREG = sreg;
}

class BoardHal : public ia::Hal {
 public:
  void write_outputs(bool hold, bool couple) override { write_channel_pins(hold, couple); }
  uint32_t now_us() override {
    uint8_t sreg = SREG;
    cli();
    uint32_t t = g_ticks;
    uint16_t c = TCNT1;
    if ((TIFR1 & _BV(OCF1A)) && c < 125) ++t;  // match pending, not yet counted
    SREG = sreg;
    return t * 1000UL + (uint32_t)c * 4UL;
  }
};

class BoardPlatform : public ia::Platform {
 public:
  void write(const char* data, uint16_t len) override { Serial.write((const uint8_t*)data, len); }
  uint16_t write_room() override { int n = Serial.availableForWrite(); return n > 0 ? (uint16_t)n : 0; }
  void lock() override { sreg_ = SREG; cli(); }
  void unlock() override { SREG = sreg_; }
  void selftest_watchdog() override {
    g_selftest_magic = kSelftestMagic;
    g_selftest = true;
  }
  void eeprom_read(uint16_t addr, uint8_t* data, uint8_t len) override {
    eeprom_read_block(data, (const void*)addr, len);
  }
  void eeprom_write(uint16_t addr, const uint8_t* data, uint8_t len) override {
    eeprom_update_block(data, (void*)addr, len);
  }
 private:
  uint8_t sreg_ = 0;
};

class BoardHx711Pins : public ia::Hx711Pins {
 public:
  // Direct port access (PD5, PD6): keeps each masked clock pulse to a few cycles.
  bool dout() override { return (PIND & _BV(PD5)) != 0; }
  void sck(bool high) override { if (high) PORTD |= _BV(PD6); else PORTD &= (uint8_t)~_BV(PD6); }
  void pause() override { delayMicroseconds(1); }
  void lock() override { sreg_ = SREG; cli(); }
  void unlock() override { SREG = sreg_; }
 private:
  uint8_t sreg_ = 0;
};

static BoardHal g_hal;
static BoardPlatform g_platform;
static BoardHx711Pins g_hx_pins;
static ia::LatchKeeper g_latch_keeper;
static ia::Config g_cfg;
static ia::Core g_core(g_hal, g_cfg);
static ia::Protocol g_proto(g_core, g_platform);
static ia::Hx711 g_hx(g_hx_pins);

ISR(TIMER1_COMPA_vect) {
  ++g_ticks;
  ia::Inputs in;
  in.estop = digitalRead(PIN_ESTOP) == HIGH;
  in.key_on = digitalRead(PIN_KEY) == LOW;
  in.button = digitalRead(PIN_FIRE) == LOW;
  uint8_t fb = PINC;  // drains through dividers: HIGH = supply present, MOSFET off
  in.hold_fb = (fb & _BV(PC0)) != 0;
  in.couple_fb = (fb & _BV(PC1)) != 0;
  g_core.tick(in);
  ia::ram_latch_set(g_ram_latch, g_core.latch(), g_core.fault(), g_core.interlock());
  digitalWrite(PIN_LED, g_core.led() ? HIGH : LOW);
  digitalWrite(PIN_BUZZER, g_core.buzzer() ? HIGH : LOW);
}

static ia::Boot boot_cause(uint8_t m) {
  if (m & _BV(WDRF)) return ia::B_WATCHDOG;
  if (m & _BV(BORF)) return ia::B_BROWNOUT;
  if (m & _BV(EXTRF)) return ia::B_EXTERNAL;
  if (m & _BV(PORF)) return ia::B_POWER;
  return ia::B_UNKNOWN;
}

void setup() {
  // Channels first: drive the rest level before the pins become outputs.
  write_channel_pins(false, false);
  pinMode(PIN_HOLD, OUTPUT);
  pinMode(PIN_COUPLE, OUTPUT);
  write_channel_pins(false, false);
  pinMode(PIN_ESTOP, INPUT_PULLUP);
  pinMode(PIN_FIRE, INPUT_PULLUP);
  pinMode(PIN_KEY, INPUT_PULLUP);
  pinMode(PIN_HX_DOUT, INPUT_PULLUP);
  digitalWrite(PIN_HX_SCK, LOW);
  pinMode(PIN_HX_SCK, OUTPUT);
  pinMode(PIN_BUZZER, OUTPUT);
  pinMode(PIN_LED, OUTPUT);
  pinMode(A0, INPUT);  // read-back dividers (no pull-up: an open divider reads LOW = fault)
  pinMode(A1, INPUT);

  Serial.begin(115200);
  // The latch kept across the reset, and whether this is a cold boot (restart interlock).
  bool ram_valid = g_warm == kWarmMagic && g_warm_check == ~kWarmMagic;
  ia::BootPlan plan = ia::plan_boot(trusted_boot_cause(), ram_valid, g_ram_latch, g_platform);
  g_latch_keeper.begin(plan.saved, plan.saved_fault);
  ia::ram_latch_set(g_ram_latch, plan.latched, plan.fault, plan.interlock);
  g_warm = kWarmMagic;
  g_warm_check = ~kWarmMagic;
  g_core.begin(plan.cause, next_boot_id(), plan.interlock, plan.latched, plan.fault);
  g_core.set_bod_mv(bod_mv_from_fuse());
  int32_t cal = 0;
  bool cal_ok = ia::load_calibration(g_platform, cal);
  g_core.set_lc_cal_restored(cal, cal_ok);

  // Timer1: CTC, prescaler 64, 250 counts = 1 ms.
  cli();
  TCCR1A = 0;
  TCCR1B = 0;
  TCNT1 = 0;
  OCR1A = 249;
  TIFR1 = _BV(OCF1A);
  TCCR1B = _BV(WGM12) | _BV(CS11) | _BV(CS10);
  TIMSK1 = _BV(OCIE1A);
  sei();

  wdt_enable(WDTO_250MS);
  g_proto.banner();
}

void loop() {
  // Feed the watchdog only while the tick interrupt is alive too.
  static uint32_t last_tick = 0;
  uint8_t sreg = SREG;
  cli();
  uint32_t now = g_ticks;
  SREG = sreg;
  if (now != last_tick && !g_selftest) {
    wdt_reset();
    last_tick = now;
  }

  // Output first (pending line, then events), so input cannot starve the events;
  // then at most IA_RX_BUDGET bytes, and none while a reply is still being sent.
  g_proto.poll_events();
  for (uint8_t n = 0; n < IA_RX_BUDGET && g_proto.accepting() && Serial.available() > 0; ++n)
    g_proto.feed((char)Serial.read());

  if (g_hx.ready()) {
    int32_t cn = g_core.scale_sample(g_hx.read());  // the division runs with interrupts on
    g_platform.lock();
    g_core.record_force(cn);
    g_platform.unlock();
  }
  g_latch_keeper.poll(g_core, g_platform);  // the latch into EEPROM (a few ms, only when it changes)
  g_proto.poll_events();
}
