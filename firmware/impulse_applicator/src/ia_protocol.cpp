/**
 * @file ia_protocol.cpp
 * Parser, dispatcher and line formatting of the serial protocol.
 */
#include "ia_protocol.h"

namespace ia {

uint16_t crc16(const char* data, uint16_t len) {
  uint16_t crc = 0xFFFF;
  for (uint16_t i = 0; i < len; ++i) {
    crc ^= (uint16_t)((uint8_t)data[i]) << 8;
    for (uint8_t b = 0; b < 8; ++b) crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
  }
  return crc;
}

LineWriter& LineWriter::str(const char* s) {
  for (char c; (c = IA_STR_BYTE(s)) != 0; ++s) put(c);
  return *this;
}

LineWriter& LineWriter::u32(uint32_t v) {
  char tmp[11];
  uint8_t i = 0;
  do { tmp[i++] = (char)('0' + v % 10); v /= 10; } while (v);
  while (i) put(tmp[--i]);
  return *this;
}

LineWriter& LineWriter::i32(int32_t v) {
  if (v < 0) { put('-'); return u32((uint32_t)(-(v + 1)) + 1u); }
  return u32((uint32_t)v);
}

LineWriter& LineWriter::kv(const char* key, const char* value) {
  put(' ');
  return str(key).str(IA_PSTR("=")).str(value);
}

LineWriter& LineWriter::kv(const char* key, uint32_t value) {
  put(' ');
  return str(key).str(IA_PSTR("=")).u32(value);
}

LineWriter& LineWriter::kvi(const char* key, int32_t value) {
  put(' ');
  return str(key).str(IA_PSTR("=")).i32(value);
}

LineWriter& LineWriter::hex16(uint16_t v) {
  static const char hex[] = "0123456789ABCDEF";
  for (int8_t shift = 12; shift >= 0; shift -= 4) put(hex[(v >> shift) & 0xF]);
  return *this;
}

void LineWriter::finish() {
  static const char hex[] = "0123456789ABCDEF";
  uint16_t crc = crc16(buf_, n_);
  buf_[n_++] = '*';
  for (int8_t shift = 12; shift >= 0; shift -= 4) buf_[n_++] = hex[(crc >> shift) & 0xF];
  buf_[n_++] = '\r';
  buf_[n_++] = '\n';
}

void LineWriter::send(Platform& p) {
  finish();
  p.write(buf_, n_);
  n_ -= 7;  // allow reuse of the payload in tests
}

bool load_calibration(Platform& p, int32_t& counts_per_n) {
  uint8_t b[kCalSize];
  p.eeprom_read(kCalAddr, b, kCalSize);
  if (b[0] != 'I' || b[1] != 'C' || b[2] != 1) return false;
  uint16_t crc = (uint16_t)(b[7] | ((uint16_t)b[8] << 8));
  if (crc16((const char*)b, 7) != crc) return false;
  uint32_t v = (uint32_t)b[3] | ((uint32_t)b[4] << 8) | ((uint32_t)b[5] << 16) | ((uint32_t)b[6] << 24);
  counts_per_n = (int32_t)v;
  return counts_per_n != 0;
}

void save_calibration(Platform& p, int32_t counts_per_n) {
  uint8_t b[kCalSize];
  uint32_t v = (uint32_t)counts_per_n;
  b[0] = 'I'; b[1] = 'C'; b[2] = 1;
  for (uint8_t i = 0; i < 4; ++i) b[3 + i] = (uint8_t)(v >> (8 * i));
  uint16_t crc = crc16((const char*)b, 7);
  b[7] = (uint8_t)crc;
  b[8] = (uint8_t)(crc >> 8);
  p.eeprom_write(kCalAddr, b, kCalSize);
}

bool parse_i32(const char* s, int32_t& out) {
  bool neg = false;
  if (*s == '-') { neg = true; ++s; }
  if (!*s) return false;
  int32_t v = 0;
  uint8_t digits = 0;
  for (; *s; ++s) {
    if (*s < '0' || *s > '9' || ++digits > 9) return false;
    v = v * 10 + (*s - '0');
  }
  out = neg ? -v : v;
  return true;
}

static int8_t hexval(char c) {
  if (c >= '0' && c <= '9') return (int8_t)(c - '0');
  if (c >= 'A' && c <= 'F') return (int8_t)(c - 'A' + 10);
  if (c >= 'a' && c <= 'f') return (int8_t)(c - 'a' + 10);
  return -1;
}

/** RAM token a equals constant string b (IA_PSTR). */
static bool same(const char* a, const char* b) {
  while (*a && *a == IA_STR_BYTE(b)) { ++a; ++b; }
  return *a == IA_STR_BYTE(b);
}

void Protocol::end_line() {
  out_.finish();
  out_sent_ = 0;
  out_busy_ = true;
  flush();
}

bool Protocol::flush() {
  if (!out_busy_) return true;
  uint16_t left = (uint16_t)(out_.size() - out_sent_);
  uint16_t room = p_.write_room();
  uint16_t n = left < room ? left : room;
  if (n) {
    p_.write(out_.data() + out_sent_, n);
    out_sent_ = (uint16_t)(out_sent_ + n);
  }
  if (out_sent_ < out_.size()) return false;
  out_busy_ = false;
  out_.clear();
  out_sent_ = 0;
  return true;
}

void Protocol::banner() {
  p_.lock();
  Boot b = core_.boot();
  uint16_t id = core_.boot_id();
  p_.unlock();
  LineWriter& w = begin_line();
  w.str(IA_PSTR("!BOOT")).kv(IA_PSTR("proto"), (uint32_t)IA_PROTO_VERSION).kv(IA_PSTR("fw"), IA_PSTR(IA_FW_VERSION));
  w.kv(IA_PSTR("reset"), boot_name(b)).str(IA_PSTR(" boot=")).hex16(id);
  end_line();
}

void Protocol::feed(char c) {
  if (line_ready_) { ++dropped_; return; }
  if (c == '\r') return;
  if (c == '\n') {
    if (overflow_) {
      overflow_ = false;
      len_ = 0;
      bool echo = (line_[0] >= '0' && line_[0] <= '9') || line_[0] == '!';
      if (out_busy_ || echo) return;  // dropped without an answer
      has_tag_ = false;  // the line (and its tag) is lost
      reply_code(E_LINE_TOO_LONG);
      return;
    }
    line_[len_] = 0;
    line_ready_ = true;
    if (!out_busy_) {
      uint8_t n = len_;
      len_ = 0;
      line_ready_ = false;
      handle(line_, n);
    }
    return;
  }
  if (len_ >= kLineMax) { overflow_ = true; return; }
  line_[len_++] = c;
}

LineWriter& Protocol::begin_reply(uint16_t code) {
  LineWriter& w = begin_line();
  w.u32(code).str(IA_PSTR(" ")).str(code_name(code));
  if (has_tag_) w.kv(IA_PSTR("tag"), (uint32_t)tag_);
  return w;
}

void Protocol::reply_code(uint16_t code) {
  p_.lock();
  State s = core_.state();
  p_.unlock();
  begin_reply(code).kv(IA_PSTR("state"), state_name(s));
  end_line();
}

void Protocol::reply_range(const char* key, int32_t lo, int32_t hi) {
  p_.lock();
  State s = core_.state();
  p_.unlock();
  begin_reply(E_OUT_OF_RANGE).kv(IA_PSTR("state"), state_name(s)).kv(IA_PSTR("key"), key);
  out_.kvi(IA_PSTR("min"), lo).kvi(IA_PSTR("max"), hi);
  end_line();
}

void Protocol::reply_hello() {
  p_.lock();
  Boot b = core_.boot();
  bool lc = core_.lc_live(), cal = core_.lc_cal_valid();
  int32_t lc_cal = core_.lc_cal();
  uint16_t id = core_.boot_id(), bod = core_.bod_mv();
  p_.unlock();
  LineWriter& w = begin_reply(OK);
  w.kv(IA_PSTR("proto"), (uint32_t)IA_PROTO_VERSION).kv(IA_PSTR("fw"), IA_PSTR(IA_FW_VERSION)).kv(IA_PSTR("dev"), IA_PSTR("impulse-applicator"));
  w.kv(IA_PSTR("min_ms"), (uint32_t)core_.config().min_duration_ms).kv(IA_PSTR("max_ms"), (uint32_t)core_.config().max_duration_ms);
  w.kv(IA_PSTR("tick_us"), (uint32_t)1000).kv(IA_PSTR("reset"), boot_name(b)).kv(IA_PSTR("lc"), (uint32_t)lc);
  w.kv(IA_PSTR("cal"), (uint32_t)cal).kvi(IA_PSTR("lc_cal"), cal ? lc_cal : 0).kv(IA_PSTR("bod_mv"), (uint32_t)bod);
  w.str(IA_PSTR(" boot=")).hex16(id);
}

void Protocol::reply_status() {
  p_.lock();
  State s = core_.state();
  Fault f = core_.fault();
  uint32_t up = core_.uptime_ms();
  uint16_t dur = core_.duration_ms(), fires = core_.fires();
  bool key = core_.key_on(), estop = core_.estop_input(), hold = core_.hold(), couple = core_.couple();
  bool lc = core_.lc_live(), cal = core_.lc_cal_valid(), tare = core_.tared(), taring = core_.taring();
  bool hfb = core_.hold_fb(), cfb = core_.couple_fb(), interlock = core_.interlock();
  int32_t force = core_.force_cn(), raw = core_.lc_raw();
  uint16_t lc_n = core_.lc_samples();
  Boot b = core_.boot();
  uint16_t id = core_.boot_id(), bod = core_.bod_mv();
  p_.unlock();
  LineWriter& w = begin_reply(OK);
  w.kv(IA_PSTR("state"), state_name(s)).kv(IA_PSTR("dur_ms"), (uint32_t)dur).kv(IA_PSTR("key"), (uint32_t)key);
  w.kv(IA_PSTR("interlock"), (uint32_t)interlock);
  w.kv(IA_PSTR("estop"), (uint32_t)estop).kv(IA_PSTR("hold"), (uint32_t)hold).kv(IA_PSTR("couple"), (uint32_t)couple);
  w.kv(IA_PSTR("fault"), fault_name(f)).kv(IA_PSTR("fires"), (uint32_t)fires).kv(IA_PSTR("uptime_ms"), up).kv(IA_PSTR("reset"), boot_name(b));
  w.kv(IA_PSTR("lc"), (uint32_t)lc).kvi(IA_PSTR("force_cn"), lc ? force : -1).kv(IA_PSTR("cal"), (uint32_t)cal);
  w.kv(IA_PSTR("tare"), (uint32_t)tare).kv(IA_PSTR("taring"), (uint32_t)taring);
  w.kvi(IA_PSTR("lc_raw"), lc ? raw : 0).kv(IA_PSTR("lc_n"), (uint32_t)lc_n);
  w.kv(IA_PSTR("hold_fb"), (uint32_t)hfb).kv(IA_PSTR("couple_fb"), (uint32_t)cfb).kv(IA_PSTR("bod_mv"), (uint32_t)bod);
  w.str(IA_PSTR(" boot=")).hex16(id);
  end_line();
}

void Protocol::handle_set(char* key, char* value) {
  int32_t v;
  if (!value || !parse_i32(value, v)) { reply_code(E_BAD_ARGUMENT); return; }
  uint16_t code;
  const char* name;
  const char* upper = 0;  // the SET key, for a range refusal
  int32_t lo = 0, hi = 0;
  bool save = false;
  p_.lock();
  if (same(key, IA_PSTR("DURATION_MS"))) {
    code = v < 0 ? (uint16_t)E_OUT_OF_RANGE : core_.cmd_set_duration((uint32_t)v);
    name = IA_PSTR("dur_ms");
    upper = IA_PSTR("DURATION_MS");
    lo = core_.config().min_duration_ms;
    hi = core_.config().max_duration_ms;
  } else if (same(key, IA_PSTR("LC_CAL"))) {
    code = core_.cmd_set_lc_cal(v);
    name = IA_PSTR("lc_cal");
    save = true;
    upper = IA_PSTR("LC_CAL");  // counts per newton, non-zero, sign = the cell's polarity
    lo = -10000000L;
    hi = 10000000L;
  } else if (same(key, IA_PSTR("LC_THRESH_CN"))) {
    code = core_.cmd_set_lc_thresh(v);
    name = IA_PSTR("lc_thresh_cn");
    upper = IA_PSTR("LC_THRESH_CN");
    lo = 1;
    hi = 1000000L;
  } else {
    code = E_BAD_ARGUMENT;
    name = 0;
  }
  p_.unlock();
  if (code == E_OUT_OF_RANGE) { reply_range(upper, lo, hi); return; }
  if (code != OK) { reply_code(code); return; }
  if (save) save_calibration(p_, v);  // stored with its CRC; restored at every boot
  begin_reply(OK).kvi(name, v);
  end_line();
}

void Protocol::fired_fields(LineWriter& w, const FireRecord& r) {
  w.str(IA_PSTR(" boot=")).hex16(core_.boot_id());
  w.kv(IA_PSTR("seq"), (uint32_t)r.seq).kv(IA_PSTR("dur_ms"), (uint32_t)r.requested_ms).kv(IA_PSTR("ticks"), r.ticks);
  w.kv(IA_PSTR("applied_us"), r.applied_us).kv(IA_PSTR("release_ms"), r.release_ms).kv(IA_PSTR("decouple_ms"), r.decouple_ms);
  w.kv(IA_PSTR("abort"), cause_name(r.abort_cause)).kv(IA_PSTR("rb"), (uint32_t)r.rb).kv(IA_PSTR("lc"), (uint32_t)r.lc);
  w.kv(IA_PSTR("cal"), (uint32_t)r.cal).kv(IA_PSTR("tare"), (uint32_t)r.tare).kvi(IA_PSTR("peak_cn"), r.peak_cn);
  w.kvi(IA_PSTR("mean_cn"), r.mean_cn).kvi(IA_PSTR("onset_ms"), r.onset_ms).kvi(IA_PSTR("end_ms"), r.end_ms);
  w.kvi(IA_PSTR("impulse_mns"), r.impulse_mns).kv(IA_PSTR("n"), (uint32_t)r.samples);
}

void Protocol::handle(char* line, uint8_t n) {
  while (n && line[n - 1] == ' ') line[--n] = 0;
  if (!n) return;
  // Our own output echoed back (a terminal in echo mode): never answer it.
  if ((line[0] >= '0' && line[0] <= '9') || line[0] == '!') return;
  // Optional "*XXXX" checksum suffix, and before it an optional " #TAG" (0..65535) that
  // the reply carries back. The tag is read first so that even a refusal of a damaged
  // line (402) tells the host which of its commands was not run.
  int16_t star = -1;
  for (int16_t i = (int16_t)n - 1; i >= 0; --i)
    if (line[i] == '*') { star = i; break; }
  uint8_t body = star >= 0 ? (uint8_t)star : n;
  has_tag_ = false;
  {
    int16_t h = (int16_t)body - 1;
    uint32_t t = 0, scale = 1;
    while (h >= 0 && line[h] >= '0' && line[h] <= '9' && scale <= 10000) {
      t += (uint32_t)(line[h] - '0') * scale;
      scale *= 10;
      --h;
    }
    if (h >= 1 && line[h] == '#' && line[h - 1] == ' ' && h < (int16_t)body - 1 && t <= 0xFFFF) {
      has_tag_ = true;
      tag_ = (uint16_t)t;
      body = (uint8_t)h;  // the command ends before " #TAG"
    }
  }
  bool checked = false;
  if (star >= 0) {
    if (n - star != 5) { reply_code(E_BAD_CHECKSUM); return; }
    uint16_t want = 0;
    for (uint8_t k = 1; k <= 4; ++k) {
      int8_t h = hexval(line[star + k]);
      if (h < 0) { reply_code(E_BAD_CHECKSUM); return; }
      want = (uint16_t)((want << 4) | (uint8_t)h);
    }
    if (crc16(line, (uint16_t)star) != want) { reply_code(E_BAD_CHECKSUM); return; }
    checked = true;
  }
  n = body;
  line[n] = 0;
  while (n && line[n - 1] == ' ') line[--n] = 0;
  // Upper-case and split into at most 4 tokens.
  char* tok[4] = {0, 0, 0, 0};
  uint8_t nt = 0;
  bool in_tok = false;
  for (uint8_t i = 0; i < n; ++i) {
    char c = line[i];
    if (c >= 'a' && c <= 'z') line[i] = c = (char)(c - 'a' + 'A');
    if (c == ' ' || c == '\t') { line[i] = 0; in_tok = false; continue; }
    if (c < 0x20 || c > 0x7E) { reply_code(E_BAD_ARGUMENT); return; }
    if (!in_tok) {
      if (nt == 4) { reply_code(E_BAD_ARGUMENT); return; }
      tok[nt++] = &line[i];
      in_tok = true;
    }
  }
  if (!nt) return;
  const char* cmd = tok[0];
  uint16_t code;
  if (same(cmd, IA_PSTR("HELLO"))) {
    // optional token, echoed so the host can tell this answer from one to an earlier HELLO
    if (nt > 2) { reply_code(E_BAD_ARGUMENT); return; }
    reply_hello();
    if (nt == 2) out_.str(IA_PSTR(" echo=")).str_ram(tok[1]);
    end_line();
    return;
  }
  if (same(cmd, IA_PSTR("STATUS"))) { reply_status(); return; }
  if (same(cmd, IA_PSTR("LAST"))) {
    FireRecord r;
    p_.lock();
    bool have = core_.last_fire_record(r);
    p_.unlock();
    LineWriter& w = begin_reply(OK);
    if (have) fired_fields(w, r);
    else w.str(IA_PSTR(" boot=")).hex16(core_.boot_id()).str(IA_PSTR(" seq=0"));
    end_line();
    return;
  }
  // Commands that change the state need the checksum: line noise or a typing
  // slip must never arm or fire. DISARM only makes things safer and stays free.
  bool needs_crc = same(cmd, IA_PSTR("ARM")) || same(cmd, IA_PSTR("FIRE")) || same(cmd, IA_PSTR("SET")) ||
                   same(cmd, IA_PSTR("TARE")) || same(cmd, IA_PSTR("SELFTEST"));
  if (needs_crc && !checked) { reply_code(E_BAD_CHECKSUM); return; }
  if (same(cmd, IA_PSTR("SET"))) {
    if (nt != 3) { reply_code(E_BAD_ARGUMENT); return; }
    handle_set(tok[1], tok[2]);
    return;
  }
  if (nt != 1 && !same(cmd, IA_PSTR("SELFTEST"))) { reply_code(E_BAD_ARGUMENT); return; }
  // The words are matched before the lock: interrupts stay off only for the state change
  // itself, so a tick due meanwhile (the release edge of a FIRE) is barely delayed.
  enum { K_ARM, K_DISARM, K_FIRE, K_TARE, K_SELFTEST, K_SELFTEST_BAD, K_UNKNOWN } kind = K_UNKNOWN;
  if (same(cmd, IA_PSTR("ARM"))) kind = K_ARM;
  else if (same(cmd, IA_PSTR("DISARM"))) kind = K_DISARM;
  else if (same(cmd, IA_PSTR("FIRE"))) kind = K_FIRE;
  else if (same(cmd, IA_PSTR("TARE"))) kind = K_TARE;
  else if (same(cmd, IA_PSTR("SELFTEST"))) kind = (nt == 2 && same(tok[1], IA_PSTR("WDT"))) ? K_SELFTEST : K_SELFTEST_BAD;
  p_.lock();
  switch (kind) {
    case K_ARM: code = core_.cmd_arm(); break;
    case K_DISARM: code = core_.cmd_disarm(); break;
    case K_FIRE: code = core_.cmd_fire(); break;
    case K_TARE: code = core_.cmd_tare(); break;
    case K_SELFTEST: code = core_.selftest_allowed() ? (uint16_t)OK : (uint16_t)E_WRONG_STATE; break;
    case K_SELFTEST_BAD: code = E_BAD_ARGUMENT; break;
    default: code = E_UNKNOWN_COMMAND;
  }
  uint16_t dur = core_.duration_ms();
  uint16_t seq = core_.fires();
  p_.unlock();
  if (code != OK) { reply_code(code); return; }
  if (kind == K_FIRE) {
    LineWriter& w = begin_reply(OK);
    w.kv(IA_PSTR("state"), IA_PSTR("FIRING")).kv(IA_PSTR("dur_ms"), (uint32_t)dur).kv(IA_PSTR("seq"), (uint32_t)seq);
    w.str(IA_PSTR(" boot=")).hex16(core_.boot_id());
    end_line();
    return;
  }
  if (kind == K_SELFTEST) {
    begin_reply(OK).kv(IA_PSTR("selftest"), IA_PSTR("WDT"));
    end_line();
    p_.selftest_watchdog();
    return;
  }
  reply_code(OK);
}

void Protocol::poll_events() {
  for (;;) {
    if (!flush()) return;
    if (line_ready_) {
      uint8_t n = len_;
      len_ = 0;
      line_ready_ = false;
      handle(line_, n);
      continue;
    }
    StateEvent ev;
    p_.lock();
    bool got = core_.take_state_event(ev);
    p_.unlock();
    if (got) {
      LineWriter& w = begin_line();
      w.str(IA_PSTR("!STATE")).kv(IA_PSTR("state"), state_name(ev.state)).kv(IA_PSTR("cause"), cause_name(ev.cause));
      end_line();
      continue;
    }
    FireRecord r;
    p_.lock();
    got = core_.take_fire_record(r);
    p_.unlock();
    if (!got) return;
    LineWriter& w = begin_line();
    w.str(IA_PSTR("!FIRED"));
    fired_fields(w, r);
    end_line();
  }
}

}  // namespace ia
