/**
 * @file test_protocol.cpp
 * Host tests of the serial protocol: framing, checksums, replies, events.
 */
#include <cstring>
#include "ia_hx711.h"
#include "test_util.h"

using namespace ia;

struct PRig {
  Rig r;
  FakePlatform p;
  Protocol proto;
  PRig() : proto(r.core, p) {}
  /** Send one line, return the verified reply payloads. */
  std::vector<std::string> send(const std::string& line) {
    for (char c : line) proto.feed(c);
    proto.feed('\n');
    std::vector<std::string> out;
    for (const std::string& l : p.lines()) {
      std::string pl = verified_payload(l);
      CHECK(!pl.empty());
      out.push_back(pl);
    }
    return out;
  }
  std::string one(const std::string& line) {
    std::vector<std::string> v = send(line);
    CHECK_EQ(v.size(), 1u);
    return v.empty() ? "" : v[0];
  }
  std::string with_crc(const std::string& s) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "*%04X", ia::crc16(s.data(), (uint16_t)s.size()));
    return s + buf;
  }
  std::vector<std::string> events() {
    proto.poll_events();
    std::vector<std::string> out;
    for (const std::string& l : p.lines()) out.push_back(verified_payload(l));
    return out;
  }
};

TEST(crc16_ccitt_false_vector) {
  CHECK_EQ(crc16("123456789", 9), 0x29B1);
  CHECK_EQ(crc16("", 0), 0xFFFF);
}

TEST(hello_reports_versions_and_limits) {
  PRig t;
  std::string r = t.one("HELLO");
  CHECK(r.rfind("200 OK", 0) == 0);
  CHECK_EQ(field(r, "proto"), "1");
  CHECK_EQ(field(r, "fw"), IA_FW_VERSION);
  CHECK_EQ(field(r, "min_ms"), "50");
  CHECK_EQ(field(r, "max_ms"), "1000");
  CHECK_EQ(field(r, "reset"), "POWER");
  CHECK_EQ(t.one("hello"), r);  // case-insensitive
  CHECK(!t.p.locked);
}

TEST(checksum_optional_but_verified) {
  PRig t;
  CHECK(t.one(t.with_crc("STATUS")).rfind("200 OK", 0) == 0);
  std::string bad = t.with_crc("STATUS");
  bad[bad.size() - 1] = bad[bad.size() - 1] == '0' ? '1' : '0';
  CHECK(t.one(bad).rfind("402 BAD_CHECKSUM", 0) == 0);
  CHECK(t.one("STATUS*12").rfind("402 ", 0) == 0);
  CHECK(t.one("STATUS*XYZW").rfind("402 ", 0) == 0);
  CHECK(t.one("ARM*0000").rfind("402 ", 0) == 0);
  CHECK_EQ(t.r.core.state(), ST_SAFE);
}

TEST(errors_have_codes) {
  PRig t;
  CHECK(t.one("JUMP").rfind("400 UNKNOWN_COMMAND", 0) == 0);
  CHECK(t.one("SET DURATION_MS abc").rfind("401 BAD_ARGUMENT", 0) == 0);
  CHECK(t.one("SET DURATION_MS").rfind("401 ", 0) == 0);
  CHECK(t.one("SET COLOUR 3").rfind("401 ", 0) == 0);
  CHECK(t.one("ARM NOW").rfind("401 ", 0) == 0);
  CHECK(t.one("SET DURATION_MS 12345678901").rfind("401 ", 0) == 0);
  std::string r = t.one("SET DURATION_MS 5000");
  CHECK(r.rfind("422 OUT_OF_RANGE", 0) == 0);
  CHECK_EQ(field(r, "min_ms"), "50");
  CHECK_EQ(field(r, "max_ms"), "1000");
  CHECK(t.one("SET DURATION_MS -300").rfind("422 ", 0) == 0);
  CHECK(t.one("FIRE").rfind("425 NOT_ARMED", 0) == 0);
  CHECK(t.one("ARM").rfind("424 KEY_OFF", 0) == 0);
  CHECK(t.one("TARE").rfind("426 NO_LOAD_CELL", 0) == 0);
  CHECK(t.one("SET DURATION_MS 300").rfind("200 OK dur_ms=300", 0) == 0);
  CHECK(t.send("").empty());
  CHECK(t.send("   ").empty());
}

TEST(long_line_is_refused_then_recovers) {
  PRig t;
  CHECK(t.one(std::string(200, 'A')).rfind("403 LINE_TOO_LONG", 0) == 0);
  CHECK(t.one("STATUS").rfind("200 OK", 0) == 0);
  CHECK(t.one(std::string(Protocol::kLineMax, 'B')).rfind("400 ", 0) == 0);
}

TEST(binary_garbage_is_refused) {
  PRig t;
  CHECK(t.one(std::string("\x01\x02\xff", 3)).rfind("401 ", 0) == 0);
}

TEST(full_fire_over_protocol) {
  PRig t;
  t.r.key_on();
  t.events();
  CHECK(t.one("SET DURATION_MS 300").rfind("200 ", 0) == 0);
  CHECK(t.one("ARM").rfind("200 OK state=ARMED", 0) == 0);
  std::string f = t.one("FIRE");
  CHECK(f.rfind("200 OK state=FIRING", 0) == 0);
  CHECK_EQ(field(f, "dur_ms"), "300");
  CHECK_EQ(field(f, "seq"), "1");
  std::string st = t.one("STATUS");
  CHECK_EQ(field(st, "state"), "FIRING");
  t.r.tick(2000);
  std::vector<std::string> ev = t.events();
  std::string fired;
  int states = 0;
  for (const std::string& e : ev) {
    if (e.rfind("!FIRED", 0) == 0) fired = e;
    if (e.rfind("!STATE", 0) == 0) ++states;
  }
  CHECK_EQ(states, 4);  // ARMED, FIRING, RELEASED, SAFE
  CHECK(!fired.empty());
  CHECK_EQ(field(fired, "ticks"), "300");
  CHECK_EQ(field(fired, "applied_us"), "300000");
  CHECK_EQ(field(fired, "abort"), "NONE");
  CHECK_EQ(field(fired, "lc"), "0");
  CHECK_EQ(field(fired, "peak_cn"), "-1");
  CHECK_EQ(field(t.one("STATUS"), "fires"), "1");
}

TEST(estop_over_protocol) {
  PRig t;
  t.r.key_on();
  t.one("ARM");
  t.r.in.estop = true;
  t.r.tick();
  std::string st = t.one("STATUS");
  CHECK_EQ(field(st, "state"), "ESTOP");
  CHECK_EQ(field(st, "estop"), "1");
  CHECK_EQ(field(st, "couple"), "0");
  CHECK(t.one("ARM").rfind("423 ESTOP_ACTIVE", 0) == 0);
  CHECK(t.one("DISARM").rfind("423 ", 0) == 0);
  t.r.in.estop = false;
  t.r.tick(200);
  CHECK(t.one("DISARM").rfind("200 OK state=SAFE", 0) == 0);
}

TEST(selftest_watchdog_only_when_idle) {
  PRig t;
  CHECK(t.one("SELFTEST").rfind("401 ", 0) == 0);
  CHECK(t.one("SELFTEST WDT").rfind("200 OK selftest=WDT", 0) == 0);
  CHECK(t.p.watchdog_stopped);
  PRig u;
  u.r.key_on();
  u.one("ARM");
  u.r.tick(200);
  u.one("FIRE");
  CHECK(u.one("SELFTEST WDT").rfind("409 WRONG_STATE", 0) == 0);
  CHECK(!u.p.watchdog_stopped);
}

TEST(banner_and_negative_numbers) {
  PRig t;
  t.proto.banner();
  std::vector<std::string> l = t.events();
  CHECK(!l.empty() && l[0].rfind("!BOOT proto=1", 0) == 0);
  LineWriter w;
  w.i32(-2147483647 - 1).str(" ").i32(-5).str(" ").u32(4294967295u);
  CHECK_EQ(std::string(w.data(), w.size()), "-2147483648 -5 4294967295");
  int32_t v = 0;
  CHECK(parse_i32("-42", v) && v == -42);
  CHECK(!parse_i32("-", v));
  CHECK(!parse_i32("4x", v));
  CHECK(!parse_i32("1234567890", v));
}

/** A fake HX711: shifts a 24-bit word out on rising clock edges. */
class FakeHx : public Hx711Pins {
 public:
  uint32_t word = 0;
  int pulses = 0;
  bool sck_high = false;
  bool dout() override {
    if (pulses == 0 && !sck_high) return false;  // ready
    int bit = 23 - (pulses - 1);
    return bit >= 0 ? ((word >> bit) & 1) : true;
  }
  void sck(bool high) override {
    if (high && !sck_high) ++pulses;
    sck_high = high;
  }
  void pause() override {}
  void lock() override {}
  void unlock() override {}
};

TEST(hx711_reads_signed_24_bit) {
  FakeHx pins;
  Hx711 hx(pins);
  pins.word = 0xFFCFC7;  // -12345
  CHECK(hx.ready());
  CHECK_EQ(hx.read(), -12345);
  CHECK_EQ(pins.pulses, 25);
  pins.pulses = 0;
  pins.word = 0x012345;
  CHECK_EQ(hx.read(), 0x012345);
}
