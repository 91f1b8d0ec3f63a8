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

TEST(estop_latches_until_released_and_acknowledged) {
  Rig r;
  arm_settled(r);
  r.in.estop = true;
  r.tick(50);
  r.in.estop = false;
  r.tick(r.cfg.estop_clear_ms - 1);
  CHECK_EQ(r.core.cmd_disarm(), E_ESTOP_ACTIVE);  // not clear long enough
  CHECK_EQ(r.core.cmd_arm(), E_ESTOP_ACTIVE);
  r.tick(1);
  r.tick(1000);
  CHECK_EQ(r.core.state(), ST_ESTOP);  // latched, even with the input released
  CHECK_EQ(r.core.cmd_disarm(), OK);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(!r.hal.couple);
  CHECK_EQ(r.core.cmd_arm(), OK);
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

TEST(arm_times_out) {
  Rig r;
  arm_settled(r);
  r.drain();
  r.tick(r.cfg.arm_timeout_ms - r.cfg.couple_settle_ms - 1);
  CHECK_EQ(r.core.state(), ST_ARMED);
  r.tick(1);
  CHECK_EQ(r.core.state(), ST_SAFE);
  CHECK(!r.hal.couple);
  StateEvent e;
  CHECK(r.core.take_state_event(e));
  CHECK_EQ(e.cause, C_TIMEOUT);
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
  CHECK_EQ(r.core.cmd_disarm(), OK);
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

TEST(load_cell_profile_statistics) {
  Rig r;
  CHECK_EQ(r.core.cmd_tare(), E_NO_LOAD_CELL);
  r.core.force_sample(5000);  // present now
  CHECK_EQ(r.core.cmd_tare(), OK);
  for (int i = 0; i < 8; ++i) r.core.force_sample(5000);
  r.core.force_sample(5000);
  CHECK_EQ(r.core.force_cn(), 0);
  CHECK_EQ(r.core.cmd_set_lc_cal(1000), OK);  // 1000 counts per newton
  CHECK_EQ(r.core.cmd_set_lc_cal(0), E_OUT_OF_RANGE);
  arm_settled(r);
  r.core.cmd_set_duration(300);
  r.core.cmd_fire();
  r.tick();
  // 10 ms sampling: force 98.1 N from 20 ms to 310 ms after release.
  for (int t = 0; t < 800; t += 10) {
    r.tick(10);
    int32_t now = t + 10;
    int32_t f_n100 = (now >= 20 && now <= 310) ? 9810 : 0;
    r.core.force_sample(5000 + f_n100 * 10);  // counts = N*1000
  }
  r.until_not(ST_RELEASED, 2000);
  FireRecord rec;
  CHECK(r.core.take_fire_record(rec));
  CHECK(rec.lc);
  CHECK_EQ(rec.peak_cn, 9810);
  CHECK_EQ(rec.onset_ms, 20);
  CHECK_EQ(rec.end_ms, 310);
  CHECK(rec.samples >= 70);
  // 98.1 N for ~300 ms = ~29.4 N*s = 29430 mN*s
  CHECK(rec.impulse_mns > 28000 && rec.impulse_mns < 31000);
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
  for (int run = 0; run < 40; ++run) {
    Config c;
    c.arm_timeout_ms = 3000;
    Rig r(c);
    bool armed_ok_since_safe = false;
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
      FireRecord rec;
      if (r.core.take_fire_record(rec)) {
        CHECK(rec.ticks <= r.cfg.max_duration_ms);
        if (rec.abort_cause == C_NONE) CHECK_EQ(rec.ticks, rec.requested_ms);
      }
      if (g_failures) return;
    }
  }
}
