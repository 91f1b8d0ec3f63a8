/**
 * @file test_latch.cpp
 * Host tests of the latch across resets: every latched state, every kind of reset,
 * with a board model that does what the pin layer does (RAM copy every tick, EEPROM
 * record from the main loop, plan_boot() at start-up).
 */
#include <memory>
#include "ia_latch.h"
#include "test_util.h"

using namespace ia;

namespace {

enum ResetKind { R_WATCHDOG, R_DTR, R_EXTERNAL, R_BROWNOUT, R_POWER };
const ResetKind kResets[] = {R_WATCHDOG, R_DTR, R_EXTERNAL, R_BROWNOUT, R_POWER};
const char* reset_name(ResetKind k) {
  switch (k) {
    case R_WATCHDOG: return "watchdog";
    case R_DTR: return "DTR (stock bootloader: no cause)";
    case R_EXTERNAL: return "external";
    case R_BROWNOUT: return "brown-out";
    case R_POWER: return "power-up";
  }
  return "?";
}

/** A board: the core and what outlives it (EEPROM, the .noinit RAM unless power is lost). */
struct Board {
  FakeHal hal;
  FakePlatform eeprom;       // its EEPROM survives every reset
  RamLatch ram = {0x5A, 0xA5, 0x77, 0x00, 0x1234};  // .noinit: garbage at first power-up
  bool ram_valid = false;
  Config cfg;
  std::unique_ptr<Core> core;
  LatchKeeper keeper;
  Inputs in;
  bool supply = true, hold_mosfet_ok = true, couple_mosfet_ok = true;
  Board() {
    in.estop = false;
    in.key_on = false;
    in.button = false;
    in.hold_fb = in.couple_fb = true;
    boot(B_POWER);
    tick(cfg.debounce_ms + 1);  // powered up with the key OFF
  }
  /** What setup() does after a reset with ``cause`` (RAM as it is now). */
  void boot(Boot cause) {
    BootPlan plan = plan_boot(cause, ram_valid, ram, eeprom);
    keeper = LatchKeeper();
    keeper.begin(plan.saved, plan.saved_fault);
    ram_latch_set(ram, plan.latched, plan.fault, plan.interlock);
    ram_valid = true;  // setup() writes the warm signature
    hal.hold = hal.couple = false;
    core.reset(new Core(hal, cfg));
    core->begin(plan.cause, 0x4242, plan.interlock, plan.latched, plan.fault);
    core->set_bod_mv(4300);
    last_plan = plan;
  }
  BootPlan last_plan;
  /** One tick of the timer interrupt, then (if ``loop``) one pass of the main loop. */
  void tick(uint32_t n = 1, bool loop = true) {
    for (uint32_t i = 0; i < n; ++i) {
      hal.us += 1000;
      in.hold_fb = supply && !(hal.hold && hold_mosfet_ok);
      in.couple_fb = supply && !(hal.couple && couple_mosfet_ok);
      core->tick(in);
      ram_latch_set(ram, core->latch(), core->fault(), core->interlock());
      if (loop) keeper.poll(*core, eeprom);
    }
  }
  void reset(ResetKind k) {
    switch (k) {
      case R_WATCHDOG: boot(B_WATCHDOG); break;
      case R_DTR: boot(B_UNKNOWN); break;       // Optiboot 4.4 clears MCUSR and passes nothing
      case R_EXTERNAL: boot(B_EXTERNAL); break;
      case R_BROWNOUT: boot(B_BROWNOUT); break;  // RAM kept, BORF set
      case R_POWER:
        ram.state = 0x37; ram.fault = 0x11; ram.check = 0xBEEF;  // RAM lost: random
        ram_valid = false;
        boot(B_UNKNOWN);
        break;
    }
  }
  void key(bool on) { in.key_on = on; tick(cfg.debounce_ms + 1); }
  void key_cycle() { key(false); key(true); }
  /** ARM is refused, the button cannot arm, nothing is energised, for ``ms``. */
  void check_refuses_arm(uint16_t want_code, uint32_t ms) {
    CHECK_EQ(core->cmd_arm(), want_code);
    CHECK_EQ(core->cmd_fire(), core->state() == ST_ESTOP ? E_ESTOP_ACTIVE : E_NOT_ARMED);
    in.button = true;
    for (uint32_t t = 0; t < ms; ++t) {
      tick();
      if (hal.hold || hal.couple || core->state() == ST_ARMED) { CHECK(!"energised while latched"); break; }
    }
    in.button = false;
    tick(cfg.debounce_ms + 1);
    CHECK_EQ(core->cmd_arm(), want_code);
  }
};

/** The latched situations a board can be in when it resets. */
enum Latched { L_ESTOP_HELD, L_ESTOP_RELEASED, L_FAULT_HOLD_MAX, L_FAULT_COUPLE_MAX, L_FAULT_READBACK };
const Latched kLatched[] = {L_ESTOP_HELD, L_ESTOP_RELEASED, L_FAULT_HOLD_MAX, L_FAULT_COUPLE_MAX, L_FAULT_READBACK};

void make_latch(Board& b, Latched what) {
  b.key(true);
  switch (what) {
    case L_ESTOP_HELD:
    case L_ESTOP_RELEASED:
      CHECK_EQ(b.core->cmd_arm(), OK);
      b.tick(150);
      b.in.estop = true;
      b.tick(5);
      if (what == L_ESTOP_RELEASED) {
        b.in.estop = false;
        b.tick(b.cfg.estop_clear_ms + 50);
      }
      CHECK_EQ(b.core->state(), ST_ESTOP);
      break;
    case L_FAULT_HOLD_MAX:
      b.cfg.hold_max_ms = 200;  // the guard trips during a 500 ms pull
      b.core.reset(nullptr);
      b.reset(R_WATCHDOG);
      b.key(false);
      b.key(true);
      CHECK_EQ(b.core->cmd_arm(), OK);
      b.tick(150);
      CHECK_EQ(b.core->cmd_set_duration(500), OK);
      CHECK_EQ(b.core->cmd_fire(), OK);
      b.tick(400);
      CHECK_EQ(b.core->fault(), F_HOLD_MAX);
      b.cfg = Config();
      break;
    case L_FAULT_COUPLE_MAX:
      b.core->test_force_outputs(false, true);  // COUPLE on in SAFE: the guard's fault
      b.tick();
      CHECK_EQ(b.core->fault(), F_COUPLE_MAX);
      break;
    case L_FAULT_READBACK:
      b.couple_mosfet_ok = false;  // COUPLE does not switch on
      CHECK_EQ(b.core->cmd_arm(), OK);
      b.tick(20);
      CHECK_EQ(b.core->fault(), F_READBACK);
      b.couple_mosfet_ok = true;
      break;
  }
  CHECK(b.core->state() == ST_ESTOP || b.core->state() == ST_FAULT);
  CHECK(!b.hal.hold && !b.hal.couple);
}

}  // namespace

TEST(every_latch_survives_every_reset_until_a_key_cycle) {
  for (Latched what : kLatched) {
    for (ResetKind kind : kResets) {
      for (int loops_before_reset : {0, 1000}) {  // 0: reset in the very tick that latched
        Board b;
        make_latch(b, what);
        if (loops_before_reset == 0 && kind == R_POWER) continue;  // see power_cut_before_the_eeprom_write
        State latched = b.core->state();
        Fault fault = b.core->fault();
        b.tick(loops_before_reset);
        b.reset(kind);
        // the key is still ON through the reset; the e-stop as it was
        b.tick(b.cfg.debounce_ms + 5);
        if (b.core->state() != latched) std::printf("  latch %d lost by a %s reset\n", (int)what, reset_name(kind));
        CHECK_EQ(b.core->state(), latched);
        CHECK_EQ(b.core->fault(), fault);
        StateEvent e;
        CHECK(b.core->take_state_event(e));
        CHECK_EQ(e.state, latched);
        CHECK_EQ(e.cause, C_RESET);
        b.check_refuses_arm(latched == ST_ESTOP ? E_ESTOP_ACTIVE : E_WRONG_STATE, 3000);
        CHECK_EQ(b.core->cmd_disarm(), latched == ST_ESTOP ? E_ESTOP_ACTIVE : E_WRONG_STATE);
        // a second reset of another kind, still latched
        b.reset(kind == R_POWER ? R_DTR : R_POWER);
        b.tick(100);
        CHECK_EQ(b.core->state(), latched);
        CHECK_EQ(b.core->cmd_arm(), latched == ST_ESTOP ? E_ESTOP_ACTIVE : E_WRONG_STATE);
        // release the e-stop, turn the key OFF and ON: SAFE, and ARM works again
        b.in.estop = false;
        b.tick(b.cfg.estop_clear_ms + 10);
        b.key_cycle();
        CHECK_EQ(b.core->state(), ST_SAFE);
        CHECK_EQ(b.core->fault(), F_NONE);
        b.tick(10);
        CHECK_EQ(b.core->cmd_arm(), OK);
        // cleared for good: the record in EEPROM says so, a reset keeps it cleared
        b.core->cmd_disarm();
        b.tick(10);
        b.reset(R_POWER);
        b.tick(50);
        CHECK_EQ(b.core->state(), ST_SAFE);
      }
    }
  }
}

TEST(a_key_cycle_through_a_reset_still_counts) {
  // e-stop released, key turned OFF, board reset (e.g. USB replugged), key turned ON: that is
  // the OFF -> ON cycle the latch asks for.
  for (ResetKind kind : kResets) {
    Board b;
    make_latch(b, L_ESTOP_RELEASED);
    b.key(false);
    b.reset(kind);
    b.tick(b.cfg.debounce_ms + 5);
    CHECK_EQ(b.core->state(), ST_ESTOP);
    b.tick(b.cfg.estop_clear_ms);
    b.key(true);
    CHECK_EQ(b.core->state(), ST_SAFE);
    b.tick(5);
    CHECK_EQ(b.core->cmd_arm(), OK);
  }
}

TEST(the_key_on_at_a_reset_is_not_a_key_cycle) {
  // key ON and stable through the reset: its first reading after boot is no ON edge
  for (ResetKind kind : kResets) {
    Board b;
    make_latch(b, L_ESTOP_RELEASED);
    b.reset(kind);
    b.tick(10000);
    CHECK_EQ(b.core->state(), ST_ESTOP);
    CHECK(b.core->key_on());
  }
}

TEST(power_up_with_the_key_on_refuses_arm_until_a_key_cycle) {
  for (ResetKind kind : {R_POWER, R_BROWNOUT}) {
    Board b;
    b.key(true);
    CHECK_EQ(b.core->cmd_arm(), OK);  // armed before the power went
    b.tick(200);
    b.reset(kind);
    b.tick(b.cfg.debounce_ms + 5);
    CHECK(b.last_plan.cold);
    CHECK_EQ(b.core->state(), ST_SAFE);
    CHECK(b.core->interlock());
    b.check_refuses_arm(E_KEY_CYCLE, 3000);
    b.key_cycle();
    CHECK(!b.core->interlock());
    b.tick(5);
    CHECK_EQ(b.core->cmd_arm(), OK);
  }
}

TEST(the_interlock_survives_warm_resets_until_a_key_cycle) {
  // powered up with the key ON; then every port open (DTR), the watchdog, the reset pin
  Board b;
  b.key(true);
  b.reset(R_POWER);
  b.tick(b.cfg.debounce_ms + 5);
  CHECK(b.core->interlock());
  for (ResetKind kind : {R_DTR, R_WATCHDOG, R_EXTERNAL, R_DTR}) {
    b.reset(kind);
    b.tick(b.cfg.debounce_ms + 5);
    CHECK(b.core->interlock());
    CHECK_EQ(b.core->cmd_arm(), E_KEY_CYCLE);
  }
  b.key_cycle();
  CHECK_EQ(b.core->cmd_arm(), OK);
  b.core->cmd_disarm();
  b.reset(R_DTR);  // cleared: a warm reset does not bring it back
  b.tick(b.cfg.debounce_ms + 5);
  CHECK(!b.core->interlock());
  CHECK_EQ(b.core->cmd_arm(), OK);
}

TEST(power_up_with_the_key_off_arms_once_it_is_turned_on) {
  Board b;
  b.tick(b.cfg.debounce_ms + 5);
  CHECK_EQ(b.core->cmd_arm(), E_KEY_OFF);
  b.key(true);
  CHECK_EQ(b.core->cmd_arm(), OK);
}

TEST(warm_reset_without_a_latch_needs_no_key_cycle) {
  // DTR (every port open on an Uno) and watchdog resets with the key ON and nothing latched
  for (ResetKind kind : {R_WATCHDOG, R_DTR, R_EXTERNAL}) {
    Board b;
    b.key(true);
    b.reset(kind);
    CHECK(!b.last_plan.cold);
    CHECK_EQ(b.core->cmd_arm(), E_KEY_OFF);  // not debounced yet
    b.tick(b.cfg.debounce_ms + 1);
    CHECK_EQ(b.core->cmd_arm(), OK);
  }
}

TEST(power_cut_before_the_eeprom_write_leaves_the_restart_interlock) {
  // The latch reaches EEPROM from the main loop a few ms after it was set; a power cut
  // inside that window loses it, but the cold boot still refuses ARM until a key cycle.
  Board b;
  b.key(true);
  CHECK_EQ(b.core->cmd_arm(), OK);
  b.tick(100);
  b.in.estop = true;
  b.tick(1, false);  // latched in this tick, no main-loop pass yet
  b.in.estop = false;
  b.reset(R_POWER);
  b.tick(b.cfg.debounce_ms + 5);
  CHECK_EQ(b.core->state(), ST_SAFE);
  b.check_refuses_arm(E_KEY_CYCLE, 500);
}

TEST(latch_record_in_eeprom) {
  FakePlatform p;
  State s;
  Fault f;
  CHECK_EQ(load_latch(p, s, f), LATCH_NONE);  // erased
  save_latch(p, ST_FAULT, F_READBACK);
  CHECK_EQ(load_latch(p, s, f), LATCH_OK);
  CHECK_EQ(s, ST_FAULT);
  CHECK_EQ(f, F_READBACK);
  CHECK_EQ(p.eeprom[kLatchAddr], 'L');
  CHECK_EQ(p.eeprom[kLatchAddr + 3], ST_FAULT);
  CHECK_EQ(p.eeprom[kLatchAddr + 5] | (p.eeprom[kLatchAddr + 6] << 8), crc16((const char*)p.eeprom + kLatchAddr, 5));
  int32_t cal = 0;
  CHECK(!load_calibration(p, cal));  // the latch does not overlap the calibration
  p.eeprom[kLatchAddr + 3] = ST_SAFE;  // a torn write
  CHECK_EQ(load_latch(p, s, f), LATCH_CORRUPT);
}

TEST(a_damaged_latch_record_boots_in_fault) {
  Board b;
  save_latch(b.eeprom, ST_SAFE, F_NONE);
  b.eeprom.eeprom[kLatchAddr + 1] ^= 0x40;
  b.reset(R_POWER);
  CHECK_EQ(b.core->state(), ST_FAULT);
  CHECK_EQ(b.core->fault(), F_LATCH_RECORD);
  b.tick(10);
  b.key(true);
  b.tick(b.cfg.estop_clear_ms);
  CHECK_EQ(b.core->state(), ST_FAULT);  // a key seen first as ON is no cycle
  b.key_cycle();
  CHECK_EQ(b.core->state(), ST_SAFE);
  State s;
  Fault f;
  CHECK_EQ(load_latch(b.eeprom, s, f), LATCH_OK);  // rewritten
  CHECK_EQ(s, ST_SAFE);
}

TEST(the_eeprom_is_written_only_when_the_latch_changes) {
  Board b;
  make_latch(b, L_ESTOP_RELEASED);
  b.tick(5000);
  CHECK_EQ(b.keeper.writes(), 1);
  b.key_cycle();
  b.tick(5000);
  CHECK_EQ(b.keeper.writes(), 2);
}

TEST(ram_copy_check_word) {
  RamLatch r = {0, 0, 0, 0, 0};
  State s;
  Fault f;
  bool i;
  CHECK(!ram_latch_get(r, s, f, i));
  ram_latch_set(r, ST_ESTOP, F_NONE, true);
  CHECK(ram_latch_get(r, s, f, i) && s == ST_ESTOP && i);
  r.state = ST_SAFE;  // one byte changed: the check no longer matches
  CHECK(!ram_latch_get(r, s, f, i));
  ram_latch_set(r, ST_SAFE, F_NONE, true);
  r.interlock = 0;
  CHECK(!ram_latch_get(r, s, f, i));
}
