/**
 * @file ia_config.h
 * Compile-time constants of the impulse applicator: versions, limits, timings.
 *
 * Every value can be overridden with -D at build time; the runtime Config
 * (ia_core.h) is initialised from these.
 */
#ifndef IA_CONFIG_H
#define IA_CONFIG_H

#define IA_FW_VERSION "3.0.0"

/* Constant strings live in flash on AVR (2 KB RAM); plain pointers elsewhere.
 * Every string handed to LineWriter::str()/kv() must come from IA_PSTR. */
#ifdef __AVR__
#include <avr/pgmspace.h>
#define IA_PSTR(s) PSTR(s)
#define IA_STR_BYTE(p) ((char)pgm_read_byte(p))
#else
#define IA_PSTR(s) (s)
#define IA_STR_BYTE(p) (*(const char*)(p))
#endif
/** Serial protocol version; bumped on any incompatible change (docs/device.md). */
#define IA_PROTO_VERSION 3

#ifndef IA_MIN_DURATION_MS
#define IA_MIN_DURATION_MS 50      /**< shortest pull the device accepts */
#endif
#ifndef IA_MAX_DURATION_MS
#define IA_MAX_DURATION_MS 1000    /**< longest pull the device accepts */
#endif
#ifndef IA_DEFAULT_DURATION_MS
#define IA_DEFAULT_DURATION_MS 300
#endif
#ifndef IA_COUPLE_SETTLE_MS
#define IA_COUPLE_SETTLE_MS 100    /**< COUPLE energised at least this long before release */
#endif
#ifndef IA_ARM_TIMEOUT_MS
#define IA_ARM_TIMEOUT_MS 60000UL  /**< ARMED falls back to SAFE after this */
#endif
#ifndef IA_RELEASED_MS
#define IA_RELEASED_MS 500         /**< dwell in RELEASED (weight settles, load cell tail) */
#endif
#ifndef IA_HOLD_MAX_MS
#define IA_HOLD_MAX_MS (IA_MAX_DURATION_MS + 100)   /**< guard: HOLD never energised longer */
#endif
#ifndef IA_COUPLE_MAX_MS
#define IA_COUPLE_MAX_MS (IA_ARM_TIMEOUT_MS + IA_MAX_DURATION_MS + 2000UL)  /**< guard for COUPLE */
#endif
#ifndef IA_DEBOUNCE_MS
#define IA_DEBOUNCE_MS 20          /**< key switch and fire button debounce */
#endif
#ifndef IA_ESTOP_CLEAR_MS
#define IA_ESTOP_CLEAR_MS 100      /**< e-stop must read released this long before reset */
#endif
#ifndef IA_LONGPRESS_ARM_MS
#define IA_LONGPRESS_ARM_MS 2000   /**< hold the fire button this long (key on) to arm without a PC */
#endif
#ifndef IA_LC_THRESH_CN
#define IA_LC_THRESH_CN 200        /**< load-cell force threshold for onset/end, centinewton */
#endif
#ifndef IA_SERIAL_ARM_TIMEOUT_MS
#define IA_SERIAL_ARM_TIMEOUT_MS 15000UL  /**< ARM over serial falls back to SAFE after this (host may die) */
#endif
#ifndef IA_READBACK_MS
#define IA_READBACK_MS 5           /**< a MOSFET drain must follow its gate within this many ticks */
#endif
#ifndef IA_LC_STALE_MS
#define IA_LC_STALE_MS 50          /**< no HX711 sample for this long: the load cell is not live */
#endif
#ifndef IA_LC_MAX_CN
#define IA_LC_MAX_CN 1000000L      /**< force clamp (10 kN), keeps the integrals in range */
#endif
#ifndef IA_RX_BUDGET
#define IA_RX_BUDGET 16            /**< at most this many received bytes are parsed per loop() */
#endif
#ifndef IA_LC_COUNTS_PER_N
#define IA_LC_COUNTS_PER_N 1000    /**< placeholder scale until calibrated; records say cal=0 meanwhile */
#endif
#ifndef IA_BOD_MIN_MV
#define IA_BOD_MIN_MV 4300         /**< ARM is refused unless the brown-out fuse is set at least this high */
#endif

#endif
