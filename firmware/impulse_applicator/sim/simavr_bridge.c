/*
 * simavr_bridge.c - run the real impulse-applicator ELF under simavr with its
 * UART0 on a pseudo-terminal, so a host program (the Python client) talks to
 * the real firmware as if it were a USB serial port.
 *
 * The pty is created here with openpty() (not simavr's uart_pty part), so no
 * /tmp/simavr-uart0 symlink is made and several bridges can run at once.
 *
 * Usage:  simavr_bridge [--speed F] [--hx711] [--dtr-reset MS] [--bootloader none|stock|r2]
 *                        [--clock-ppm P] firmware.elf
 *   --speed F        run at F times real time (default 1.0; 0 = as fast as possible)
 *   --hx711          emulate an HX711 load-cell amplifier on D5 (DOUT) / D6 (SCK)
 *   --dtr-reset MS   like an Uno's DTR auto-reset: every time a program opens the
 *                    port the MCU is reset and a bootloader ignores all input for
 *                    MS milliseconds before the firmware starts; output while the
 *                    port is closed is lost
 *   --bootloader B   how a bootloader hands over after every reset: "none" (default:
 *                    MCUSR intact), "stock" (Optiboot 4.4 as shipped on the Uno:
 *                    version word 4.4 at the end of flash, MCUSR cleared, r2 garbage),
 *                    "r2" (Optiboot 8: MCUSR cleared and passed in r2)
 *   --clock-ppm P    the resonator runs P ppm fast (negative: slow); the MCU cannot
 *                    tell, true_us in EDGE/TIME lines is the real time
 *   --active-low     the power stage energises a channel when its pin drives LOW (relay
 *                    boards; build the ELF with -DIA_OUTPUT_ACTIVE_LOW=1)
 *   --efuse HEX      extended fuse the firmware reads (default 0xFC, brown-out at 4.3 V as
 *                    the README's "Fuses" asks; an ELF .fuse section overrides the default);
 *                    simavr itself does not implement fuse reads (LPM after BLBSET),
 *                    so the bridge does
 *
 * Power stage model: each MOSFET drain is read back on A0 (HOLD) / A1 (COUPLE):
 * HIGH when the coil supply is on and the MOSFET is not conducting.
 *
 * stdout (one line each):
 *   PTY <path>                        the serial port to open
 *   EDGE <HOLD|COUPLE> <0|1> sim_us=<t> wall_us=<t> true_us=<t>   channel energised (1) or not:
 *                                     the pin drives (DDR set) its active level
 *   ACK <command> sim_us=<t> wall_us=<t>             control command applied
 *   RESET DTR sim_us=<t> wall_us=<t>                 the port was opened: MCU reset
 *   RESET <cause> sim_us=<t> wall_us=<t>             a RESET control command was applied
 *   TIME sim_us=<t> wall_us=<t> true_us=<t>
 * stdin (control commands, one per line):
 *   SET ESTOP|KEY|FIRE 0|1   logical inputs (ESTOP 1 = stop pressed, KEY 1 = on)
 *   SET SUPPLY 0|1           coil supply (0 = cut, e.g. by the e-stop's hardware channel)
 *   SET HOLD_MOSFET|COUPLE_MOSFET 0|1   0 = the MOSFET stays open when driven
 *   HX DROP 0|1              1 = the HX711 stops converting (DOUT stays high)
 *   HX RESET AT <n>          reset the MCU (its reset pin, as a DTR edge does) at the n-th
 *                            clock pulse of the next HX711 read: the read is abandoned midway
 *   LOAD <newtons>           force the load cell sees while the weight pulls
 *   HANG <newtons>           force the load cell sees at rest (a calibration mass)
 *   RESET WATCHDOG|EXTERNAL|BROWNOUT|POWER   reset the MCU with that cause (MCUSR flag); POWER
 *                            also loses the RAM (random contents, EEPROM kept); the
 *                            bootloader hands over as after every reset; EXTERNAL waits out
 *                            the bootloader delay of --dtr-reset. Prints "RESET <cause> ..." 
 *   PAUSE | RESUME           freeze / continue the simulated MCU
 *   MUTE 0|1                 drop the device's serial output
 *   INJECT <text>            send "<text>\r\n" to the host as if from the device
 *   CORRUPT [XY]             flip one bit in the third byte of the next line (that starts
 *                            with the two characters XY, e.g. "!F" for the fire record)
 *   LATENCY                  print and restart the tick interrupt's entry latency
 *                            (cycles from the Timer1 compare to its vector being taken):
 *                            "LATENCY n=<count> p50_us= p99_us= p999_us= max_us="
 *   TIME | QUIT
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/inotify.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "sim_interrupts.h"
#include "sim_irq.h"
#include "sim_time.h"

#define FREQ 16000000UL

/* Pin map, must match impulse_applicator.ino */
#define PIN_ESTOP 2   /* PD2 */
#define PIN_FIRE 3    /* PD3 */
#define PIN_KEY 4     /* PD4 */
#define PIN_HX_DOUT 5 /* PD5 */
#define PIN_HX_SCK 6  /* PD6 */
#define PIN_HOLD 7    /* PD7 */
#define PIN_COUPLE 0  /* PB0 */
#define PIN_HOLD_FB 0   /* PC0 = A0 */
#define PIN_COUPLE_FB 1 /* PC1 = A1 */
#define MCUSR_ADDR 0x54

static avr_t *avr;
static FILE *ctl; /* our stdout; simavr's own prints go to stderr */
static int master_fd = -1;
static double speed = 1.0;
static int paused = 0, muted = 0, corrupt_next = 0, line_pos = 0;
static char corrupt_prefix[3] = "", line_head[3] = "";
static int uart_xon = 1;
static uint8_t in_buf[512];
static size_t in_len = 0;
static uint64_t wall_start_ns, wall_paused_ns = 0, pause_began_ns = 0;
static avr_cycle_count_t cycle_start;

static int hold_state = 0, couple_state = 0;
/* what the pins do: PORT bit and DDR bit of PD7 (HOLD) and PB0 (COUPLE) */
static int hold_port = 0, hold_ddr = 0, couple_port = 0, couple_ddr = 0, active_low = 0;

/* power stage */
static int supply_on = 1, hold_mosfet_ok = 1, couple_mosfet_ok = 1;

/* DTR reset and bootloader */
static int dtr_reset_ms = -1, port_open = 1, booting = 0, at_reset_vector = 0, open_watch = -1;
static uint64_t boot_until_ns = 0;
static enum { BL_NONE, BL_STOCK, BL_R2 } bootloader = BL_NONE;
static double clock_ppm = 0.0;

/* fuse reads: bytes at Z = 0 (low), 1 (lock), 2 (extended), 3 (high) */
#define SPMCSR_ADDR 0x57
static uint8_t fuses[4] = {0xFF, 0xFF, 0xFC, 0xDE}; /* low, lock, extended, high: an Uno with BOD at 4.3 V */
static int fuse_patch = -1, efuse_override = -1;
static uint8_t fuse_saved = 0;
static avr_cycle_count_t fuse_restore_at = 0;

/* HX711 emulation */
static int hx_enabled = 0, hx_ready = 0, hx_pulses = 0, hx_sck = 0, hx_dropped = 0;
static int hx_reset_at_pulse = 0, hx_reset_pending = 0;
static avr_cycle_count_t hx_last_edge = 0;
/* SCK quiet this long after a pulse: a read was abandoned (an MCU reset midway), and the next
 * conversion replaces its word, as the chip's output register is rewritten every conversion */
#define HX_ABANDONED_US 1000
static uint32_t hx_word = 0;
static double load_n = 0.0, hang_n = 0.0;
static const int32_t HX_OFFSET = 12345;     /* counts with no load (tests TARE) */
static const int32_t HX_COUNTS_PER_N = 1000; /* firmware default calibration */

static uint64_t mono_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000000ULL + (uint64_t)ts.tv_nsec;
}

static uint64_t sim_us(void) { return (uint64_t)((avr->cycle - cycle_start) / (FREQ / 1000000UL)); }
/* real time: the resonator is clock_ppm fast, so each cycle is shorter than nominal */
static uint64_t true_us(void) { return (uint64_t)((double)sim_us() / (1.0 + clock_ppm * 1e-6)); }
static uint64_t wall_us(void) {
  uint64_t now = paused ? pause_began_ns : mono_ns();
  return (now - wall_start_ns - wall_paused_ns) / 1000ULL;
}

/* Drive an input pin of port D. The "external" state is what the pin reads
 * when the firmware's pull-up write would otherwise override our level. */
static uint8_t ext_value = 0;
static const uint8_t EXT_MASK = (1u << PIN_ESTOP) | (1u << PIN_FIRE) | (1u << PIN_KEY) | (1u << PIN_HX_DOUT);

static uint8_t ext_c = 0;
static const uint8_t EXT_MASK_C = (1u << PIN_HOLD_FB) | (1u << PIN_COUPLE_FB);

static void set_pin(char port, int pin, int value) {
  if (port == 'C' && (EXT_MASK_C & (1u << pin))) {
    ext_c = (uint8_t)(value ? (ext_c | (1u << pin)) : (ext_c & ~(1u << pin)));
    avr_ioport_external_t e;
    e.name = 'C';
    e.mask = EXT_MASK_C;
    e.value = ext_c;
    avr_ioctl(avr, AVR_IOCTL_IOPORT_SET_EXTERNAL('C'), &e);
  }
  if (port == 'D' && (EXT_MASK & (1u << pin))) {
    ext_value = (uint8_t)(value ? (ext_value | (1u << pin)) : (ext_value & ~(1u << pin)));
    avr_ioport_external_t e;
    e.name = 'D';
    e.mask = EXT_MASK;
    e.value = ext_value;
    avr_ioctl(avr, AVR_IOCTL_IOPORT_SET_EXTERNAL('D'), &e);
  }
  avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin), value ? 1 : 0);
}

/* After an MCU reset simavr forgets the levels we drive; the outside world
 * does not, so re-drive any input pin that reads differently. */
static void reassert_port(char port, uint8_t ext, uint8_t mask) {
  avr_ioport_state_t st;
  if (avr_ioctl(avr, AVR_IOCTL_IOPORT_GETSTATE(port), &st) != 0) return;
  uint8_t diff = (uint8_t)((st.pin ^ ext) & mask & (uint8_t)~st.ddr);
  if (getenv("IA_BRIDGE_DEBUG") && diff) fprintf(stderr, "reassert %c pin=%02x ddr=%02x port=%02x ext=%02x\n", port, st.pin, st.ddr, st.port, ext);
  for (int pin = 0; pin < 8; ++pin) {
    if (!(diff & (1u << pin))) continue;
    /* the IRQ still holds the old level, so a plain raise would be filtered */
    avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin);
    int v = (ext >> pin) & 1u;
    avr_raise_irq(irq, !v);
    avr_raise_irq(irq, v);
  }
}

static void reassert_inputs(void) {
  reassert_port('D', ext_value, EXT_MASK);
  reassert_port('C', ext_c, EXT_MASK_C);
}

/* MOSFET drains as the read-back dividers see them. */
static void update_drains(void) {
  set_pin('C', PIN_HOLD_FB, supply_on && !(hold_state && hold_mosfet_ok));
  set_pin('C', PIN_COUPLE_FB, supply_on && !(couple_state && couple_mosfet_ok));
}

/* ---- tick interrupt latency (TIMER1_COMPA = vector 11) ---- */
#define TICK_VECTOR 11
#define LAT_MAX 16000
static uint32_t lat_hist[LAT_MAX + 1];
static uint32_t lat_n = 0;
static avr_cycle_count_t lat_pending_at = 0;
static int lat_pending = 0;
static uint32_t lat_pending_pc = 0;

static void tick_pending_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  if (value && !lat_pending) { lat_pending = 1; lat_pending_at = avr->cycle; lat_pending_pc = avr->pc; }
}

static void tick_running_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  if (!value || !lat_pending) return;
  avr_cycle_count_t d = avr->cycle - lat_pending_at;
  lat_hist[d > LAT_MAX ? LAT_MAX : d]++;
  if (d > 160 && getenv("IA_BRIDGE_DEBUG")) fprintf(stderr, "latency %llu cycles, pc=0x%x sreg_i=%d\n", (unsigned long long)d, lat_pending_pc, avr->sreg[7]);
  lat_n++;
  lat_pending = 0;
}

static double lat_quantile(double q) {
  uint64_t want = (uint64_t)(q * (double)lat_n + 0.999999), seen = 0;
  for (int c = 0; c <= LAT_MAX; ++c) {
    seen += lat_hist[c];
    if (seen >= want && lat_hist[c]) return c / (FREQ / 1e6);
  }
  return 0;
}

static void report_latency(void) {
  double mx = 0;
  for (int c = LAT_MAX; c >= 0; --c) if (lat_hist[c]) { mx = c / (FREQ / 1e6); break; }
  fprintf(ctl, "LATENCY n=%u p50_us=%.3f p99_us=%.3f p999_us=%.3f max_us=%.3f\n", lat_n, lat_quantile(0.5),
          lat_quantile(0.99), lat_quantile(0.999), mx);
  fflush(ctl);
  memset(lat_hist, 0, sizeof lat_hist);
  lat_n = 0;
}

/* SPMCSR = BLBSET|SPMEN makes the next LPM (within 3 cycles) read a fuse or the lock
 * byte instead of flash: patch that flash byte for those few cycles. */
static void spmcsr_write(avr_t *a, avr_io_addr_t addr, uint8_t v, void *param) {
  (void)param;
  a->data[addr] = v;
  if ((v & 0x09) != 0x09) return;
  uint16_t z = (uint16_t)(a->data[30] | (a->data[31] << 8));
  if (z > 3) return;
  if (fuse_patch >= 0) a->flash[fuse_patch] = fuse_saved;
  fuse_patch = z;
  fuse_saved = a->flash[z];
  a->flash[z] = fuses[z];
  fuse_restore_at = a->cycle + 4;
}

/* What a bootloader leaves behind when it starts the firmware (called at every reset). */
static void bootloader_handoff(void) {
  uint8_t mcusr = avr->data[MCUSR_ADDR];
  if (bootloader == BL_STOCK) {
    avr->data[MCUSR_ADDR] = 0;
    avr->data[2] = 0x0C; /* whatever r2 held: reads as WDRF|BORF to a firmware that trusts it */
  } else if (bootloader == BL_R2) {
    avr->data[MCUSR_ADDR] = 0;
    avr->data[2] = mcusr;
  }
}

/* ---- UART <-> pty ---- */
static void uart_out_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  uint8_t b = (uint8_t)value;
  if (!port_open) return; /* nobody listening: lost, like a closed USB port */
  if (b == '\n') {
    line_pos = 0;
  } else {
    if (line_pos < 2) line_head[line_pos] = (char)b;
    if (line_pos == 2 && corrupt_next &&
        (!corrupt_prefix[0] || (line_head[0] == corrupt_prefix[0] && (!corrupt_prefix[1] || line_head[1] == corrupt_prefix[1])))) {
      b ^= 0x01;
      corrupt_next = 0;
    }
    ++line_pos;
  }
  if (muted) return;
  ssize_t w = write(master_fd, &b, 1);
  (void)w; /* a full pty buffer drops bytes, like a real unread port */
}

static void uart_xon_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value; (void)param;
  uart_xon = 1;
}

static void uart_xoff_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value; (void)param;
  uart_xon = 0;
}

static void feed_uart(void) {
  size_t i = 0;
  avr_irq_t *in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  while (uart_xon && i < in_len) avr_raise_irq(in, in_buf[i++]);
  memmove(in_buf, in_buf + i, in_len - i);
  in_len -= i;
}

/* ---- channel outputs ---- */
static void edge(const char *name, int *state, uint32_t value) {
  int v = value ? 1 : 0;
  if (v == *state) return;
  *state = v;
  fprintf(ctl, "EDGE %s %d sim_us=%llu wall_us=%llu true_us=%llu\n", name, v, (unsigned long long)sim_us(),
         (unsigned long long)wall_us(), (unsigned long long)true_us());
  fflush(ctl);
  update_drains();
}
/* A channel is energised only when its pin is an output at the active level; an input
 * (reset, bootloader) floats and the driver's gate resistor keeps it off. */
static void recompute_channels(void) {
  hold_ddr = (avr->data[0x2A] >> PIN_HOLD) & 1u;      /* DDRD */
  hold_port = (avr->data[0x2B] >> PIN_HOLD) & 1u;     /* PORTD */
  couple_ddr = (avr->data[0x24] >> PIN_COUPLE) & 1u;  /* DDRB */
  couple_port = (avr->data[0x25] >> PIN_COUPLE) & 1u; /* PORTB */
  edge("HOLD", &hold_state, (uint32_t)(hold_ddr && (hold_port != active_low)));
  edge("COUPLE", &couple_state, (uint32_t)(couple_ddr && (couple_port != active_low)));
}
/* Port and direction changes of PD7/PB0; the registers are read back because a filtered
 * IRQ keeps its value across an MCU reset and would swallow the first write after it. */
static void pins_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value; (void)param;
  recompute_channels();
}

/* ---- HX711: 80 samples/s, DOUT low when ready, MSB first on SCK rising edges ---- */
static avr_cycle_count_t hx_convert(avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a; (void)param;
  int reading = hx_ready && hx_pulses > 0 && a->cycle - hx_last_edge < avr_usec_to_cycles(a, HX_ABANDONED_US);
  if (hx_enabled && !reading && !hx_dropped) {
    /* the weight pulls the rope only while it is released and coupled, which needs the coils powered */
    int pulling = hold_state && couple_state && supply_on && hold_mosfet_ok && couple_mosfet_ok;
    double f = hang_n + (pulling ? load_n : 0.0);
    int32_t counts = HX_OFFSET + (int32_t)(f * HX_COUNTS_PER_N);
    hx_word = (uint32_t)counts & 0xFFFFFFu;
    hx_ready = 1;
    hx_pulses = 0;
    set_pin('D', PIN_HX_DOUT, 0);
  }
  return when + avr_usec_to_cycles(avr, 12500);
}

static void hx_sck_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  int v = value ? 1 : 0;
  if (v == hx_sck) return;
  hx_sck = v;
  if (!hx_ready) return;
  hx_last_edge = avr->cycle;
  if (v) {
    ++hx_pulses;
    if (hx_reset_at_pulse && hx_pulses == hx_reset_at_pulse) { hx_reset_at_pulse = 0; hx_reset_pending = 1; }
    if (hx_pulses <= 24) set_pin('D', PIN_HX_DOUT, (hx_word >> (24 - hx_pulses)) & 1u);
    else set_pin('D', PIN_HX_DOUT, 1);
  } else if (hx_pulses >= 25) {
    hx_ready = 0; /* conversion consumed; DOUT stays high until the next one */
  }
}

static void mcu_reset(const char *cause, uint8_t mcusr, int lose_ram);

/* ---- control commands ---- */
static void ack(const char *cmd) {
  fprintf(ctl, "ACK %s sim_us=%llu wall_us=%llu\n", cmd, (unsigned long long)sim_us(), (unsigned long long)wall_us());
  fflush(ctl);
}

static void control(char *line) {
  line[strcspn(line, "\r\n")] = 0;
  char name[16] = {0};
  int v = 0;
  if (sscanf(line, "SET %15s %d", name, &v) == 2) {
    if (!strcmp(name, "ESTOP")) set_pin('D', PIN_ESTOP, v);       /* NC contact opens: HIGH */
    else if (!strcmp(name, "KEY")) set_pin('D', PIN_KEY, !v);     /* key closes to GND */
    else if (!strcmp(name, "FIRE")) set_pin('D', PIN_FIRE, !v);   /* button closes to GND */
    else if (!strcmp(name, "SUPPLY")) { supply_on = v; update_drains(); }
    else if (!strcmp(name, "HOLD_MOSFET")) { hold_mosfet_ok = v; update_drains(); }
    else if (!strcmp(name, "COUPLE_MOSFET")) { couple_mosfet_ok = v; update_drains(); }
    else { fprintf(ctl, "ERR unknown input %s\n", name); fflush(ctl); return; }
  } else if (sscanf(line, "HX RESET AT %d", &v) == 1) {
    if (v < 1 || v > 25) { fprintf(ctl, "ERR pulse %d outside 1..25\n", v); fflush(ctl); return; }
    hx_reset_at_pulse = v;
  } else if (sscanf(line, "HX DROP %d", &v) == 1) {
    hx_dropped = v;
    if (v) { hx_ready = 0; set_pin('D', PIN_HX_DOUT, 1); }
  } else if (!strncmp(line, "LOAD ", 5)) {
    load_n = atof(line + 5);
    hx_enabled = 1;
  } else if (!strncmp(line, "HANG ", 5)) {
    hang_n = atof(line + 5);
    hx_enabled = 1;
  } else if (!strncmp(line, "RESET ", 6)) {
    const char *k = line + 6;
    /* MCUSR: PORF bit 0, EXTRF bit 1, BORF bit 2, WDRF bit 3 */
    if (!strcmp(k, "WATCHDOG")) mcu_reset(k, 1u << 3, 0);
    else if (!strcmp(k, "EXTERNAL")) mcu_reset(k, 1u << 1, 0);
    else if (!strcmp(k, "BROWNOUT")) mcu_reset(k, 1u << 2, 0);
    else if (!strcmp(k, "POWER")) mcu_reset(k, 1u << 0, 1);
    else { fprintf(ctl, "ERR unknown reset %s\n", k); fflush(ctl); return; }
  } else if (!strcmp(line, "PAUSE")) {
    if (!paused) { paused = 1; pause_began_ns = mono_ns(); }
  } else if (!strcmp(line, "RESUME")) {
    if (paused) { wall_paused_ns += mono_ns() - pause_began_ns; paused = 0; }
  } else if (sscanf(line, "MUTE %d", &v) == 1) {
    muted = v;
  } else if (!strncmp(line, "INJECT ", 7)) {
    ssize_t w = write(master_fd, line + 7, strlen(line + 7));
    w = write(master_fd, "\r\n", 2);
    (void)w;
  } else if (!strcmp(line, "LATENCY")) {
    report_latency();
    return;
  } else if (!strcmp(line, "CORRUPT")) {
    corrupt_next = 1;
    corrupt_prefix[0] = 0;
  } else if (!strncmp(line, "CORRUPT ", 8)) {
    corrupt_next = 1;
    corrupt_prefix[0] = line[8];
    corrupt_prefix[1] = line[8] ? line[9] : 0;
    corrupt_prefix[2] = 0;
  } else if (!strcmp(line, "TIME")) {
    fprintf(ctl, "TIME sim_us=%llu wall_us=%llu true_us=%llu\n", (unsigned long long)sim_us(),
            (unsigned long long)wall_us(), (unsigned long long)true_us());
    fflush(ctl);
    return;
  } else if (!strcmp(line, "QUIT")) {
    ack(line);
    exit(0);
  } else if (line[0]) {
    fprintf(ctl, "ERR unknown command %s\n", line);
    fflush(ctl);
    return;
  } else {
    return;
  }
  ack(line);
}

static char ctl_buf[512];
static size_t ctl_len = 0;

static void read_control(void) {
  ssize_t n = read(STDIN_FILENO, ctl_buf + ctl_len, sizeof ctl_buf - 1 - ctl_len);
  if (n == 0) exit(0); /* controller went away */
  if (n < 0) return;
  ctl_len += (size_t)n;
  char *nl;
  while ((nl = memchr(ctl_buf, '\n', ctl_len)) != NULL) {
    *nl = 0;
    control(ctl_buf);
    size_t used = (size_t)(nl - ctl_buf) + 1;
    memmove(ctl_buf, ctl_buf + used, ctl_len - used);
    ctl_len -= used;
  }
  if (ctl_len == sizeof ctl_buf - 1) ctl_len = 0;
}

static void read_host(void) {
  if (booting) { /* the bootloader swallows whatever arrives */
    uint8_t junk[256];
    while (read(master_fd, junk, sizeof junk) > 0) {}
    return;
  }
  if (in_len >= sizeof in_buf) return;
  ssize_t n = read(master_fd, in_buf + in_len, sizeof in_buf - in_len);
  if (n > 0) in_len += (size_t)n;
}

/* The host opened the port: DTR pulses, the MCU resets, the bootloader runs. */
static void dtr_reset(void) {
  fprintf(ctl, "RESET DTR sim_us=%llu wall_us=%llu\n", (unsigned long long)sim_us(), (unsigned long long)wall_us());
  fflush(ctl);
  tcflush(master_fd, TCIOFLUSH);
  in_len = 0;
  avr_reset(avr);
  hold_ddr = couple_ddr = hold_port = couple_port = 0; /* pins float, gate pull-downs turn the MOSFETs off */
  recompute_channels();
  update_drains();
  if (!paused) { paused = 1; pause_began_ns = mono_ns(); }
  booting = 1;
  boot_until_ns = mono_ns() + (uint64_t)((double)dtr_reset_ms * 1e6 / (speed > 0 ? speed : 1.0));
}

/* A reset of the MCU with the given MCUSR flags (RESET control command). simavr's avr_reset()
 * clears the I/O registers but keeps SRAM and EEPROM, as a warm reset does; a power-up also
 * loses SRAM, modelled by random contents. */
static void mcu_reset(const char *cause, uint8_t mcusr, int lose_ram) {
  fprintf(ctl, "RESET %s sim_us=%llu wall_us=%llu\n", cause, (unsigned long long)sim_us(), (unsigned long long)wall_us());
  fflush(ctl);
  avr_reset(avr);
  if (lose_ram)
    for (uint32_t a = 0x100; a <= avr->ramend; ++a) avr->data[a] = (uint8_t)(rand() >> 7);
  avr->data[MCUSR_ADDR] = mcusr;
  hold_ddr = couple_ddr = hold_port = couple_port = 0; /* pins float, gate pull-downs turn the MOSFETs off */
  recompute_channels();
  update_drains();
  if (!strcmp(cause, "EXTERNAL") && dtr_reset_ms >= 0) {
    if (!paused) { paused = 1; pause_began_ns = mono_ns(); }
    booting = 1;
    boot_until_ns = mono_ns() + (uint64_t)((double)dtr_reset_ms * 1e6 / (speed > 0 ? speed : 1.0));
  }
}

/* Every open() of the port is a DTR edge, however soon after a close: watched with
 * inotify (IN_OPEN), which cannot miss a quick close/open pair. A closed port shows as
 * POLLHUP on the master. */
static void check_port(void) {
  char evbuf[4096] __attribute__((aligned(__alignof__(struct inotify_event))));
  ssize_t n;
  int opened = 0;
  while ((n = read(open_watch, evbuf, sizeof evbuf)) > 0) {
    for (char *p = evbuf; p < evbuf + n;) {
      struct inotify_event *ev = (struct inotify_event *)p;
      if (ev->mask & IN_OPEN) opened = 1;
      p += sizeof *ev + ev->len;
    }
  }
  if (opened) { port_open = 1; dtr_reset(); }
  else if (port_open) {
    struct pollfd q = {master_fd, POLLIN, 0};
    if (poll(&q, 1, 0) >= 0 && (q.revents & POLLHUP)) port_open = 0;
  }
  if (booting && mono_ns() >= boot_until_ns) {
    booting = 0;
    wall_paused_ns += mono_ns() - pause_began_ns;
    paused = 0;
  }
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long) { (void)a; (void)how_long; }

int main(int argc, char **argv) {
  const char *elf = NULL;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--speed") && i + 1 < argc) speed = atof(argv[++i]);
    else if (!strcmp(argv[i], "--hx711")) hx_enabled = 1;
    else if (!strcmp(argv[i], "--dtr-reset") && i + 1 < argc) dtr_reset_ms = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--clock-ppm") && i + 1 < argc) clock_ppm = atof(argv[++i]);
    else if (!strcmp(argv[i], "--active-low")) active_low = 1;
    else if (!strcmp(argv[i], "--efuse") && i + 1 < argc) efuse_override = (int)strtol(argv[++i], NULL, 16);
    else if (!strcmp(argv[i], "--bootloader") && i + 1 < argc) {
      const char *b = argv[++i];
      if (!strcmp(b, "stock")) bootloader = BL_STOCK;
      else if (!strcmp(b, "r2")) bootloader = BL_R2;
      else if (!strcmp(b, "none")) bootloader = BL_NONE;
      else { fprintf(stderr, "unknown bootloader %s\n", b); return 2; }
    }
    else elf = argv[i];
  }
  if (!elf) {
    fprintf(stderr, "usage: %s [--speed F] [--hx711] [--dtr-reset MS] [--bootloader none|stock|r2] [--clock-ppm P] [--active-low] [--efuse HEX] firmware.elf\n", argv[0]);
    return 2;
  }
  signal(SIGPIPE, SIG_IGN);
  ctl = fdopen(dup(STDOUT_FILENO), "w");
  dup2(STDERR_FILENO, STDOUT_FILENO);

  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(elf, &fw) != 0) {
    fprintf(stderr, "cannot read %s\n", elf);
    return 2;
  }
  avr = avr_make_mcu_by_name("atmega328p");
  if (!avr) return 2;
  avr_init(avr);
  avr->frequency = FREQ;
  avr->sleep = no_sleep;
  avr_load_firmware(avr, &fw);
  srand(12345);  /* first power-up: SRAM holds no valid data (same pattern every run) */
  for (uint32_t a = 0x100; a <= avr->ramend; ++a) avr->data[a] = (uint8_t)(rand() >> 7);
  if (fw.fuse && fw.fusesize >= 3) { fuses[0] = fw.fuse[0]; fuses[3] = fw.fuse[1]; fuses[2] = fw.fuse[2]; }
  if (efuse_override >= 0) fuses[2] = (uint8_t)efuse_override;
  avr_register_io_write(avr, SPMCSR_ADDR, spmcsr_write, NULL);
  /* the bootloader's version word, last word of flash (minor, major) */
  if (bootloader == BL_STOCK) { avr->flash[avr->flashend - 1] = 4; avr->flash[avr->flashend] = 4; }
  else if (bootloader == BL_R2) { avr->flash[avr->flashend - 1] = 0; avr->flash[avr->flashend] = 8; }

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~AVR_UART_FLAG_STDIO;
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

  int slave_fd;
  char slave_name[256];
  if (openpty(&master_fd, &slave_fd, slave_name, NULL, NULL) != 0) {
    perror("openpty");
    return 2;
  }
  struct termios tio;
  tcgetattr(slave_fd, &tio);
  cfmakeraw(&tio);
  tcsetattr(slave_fd, TCSANOW, &tio);
  fcntl(master_fd, F_SETFL, fcntl(master_fd, F_GETFL) | O_NONBLOCK);
  fcntl(STDIN_FILENO, F_SETFL, fcntl(STDIN_FILENO, F_GETFL) | O_NONBLOCK);
  /* Without --dtr-reset slave_fd stays open: the pty survives clients opening and
   * closing it. With it, we close our end so that a client's open() can be seen
   * (the master stops reporting POLLHUP). */
  if (dtr_reset_ms >= 0) {
    close(slave_fd);
    port_open = 0;
    open_watch = inotify_init1(IN_NONBLOCK);
    if (open_watch < 0 || inotify_add_watch(open_watch, slave_name, IN_OPEN) < 0) {
      perror("inotify");
      return 2;
    }
  }

  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_cb, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon_cb, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff_cb, NULL);
  {
    avr_irq_t *watch[4] = {
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), PIN_HOLD),
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), PIN_COUPLE),
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), IOPORT_IRQ_DIRECTION_ALL),
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), IOPORT_IRQ_DIRECTION_ALL)};
    for (int i = 0; i < 4; ++i) {
      watch[i]->flags &= ~IRQ_FLAG_FILTERED;
      avr_irq_register_notify(watch[i], pins_cb, NULL);
    }
  }
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), PIN_HX_SCK), hx_sck_cb, NULL);
  avr_cycle_timer_register_usec(avr, 12500, hx_convert, NULL);
  avr_irq_t *tick_irq = avr_get_interrupt_irq(avr, TICK_VECTOR);
  if (tick_irq) {
    avr_irq_register_notify(tick_irq + AVR_INT_IRQ_PENDING, tick_pending_cb, NULL);
    avr_irq_register_notify(tick_irq + AVR_INT_IRQ_RUNNING, tick_running_cb, NULL);
  }

  /* Idle inputs: e-stop healthy (NC closed = LOW), key off, button released, no HX711 data. */
  set_pin('D', PIN_ESTOP, 0);
  set_pin('D', PIN_KEY, 1);
  set_pin('D', PIN_FIRE, 1);
  set_pin('D', PIN_HX_DOUT, 1);
  update_drains();

  fprintf(ctl, "PTY %s\n", slave_name);
  fflush(ctl);

  wall_start_ns = mono_ns();
  cycle_start = avr->cycle;
  const avr_cycle_count_t slice = FREQ / 4000; /* 250 us of simulated time */
  for (;;) {
    if (dtr_reset_ms >= 0) check_port();
    if (!paused) {
      reassert_inputs();
      feed_uart();
      avr_cycle_count_t target = avr->cycle + slice;
      while (avr->cycle < target) {
        if (avr->pc == 0) {
          if (!at_reset_vector) {
            at_reset_vector = 1;
            bootloader_handoff();
            recompute_channels(); /* any reset (watchdog, DTR) leaves the pins inputs */
            /* avr_reset() drops every cycle timer: the HX711 is a separate chip and keeps
             * converting through an MCU reset */
            avr_cycle_timer_cancel(avr, hx_convert, NULL);
            avr_cycle_timer_register_usec(avr, 12500, hx_convert, NULL);
          }
        } else {
          at_reset_vector = 0;
        }
        int st = avr_run(avr);
        if (hx_reset_pending) { hx_reset_pending = 0; mcu_reset("EXTERNAL", 1u << 1, 0); }  /* not inside the pin callback */
        if (fuse_patch >= 0 && avr->cycle >= fuse_restore_at) { avr->flash[fuse_patch] = fuse_saved; fuse_patch = -1; }
        if (st == cpu_Done || st == cpu_Crashed) {
          fprintf(ctl, "HALT state=%d sim_us=%llu\n", st, (unsigned long long)sim_us());
          fflush(ctl);
          return 3;
        }
      }
    }
    /* Wait until wall time catches up with simulated time, serving I/O meanwhile. */
    int64_t ahead_us = 0;
    if (!paused && speed > 0) ahead_us = (int64_t)((double)true_us() / speed) - (int64_t)wall_us();
    if (paused) ahead_us = booting ? 1000 : 5000;
    if (!port_open) ahead_us = ahead_us > 2000 ? 2000 : ahead_us; /* notice an open() soon */
    /* a closed port polls as POLLHUP all the time: leave it out then */
    struct pollfd pfd[3] = {{port_open ? master_fd : -1, POLLIN, 0}, {STDIN_FILENO, POLLIN, 0}, {open_watch, POLLIN, 0}};
    struct timespec ts = {0, ahead_us > 0 ? (long)ahead_us * 1000L : 0};
    if (ahead_us > 900000) ts.tv_nsec = 900000000L;
    int n = ppoll(pfd, 3, &ts, NULL);
    if (n > 0) {
      if (pfd[0].revents & POLLIN) read_host();
      if (pfd[1].revents & (POLLIN | POLLHUP)) read_control();
    }
  }
}
