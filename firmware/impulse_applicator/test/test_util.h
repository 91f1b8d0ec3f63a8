/**
 * @file test_util.h
 * Tiny host test harness plus the fakes: a fake clock, fake pins and a fake
 * platform that captures protocol output.
 */
#ifndef IA_TEST_UTIL_H
#define IA_TEST_UTIL_H

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>
#include "ia_core.h"
#include "ia_protocol.h"

extern int g_checks, g_failures;

#define CHECK(cond)                                                               \
  do {                                                                            \
    ++g_checks;                                                                   \
    if (!(cond)) {                                                                \
      ++g_failures;                                                               \
      std::printf("  FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);               \
    }                                                                             \
  } while (0)

inline std::string show_(const std::string& s) { return "\"" + s + "\""; }
inline std::string show_(const char* s) { return show_(std::string(s)); }
template <class T>
std::string show_(const T& v) { return std::to_string((long long)v); }
inline bool eq_(const std::string& a, const std::string& b) { return a == b; }
inline bool eq_(const std::string& a, const char* b) { return a == b; }
template <class A, class B>
bool eq_(const A& a, const B& b) { return (long long)a == (long long)b; }

#define CHECK_EQ(a, b)                                                           \
  do {                                                                           \
    ++g_checks;                                                                  \
    if (!eq_((a), (b))) {                                                        \
      ++g_failures;                                                              \
      std::printf("  FAIL %s:%d: %s == %s (%s != %s)\n", __FILE__, __LINE__, #a, \
                  #b, show_(a).c_str(), show_(b).c_str());                       \
    }                                                                            \
  } while (0)

typedef void (*TestFn)();
struct TestReg {
  TestReg(const char* name, TestFn fn);
};
#define TEST(name)                              \
  static void name();                           \
  static TestReg reg_##name(#name, name);       \
  static void name()

/** One write to the channel pins, with the fake clock's time. */
struct PinWrite {
  uint32_t us;
  bool hold, couple;
};

/** Fake clock + fake pins. The timer's microsecond clock advances by the real
 *  tick period (tick_us, 1000 by default; set it to model a resonator error as
 *  the timer sees it) and each now_us() read lands a varying latency into the
 *  tick (latency_us[] cycled), like an interrupt entered late. */
class FakeHal : public ia::Hal {
 public:
  uint32_t us = 0;                 ///< timer time at the start of the current tick
  uint32_t tick_us = 1000;
  std::vector<uint32_t> latency_us = {7};
  size_t reads = 0;
  std::vector<PinWrite> writes;
  bool hold = false, couple = false;
  void write_outputs(bool h, bool c) override {
    hold = h;
    couple = c;
    writes.push_back(PinWrite{us, h, c});
  }
  uint32_t now_us() override { return us + latency_us[reads++ % latency_us.size()]; }
};

/** A core wired to fakes, with helpers to run ticks. */
struct Rig {
  FakeHal hal;
  ia::Config cfg;
  ia::Core core;
  ia::Inputs in;
  // The power stage: coil supply, and whether each MOSFET conducts when driven.
  bool supply = true, hold_mosfet_ok = true, couple_mosfet_ok = true;
  explicit Rig(const ia::Config& c = ia::Config()) : cfg(c), core(hal, cfg) {
    in.estop = false;
    in.key_on = false;
    in.button = false;
    in.hold_fb = in.couple_fb = true;
    core.begin(ia::B_POWER, 0x1234);
    core.set_bod_mv(4300);
  }
  void tick(uint32_t n = 1) {
    for (uint32_t i = 0; i < n; ++i) {
      hal.us += hal.tick_us;
      // drains as the pin layer samples them: HIGH unless the coil has no supply or the MOSFET pulls it down
      in.hold_fb = supply && !(hal.hold && hold_mosfet_ok);
      in.couple_fb = supply && !(hal.couple && couple_mosfet_ok);
      core.tick(in);
    }
  }
  /** Turn the key on and let the debounce settle. */
  void key_on() { in.key_on = true; tick(cfg.debounce_ms + 1); }
  void drain() {
    ia::StateEvent e;
    while (core.take_state_event(e)) {}
  }
  /** Run until the state changes or max ticks pass; returns ticks run. */
  uint32_t until_not(ia::State s, uint32_t max) {
    uint32_t n = 0;
    while (core.state() == s && n < max) { tick(); ++n; }
    return n;
  }
};

/** Captures protocol output lines. */
class FakePlatform : public ia::Platform {
 public:
  std::string out;
  int locks = 0;
  bool locked = false;
  bool watchdog_stopped = false;
  uint16_t room = 0xFFFF;          ///< free transmit buffer reported to the protocol
  uint8_t eeprom[64];
  int eeprom_writes = 0;
  FakePlatform() { for (uint8_t& b : eeprom) b = 0xFF; }
  void write(const char* d, uint16_t n) override {
    if (n > room) std::printf("  FAIL write of %u bytes with %u free\n", n, room), ++g_failures;
    out.append(d, n);
  }
  uint16_t write_room() override { return room; }
  void eeprom_read(uint16_t a, uint8_t* d, uint8_t n) override { for (uint8_t i = 0; i < n; ++i) d[i] = eeprom[a + i]; }
  void eeprom_write(uint16_t a, const uint8_t* d, uint8_t n) override {
    ++eeprom_writes;
    for (uint8_t i = 0; i < n; ++i) eeprom[a + i] = d[i];
  }
  void lock() override {
    if (locked) std::printf("  FAIL nested lock\n"), ++g_failures;
    locked = true;
    ++locks;
  }
  void unlock() override { locked = false; }
  void selftest_watchdog() override { watchdog_stopped = true; }
  /** Pop all complete lines (without "\r\n"). */
  std::vector<std::string> lines() {
    std::vector<std::string> r;
    size_t pos;
    while ((pos = out.find("\r\n")) != std::string::npos) {
      r.push_back(out.substr(0, pos));
      out.erase(0, pos + 2);
    }
    return r;
  }
};

/** Check "payload*XXXX" and return the payload ("" if the checksum is bad). */
std::string verified_payload(const std::string& line);
/** Value of key=... in a payload, or "" if absent. */
std::string field(const std::string& payload, const std::string& key);

#endif
