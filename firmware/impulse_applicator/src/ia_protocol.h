/**
 * @file ia_protocol.h
 * Line-based serial protocol, version IA_PROTO_VERSION (spec: docs/device.md).
 *
 * Host -> device:  "CMD [ARG ...][ #TAG][*CRC4]\n"   (checksum verified if present; required for
 *                  the state-changing commands ARM, FIRE, SET, TARE, SELFTEST; TAG 0..65535)
 * Device -> host:  "<payload>*CRC4\r\n"
 *   reply payload:  "<code> <NAME>[ tag=TAG] key=value ..."  (exactly one per command line; the
 *                   tag of the line it answers, so a host can tell its reply from a stale one)
 *   event payload:  "!<EVENT> key=value ..."       (asynchronous)
 * CRC4 is CRC-16/CCITT-FALSE of the payload bytes, four upper-case hex digits.
 *
 * Portable: no Arduino header; output goes through Platform.
 *
 * Output never blocks: one line at a time is built in a buffer and written
 * only as far as Platform::write_room() allows; while it is pending no input
 * line is handled and no event is formatted (the main loop stays short).
 * Lines starting with a digit or '!' (the device's own output echoed back by
 * a terminal) are ignored.
 */
#ifndef IA_PROTOCOL_H
#define IA_PROTOCOL_H

#include <stdint.h>
#include "ia_core.h"

namespace ia {

/** CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xor-out). */
uint16_t crc16(const char* data, uint16_t len);

/** What the protocol needs from the board. */
class Platform {
 public:
  virtual void write(const char* data, uint16_t len) = 0;
  /** Mask the tick interrupt (calls never nest). */
  virtual void lock() = 0;
  virtual void unlock() = 0;
  /** Bytes that can be written now without blocking. */
  virtual uint16_t write_room() = 0;
  /** Stop feeding the watchdog so it resets the board (self-test). */
  virtual void selftest_watchdog() = 0;
  virtual void eeprom_read(uint16_t addr, uint8_t* data, uint8_t len) = 0;
  virtual void eeprom_write(uint16_t addr, const uint8_t* data, uint8_t len) = 0;
};

/** Load-cell calibration in EEPROM: "IC", version 1, int32 little-endian, CRC-16 of those 7 bytes. */
static const uint16_t kCalAddr = 0;
static const uint8_t kCalSize = 9;
/** True (and the value) if the EEPROM holds a calibration with a good CRC. */
bool load_calibration(Platform& p, int32_t& counts_per_n);
void save_calibration(Platform& p, int32_t counts_per_n);

/** Builds one checksummed output line in a fixed buffer. */
class LineWriter {
 public:
  static const uint16_t kMax = 296;  // the longest reply (LAST with every field at its widest) is 276
  LineWriter() : n_(0) {}
  void clear() { n_ = 0; }
  LineWriter& hex16(uint16_t v);
  LineWriter& str(const char* s);
  /** Append a string held in RAM (str() reads flash on AVR). */
  LineWriter& str_ram(const char* s) { while (*s) put(*s++); return *this; }
  LineWriter& u32(uint32_t v);
  LineWriter& i32(int32_t v);
  LineWriter& kv(const char* key, const char* value);
  LineWriter& kv(const char* key, uint32_t value);
  LineWriter& kvi(const char* key, int32_t value);
  /** Append "*CRC4\r\n" (the line is then complete in data()/size()). */
  void finish();
  /** finish() and write the whole line (tests and the banner). */
  void send(Platform& p);
  const char* data() const { return buf_; }
  uint16_t size() const { return n_; }

 private:
  void put(char c) { if (n_ < kMax) buf_[n_++] = c; }
  char buf_[kMax + 8];
  uint16_t n_;
};

/** Parses decimal integer text; false on anything else or overflow. */
bool parse_i32(const char* s, int32_t& out);

class Protocol {
 public:
  static const uint8_t kLineMax = 64;
  Protocol(Core& core, Platform& platform)
      : core_(core), p_(platform), len_(0), overflow_(false), line_ready_(false), out_sent_(0), out_busy_(false) {}
  /** "!BOOT ..." banner, once after reset. */
  void banner();
  /** Feed one received byte. A completed line is handled at once when no output
   *  is pending, else by the next poll_events(); bytes arriving meanwhile are dropped. */
  void feed(char c);
  /** May the main loop feed another byte now? (no complete line waiting for its turn; input
   *  keeps being read while a reply is still going out, so the receive buffer drains) */
  bool accepting() const { return !line_ready_; }
  /** Write pending output as far as the transmit buffer allows; true when none is left. */
  bool flush();
  /** Flush; then handle a waiting line or turn queued core events into "!STATE" /
   *  "!FIRED" lines, as long as each line fits the transmit buffer at once. */
  void poll_events();
  /** Bytes dropped because a line arrived while output was pending. */
  uint16_t dropped() const { return dropped_; }

 private:
  LineWriter& begin_line() { out_.clear(); return out_; }
  /** "<code> <NAME>" and the tag of the line being answered. */
  LineWriter& begin_reply(uint16_t code);
  void end_line();
  void fired_fields(LineWriter& w, const FireRecord& r);
  void handle(char* line, uint8_t n);
  void reply_code(uint16_t code);
  void reply_range(const char* key, int32_t lo, int32_t hi);
  void reply_status();
  void reply_hello();
  void handle_set(char* key, char* value);
  Core& core_;
  Platform& p_;
  char line_[kLineMax + 1];
  uint8_t len_;
  bool overflow_;
  bool line_ready_;
  LineWriter out_;
  uint16_t out_sent_;
  bool out_busy_;
  uint16_t dropped_ = 0;
  bool has_tag_ = false;   ///< the line being answered carried "#TAG"
  uint16_t tag_ = 0;
};

}  // namespace ia

#endif
