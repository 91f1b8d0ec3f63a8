/**
 * @file ia_core.h
 * Portable core of the impulse applicator: the safety state machine.
 *
 * No Arduino or AVR header is used here, so the same code runs on the board and
 * in the host tests (fake clock, fake pins).
 *
 * States:  SAFE -> ARMED -> FIRING -> RELEASED -> SAFE, plus ESTOP and FAULT.
 *
 * ESTOP and FAULT latch, across resets too: the pin layer keeps the latch in
 * .noinit RAM (written every tick) and in EEPROM (ia_latch.h), and begin() takes
 * the restored latch back. They are left only by turning the key OFF and ON. A
 * cold boot (power-up) with the key ON refuses ARM until the key has been seen
 * OFF (the restart interlock).
 *
 * Channels (logical, true = energised):
 *  - HOLD   energised = weight RELEASED (fail-secure holding magnet: unpowered
 *           it holds the weight). Energised only during the pull.
 *  - COUPLE energised = rope COUPLED to the weight. Unpowered = decoupled, so
 *           no force can reach the robot. Energised from ARM until the end of
 *           the pull.
 * The rest state of both outputs is "off", which is also what the pins do
 * during reset, watchdog reset, brown-out and power loss.
 *
 * Concurrency: tick() runs in the 1 kHz timer interrupt; every cmd_*() and
 * force_sample() call must be made with that interrupt masked.
 */
#ifndef IA_CORE_H
#define IA_CORE_H

#include <stdint.h>
#include "ia_config.h"

namespace ia {

enum State : uint8_t { ST_SAFE, ST_ARMED, ST_FIRING, ST_RELEASED, ST_ESTOP, ST_FAULT };
enum Fault : uint8_t { F_NONE, F_HOLD_MAX, F_COUPLE_MAX, F_READBACK, F_LATCH_RECORD };
/** Why a state change or an abort happened. */
/** C_RESET: a latched ESTOP/FAULT restored after a reset. */
enum Cause : uint8_t { C_NONE, C_BOOT, C_CMD, C_BUTTON, C_KEY, C_ESTOP, C_TIMEOUT, C_DONE, C_GUARD, C_READBACK,
                       C_RESET };
/** Reset causes as reported by the pin layer. */
enum Boot : uint8_t { B_UNKNOWN, B_POWER, B_EXTERNAL, B_BROWNOUT, B_WATCHDOG };

/** Reply status codes (see docs/device.md). */
enum Code : uint16_t {
  OK = 200,
  E_UNKNOWN_COMMAND = 400,
  E_BAD_ARGUMENT = 401,
  E_BAD_CHECKSUM = 402,
  E_LINE_TOO_LONG = 403,
  E_WRONG_STATE = 409,
  E_OUT_OF_RANGE = 422,
  E_ESTOP_ACTIVE = 423,
  E_KEY_OFF = 424,
  E_NOT_ARMED = 425,
  E_NO_LOAD_CELL = 426,
  E_READBACK = 427,
  E_BOD_FUSE = 428,
  E_BUSY = 429,
  E_KEY_CYCLE = 430,   ///< power-up with the key ON: turn it OFF and ON before arming
};

const char* state_name(State s);
const char* fault_name(Fault f);
const char* cause_name(Cause c);
const char* boot_name(Boot b);
const char* code_name(uint16_t code);

/** Runtime limits and timings, all in milliseconds (1 ms = 1 timer tick). */
struct Config {
  uint16_t min_duration_ms = IA_MIN_DURATION_MS;
  uint16_t max_duration_ms = IA_MAX_DURATION_MS;
  uint16_t default_duration_ms = IA_DEFAULT_DURATION_MS;
  uint16_t couple_settle_ms = IA_COUPLE_SETTLE_MS;
  uint32_t arm_timeout_ms = IA_ARM_TIMEOUT_MS;                ///< armed with the button
  uint32_t serial_arm_timeout_ms = IA_SERIAL_ARM_TIMEOUT_MS;  ///< armed over serial
  uint16_t readback_ms = IA_READBACK_MS;
  uint16_t lc_stale_ms = IA_LC_STALE_MS;
  uint16_t released_ms = IA_RELEASED_MS;
  uint32_t hold_max_ms = IA_HOLD_MAX_MS;
  uint32_t couple_max_ms = IA_COUPLE_MAX_MS;
  uint16_t debounce_ms = IA_DEBOUNCE_MS;
  uint16_t estop_clear_ms = IA_ESTOP_CLEAR_MS;
  uint16_t longpress_arm_ms = IA_LONGPRESS_ARM_MS;
};

/** Logical inputs, sampled by the pin layer once per tick. */
struct Inputs {
  bool estop;   ///< true = stop requested (button pressed OR wire broken)
  bool key_on;  ///< arm key switch in the ON position
  bool button;  ///< fire button pressed
  /** Read-back of each MOSFET drain (through a divider): true = drain HIGH, i.e.
   *  coil supply present and the MOSFET not conducting. A healthy channel reads
   *  HIGH when off and LOW when on. */
  bool hold_fb;
  bool couple_fb;
};

/** Hardware the core drives; implemented by the pin layer or the test fakes. */
class Hal {
 public:
  virtual void write_outputs(bool hold, bool couple) = 0;
  /** Free-running microsecond clock from the hardware timer (wraps). */
  virtual uint32_t now_us() = 0;
};

/** What one fire actually did, reported in the FIRED event. */
struct FireRecord {
  uint16_t seq;           ///< 1, 2, ... since boot
  uint16_t requested_ms;  ///< duration asked for
  uint32_t ticks;         ///< 1 ms timer ticks between release and decouple
  uint32_t applied_us;    ///< microseconds between the two output edges
  uint32_t release_ms;    ///< uptime at which HOLD released the weight (0 if never)
  uint32_t decouple_ms;   ///< uptime at which COUPLE let go of the rope
  Cause abort_cause;      ///< C_NONE for a complete fire
  bool rb;                ///< output read-back confirmed both channels switched (on, then off)
  bool lc;                ///< load cell live (samples throughout the window): force fields valid
  bool cal;               ///< calibration valid (from EEPROM with a good CRC, or set this boot)
  bool tare;              ///< a TARE completed after the previous fire and before this release
  int32_t peak_cn;        ///< peak force, centinewton
  int32_t mean_cn;        ///< mean of the samples at or above the threshold, centinewton (-1: none)
  int32_t onset_ms;       ///< first sample >= threshold, ms after release (-1: none)
  int32_t end_ms;         ///< last sample >= threshold, ms after release (-1: none)
  int32_t impulse_mns;    ///< integral of force, millinewton-seconds
  uint16_t samples;       ///< load-cell samples in the window
};

/** A state change to report as an event. */
struct StateEvent {
  State state;
  Cause cause;
};

class Core {
 public:
  Core(Hal& hal, const Config& cfg);

  /** After any reset: outputs off, remember the reset cause and this boot's nonce.
   *  ``interlock``: ARM waits for the key to be seen OFF (a power-up, or an interlock still
   *  pending before a warm reset). ``latched`` (ST_ESTOP or ST_FAULT, with ``fault``): a
   *  latch kept across the reset, restored (cause RESET); anything else boots SAFE. */
  void begin(Boot boot, uint16_t boot_id = 0, bool interlock = false, State latched = ST_SAFE,
             Fault fault = F_NONE);
  /** Brown-out detection level set by the fuses, in mV (0 = disabled); ARM needs >= IA_BOD_MIN_MV. */
  void set_bod_mv(uint16_t mv) { bod_mv_ = mv; }
  /** Calibration restored at boot (valid = EEPROM record with a good CRC). */
  void set_lc_cal_restored(int32_t counts_per_n, bool valid);
  /** One 1 ms timer tick. Runs in the timer interrupt. */
  void tick(const Inputs& in);

  // Commands (interrupt masked). Return a Code.
  uint16_t cmd_arm();
  uint16_t cmd_disarm();
  uint16_t cmd_fire();
  uint16_t cmd_set_duration(uint32_t ms);
  uint16_t cmd_tare();
  uint16_t cmd_set_lc_cal(int32_t counts_per_n);
  uint16_t cmd_set_lc_thresh(int32_t cn);
  /** May the watchdog self-test run now (SAFE or ARMED)? */
  bool selftest_allowed() const { return state_ == ST_SAFE || state_ == ST_ARMED; }

  /** One raw HX711 reading: scale_sample() then record_force() (host tests). */
  void force_sample(int32_t raw) { record_force(scale_sample(raw)); }
  /** Tare and scale one raw reading to centinewton. Main loop, interrupt NOT masked: it
   *  touches only load-cell state the tick never writes (and a 32-bit division takes ~40 us). */
  int32_t scale_sample(int32_t raw);
  /** Record one scaled sample (interrupt masked). Marks the load cell live. */
  void record_force(int32_t cn);

  // Event queue, drained by the main loop (interrupt masked).
  bool take_state_event(StateEvent& out);
  /** The completed fire record not yet reported (a new fire is refused until it is, never overwrites it). */
  bool take_fire_record(FireRecord& out);
  /** A completed record waits to be reported. */
  bool fire_record_pending() const { return done_pending_; }
  /** The most recent completed fire record (for LAST); false if none since boot. */
  bool last_fire_record(FireRecord& out) const;

  // Queries.
  State state() const { return state_; }
  Fault fault() const { return fault_; }
  Boot boot() const { return boot_; }
  uint32_t uptime_ms() const { return ms_; }
  uint16_t duration_ms() const { return duration_ms_; }
  uint16_t fires() const { return fires_; }
  bool hold() const { return hold_; }
  bool couple() const { return couple_; }
  bool key_on() const { return key_; }
  /** ARM refused until the key is seen OFF (power-up with the key ON). */
  bool interlock() const { return interlock_; }
  /** The latch to keep across a reset: ST_ESTOP or ST_FAULT, else ST_SAFE. */
  State latch() const { return state_ == ST_ESTOP || state_ == ST_FAULT ? state_ : ST_SAFE; }
  bool estop_input() const { return estop_in_; }
  uint16_t boot_id() const { return boot_id_; }
  uint16_t bod_mv() const { return bod_mv_; }
  bool lc_present() const { return lc_present_; }
  /** A sample arrived within lc_stale_ms. */
  bool lc_live() const { return lc_present_ && ms_ - lc_sample_ms_ <= cfg_.lc_stale_ms; }
  bool lc_cal_valid() const { return lc_cal_valid_; }
  bool tared() const { return tared_; }
  bool taring() const { return tare_left_ != 0; }
  int32_t force_cn() const { return force_cn_; }
  int32_t lc_cal() const { return lc_counts_per_n_; }
  /** Last load-cell reading in counts, tare offset removed (for calibration). */
  int32_t lc_raw() const { return lc_raw_; }
  /** Load-cell samples since boot (wraps): tells a new reading from a repeated one. */
  uint16_t lc_samples() const { return lc_count_; }
  bool hold_fb() const { return hold_fb_; }
  bool couple_fb() const { return couple_fb_; }
  /** Indicator outputs for the current tick. */
  bool led() const;
  bool buzzer() const;
  const Config& config() const { return cfg_; }
#ifdef IA_HOST_TEST
  /** Host tests only: drive the outputs behind the state machine's back (a bug the guard must catch). */
  void test_force_outputs(bool hold, bool couple) { set_outputs(hold, couple); }
#endif

 private:
  void set_outputs(bool hold, bool couple);
  void enter(State s, Cause c);
  void release_weight();
  void decouple(Cause abort_cause);
  void go_safe_from_active(State target, Cause c);
  void guard();
  void finish_record();
  void check_readback();
  void start_fire(Cause c);
  void enter_armed(Cause c, uint32_t timeout_ms);

  Hal& hal_;
  Config cfg_;
  State state_ = ST_SAFE;
  Fault fault_ = F_NONE;
  Boot boot_ = B_UNKNOWN;
  uint16_t boot_id_ = 0;
  uint16_t bod_mv_ = 0;
  uint32_t ms_ = 0;
  uint16_t duration_ms_;
  uint16_t fires_ = 0;

  bool hold_ = false, couple_ = false;
  uint32_t hold_on_ms_ = 0, couple_on_ms_ = 0;
  uint32_t switched_ms_ = 0;             ///< last output change (read-back settles after it)
  bool hold_fb_ = false, couple_fb_ = false;
  bool rb_on_ok_ = false;                ///< both drains went LOW during the current pull

  // inputs (debounced)
  bool key_ = false, button_ = false, estop_in_ = false;
  uint16_t key_cnt_ = 0, button_cnt_ = 0, estop_clear_cnt_ = 0;
  bool button_needs_release_ = false;
  uint32_t button_down_ms_ = 0;
  uint32_t key_on_ms_ = 0;               ///< when the key was (debounced) turned ON
  bool key_cycle_off_ = false;           ///< key seen OFF since entering ESTOP/FAULT
  bool key_known_ = false;               ///< the key's position has been debounced once since boot
  bool key_first_ = false;               ///< the key's first reading while it is not known yet
  bool interlock_ = false;               ///< cold boot: ARM waits until the key is seen OFF

  // current fire
  uint32_t armed_ms_ = 0;
  uint32_t arm_timeout_ms_ = 0;
  uint32_t state_ms_ = 0;
  bool released_ = false;
  uint32_t release_tick_ = 0;
  uint32_t release_us_ = 0;
  FireRecord rec_ = {};                  ///< the fire in progress
  FireRecord done_ = {};                 ///< the last completed fire (kept for LAST)
  bool done_pending_ = false;            ///< done_ not yet reported; FIRE waits (429) until it is
  bool have_last_ = false;
  bool rec_open_ = false;                ///< rec_ belongs to a fire not yet finished

  // load cell
  bool lc_present_ = false;
  uint32_t lc_sample_ms_ = 0;
  uint32_t lc_max_gap_ = 0;
  bool tared_ = false;
  bool lc_cal_valid_ = false;
  int32_t lc_offset_ = 0;
  int32_t lc_counts_per_n_ = IA_LC_COUNTS_PER_N;
  int32_t lc_above_sum_ = 0;
  uint16_t lc_above_n_ = 0;
  int32_t lc_thresh_cn_ = IA_LC_THRESH_CN;
  int32_t force_cn_ = 0;
  int32_t lc_raw_ = 0;
  uint16_t lc_count_ = 0;
  uint8_t tare_left_ = 0;
  int32_t tare_sum_ = 0;
  bool lc_window_ = false;
  uint32_t lc_last_ms_ = 0;
  int32_t lc_impulse_acc_ = 0;

  // state event ring
  static const uint8_t kEvents = 8;
  StateEvent events_[kEvents];
  uint8_t ev_head_ = 0, ev_count_ = 0;
};

}  // namespace ia

#endif
