/**
 * @file ia_protocol.h
 * Line-based serial protocol, version IA_PROTO_VERSION (spec: docs/device.md).
 *
 * Host -> device:  "CMD [ARG ...][*CRC4]\n"   (checksum optional, verified if present)
 * Device -> host:  "<payload>*CRC4\r\n"
 *   reply payload:  "<code> <NAME> key=value ..."  (exactly one per command line)
 *   event payload:  "!<EVENT> key=value ..."       (asynchronous)
 * CRC4 is CRC-16/CCITT-FALSE of the payload bytes, four upper-case hex digits.
 *
 * Portable: no Arduino header; output goes through Platform.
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
  /** Stop feeding the watchdog so it resets the board (self-test). */
  virtual void selftest_watchdog() = 0;
};

/** Builds one checksummed output line in a fixed buffer. */
class LineWriter {
 public:
  static const uint16_t kMax = 200;
  LineWriter() : n_(0) {}
  LineWriter& str(const char* s);
  LineWriter& u32(uint32_t v);
  LineWriter& i32(int32_t v);
  LineWriter& kv(const char* key, const char* value);
  LineWriter& kv(const char* key, uint32_t value);
  LineWriter& kvi(const char* key, int32_t value);
  /** Append "*CRC4\r\n" and write the line. */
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
  Protocol(Core& core, Platform& platform) : core_(core), p_(platform), len_(0), overflow_(false) {}
  /** "!BOOT ..." banner, once after reset. */
  void banner();
  /** Feed one received byte. */
  void feed(char c);
  /** Turn queued core events into "!STATE" / "!FIRED" lines. */
  void poll_events();

 private:
  void handle(char* line, uint8_t n);
  void reply_code(uint16_t code);
  void reply_status();
  void reply_hello();
  void handle_set(char* key, char* value);
  Core& core_;
  Platform& p_;
  char line_[kLineMax + 1];
  uint8_t len_;
  bool overflow_;
};

}  // namespace ia

#endif
