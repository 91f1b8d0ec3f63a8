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

/** Fake clock + fake pins: the clock advances 1000 us per tick. */
class FakeHal : public ia::Hal {
 public:
  uint32_t us = 0;
  std::vector<PinWrite> writes;
  bool hold = false, couple = false;
  void write_outputs(bool h, bool c) override {
    hold = h;
    couple = c;
    writes.push_back(PinWrite{us, h, c});
  }
  uint32_t now_us() override { return us + 7; }  // edges happen 7 us into the tick
};

/** A core wired to fakes, with helpers to run ticks. */
struct Rig {
  FakeHal hal;
  ia::Config cfg;
  ia::Core core;
  ia::Inputs in;
  explicit Rig(const ia::Config& c = ia::Config()) : cfg(c), core(hal, cfg) {
    in.estop = false;
    in.key_on = false;
    in.button = false;
    core.begin(ia::B_POWER);
  }
  void tick(uint32_t n = 1) {
    for (uint32_t i = 0; i < n; ++i) {
      hal.us += 1000;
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
  void write(const char* d, uint16_t n) override { out.append(d, n); }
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
