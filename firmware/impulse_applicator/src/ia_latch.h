/**
 * @file ia_latch.h
 * The ESTOP / FAULT latch kept across resets.
 *
 * A latch must survive every kind of reset (watchdog, DTR auto-reset, brown-out,
 * power-up) until the key is turned OFF and ON. Two copies are kept:
 *  - in RAM (.noinit, written by the pin layer every tick): survives a watchdog,
 *    external or DTR reset at once, even 1 ms after the latch;
 *  - in EEPROM (written from the main loop when the latch changes): survives power
 *    loss. Record at kLatchAddr: "LK", version 1, state, fault, CRC-16 LE of the
 *    first 5 bytes. Erased (all 0xFF) = no latch; anything else unreadable is
 *    treated as a latched FAULT (LATCH_RECORD), so a torn write fails safe.
 * At boot the more severe of the two wins (ESTOP over FAULT over SAFE): clearing
 * a latch and resetting before the EEPROM is updated latches again, never the
 * other way round.
 */
#ifndef IA_LATCH_H
#define IA_LATCH_H

#include <stdint.h>
#include "ia_core.h"
#include "ia_protocol.h"

namespace ia {

static const uint16_t kLatchAddr = 16;
static const uint8_t kLatchSize = 7;

enum LatchLoad : uint8_t { LATCH_NONE, LATCH_OK, LATCH_CORRUPT };

/** Read the EEPROM record (state SAFE and fault NONE unless LATCH_OK says otherwise). */
LatchLoad load_latch(Platform& p, State& state, Fault& fault);
void save_latch(Platform& p, State state, Fault fault);

/** The RAM copy (the pin layer places one in .noinit): the latch, and the restart interlock,
 *  which a warm reset (every port open on an Uno) must not clear either. */
struct RamLatch {
  uint8_t state;
  uint8_t fault;
  uint8_t interlock;
  uint8_t spare;
  uint16_t check;
};
/** Update the RAM copy (cheap: writes only on a change; tick interrupt). */
void ram_latch_set(volatile RamLatch& ram, State state, Fault fault, bool interlock);
/** The RAM copy's state, fault and interlock; false if its check word does not match. */
bool ram_latch_get(const volatile RamLatch& ram, State& state, Fault& fault, bool& interlock);

/** What begin() restores: the more severe of the RAM copy (only when ``ram_valid``, i.e.
 *  RAM survived the reset) and the EEPROM record, and whether the RAM copy held the
 *  interlock. ``eeprom_state``/``eeprom_fault``: what the EEPROM holds now (for
 *  LatchKeeper::begin). */
void boot_latch(Platform& p, bool ram_valid, const volatile RamLatch& ram, State& state, Fault& fault,
                bool& interlock, State& eeprom_state, Fault& eeprom_fault);

/** How to start after a reset (what setup() hands to Core::begin and LatchKeeper::begin). */
struct BootPlan {
  Boot cause;         ///< the reset cause, POWER when RAM was lost and the bootloader said nothing
  bool cold;          ///< power-up or brown-out
  bool interlock;     ///< ARM waits for a key OFF -> ON: a cold boot, or one that was pending before the reset
  State latched;      ///< ST_ESTOP, ST_FAULT or ST_SAFE
  Fault fault;
  State saved;        ///< what the EEPROM record holds now
  Fault saved_fault;
};
/** ``cause``: as the reset flags (or bootloader) report it; ``ram_valid``: RAM survived the reset. */
BootPlan plan_boot(Boot cause, bool ram_valid, const volatile RamLatch& ram, Platform& p);

/** Keeps the EEPROM record equal to the core's latch; poll() from the main loop. */
class LatchKeeper {
 public:
  void begin(State saved, Fault saved_fault) { saved_ = saved; saved_fault_ = saved_fault; }
  /** Write the record if the latch changed (interrupt masked only to read the core). */
  void poll(Core& core, Platform& p);
  uint16_t writes() const { return writes_; }

 private:
  State saved_ = ST_SAFE;
  Fault saved_fault_ = F_NONE;
  uint16_t writes_ = 0;
};

}  // namespace ia

#endif
