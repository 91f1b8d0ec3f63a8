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
 * TCNT1 (4 us resolution) to measure the applied duration between the edges.
 *
 * Wiring table and safety reasoning: README.md.
 */
#include <Arduino.h>
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/wdt.h>
#include "src/ia_core.h"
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

#ifndef IA_OUTPUT_ACTIVE_LOW
#define IA_OUTPUT_ACTIVE_LOW 0         // 1 for relay boards that energise on LOW
#endif

// ---- reset cause, captured before the C runtime and the bootloader's WDT state ----
extern "C" {
uint8_t g_mcusr __attribute__((section(".noinit")));
}
void ia_early_init(void) __attribute__((naked, used, section(".init3")));
void ia_early_init(void) {
  asm volatile("sts g_mcusr, r2");  // Optiboot passes the reset cause in r2
  if (MCUSR) g_mcusr = MCUSR;       // other bootloaders (or none) leave it in MCUSR
  MCUSR = 0;
  wdt_disable();  // a watchdog reset leaves the WDT running at 16 ms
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
  void lock() override { sreg_ = SREG; cli(); }
  void unlock() override { SREG = sreg_; }
  void selftest_watchdog() override { g_selftest = true; }
 private:
  uint8_t sreg_ = 0;
};

class BoardHx711Pins : public ia::Hx711Pins {
 public:
  bool dout() override { return digitalRead(PIN_HX_DOUT) == HIGH; }
  void sck(bool high) override { digitalWrite(PIN_HX_SCK, high ? HIGH : LOW); }
  void pause() override { delayMicroseconds(1); }
  void lock() override { sreg_ = SREG; cli(); }
  void unlock() override { SREG = sreg_; }
 private:
  uint8_t sreg_ = 0;
};

static BoardHal g_hal;
static BoardPlatform g_platform;
static BoardHx711Pins g_hx_pins;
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
  g_core.tick(in);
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

  Serial.begin(115200);
  g_core.begin(boot_cause(g_mcusr));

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

  while (Serial.available() > 0) g_proto.feed((char)Serial.read());

  if (g_hx.ready()) {
    int32_t raw = g_hx.read();
    g_platform.lock();
    g_core.force_sample(raw);
    g_platform.unlock();
  }
  g_proto.poll_events();
}
