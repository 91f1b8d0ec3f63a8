/**
 * @file ia_latch.cpp
 * The latch kept across resets (see ia_latch.h).
 */
#include "ia_latch.h"

namespace ia {

static bool latched(uint8_t s) { return s == ST_ESTOP || s == ST_FAULT; }

static uint16_t ram_check(uint8_t state, uint8_t fault, uint8_t interlock) {
  return (uint16_t)(0xA5C3u ^ (uint16_t)(state | ((uint16_t)fault << 8)) ^ (uint16_t)(interlock * 0x3C5Au));
}

LatchLoad load_latch(Platform& p, State& state, Fault& fault) {
  uint8_t b[kLatchSize];
  p.eeprom_read(kLatchAddr, b, kLatchSize);
  state = ST_SAFE;
  fault = F_NONE;
  bool erased = true;
  for (uint8_t i = 0; i < kLatchSize; ++i) erased = erased && b[i] == 0xFF;
  if (erased) return LATCH_NONE;
  uint16_t crc = (uint16_t)(b[5] | ((uint16_t)b[6] << 8));
  if (b[0] != 'L' || b[1] != 'K' || b[2] != 1 || crc16((const char*)b, 5) != crc) return LATCH_CORRUPT;
  if (b[3] != ST_SAFE && !latched(b[3])) return LATCH_CORRUPT;
  if (b[4] > F_LATCH_RECORD) return LATCH_CORRUPT;
  state = (State)b[3];
  fault = (Fault)b[4];
  return LATCH_OK;
}

void save_latch(Platform& p, State state, Fault fault) {
  uint8_t b[kLatchSize] = {'L', 'K', 1, (uint8_t)state, (uint8_t)fault, 0, 0};
  uint16_t crc = crc16((const char*)b, 5);
  b[5] = (uint8_t)crc;
  b[6] = (uint8_t)(crc >> 8);
  p.eeprom_write(kLatchAddr, b, kLatchSize);
}

void ram_latch_set(volatile RamLatch& ram, State state, Fault fault, bool interlock) {
  uint8_t f = state == ST_FAULT ? (uint8_t)fault : (uint8_t)F_NONE;
  uint8_t i = interlock ? 1 : 0;
  if (ram.state == state && ram.fault == f && ram.interlock == i && ram.check == ram_check(state, f, i)) return;
  ram.state = (uint8_t)state;
  ram.fault = f;
  ram.interlock = i;
  ram.check = ram_check(state, f, i);
}

bool ram_latch_get(const volatile RamLatch& ram, State& state, Fault& fault, bool& interlock) {
  uint8_t s = ram.state, f = ram.fault, i = ram.interlock;
  if (ram.check != ram_check(s, f, i) || (s != ST_SAFE && !latched(s)) || f > F_LATCH_RECORD || i > 1) return false;
  state = (State)s;
  fault = (Fault)f;
  interlock = i != 0;
  return true;
}

/** ESTOP over FAULT over SAFE. */
static void keep_worse(State& state, Fault& fault, State s, Fault f) {
  if (s == ST_ESTOP && state != ST_ESTOP) { state = ST_ESTOP; fault = F_NONE; }
  else if (s == ST_FAULT && state == ST_SAFE) { state = ST_FAULT; fault = f; }
}

void boot_latch(Platform& p, bool ram_valid, const volatile RamLatch& ram, State& state, Fault& fault,
                bool& interlock, State& eeprom_state, Fault& eeprom_fault) {
  state = ST_SAFE;
  fault = F_NONE;
  interlock = false;
  LatchLoad how = load_latch(p, eeprom_state, eeprom_fault);
  if (how == LATCH_CORRUPT) keep_worse(state, fault, ST_FAULT, F_LATCH_RECORD);
  else keep_worse(state, fault, eeprom_state, eeprom_fault);
  if (how == LATCH_CORRUPT) { eeprom_state = ST_FAULT; eeprom_fault = F_NONE; }  // rewritten by the keeper
  if (ram_valid) {
    State s;
    Fault f;
    bool i;
    if (ram_latch_get(ram, s, f, i)) {
      keep_worse(state, fault, s, f);
      interlock = i;
    } else {
      keep_worse(state, fault, ST_FAULT, F_LATCH_RECORD);  // RAM survived but the copy is damaged
      interlock = true;
    }
  }
}

BootPlan plan_boot(Boot cause, bool ram_valid, const volatile RamLatch& ram, Platform& p) {
  BootPlan plan;
  plan.cause = (!ram_valid && cause == B_UNKNOWN) ? B_POWER : cause;  // RAM lost: the supply went away
  plan.cold = !ram_valid || plan.cause == B_POWER || plan.cause == B_BROWNOUT;
  bool pending = false;
  boot_latch(p, ram_valid, ram, plan.latched, plan.fault, pending, plan.saved, plan.saved_fault);
  plan.interlock = plan.cold || pending;
  return plan;
}

void LatchKeeper::poll(Core& core, Platform& p) {
  p.lock();
  State s = core.latch();
  Fault f = s == ST_FAULT ? core.fault() : F_NONE;
  p.unlock();
  if (s == saved_ && f == saved_fault_) return;
  save_latch(p, s, f);
  saved_ = s;
  saved_fault_ = f;
  ++writes_;
}

}  // namespace ia
