/**
 * @file ia_core.cpp
 * State machine of the impulse applicator (see ia_core.h for the contract).
 */
#include "ia_core.h"

namespace ia {

const char* state_name(State s) {
  switch (s) {
    case ST_SAFE: return IA_PSTR("SAFE");
    case ST_ARMED: return IA_PSTR("ARMED");
    case ST_FIRING: return IA_PSTR("FIRING");
    case ST_RELEASED: return IA_PSTR("RELEASED");
    case ST_ESTOP: return IA_PSTR("ESTOP");
    case ST_FAULT: return IA_PSTR("FAULT");
  }
  return IA_PSTR("?");
}

const char* fault_name(Fault f) {
  switch (f) {
    case F_NONE: return IA_PSTR("NONE");
    case F_HOLD_MAX: return IA_PSTR("HOLD_MAX");
    case F_COUPLE_MAX: return IA_PSTR("COUPLE_MAX");
    case F_READBACK: return IA_PSTR("READBACK");
    case F_LATCH_RECORD: return IA_PSTR("LATCH_RECORD");
  }
  return IA_PSTR("?");
}

const char* cause_name(Cause c) {
  switch (c) {
    case C_NONE: return IA_PSTR("NONE");
    case C_BOOT: return IA_PSTR("BOOT");
    case C_CMD: return IA_PSTR("CMD");
    case C_BUTTON: return IA_PSTR("BUTTON");
    case C_KEY: return IA_PSTR("KEY");
    case C_ESTOP: return IA_PSTR("ESTOP");
    case C_TIMEOUT: return IA_PSTR("TIMEOUT");
    case C_DONE: return IA_PSTR("DONE");
    case C_GUARD: return IA_PSTR("GUARD");
    case C_READBACK: return IA_PSTR("READBACK");
    case C_RESET: return IA_PSTR("RESET");
  }
  return IA_PSTR("?");
}

const char* boot_name(Boot b) {
  switch (b) {
    case B_UNKNOWN: return IA_PSTR("UNKNOWN");
    case B_POWER: return IA_PSTR("POWER");
    case B_EXTERNAL: return IA_PSTR("EXTERNAL");
    case B_BROWNOUT: return IA_PSTR("BROWNOUT");
    case B_WATCHDOG: return IA_PSTR("WATCHDOG");
  }
  return IA_PSTR("?");
}

const char* code_name(uint16_t code) {
  switch (code) {
    case OK: return IA_PSTR("OK");
    case E_UNKNOWN_COMMAND: return IA_PSTR("UNKNOWN_COMMAND");
    case E_BAD_ARGUMENT: return IA_PSTR("BAD_ARGUMENT");
    case E_BAD_CHECKSUM: return IA_PSTR("BAD_CHECKSUM");
    case E_LINE_TOO_LONG: return IA_PSTR("LINE_TOO_LONG");
    case E_WRONG_STATE: return IA_PSTR("WRONG_STATE");
    case E_OUT_OF_RANGE: return IA_PSTR("OUT_OF_RANGE");
    case E_ESTOP_ACTIVE: return IA_PSTR("ESTOP_ACTIVE");
    case E_KEY_OFF: return IA_PSTR("KEY_OFF");
    case E_NOT_ARMED: return IA_PSTR("NOT_ARMED");
    case E_NO_LOAD_CELL: return IA_PSTR("NO_LOAD_CELL");
    case E_READBACK: return IA_PSTR("READBACK");
    case E_BOD_FUSE: return IA_PSTR("BOD_FUSE");
    case E_BUSY: return IA_PSTR("BUSY");
    case E_KEY_CYCLE: return IA_PSTR("KEY_CYCLE");
  }
  return IA_PSTR("ERROR");
}

Core::Core(Hal& hal, const Config& cfg) : hal_(hal), cfg_(cfg), duration_ms_(cfg.default_duration_ms) {}

void Core::begin(Boot boot, uint16_t boot_id, bool interlock, State latched, Fault fault) {
  boot_ = boot;
  boot_id_ = boot_id;
  // A button stuck or held at power-up never arms: treat it as pressed until
  // it has read released for the debounce time.
  button_ = true;
  button_needs_release_ = true;
  // The key's position is unknown until debounced; its first reading is no edge, so a
  // key left ON through a reset can neither clear a latch nor count as turned ON.
  key_ = key_first_ = false;
  key_known_ = false;
  key_cnt_ = 0;
  interlock_ = interlock;
  hold_ = couple_ = true;  // force a write of the rest state
  set_outputs(false, false);
  state_ = ST_SAFE;
  if (latched == ST_ESTOP || latched == ST_FAULT) {
    fault_ = latched == ST_FAULT ? (fault == F_NONE ? F_LATCH_RECORD : fault) : F_NONE;
    enter(latched, C_RESET);
  } else {
    enter(ST_SAFE, C_BOOT);
  }
}

void Core::set_lc_cal_restored(int32_t counts_per_n, bool valid) {
  if (valid && counts_per_n != 0) {
    lc_counts_per_n_ = counts_per_n;
    lc_cal_valid_ = true;
  } else {
    lc_cal_valid_ = false;
  }
}

void Core::set_outputs(bool hold, bool couple) {
  if (hold == hold_ && couple == couple_) return;
  hal_.write_outputs(hold, couple);
  if (hold && !hold_) hold_on_ms_ = ms_;
  if (couple && !couple_) couple_on_ms_ = ms_;
  hold_ = hold;
  couple_ = couple;
  switched_ms_ = ms_;
}

void Core::enter(State s, Cause c) {
  state_ = s;
  state_ms_ = ms_;
  if (s == ST_ESTOP || s == ST_FAULT) key_cycle_off_ = false;
  if (ev_count_ == kEvents) {  // full: drop the oldest
    ev_head_ = (uint8_t)((ev_head_ + 1) % kEvents);
    --ev_count_;
  }
  events_[(ev_head_ + ev_count_) % kEvents] = StateEvent{s, c};
  ++ev_count_;
}

void Core::enter_armed(Cause c, uint32_t timeout_ms) {
  set_outputs(false, true);
  armed_ms_ = ms_;
  arm_timeout_ms_ = timeout_ms;
  enter(ST_ARMED, c);
}

void Core::start_fire(Cause c) {
  rec_ = FireRecord();
  rec_.seq = ++fires_;
  rec_.requested_ms = duration_ms_;
  rec_open_ = true;
  released_ = false;
  rb_on_ok_ = false;
  enter(ST_FIRING, c);
}

void Core::release_weight() {
  set_outputs(true, true);
  release_us_ = hal_.now_us();
  release_tick_ = ms_;
  released_ = true;
  rec_.release_ms = ms_;
  rec_.tare = tared_ && !tare_left_;
  rec_.cal = lc_cal_valid_;
  lc_window_ = true;
  lc_last_ms_ = ms_;
  // a load cell that was already silent at release is not live for this fire
  lc_max_gap_ = lc_present_ ? ms_ - lc_sample_ms_ : 0xFFFFFFFFUL;
  lc_impulse_acc_ = 0;
  lc_above_sum_ = 0;
  lc_above_n_ = 0;
  rec_.peak_cn = 0;
  rec_.onset_ms = rec_.end_ms = -1;
  rec_.samples = 0;
}

void Core::decouple(Cause abort_cause) {
  set_outputs(false, false);
  uint32_t us = hal_.now_us();
  rec_.decouple_ms = ms_;
  if (released_) {
    rec_.ticks = ms_ - release_tick_;
    rec_.applied_us = us - release_us_;
  } else {
    rec_.ticks = 0;
    rec_.applied_us = 0;
  }
  rec_.abort_cause = abort_cause;
  if (abort_cause != C_NONE) finish_record();
}

void Core::finish_record() {
  if (!rec_open_) return;
  rec_open_ = false;
  // Live: samples kept arriving through the whole window (release .. now).
  uint32_t gap = ms_ - lc_sample_ms_;
  if (gap > lc_max_gap_) lc_max_gap_ = gap;
  rec_.lc = lc_present_ && released_ && rec_.samples > 0 && lc_max_gap_ <= cfg_.lc_stale_ms;
  // Read-back: both drains went LOW while on and came back HIGH after the pull.
  rec_.rb = released_ && rb_on_ok_ && hold_fb_ && couple_fb_;
  rec_.impulse_mns = lc_impulse_acc_ / 100;  // cN*ms -> mN*s
  rec_.mean_cn = lc_above_n_ ? lc_above_sum_ / (int32_t)lc_above_n_ : -1;
  if (!rec_.lc) {
    rec_.peak_cn = rec_.onset_ms = rec_.end_ms = rec_.impulse_mns = rec_.mean_cn = -1;
    rec_.samples = 0;
  }
  lc_window_ = false;
  tared_ = false;  // every fire needs its own TARE
  done_ = rec_;  // FIRE is refused while done_ is pending, so nothing is overwritten
  done_pending_ = true;
  have_last_ = true;
}

void Core::go_safe_from_active(State target, Cause c) {
  if (state_ == ST_FIRING) decouple(c);
  else if (state_ == ST_RELEASED) finish_record();
  set_outputs(false, false);
  enter(target, c);
}

void Core::guard() {
  Fault f = F_NONE;
  if (hold_ && ms_ - hold_on_ms_ >= cfg_.hold_max_ms) f = F_HOLD_MAX;
  else if (couple_ && ms_ - couple_on_ms_ >= cfg_.couple_max_ms) f = F_COUPLE_MAX;
  // Outputs that do not belong to the state are a bug: force them off.
  bool hold_ok = state_ == ST_FIRING;
  bool couple_ok = state_ == ST_ARMED || state_ == ST_FIRING;
  if (f == F_NONE && ((hold_ && !hold_ok) || (couple_ && !couple_ok))) f = hold_ ? F_HOLD_MAX : F_COUPLE_MAX;
  if (f == F_NONE) return;
  fault_ = f;
  go_safe_from_active(ST_FAULT, C_GUARD);
}

void Core::check_readback() {
  // Drains settle readback_ms after a switch; SAFE/ESTOP/FAULT are not checked
  // (ARM checks them before energising anything).
  if (ms_ - switched_ms_ < cfg_.readback_ms) return;
  bool ok_hold = hold_fb_ == !hold_;
  bool ok_couple = couple_fb_ == !couple_;
  switch (state_) {
    case ST_ARMED:
    case ST_FIRING:
      if (state_ == ST_FIRING && released_ && ok_hold && ok_couple) rb_on_ok_ = true;
      if (ok_hold && ok_couple) return;
      break;
    case ST_RELEASED:
      if (ok_hold && ok_couple) return;
      break;
    default:
      return;
  }
  fault_ = F_READBACK;
  go_safe_from_active(ST_FAULT, C_READBACK);
}

void Core::tick(const Inputs& in) {
  ++ms_;
  hold_fb_ = in.hold_fb;
  couple_fb_ = in.couple_fb;

  // Emergency stop: acts on the first sample, from every state.
  estop_in_ = in.estop;
  if (in.estop) {
    estop_clear_cnt_ = 0;
    if (state_ != ST_ESTOP) go_safe_from_active(ST_ESTOP, C_ESTOP);
  } else if (estop_clear_cnt_ < 0xFFFF) {
    ++estop_clear_cnt_;
  }

  // Debounce key switch and fire button.
  bool key_was = key_;
  bool key_on_edge = false;
  if (!key_known_) {
    // First reading after a reset: the position, stable for the debounce time, but no edge
    // (key_ reads OFF meanwhile, so nothing can arm).
    if (in.key_on != key_first_) { key_first_ = in.key_on; key_cnt_ = 0; }
    if (++key_cnt_ >= cfg_.debounce_ms) {
      key_known_ = true;
      key_cnt_ = 0;
      key_ = key_first_;
      if (key_) key_on_ms_ = ms_;
    }
  } else {
    if (in.key_on != key_) {
      if (++key_cnt_ >= cfg_.debounce_ms) { key_ = in.key_on; key_cnt_ = 0; }
    } else {
      key_cnt_ = 0;
    }
    key_on_edge = key_ && !key_was;
    if (key_on_edge) key_on_ms_ = ms_;
  }
  if (key_known_ && !key_) {
    key_cycle_off_ = true;
    interlock_ = false;
  }
  bool was_pressed = button_;
  if (in.button != button_) {
    if (++button_cnt_ >= cfg_.debounce_ms) { button_ = in.button; button_cnt_ = 0; }
  } else {
    button_cnt_ = 0;
  }
  bool pressed_edge = button_ && !was_pressed;
  if (pressed_edge) button_down_ms_ = ms_;
  if (!button_) button_needs_release_ = false;

  switch (state_) {
    case ST_SAFE: {
      // The long press counts from whichever came last: button down or key ON.
      uint32_t since = (int32_t)(key_on_ms_ - button_down_ms_) > 0 ? key_on_ms_ : button_down_ms_;
      if (button_ && !button_needs_release_ && key_ && !estop_in_ && ms_ - since >= cfg_.longpress_arm_ms &&
          !interlock_ && hold_fb_ && couple_fb_ && bod_mv_ >= IA_BOD_MIN_MV) {
        button_needs_release_ = true;  // this press must not also fire
        enter_armed(C_BUTTON, cfg_.arm_timeout_ms);
      }
      break;
    }
    case ST_ARMED:
      if (!key_) go_safe_from_active(ST_SAFE, C_KEY);
      else if (ms_ - armed_ms_ >= arm_timeout_ms_) go_safe_from_active(ST_SAFE, C_TIMEOUT);
      else if (pressed_edge && !button_needs_release_ && !done_pending_) start_fire(C_BUTTON);
      break;
    case ST_FIRING:
      if (!key_) {
        go_safe_from_active(ST_SAFE, C_KEY);
      } else if (!released_) {
        if (ms_ - couple_on_ms_ >= cfg_.couple_settle_ms) release_weight();
      } else if (ms_ - release_tick_ >= rec_.requested_ms) {
        decouple(C_NONE);
        enter(ST_RELEASED, C_DONE);
      }
      break;
    case ST_RELEASED:
      if (ms_ - state_ms_ >= cfg_.released_ms) {
        finish_record();
        enter(ST_SAFE, C_DONE);
      }
      break;
    case ST_ESTOP:
    case ST_FAULT:
      set_outputs(false, false);
      // Leave only by turning the key OFF and ON again, with the e-stop released long enough.
      if (key_on_edge && key_cycle_off_ && !estop_in_ && estop_clear_cnt_ >= cfg_.estop_clear_ms) {
        fault_ = F_NONE;
        enter(ST_SAFE, C_KEY);
      }
      break;
  }
  if (state_ != ST_ESTOP && state_ != ST_FAULT) check_readback();
  guard();
}

uint16_t Core::cmd_arm() {
  if (estop_in_ || state_ == ST_ESTOP) return E_ESTOP_ACTIVE;
  if (state_ == ST_ARMED) return OK;
  if (state_ != ST_SAFE) return E_WRONG_STATE;
  if (!key_) return E_KEY_OFF;
  if (interlock_) return E_KEY_CYCLE;
  if (bod_mv_ < IA_BOD_MIN_MV) return E_BOD_FUSE;
  // Both drains HIGH with both channels off: coil supply present, no MOSFET shorted.
  // Right after a switch the drains are still settling: check_readback() in ARMED
  // then catches a missing supply readback_ms later.
  if (ms_ - switched_ms_ >= cfg_.readback_ms && (!hold_fb_ || !couple_fb_)) return E_READBACK;
  enter_armed(C_CMD, cfg_.serial_arm_timeout_ms);
  return OK;
}

uint16_t Core::cmd_disarm() {
  switch (state_) {
    case ST_SAFE:
      return OK;
    case ST_ESTOP:
      return E_ESTOP_ACTIVE;  // key OFF -> ON leaves ESTOP
    case ST_FAULT:
      return E_WRONG_STATE;   // key OFF -> ON leaves FAULT
    default:
      go_safe_from_active(ST_SAFE, C_CMD);
      return OK;
  }
}

uint16_t Core::cmd_fire() {
  if (estop_in_ || state_ == ST_ESTOP) return E_ESTOP_ACTIVE;
  if (state_ == ST_FIRING) return E_WRONG_STATE;
  if (state_ != ST_ARMED) return E_NOT_ARMED;
  if (!key_) return E_KEY_OFF;
  if (done_pending_) return E_BUSY;  // the previous record is not reported yet
  start_fire(C_CMD);
  return OK;
}

uint16_t Core::cmd_set_duration(uint32_t ms) {
  if (state_ == ST_FIRING || state_ == ST_RELEASED) return E_WRONG_STATE;
  if (ms < cfg_.min_duration_ms || ms > cfg_.max_duration_ms) return E_OUT_OF_RANGE;
  duration_ms_ = (uint16_t)ms;
  return OK;
}

uint16_t Core::cmd_tare() {
  if (!lc_live()) return E_NO_LOAD_CELL;
  if (state_ == ST_FIRING || state_ == ST_RELEASED) return E_WRONG_STATE;
  tare_left_ = 8;
  tare_sum_ = 0;
  tared_ = false;
  return OK;
}

uint16_t Core::cmd_set_lc_cal(int32_t counts_per_n) {
  if (state_ == ST_FIRING || state_ == ST_RELEASED) return E_WRONG_STATE;
  if (counts_per_n == 0 || counts_per_n > 10000000L || counts_per_n < -10000000L) return E_OUT_OF_RANGE;
  lc_counts_per_n_ = counts_per_n;
  lc_cal_valid_ = true;
  return OK;
}

uint16_t Core::cmd_set_lc_thresh(int32_t cn) {
  if (cn < 1 || cn > 1000000L) return E_OUT_OF_RANGE;
  lc_thresh_cn_ = cn;
  return OK;
}

int32_t Core::scale_sample(int32_t raw) {
  if (tare_left_) {
    tare_sum_ += raw / 8;
    if (--tare_left_ == 0) { lc_offset_ = tare_sum_; tared_ = true; }
  }
  int32_t delta = raw - lc_offset_;
  if (delta > 20000000L) delta = 20000000L;  // |delta| * 100 stays inside 32 bits
  if (delta < -20000000L) delta = -20000000L;
  lc_raw_ = delta;
  int32_t f = delta * 100 / lc_counts_per_n_;
  if (f > IA_LC_MAX_CN) f = IA_LC_MAX_CN;
  if (f < -IA_LC_MAX_CN) f = -IA_LC_MAX_CN;
  return f;
}

void Core::record_force(int32_t cn) {
  if (lc_present_) {
    uint32_t gap = ms_ - lc_sample_ms_;
    if (lc_window_ && gap > lc_max_gap_) lc_max_gap_ = gap;
  }
  lc_present_ = true;
  lc_sample_ms_ = ms_;
  force_cn_ = cn;
  ++lc_count_;
  if (!lc_window_) return;
  // |force| <= IA_LC_MAX_CN (1e6 cN) and the window is at most max_duration + released_ms
  // (1.5 s), so the integral stays below 1.5e9 cN*ms: 32 bits suffice.
  uint32_t dt = ms_ - lc_last_ms_;
  lc_last_ms_ = ms_;
  lc_impulse_acc_ += force_cn_ * (int32_t)dt;
  if (rec_.samples < 0xFFFF) ++rec_.samples;
  if (force_cn_ > rec_.peak_cn) rec_.peak_cn = force_cn_;
  if (force_cn_ >= lc_thresh_cn_) {
    int32_t t = (int32_t)(ms_ - release_tick_);
    if (rec_.onset_ms < 0) rec_.onset_ms = t;
    rec_.end_ms = t;
    if (lc_above_n_ < 2000) { lc_above_sum_ += force_cn_; ++lc_above_n_; }  // 2000 * 1e6 < 2^31
  }
}

bool Core::take_state_event(StateEvent& out) {
  if (!ev_count_) return false;
  out = events_[ev_head_];
  ev_head_ = (uint8_t)((ev_head_ + 1) % kEvents);
  --ev_count_;
  return true;
}

bool Core::take_fire_record(FireRecord& out) {
  if (!done_pending_) return false;
  out = done_;
  done_pending_ = false;
  return true;
}

bool Core::last_fire_record(FireRecord& out) const {
  if (!have_last_) return false;
  out = done_;
  return true;
}

bool Core::led() const {
  switch (state_) {
    case ST_SAFE: return ms_ % 1000 < 50;
    case ST_ARMED: return ms_ % 250 < 125;
    case ST_FIRING:
    case ST_RELEASED: return true;
    default: return ms_ % 100 < 50;
  }
}

bool Core::buzzer() const {
  switch (state_) {
    case ST_ARMED: return ms_ % 1000 < 30;
    case ST_FIRING: return true;
    case ST_ESTOP: return ms_ % 1000 < 200;
    case ST_FAULT: return ms_ % 500 < 250;
    default: return false;
  }
}

}  // namespace ia
