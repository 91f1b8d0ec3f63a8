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
  /** Send a line with its checksum (as the client does). */
  std::string cmd(const std::string& line) { return one(with_crc(line)); }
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
  CHECK_EQ(field(r, "proto"), "3");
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
  CHECK(t.cmd("SET DURATION_MS abc").rfind("401 BAD_ARGUMENT", 0) == 0);
  CHECK(t.cmd("SET DURATION_MS").rfind("401 ", 0) == 0);
  CHECK(t.cmd("SET COLOUR 3").rfind("401 ", 0) == 0);
  CHECK(t.cmd("ARM NOW").rfind("401 ", 0) == 0);
  CHECK(t.cmd("SET DURATION_MS 12345678901").rfind("401 ", 0) == 0);
  std::string r = t.cmd("SET DURATION_MS 5000");
  CHECK(r.rfind("422 OUT_OF_RANGE", 0) == 0);
  CHECK_EQ(field(r, "key"), "DURATION_MS");
  CHECK_EQ(field(r, "min"), "50");
  CHECK_EQ(field(r, "max"), "1000");
  // each setting is refused with its own range, not the durations'
  r = t.cmd("SET LC_CAL 20000000");
  CHECK(r.rfind("422 OUT_OF_RANGE", 0) == 0);
  CHECK_EQ(field(r, "key"), "LC_CAL");
  CHECK_EQ(field(r, "min"), "-10000000");
  CHECK_EQ(field(r, "max"), "10000000");
  CHECK_EQ(field(t.cmd("SET LC_THRESH_CN 0"), "key"), "LC_THRESH_CN");
  CHECK_EQ(field(t.cmd("SET LC_THRESH_CN 0"), "min"), "1");
  CHECK(t.cmd("SET DURATION_MS -300").rfind("422 ", 0) == 0);
  CHECK(t.cmd("FIRE").rfind("425 NOT_ARMED", 0) == 0);
  CHECK(t.cmd("ARM").rfind("424 KEY_OFF", 0) == 0);
  CHECK(t.cmd("TARE").rfind("426 NO_LOAD_CELL", 0) == 0);
  CHECK(t.cmd("SET DURATION_MS 300").rfind("200 OK dur_ms=300", 0) == 0);
  CHECK(t.send("").empty());
  CHECK(t.send("   ").empty());
}

TEST(long_line_is_refused_then_recovers) {
  PRig t;
  CHECK(t.one(std::string(200, 'A')).rfind("403 LINE_TOO_LONG", 0) == 0);
  CHECK(t.one("STATUS").rfind("200 OK", 0) == 0);
  CHECK(t.one(std::string(Protocol::kLineMax, 'B')).rfind("400 ", 0) == 0);
}

TEST(state_changing_commands_need_the_checksum) {
  PRig t;
  t.r.key_on();
  for (const char* c : {"ARM", "FIRE", "SET DURATION_MS 300", "TARE", "SELFTEST WDT"})
    CHECK(t.one(c).rfind("402 BAD_CHECKSUM", 0) == 0);
  CHECK_EQ(t.r.core.state(), ST_SAFE);
  CHECK(!t.p.watchdog_stopped);
  CHECK(t.one("STATUS").rfind("200 OK", 0) == 0);  // queries and DISARM stay typeable
  CHECK(t.one("DISARM").rfind("200 OK", 0) == 0);
  CHECK(t.cmd("ARM").rfind("200 OK state=ARMED", 0) == 0);
}

TEST(echoed_device_lines_are_ignored) {
  PRig t;
  t.r.key_on();
  t.events();
  // a terminal that echoes the device's own output back must not cause replies
  std::string status = t.one("STATUS");
  CHECK(t.send(status).empty());
  CHECK(t.send("!STATE state=SAFE cause=BOOT*1234").empty());
  CHECK(t.send("200 OK").empty());
  CHECK_EQ(t.r.core.state(), ST_SAFE);
}

TEST(binary_garbage_is_refused) {
  PRig t;
  CHECK(t.one(std::string("\x01\x02\xff", 3)).rfind("401 ", 0) == 0);
}

TEST(full_fire_over_protocol) {
  PRig t;
  t.r.key_on();
  t.events();
  CHECK(t.cmd("SET DURATION_MS 300").rfind("200 ", 0) == 0);
  CHECK(t.cmd("ARM").rfind("200 OK state=ARMED", 0) == 0);
  std::string f = t.cmd("FIRE");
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
  CHECK_EQ(field(fired, "rb"), "1");
  CHECK_EQ(field(fired, "boot"), "1234");
  CHECK_EQ(field(t.one("STATUS"), "fires"), "1");
  // LAST re-reads the same record, with this boot's nonce
  std::string last = t.one("LAST");
  CHECK_EQ(last.substr(0, 7), "200 OK ");
  CHECK_EQ(last.substr(7), fired.substr(7));
}

TEST(estop_over_protocol) {
  PRig t;
  t.r.key_on();
  t.cmd("ARM");
  t.r.in.estop = true;
  t.r.tick();
  std::string st = t.one("STATUS");
  CHECK_EQ(field(st, "state"), "ESTOP");
  CHECK_EQ(field(st, "estop"), "1");
  CHECK_EQ(field(st, "couple"), "0");
  CHECK(t.cmd("ARM").rfind("423 ESTOP_ACTIVE", 0) == 0);
  CHECK(t.one("DISARM").rfind("423 ", 0) == 0);
  t.r.in.estop = false;
  t.r.tick(200);
  CHECK(t.one("DISARM").rfind("423 ", 0) == 0);  // latched until the key is turned OFF and ON
  t.r.in.key_on = false;
  t.r.tick(30);
  t.r.in.key_on = true;
  t.r.tick(30);
  CHECK_EQ(field(t.one("STATUS"), "state"), "SAFE");
}

TEST(selftest_watchdog_only_when_idle) {
  PRig t;
  CHECK(t.cmd("SELFTEST").rfind("401 ", 0) == 0);
  CHECK(t.cmd("SELFTEST WDT").rfind("200 OK selftest=WDT", 0) == 0);
  CHECK(t.p.watchdog_stopped);
  PRig u;
  u.r.key_on();
  u.cmd("ARM");
  u.r.tick(200);
  u.cmd("FIRE");
  CHECK(u.cmd("SELFTEST WDT").rfind("409 WRONG_STATE", 0) == 0);
  CHECK(!u.p.watchdog_stopped);
}

TEST(banner_and_negative_numbers) {
  PRig t;
  t.proto.banner();
  std::vector<std::string> l = t.events();
  CHECK(!l.empty() && l[0].rfind("!BOOT proto=3", 0) == 0);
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

TEST(calibration_is_stored_with_a_crc) {
  FakePlatform p;
  int32_t v = 0;
  CHECK(!load_calibration(p, v));  // erased EEPROM
  save_calibration(p, -123456);
  CHECK(load_calibration(p, v));
  CHECK_EQ(v, -123456);
  // layout: "IC", 1, int32 LE, CRC-16/CCITT-FALSE of the first 7 bytes, LE
  CHECK_EQ(p.eeprom[0], 'I');
  CHECK_EQ(p.eeprom[2], 1);
  uint32_t u = (uint32_t)-123456;
  CHECK_EQ(p.eeprom[3], u & 0xFF);
  CHECK_EQ(p.eeprom[6], (u >> 24) & 0xFF);
  uint16_t crc = crc16((const char*)p.eeprom, 7);
  CHECK_EQ(p.eeprom[7] | (p.eeprom[8] << 8), crc);
  p.eeprom[4] ^= 0x10;  // one flipped bit
  CHECK(!load_calibration(p, v));
}

TEST(set_lc_cal_persists_and_is_reported) {
  PRig t;
  CHECK_EQ(field(t.one("HELLO"), "cal"), "0");
  CHECK(t.cmd("SET LC_CAL 2000").rfind("200 OK lc_cal=2000", 0) == 0);
  CHECK_EQ(t.p.eeprom_writes, 1);
  CHECK_EQ(field(t.one("STATUS"), "cal"), "1");
  int32_t v = 0;
  CHECK(load_calibration(t.p, v));
  CHECK_EQ(v, 2000);
  CHECK(t.cmd("SET LC_CAL 0").rfind("422 ", 0) == 0);
  CHECK_EQ(t.p.eeprom_writes, 1);
}

TEST(hello_echoes_its_token) {
  PRig t;
  std::string r = t.one("HELLO 17");
  CHECK_EQ(field(r, "echo"), "17");
  CHECK_EQ(field(r, "boot"), "1234");
  CHECK(t.one("HELLO 1 2").rfind("401 ", 0) == 0);
}

TEST(output_never_blocks_and_input_waits_for_it) {
  PRig t;
  t.r.key_on();
  t.events();
  t.p.room = 10;  // a nearly full transmit buffer
  for (char c : t.with_crc("ARM")) t.proto.feed(c);
  t.proto.feed('\n');
  CHECK_EQ(t.p.out.size(), 10u);        // only what fitted was written
  CHECK(t.proto.accepting());           // input is still read while the reply goes out ...
  for (char c : std::string("STATUS\n")) t.proto.feed(c);  // ... until a second line is complete
  CHECK(!t.proto.accepting());
  for (char c : std::string("STATUS\n")) t.proto.feed(c);  // a third line meanwhile: dropped, counted
  CHECK_EQ(t.proto.dropped(), 7u);
  int loops = 0;
  while (loops < 200 && !(t.proto.accepting() && t.proto.flush())) {
    t.proto.poll_events();
    ++loops;
  }
  t.proto.poll_events();
  t.p.room = 0xFFFF;
  t.proto.poll_events();
  std::vector<std::string> lines = t.p.lines();
  CHECK(loops > 5);
  CHECK_EQ(lines.size(), 3u);  // ARM reply, STATUS reply, !STATE ARMED
  if (lines.size() == 3u) {
    CHECK(verified_payload(lines[0]).rfind("200 OK state=ARMED", 0) == 0);
    CHECK_EQ(field(verified_payload(lines[1]), "state"), "ARMED");
    CHECK(verified_payload(lines[2]).rfind("!STATE state=ARMED", 0) == 0);
  }
}

TEST(disarm_arm_fire_in_one_write_keeps_the_first_record) {
  PRig t;
  t.r.key_on();
  t.cmd("SET DURATION_MS 1000");
  t.cmd("ARM");
  t.r.tick(200);
  t.cmd("FIRE");
  t.r.tick(300);
  t.events();
  std::string burst = std::string("DISARM\n") + t.with_crc("ARM") + "\n" + t.with_crc("FIRE") + "\n";
  for (char c : burst) t.proto.feed(c);
  t.r.tick(2000);
  std::vector<std::string> out;
  for (const std::string& l : t.p.lines()) out.push_back(verified_payload(l));
  for (const std::string& l : t.events()) out.push_back(l);
  std::vector<std::string> fired;
  for (const std::string& l : out) if (l.rfind("!FIRED", 0) == 0) fired.push_back(l);
  CHECK_EQ(fired.size(), 1u);
  if (!fired.empty()) {
    CHECK_EQ(field(fired[0], "seq"), "1");
    CHECK_EQ(field(fired[0], "abort"), "CMD");
    CHECK(std::atoi(field(fired[0], "ticks").c_str()) > 200);
  }
  CHECK(out.size() >= 3 && out[2].rfind("429 BUSY", 0) == 0);
}

TEST(replies_carry_the_tag_of_their_line) {
  PRig t;
  t.r.key_on();
  t.events();
  std::string r = t.one(t.with_crc("STATUS #17"));
  CHECK(r.rfind("200 OK tag=17 state=SAFE", 0) == 0);
  CHECK(t.one("STATUS #65535").rfind("200 OK tag=65535 ", 0) == 0);
  CHECK(t.one("STATUS").rfind("200 OK state=", 0) == 0);  // untagged line, untagged reply
  CHECK(t.cmd("FIRE #3").rfind("425 NOT_ARMED tag=3 state=SAFE", 0) == 0);
  CHECK(t.cmd("SET DURATION_MS 400 #4").rfind("200 OK tag=4 dur_ms=400", 0) == 0);
  CHECK(t.cmd("SET DURATION_MS 4000 #5").rfind("422 OUT_OF_RANGE tag=5 ", 0) == 0);
  CHECK(t.cmd("ARM #6").rfind("200 OK tag=6 state=ARMED", 0) == 0);
  t.r.tick(200);
  std::string f = t.cmd("FIRE #7");
  CHECK(f.rfind("200 OK tag=7 state=FIRING", 0) == 0);
  CHECK_EQ(field(f, "seq"), "1");
  t.r.tick(2000);
  t.events();
  std::string last = t.one("LAST #8");
  CHECK(last.rfind("200 OK tag=8 boot=1234 seq=1 ", 0) == 0);
  // ARM, FIRE and SET need the checksum: a tag alone is not enough
  CHECK(t.one("ARM #9").rfind("402 BAD_CHECKSUM tag=9 ", 0) == 0);
  // a damaged line is refused with its tag, so the host knows that command did not run
  std::string bad = t.with_crc("FIRE #10");
  bad[0] = 'G';
  CHECK(t.one(bad).rfind("402 BAD_CHECKSUM tag=10 ", 0) == 0);
  // not tags: a tag too large, a tag without digits, "#" inside a word
  CHECK(t.one("DISARM #65536").rfind("401 BAD_ARGUMENT state=", 0) == 0);
  CHECK(t.one("DISARM #").rfind("401 BAD_ARGUMENT state=", 0) == 0);
  CHECK(t.one("STATUS#5").rfind("400 UNKNOWN_COMMAND state=", 0) == 0);
  // a line too long loses its tag with it
  CHECK(t.one(std::string(100, 'A') + " #11").rfind("403 LINE_TOO_LONG state=", 0) == 0);
}

TEST(hello_answers_protocol_2_and_3_clients) {
  PRig t;
  std::string v3 = t.one(t.with_crc("HELLO #1"));
  CHECK(v3.rfind("200 OK tag=1 proto=3 ", 0) == 0);
  CHECK_EQ(field(v3, "echo"), "");
  std::string v2 = t.one(t.with_crc("HELLO 5"));  // a protocol-2 client: its token echoed, so it can refuse us
  CHECK_EQ(field(v2, "echo"), "5");
  CHECK_EQ(field(v2, "proto"), "3");
  CHECK_EQ(field(v3, "lc_cal"), "0");  // uncalibrated
  t.cmd("SET LC_CAL 2135");
  CHECK_EQ(field(t.one("HELLO #2"), "lc_cal"), "2135");
  CHECK_EQ(field(t.one("HELLO #2"), "cal"), "1");
}

TEST(garbage_then_a_newline_then_a_tagged_command) {
  PRig t;
  t.r.key_on();
  t.events();
  // a modem probe and binary noise, no newline at the end: the host's leading newline ends it
  std::string junk = "AT\r\nATZ\r\nAT+CGMI\r\n";
  for (int i = 0; i < 500; ++i) junk += (char)(0x80 + (i * 37) % 100);
  for (char c : junk) t.proto.feed(c);
  std::string line = "\n" + t.with_crc("STATUS #42") + "\n";
  for (char c : line) t.proto.feed(c);
  std::vector<std::string> replies;
  for (const std::string& l : t.p.lines()) replies.push_back(verified_payload(l));
  CHECK(replies.size() >= 2u);
  int tagged = 0;
  for (const std::string& r : replies) {
    if (field(r, "tag") == "42") { ++tagged; CHECK(r.rfind("200 OK tag=42 state=SAFE", 0) == 0); }
    else CHECK_EQ(field(r, "tag"), "");  // the garbage's refusals carry no tag
  }
  CHECK_EQ(tagged, 1);
}

TEST(status_reports_the_interlock_and_the_raw_load_cell) {
  PRig t;
  t.r.core.begin(B_POWER, 0x1234, true);  // a cold boot, key ON
  t.r.in.key_on = true;
  t.r.tick(30);
  std::string st = t.one("STATUS");
  CHECK_EQ(field(st, "interlock"), "1");
  CHECK(t.cmd("ARM").rfind("430 KEY_CYCLE", 0) == 0);
  t.r.core.force_sample(12345 + 2000);
  st = t.one("STATUS");
  CHECK_EQ(field(st, "lc_raw"), "14345");  // not tared yet
  CHECK_EQ(field(st, "lc_n"), "1");
}

TEST(the_longest_replies_fit_the_line_buffer) {
  // LAST (and !FIRED) and STATUS with every field at its widest, tag included
  const char* widest[] = {
      "200 OK tag=65535 boot=ABCD seq=65535 dur_ms=1000 ticks=4294967295 applied_us=4294967295 "
      "release_ms=4294967295 decouple_ms=4294967295 abort=READBACK rb=1 lc=1 cal=1 tare=1 peak_cn=-1000000 "
      "mean_cn=-1000000 onset_ms=-2147483648 end_ms=-2147483648 impulse_mns=-2147483648 n=65535",
      "200 OK tag=65535 state=RELEASED dur_ms=1000 key=1 interlock=0 estop=0 hold=0 couple=0 "
      "fault=LATCH_RECORD fires=65535 uptime_ms=4294967295 reset=WATCHDOG lc=1 force_cn=-1000000 cal=1 "
      "tare=1 taring=0 lc_raw=-20000000 lc_n=65535 hold_fb=1 couple_fb=1 bod_mv=4300 boot=ABCD"};
  for (const char* payload : widest) {
    LineWriter w;
    w.str(payload);
    CHECK_EQ(w.size(), std::strlen(payload));
    w.finish();
    CHECK_EQ(w.size(), std::strlen(payload) + 7);
    CHECK_EQ(verified_payload(std::string(w.data(), w.size() - 2)), std::string(payload));
  }
}
