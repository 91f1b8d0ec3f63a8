/**
 * @file test_core.cpp
 * Host tests of the state machine: every transition, every fault, the timing.
 */
#include "test_util.h"

using namespace ia;

/** Arm with the key on and wait for the coupling magnet to settle. */
static void arm_settled(Rig& r) {
  r.key_on();
  CHECK_EQ(r.core.cmd_arm(), OK);
  r.tick(r.cfg.couple_settle_ms);
}

TEST(boot_is_safe_with_outputs_off) {
  Rig r;
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK_EQ(r.hal.writes.size(), 1u);
  CHECK(!r.hal.hold && !r.hal.couple);
  StateEvent e;
  CHECK(r.core.take_state_event(e));
  CHECK_EQ(e.state, ST_SAFE);
  CHECK_EQ(e.cause, C_BOOT);
  CHECK_EQ(r.core.boot(), B_POWER);
  r.tick(5000);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(!r.hal.hold && !r.hal.couple);
}

TEST(arm_needs_key) {
  Rig r;
  CHECK_EQ(r.core.cmd_arm(), E_KEY_OFF);
  CHECK_EQ(r.core.state(), ST_SAFE);
  r.in.key_on = true;
  r.tick(r.cfg.debounce_ms - 1);  // not yet debounced
  CHECK_EQ(r.core.cmd_arm(), E_KEY_OFF);
  r.tick(2);
  CHECK_EQ(r.core.cmd_arm(), OK);
  CHECK_EQ(r.core.state(), ST_ARMED);
  CHECK(r.hal.couple && !r.hal.hold);
  CHECK_EQ(r.core.cmd_arm(), OK);  // idempotent
}

TEST(fire_without_arm_is_refused) {
  Rig r;
  r.key_on();
  size_t writes = r.hal.writes.size();
  CHECK_EQ(r.core.cmd_fire(), E_NOT_ARMED);
  r.tick(2000);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK_EQ(r.hal.writes.size(), writes);
  CHECK(!r.hal.hold && !r.hal.couple);
}

static void check_fire_exact(uint16_t dur) {
  Rig r;
  arm_settled(r);
  CHECK_EQ(r.core.cmd_set_duration(dur), OK);
  CHECK_EQ(r.core.cmd_fire(), OK);
  CHECK_EQ(r.core.state(), ST_FIRING);
  CHECK(!r.hal.hold);
  r.tick();  // release happens on the next tick
  CHECK(r.hal.hold && r.hal.couple);
  uint32_t t_release = r.hal.writes.back().us;
  uint32_t n = r.until_not(ST_FIRING, 5000);
  CHECK_EQ(n, dur);
  CHECK_EQ(r.core.state(), ST_RELEASED);
  CHECK(!r.hal.hold && !r.hal.couple);
  CHECK_EQ(r.hal.writes.back().us - t_release, (uint32_t)dur * 1000u);
  FireRecord rec;
  CHECK(!r.core.take_fire_record(rec));  // reported after the RELEASED dwell
  n = r.until_not(ST_RELEASED, 5000);
  CHECK_EQ(n, r.cfg.released_ms);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.ticks, dur);
  CHECK_EQ(rec.applied_us, (uint32_t)dur * 1000u);
  CHECK_EQ(rec.requested_ms, dur);
  CHECK_EQ(rec.decouple_ms - rec.release_ms, dur);
  CHECK_EQ(rec.abort_cause, C_NONE);
  CHECK_EQ(rec.seq, 1);
  CHECK(!rec.lc);
  CHECK_EQ(rec.peak_cn, -1);
}

TEST(fire_duration_exact_in_ticks) {
  check_fire_exact(50);
  check_fire_exact(200);
  check_fire_exact(300);
  check_fire_exact(500);
  check_fire_exact(1000);
}

TEST(fire_right_after_arm_waits_for_couple_settle) {
  Rig r;
  r.key_on();
  CHECK_EQ(r.core.cmd_arm(), OK);
  CHECK_EQ(r.core.cmd_fire(), OK);
  uint32_t n = 0;
  while (!r.hal.hold && n < 1000) { r.tick(); ++n; }
  CHECK_EQ(n, r.cfg.couple_settle_ms);
  CHECK_EQ(r.core.state(), ST_FIRING);
}

TEST(durations_outside_limits_are_refused) {
  Rig r;
  CHECK_EQ(r.core.cmd_set_duration(49), E_OUT_OF_RANGE);
  CHECK_EQ(r.core.cmd_set_duration(1001), E_OUT_OF_RANGE);
  CHECK_EQ(r.core.cmd_set_duration(0), E_OUT_OF_RANGE);
  CHECK_EQ(r.core.cmd_set_duration(4000000000u), E_OUT_OF_RANGE);
  CHECK_EQ(r.core.duration_ms(), IA_DEFAULT_DURATION_MS);
  CHECK_EQ(r.core.cmd_set_duration(50), OK);
  CHECK_EQ(r.core.cmd_set_duration(1000), OK);
  CHECK_EQ(r.core.duration_ms(), 1000);
}

TEST(duration_locked_while_firing) {
  Rig r;
  arm_settled(r);
  CHECK_EQ(r.core.cmd_set_duration(300), OK);
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.tick(10);
  CHECK_EQ(r.core.cmd_set_duration(100), E_WRONG_STATE);
  CHECK_EQ(r.core.cmd_fire(), E_WRONG_STATE);
  r.until_not(ST_FIRING, 2000);
  CHECK_EQ(r.core.cmd_set_duration(100), E_WRONG_STATE);  // RELEASED
  CHECK_EQ(r.core.cmd_fire(), E_NOT_ARMED);
  CHECK_EQ(r.core.cmd_arm(), E_WRONG_STATE);
  r.until_not(ST_RELEASED, 2000);
  CHECK_EQ(r.core.cmd_set_duration(100), OK);
}

/** Put a rig into the named situation. */
static void reach(Rig& r, int where) {
  switch (where) {
    case 0: r.key_on(); break;                                       // SAFE
    case 1: arm_settled(r); break;                                   // ARMED
    case 2: r.key_on(); r.core.cmd_arm(); r.core.cmd_fire(); r.tick(3); break;  // FIRING (lead)
    case 3: arm_settled(r); r.core.cmd_fire(); r.tick(100); break;    // FIRING (pull)
    case 4: arm_settled(r); r.core.cmd_set_duration(50); r.core.cmd_fire(); r.tick(60); break;  // RELEASED
  }
}

TEST(estop_wins_in_every_state) {
  for (int where = 0; where < 5; ++where) {
    Rig r;
    reach(r, where);
    State before = r.core.state();
    r.in.estop = true;
    r.tick();
    CHECK_EQ(r.core.state(), ST_ESTOP);
    CHECK(!r.hal.hold && !r.hal.couple);
    FireRecord rec;
    bool had = r.core.take_fire_record(rec);
    CHECK_EQ(had, before == ST_FIRING || before == ST_RELEASED);
    if (before == ST_FIRING) {
      CHECK_EQ(rec.abort_cause, C_ESTOP);
      CHECK(rec.ticks < 300);
      CHECK_EQ(rec.ticks, where == 3 ? 100u : 0u);
    }
    // Nothing can re-energise while the e-stop is held.
    CHECK_EQ(r.core.cmd_arm(), E_ESTOP_ACTIVE);
    CHECK_EQ(r.core.cmd_fire(), E_ESTOP_ACTIVE);
    CHECK_EQ(r.core.cmd_disarm(), E_ESTOP_ACTIVE);
    r.in.button = true;
    r.tick(5000);
    CHECK(!r.hal.hold && !r.hal.couple);
    CHECK_EQ(r.core.state(), ST_ESTOP);
  }
}

/** Turn the key OFF and ON again (each debounced). */
static void key_cycle(Rig& r) {
  r.in.key_on = false;
  r.tick(r.cfg.debounce_ms + 1);
  r.in.key_on = true;
  r.tick(r.cfg.debounce_ms + 1);
}

TEST(estop_latches_until_released_and_key_cycled) {
  Rig r;
  arm_settled(r);
  r.in.estop = true;
  r.tick(50);
  r.in.estop = false;
  r.tick(r.cfg.estop_clear_ms - 1);
  CHECK_EQ(r.core.cmd_arm(), E_ESTOP_ACTIVE);
  r.tick(1000);
  CHECK_EQ(r.core.state(), ST_ESTOP);  // latched, even with the input released
  CHECK_EQ(r.core.cmd_disarm(), E_ESTOP_ACTIVE);  // DISARM (the client sends one on exit) does not leave it
  CHECK_EQ(r.core.state(), ST_ESTOP);
  key_cycle(r);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(!r.hal.couple);
  CHECK_EQ(r.core.cmd_arm(), OK);
}

TEST(estop_key_cycle_needs_estop_released_long_enough) {
  Rig r;
  arm_settled(r);
  r.in.estop = true;
  r.tick(10);
  r.in.key_on = false;
  r.tick(r.cfg.debounce_ms + 1);
  r.in.estop = false;  // released while the key is off, key back on at once
  r.in.key_on = true;
  r.tick(r.cfg.debounce_ms + 1);
  CHECK(r.cfg.debounce_ms + 1 < r.cfg.estop_clear_ms);
  CHECK_EQ(r.core.state(), ST_ESTOP);  // e-stop not clear long enough at the key-on edge
  r.tick(500);
  CHECK_EQ(r.core.state(), ST_ESTOP);  // no key edge: stays latched
  key_cycle(r);
  CHECK_EQ(r.core.state(), ST_SAFE);
}

TEST(estop_glitch_of_one_tick_still_stops) {
  Rig r;
  reach(r, 3);
  r.in.estop = true;
  r.tick();
  r.in.estop = false;
  r.tick(10);
  CHECK_EQ(r.core.state(), ST_ESTOP);
  CHECK(!r.hal.hold && !r.hal.couple);
}

TEST(key_off_disarms_and_aborts) {
  {
    Rig r;
    arm_settled(r);
    r.drain();
    r.in.key_on = false;
    r.tick(r.cfg.debounce_ms);
    CHECK_EQ(r.core.state(), ST_SAFE);
    CHECK(!r.hal.couple);
    StateEvent e;
    CHECK(r.core.take_state_event(e));
    CHECK_EQ(e.cause, C_KEY);
  }
  {
    Rig r;
    reach(r, 3);
    r.in.key_on = false;
    r.tick(r.cfg.debounce_ms);
    CHECK_EQ(r.core.state(), ST_SAFE);
    CHECK(!r.hal.hold && !r.hal.couple);
    FireRecord rec;
    CHECK(r.core.take_fire_record(rec));
    CHECK_EQ(rec.abort_cause, C_KEY);
    CHECK_EQ(rec.ticks, 100u + r.cfg.debounce_ms - 1);
  }
}

TEST(disarm_from_every_state) {
  for (int where = 0; where < 5; ++where) {
    Rig r;
    reach(r, where);
    State before = r.core.state();
    r.drain();
    CHECK_EQ(r.core.cmd_disarm(), OK);
    CHECK_EQ(r.core.state(), ST_SAFE);
    CHECK(!r.hal.hold && !r.hal.couple);
    FireRecord rec;
    bool had = r.core.take_fire_record(rec);
    CHECK_EQ(had, before == ST_FIRING || before == ST_RELEASED);
    if (had && before == ST_FIRING) CHECK_EQ(rec.abort_cause, C_CMD);
    if (had && before == ST_RELEASED) CHECK_EQ(rec.abort_cause, C_NONE);
  }
}

TEST(serial_arm_times_out_sooner) {
  Rig r;
  CHECK(r.cfg.serial_arm_timeout_ms < r.cfg.arm_timeout_ms);
  arm_settled(r);
  r.drain();
  r.tick(r.cfg.serial_arm_timeout_ms - r.cfg.couple_settle_ms - 1);
  CHECK_EQ(r.core.state(), ST_ARMED);
  r.tick(1);
  CHECK_EQ(r.core.state(), ST_SAFE);  // a host that died after ARM leaves COUPLE on 15 s, not 60 s
  CHECK(!r.hal.couple);
  StateEvent e;
  CHECK(r.core.take_state_event(e));
  CHECK_EQ(e.cause, C_TIMEOUT);
}

TEST(button_arm_times_out_after_the_long_timeout) {
  Rig r;
  r.key_on();
  r.in.button = true;
  r.tick(r.cfg.debounce_ms + r.cfg.longpress_arm_ms + 1);
  CHECK_EQ(r.core.state(), ST_ARMED);
  r.in.button = false;
  uint32_t n = r.until_not(ST_ARMED, 100000);
  CHECK_EQ(n, r.cfg.arm_timeout_ms - 1);  // the tick that armed counted as the first
  CHECK_EQ(r.core.state(), ST_SAFE);
}

TEST(guard_hold_max_faults) {
  Config c;
  c.hold_max_ms = 200;  // deliberately shorter than the duration
  Rig r(c);
  arm_settled(r);
  r.core.cmd_set_duration(500);
  r.core.cmd_fire();
  r.tick();
  CHECK(r.hal.hold);
  uint32_t n = r.until_not(ST_FIRING, 2000);
  CHECK_EQ(n, 200u);
  CHECK_EQ(r.core.state(), ST_FAULT);
  CHECK_EQ(r.core.fault(), F_HOLD_MAX);
  CHECK(!r.hal.hold && !r.hal.couple);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.abort_cause, C_GUARD);
  CHECK_EQ(r.core.cmd_arm(), E_WRONG_STATE);
  CHECK_EQ(r.core.cmd_fire(), E_NOT_ARMED);
  r.tick(3000);
  CHECK_EQ(r.core.state(), ST_FAULT);
  CHECK_EQ(r.core.cmd_disarm(), E_WRONG_STATE);  // only the key OFF -> ON leaves FAULT
  CHECK_EQ(r.core.fault(), F_HOLD_MAX);
  key_cycle(r);
  CHECK_EQ(r.core.fault(), F_NONE);
  CHECK_EQ(r.core.state(), ST_SAFE);
}

TEST(guard_couple_max_faults) {
  Config c;
  c.couple_max_ms = 5000;  // shorter than the arm timeout
  Rig r(c);
  r.key_on();
  r.core.cmd_arm();
  uint32_t n = r.until_not(ST_ARMED, 100000);
  CHECK_EQ(n, 5000u);
  CHECK_EQ(r.core.state(), ST_FAULT);
  CHECK_EQ(r.core.fault(), F_COUPLE_MAX);
  CHECK(!r.hal.couple);
}

TEST(button_long_press_arms_then_press_fires) {
  Rig r;
  r.key_on();
  r.in.button = true;
  r.tick(r.cfg.debounce_ms + r.cfg.longpress_arm_ms - 1);
  CHECK_EQ(r.core.state(), ST_SAFE);
  r.tick(2);
  CHECK_EQ(r.core.state(), ST_ARMED);
  r.tick(3000);  // still held: must not fire
  CHECK_EQ(r.core.state(), ST_ARMED);
  r.in.button = false;
  r.tick(100);
  CHECK_EQ(r.core.state(), ST_ARMED);
  r.in.button = true;
  r.tick(r.cfg.debounce_ms);
  CHECK_EQ(r.core.state(), ST_FIRING);
  r.in.button = false;
  r.until_not(ST_FIRING, 3000);
  CHECK_EQ(r.core.state(), ST_RELEASED);
}

TEST(button_short_press_and_glitches_do_nothing) {
  Rig r;
  r.key_on();
  r.in.button = true;
  r.tick(500);
  r.in.button = false;
  r.tick(100);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK_EQ(r.core.cmd_arm(), OK);
  r.tick(200);
  for (int i = 0; i < 50; ++i) {  // bouncing shorter than the debounce
    r.in.button = true;
    r.tick(r.cfg.debounce_ms - 2);
    r.in.button = false;
    r.tick(1);
  }
  CHECK_EQ(r.core.state(), ST_ARMED);
}

TEST(button_held_at_boot_never_arms) {
  Rig r;
  r.in.key_on = true;
  r.in.button = true;  // stuck or held while powering up
  r.tick(10000);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(!r.hal.couple);
  r.in.button = false;
  r.tick(100);
  r.in.button = true;
  r.tick(r.cfg.debounce_ms + r.cfg.longpress_arm_ms + 1);
  CHECK_EQ(r.core.state(), ST_ARMED);
}

TEST(button_without_key_never_arms) {
  Rig r;
  r.in.button = true;
  r.tick(10000);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(!r.hal.couple);
}

TEST(second_fire_counts_seq) {
  Rig r;
  for (int i = 1; i <= 3; ++i) {
    arm_settled(r);
    CHECK_EQ(r.core.cmd_fire(), OK);
    r.until_not(ST_FIRING, 2000);
    r.until_not(ST_RELEASED, 2000);
    FireRecord rec;
    CHECK(r.core.take_fire_record(rec));
    CHECK_EQ(rec.seq, i);
  }
  CHECK_EQ(r.core.fires(), 3);
}

/** Run n ticks feeding an HX711 sample every 12 ticks (~80 Hz) with raw(t), t = ms since release. */
template <class F>
static void run_with_samples(Rig& r, uint32_t n, F raw) {
  for (uint32_t i = 0; i < n; ++i) {
    r.tick();
    if (r.core.uptime_ms() % 12 == 0) r.core.force_sample(raw());
  }
}

TEST(load_cell_profile_statistics) {
  Rig r;
  CHECK_EQ(r.core.cmd_tare(), E_NO_LOAD_CELL);
  r.core.force_sample(5000);  // live now
  CHECK_EQ(r.core.cmd_tare(), OK);
  CHECK(r.core.taring());
  for (int i = 0; i < 8; ++i) r.core.force_sample(5000);
  CHECK(r.core.tared() && !r.core.taring());
  r.core.force_sample(5000);
  CHECK_EQ(r.core.force_cn(), 0);
  CHECK(!r.core.lc_cal_valid());
  CHECK_EQ(r.core.cmd_set_lc_cal(1000), OK);  // 1000 counts per newton
  CHECK(r.core.lc_cal_valid());
  CHECK_EQ(r.core.cmd_set_lc_cal(0), E_OUT_OF_RANGE);
  r.key_on();
  CHECK_EQ(r.core.cmd_arm(), OK);
  uint32_t release = 0;
  bool firing = false;
  // force 98.1 N from 20 ms to 310 ms after release, sampled every 12 ms
  auto raw = [&]() {
    if (!firing) return (int32_t)5000;
    int32_t t = (int32_t)(r.core.uptime_ms() - release);
    return (int32_t)(5000 + ((t >= 20 && t <= 310) ? 98100 : 0));
  };
  run_with_samples(r, r.cfg.couple_settle_ms, raw);
  r.core.cmd_set_duration(300);
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.tick();
  release = r.core.uptime_ms();
  firing = true;
  CHECK(r.hal.hold);
  run_with_samples(r, 300 + r.cfg.released_ms + 10, raw);
  CHECK_EQ(r.core.state(), ST_SAFE);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK(rec.lc && rec.cal && rec.tare && rec.rb);
  CHECK_EQ(rec.peak_cn, 9810);
  CHECK_EQ(rec.mean_cn, 9810);
  // first/last 12 ms sample inside [20, 310] ms after release
  int32_t first = -1, last = -1;
  for (int32_t t = 0; t < 900; ++t)
    if ((release + (uint32_t)t) % 12 == 0 && t >= 20 && t <= 310) { if (first < 0) first = t; last = t; }
  CHECK_EQ(rec.onset_ms, first);
  CHECK_EQ(rec.end_ms, last);
  // 98.1 N over the samples above threshold, each weighted by its 12 ms interval
  int32_t above = (last - first) / 12 + 1;
  CHECK_EQ(rec.impulse_mns, above * 9810 * 12 / 100);
  CHECK(rec.samples >= 800 / 12 - 1);
  CHECK(!r.core.tared());  // the next fire needs its own TARE
}

TEST(load_cell_dropout_is_not_live) {
  Rig r;
  r.core.cmd_set_lc_cal(1000);
  r.key_on();
  CHECK_EQ(r.core.cmd_arm(), OK);
  bool dead = false;
  auto raw = [&]() { return (int32_t)5000; };
  run_with_samples(r, r.cfg.couple_settle_ms, raw);
  CHECK(r.core.lc_live());
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.tick();
  run_with_samples(r, 100, raw);
  dead = true;  // the HX711 stops answering mid-pull (DOUT stays high)
  r.tick(200 + r.cfg.released_ms + 10);
  (void)dead;
  CHECK(!r.core.lc_live());
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.abort_cause, C_NONE);
  CHECK(!rec.lc);
  CHECK_EQ(rec.peak_cn, -1);
  CHECK_EQ(rec.samples, 0);
  CHECK_EQ(r.core.cmd_tare(), E_NO_LOAD_CELL);
}

TEST(load_cell_scaling_has_no_overflow) {
  Rig r;
  CHECK_EQ(r.core.cmd_set_lc_cal(1), OK);
  r.core.force_sample(8388607);  // HX711 full scale with 1 count per newton
  CHECK_EQ(r.core.force_cn(), IA_LC_MAX_CN);
  r.core.force_sample(-8388608);
  CHECK_EQ(r.core.force_cn(), -IA_LC_MAX_CN);
  CHECK_EQ(r.core.cmd_set_lc_cal(-3), OK);
  r.core.force_sample(300);
  CHECK_EQ(r.core.force_cn(), -10000);
  // a whole 1000 ms fire at full scale with 1 count/N: the integrals stay defined (UBSan build)
  CHECK_EQ(r.core.cmd_set_lc_cal(1), OK);
  r.key_on();
  CHECK_EQ(r.core.cmd_arm(), OK);
  auto full = []() { return (int32_t)8388607; };
  run_with_samples(r, r.cfg.couple_settle_ms, full);
  r.core.cmd_set_duration(1000);
  CHECK_EQ(r.core.cmd_fire(), OK);
  run_with_samples(r, 1000 + r.cfg.released_ms + 10, full);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.peak_cn, IA_LC_MAX_CN);
  CHECK_EQ(rec.mean_cn, IA_LC_MAX_CN);
  CHECK(rec.impulse_mns > 0);
}

TEST(indicators_follow_state) {
  Rig r;
  int led_on = 0, buzz = 0;
  for (int i = 0; i < 1000; ++i) { r.tick(); led_on += r.core.led(); buzz += r.core.buzzer(); }
  CHECK_EQ(led_on, 50);
  CHECK_EQ(buzz, 0);
  arm_settled(r);
  led_on = buzz = 0;
  for (int i = 0; i < 1000; ++i) { r.tick(); led_on += r.core.led(); buzz += r.core.buzzer(); }
  CHECK_EQ(led_on, 500);
  CHECK_EQ(buzz, 30);
  r.core.cmd_fire();
  r.tick();
  CHECK(r.core.led() && r.core.buzzer());
}

TEST(event_ring_drops_oldest) {
  Rig r;
  r.key_on();
  for (int i = 0; i < 10; ++i) { r.core.cmd_arm(); r.core.cmd_disarm(); }
  int n = 0;
  StateEvent e, last = {ST_FAULT, C_NONE};
  while (r.core.take_state_event(e)) { ++n; last = e; }
  CHECK_EQ(n, 8);
  CHECK_EQ(last.state, ST_SAFE);
}

/** Random inputs and commands; the safety invariants must hold on every tick. */
TEST(random_walk_keeps_invariants) {
  uint32_t seed = 12345;
  auto rnd = [&seed](uint32_t n) { seed = seed * 1103515245u + 12345u; return (seed >> 16) % n; };
  int taken = 0, fires = 0;
  for (int run = 0; run < 40; ++run) {
    Config c;
    c.arm_timeout_ms = 3000;
    Rig r(c);
    bool armed_ok_since_safe = false;
    uint16_t last_seq = 0;
    for (int t = 0; t < 20000; ++t) {
      uint32_t k = rnd(1000);
      if (k < 3) r.in.estop = !r.in.estop;
      else if (k < 8) r.in.key_on = !r.in.key_on;
      else if (k < 20) r.in.button = !r.in.button;
      else if (k < 24) { if (r.core.cmd_arm() == OK) armed_ok_since_safe = true; }
      else if (k < 30) r.core.cmd_fire();
      else if (k < 32) r.core.cmd_disarm();
      else if (k < 35) r.core.cmd_set_duration(rnd(1200));
      State before = r.core.state();
      r.tick();
      State s = r.core.state();
      if (s == ST_ARMED && before != ST_ARMED) armed_ok_since_safe = true;  // button arming
      if (r.hal.hold) {
        CHECK(s == ST_FIRING);
        CHECK(armed_ok_since_safe);
      }
      if (r.hal.couple) CHECK(s == ST_ARMED || s == ST_FIRING);
      if (r.in.estop) {
        CHECK(!r.hal.hold && !r.hal.couple);
        CHECK_EQ(s, ST_ESTOP);
      }
      if (s == ST_SAFE || s == ST_ESTOP || s == ST_FAULT) armed_ok_since_safe = false;
      CHECK(r.hal.hold == r.core.hold() && r.hal.couple == r.core.couple());
      // Reported only now and then (a busy serial line): pending records must
      // neither be lost nor overwritten by the next fire.
      FireRecord rec;
      if (rnd(500) == 0 && r.core.take_fire_record(rec)) {
        CHECK(rec.ticks <= r.cfg.max_duration_ms);
        if (rec.abort_cause == C_NONE) CHECK_EQ(rec.ticks, rec.requested_ms);
        if (rec.abort_cause == C_NONE) CHECK(rec.rb);
        CHECK(rec.seq > last_seq);
        last_seq = rec.seq;
        ++taken;
      }
      if (g_failures) return;
    }
    fires += r.core.fires();
    FireRecord rec;
    if (r.core.take_fire_record(rec)) { CHECK(rec.seq > last_seq); ++taken; }
  }
  CHECK(fires > 40);
  CHECK(taken > 0);
}

TEST(edge_interval_uses_the_timer_reads_at_the_edges) {
  // ISR entry latency differs per edge: 2 us at release, 23 us at decouple.
  Rig r;
  r.hal.latency_us = {2, 23};
  arm_settled(r);
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.until_not(ST_FIRING, 2000);
  r.until_not(ST_RELEASED, 2000);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.ticks, 300u);
  CHECK_EQ(rec.applied_us, 300u * 1000u + 21u);
}

TEST(readback_refuses_arm_without_coil_supply) {
  Rig r;
  r.key_on();
  r.supply = false;
  r.tick(2);
  CHECK_EQ(r.core.cmd_arm(), E_READBACK);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(!r.hal.couple);
  r.supply = true;
  r.tick(2);
  CHECK_EQ(r.core.cmd_arm(), OK);
}

TEST(readback_faults_when_couple_does_not_switch) {
  Rig r;
  r.key_on();
  r.couple_mosfet_ok = false;  // open MOSFET: the drain stays HIGH although driven
  CHECK_EQ(r.core.cmd_arm(), OK);
  uint32_t n = r.until_not(ST_ARMED, 1000);
  CHECK_EQ(n, r.cfg.readback_ms);
  CHECK_EQ(r.core.state(), ST_FAULT);
  CHECK_EQ(r.core.fault(), F_READBACK);
  CHECK(!r.hal.couple && !r.hal.hold);
}

TEST(readback_aborts_a_fire_whose_hold_does_not_switch) {
  Rig r;
  arm_settled(r);
  r.hold_mosfet_ok = false;
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.until_not(ST_FIRING, 2000);
  CHECK_EQ(r.core.state(), ST_FAULT);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.abort_cause, C_READBACK);
  CHECK(!rec.rb);
  CHECK(rec.ticks <= r.cfg.readback_ms + 1u);
}

TEST(readback_flags_a_pull_whose_coil_supply_was_cut) {
  // The e-stop's hardware channel (or a blown fuse) cuts the coil supply mid-pull:
  // invisible while the MOSFETs conduct, seen when the drains stay LOW after decouple.
  Rig r;
  arm_settled(r);
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.tick(100);
  r.supply = false;
  r.until_not(ST_FIRING, 2000);
  r.until_not(ST_RELEASED, 2000);
  CHECK_EQ(r.core.state(), ST_FAULT);
  CHECK_EQ(r.core.fault(), F_READBACK);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.abort_cause, C_NONE);  // the MCU did time the pull ...
  CHECK_EQ(rec.ticks, 300u);
  CHECK(!rec.rb);                     // ... but it is not a pull that reached the robot
}

TEST(brownout_fuse_below_4v3_refuses_arm) {
  Rig r;
  r.core.set_bod_mv(2700);  // the Arduino default, too low for 16 MHz
  r.key_on();
  CHECK_EQ(r.core.cmd_arm(), E_BOD_FUSE);
  r.in.button = true;
  r.tick(r.cfg.debounce_ms + r.cfg.longpress_arm_ms + 10);
  CHECK_EQ(r.core.state(), ST_SAFE);
  r.core.set_bod_mv(0);  // disabled
  CHECK_EQ(r.core.cmd_arm(), E_BOD_FUSE);
  r.core.set_bod_mv(4300);
  CHECK_EQ(r.core.cmd_arm(), OK);
}

TEST(long_press_counts_from_key_on) {
  Rig r;
  r.in.button = true;  // button held first, key turned on later
  r.tick(100);
  r.in.button = false;
  r.tick(100);
  r.in.button = true;
  r.tick(5000);
  CHECK_EQ(r.core.state(), ST_SAFE);
  r.in.key_on = true;
  r.tick(r.cfg.debounce_ms + r.cfg.longpress_arm_ms - 5);
  CHECK_EQ(r.core.state(), ST_SAFE);  // the 2 s start when the key is ON
  r.tick(10);
  CHECK_EQ(r.core.state(), ST_ARMED);
}

TEST(pending_record_is_never_overwritten) {
  Rig r;
  arm_settled(r);
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.tick(150);
  // DISARM, ARM, FIRE before the aborted record of fire 1 was reported
  CHECK_EQ(r.core.cmd_disarm(), OK);
  CHECK_EQ(r.core.cmd_arm(), OK);
  r.tick(r.cfg.couple_settle_ms);
  CHECK_EQ(r.core.cmd_fire(), E_BUSY);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.seq, 1);
  CHECK_EQ(rec.abort_cause, C_CMD);
  CHECK_EQ(rec.ticks, 149u);
  CHECK(!r.core.take_fire_record(rec));
  CHECK_EQ(r.core.cmd_fire(), OK);
  r.until_not(ST_FIRING, 2000);
  r.until_not(ST_RELEASED, 2000);
  CHECK(r.core.take_fire_record(rec));
  CHECK_EQ(rec.seq, 2);
  CHECK_EQ(rec.ticks, 300u);
}

TEST(guard_catches_an_output_on_in_the_wrong_state) {
  struct Case { int where; bool hold, couple; Fault want; };
  // SAFE with COUPLE on, SAFE with HOLD on, ARMED with HOLD on, RELEASED with COUPLE on
  const Case cases[] = {{0, false, true, F_COUPLE_MAX}, {0, true, false, F_HOLD_MAX},
                        {1, true, true, F_HOLD_MAX}, {4, false, true, F_COUPLE_MAX}};
  for (const Case& c : cases) {
    Rig r;
    reach(r, c.where);
    r.core.test_force_outputs(c.hold, c.couple);
    CHECK(r.hal.hold == c.hold && r.hal.couple == c.couple);
    r.tick();
    CHECK_EQ(r.core.state(), ST_FAULT);
    CHECK_EQ(r.core.fault(), c.want);
    CHECK(!r.hal.hold && !r.hal.couple);
  }
}
