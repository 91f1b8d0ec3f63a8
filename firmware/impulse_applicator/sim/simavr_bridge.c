/*
 * simavr_bridge.c - run the real impulse-applicator ELF under simavr with its
 * UART0 on a pseudo-terminal, so a host program (the Python client) talks to
 * the real firmware as if it were a USB serial port.
 *
 * The pty is created here with openpty() (not simavr's uart_pty part), so no
 * /tmp/simavr-uart0 symlink is made and several bridges can run at once.
 *
 * Usage:  simavr_bridge [--speed F] [--hx711] firmware.elf
 *   --speed F  run at F times real time (default 1.0; 0 = as fast as possible)
 *   --hx711    emulate an HX711 load-cell amplifier on D5 (DOUT) / D6 (SCK)
 *
 * stdout (one line each):
 *   PTY <path>                        the serial port to open
 *   EDGE <HOLD|COUPLE> <0|1> sim_us=<t> wall_us=<t>   channel output changed
 *   ACK <command> sim_us=<t> wall_us=<t>             control command applied
 *   TIME sim_us=<t> wall_us=<t>
 * stdin (control commands, one per line):
 *   SET ESTOP|KEY|FIRE 0|1   logical inputs (ESTOP 1 = stop pressed, KEY 1 = on)
 *   LOAD <newtons>           force the load cell sees while the weight pulls
 *   PAUSE | RESUME           freeze / continue the simulated MCU
 *   MUTE 0|1                 drop the device's serial output
 *   INJECT <text>            send "<text>\r\n" to the host as if from the device
 *   CORRUPT                  flip one bit in the third byte of the next line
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
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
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

static avr_t *avr;
static FILE *ctl; /* our stdout; simavr's own prints go to stderr */
static int master_fd = -1;
static double speed = 1.0;
static int paused = 0, muted = 0, corrupt_next = 0, line_pos = 0;
static int uart_xon = 1;
static uint8_t in_buf[512];
static size_t in_len = 0;
static uint64_t wall_start_ns, wall_paused_ns = 0, pause_began_ns = 0;
static avr_cycle_count_t cycle_start;

static int hold_state = 0, couple_state = 0;

/* HX711 emulation */
static int hx_enabled = 0, hx_ready = 0, hx_pulses = 0, hx_sck = 0;
static uint32_t hx_word = 0;
static double load_n = 0.0;
static const int32_t HX_OFFSET = 12345;     /* counts with no load (tests TARE) */
static const int32_t HX_COUNTS_PER_N = 1000; /* firmware default calibration */

static uint64_t mono_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000000ULL + (uint64_t)ts.tv_nsec;
}

static uint64_t sim_us(void) { return (uint64_t)((avr->cycle - cycle_start) / (FREQ / 1000000UL)); }
static uint64_t wall_us(void) {
  uint64_t now = paused ? pause_began_ns : mono_ns();
  return (now - wall_start_ns - wall_paused_ns) / 1000ULL;
}

/* Drive an input pin of port D. The "external" state is what the pin reads
 * when the firmware's pull-up write would otherwise override our level. */
static uint8_t ext_value = 0;
static const uint8_t EXT_MASK = (1u << PIN_ESTOP) | (1u << PIN_FIRE) | (1u << PIN_KEY) | (1u << PIN_HX_DOUT);

static void set_pin(char port, int pin, int value) {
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
static void reassert_inputs(void) {
  avr_ioport_state_t st;
  if (avr_ioctl(avr, AVR_IOCTL_IOPORT_GETSTATE('D'), &st) != 0) return;
  uint8_t diff = (uint8_t)((st.pin ^ ext_value) & EXT_MASK & (uint8_t)~st.ddr);
  if (getenv("IA_BRIDGE_DEBUG") && diff) fprintf(stderr, "reassert pin=%02x ddr=%02x port=%02x ext=%02x\n", st.pin, st.ddr, st.port, ext_value);
  for (int pin = 0; pin < 8; ++pin) {
    if (!(diff & (1u << pin))) continue;
    /* the IRQ still holds the old level, so a plain raise would be filtered */
    avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), pin);
    int v = (ext_value >> pin) & 1u;
    avr_raise_irq(irq, !v);
    avr_raise_irq(irq, v);
  }
}

/* ---- UART <-> pty ---- */
static void uart_out_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  uint8_t b = (uint8_t)value;
  if (b == '\n') {
    line_pos = 0;
  } else {
    if (line_pos == 2 && corrupt_next) {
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
  fprintf(ctl, "EDGE %s %d sim_us=%llu wall_us=%llu\n", name, v, (unsigned long long)sim_us(),
         (unsigned long long)wall_us());
  fflush(ctl);
}
static void hold_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  edge("HOLD", &hold_state, value);
}
static void couple_cb(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  edge("COUPLE", &couple_state, value);
}

/* ---- HX711: 80 samples/s, DOUT low when ready, MSB first on SCK rising edges ---- */
static avr_cycle_count_t hx_convert(avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a; (void)param;
  if (hx_enabled && !hx_ready) {
    double f = (hold_state && couple_state) ? load_n : 0.0; /* weight pulls the rope */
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
  if (v) {
    ++hx_pulses;
    if (hx_pulses <= 24) set_pin('D', PIN_HX_DOUT, (hx_word >> (24 - hx_pulses)) & 1u);
    else set_pin('D', PIN_HX_DOUT, 1);
  } else if (hx_pulses >= 25) {
    hx_ready = 0; /* conversion consumed; DOUT stays high until the next one */
  }
}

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
    else { fprintf(ctl, "ERR unknown input %s\n", name); fflush(ctl); return; }
  } else if (!strncmp(line, "LOAD ", 5)) {
    load_n = atof(line + 5);
    hx_enabled = 1;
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
  } else if (!strcmp(line, "CORRUPT")) {
    corrupt_next = 1;
  } else if (!strcmp(line, "TIME")) {
    fprintf(ctl, "TIME sim_us=%llu wall_us=%llu\n", (unsigned long long)sim_us(), (unsigned long long)wall_us());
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
  if (in_len >= sizeof in_buf) return;
  ssize_t n = read(master_fd, in_buf + in_len, sizeof in_buf - in_len);
  if (n > 0) in_len += (size_t)n;
}

static void no_sleep(avr_t *a, avr_cycle_count_t how_long) { (void)a; (void)how_long; }

int main(int argc, char **argv) {
  const char *elf = NULL;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--speed") && i + 1 < argc) speed = atof(argv[++i]);
    else if (!strcmp(argv[i], "--hx711")) hx_enabled = 1;
    else elf = argv[i];
  }
  if (!elf) {
    fprintf(stderr, "usage: %s [--speed F] [--hx711] firmware.elf\n", argv[0]);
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
  /* slave_fd stays open: the pty survives clients opening and closing it */

  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_cb, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon_cb, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff_cb, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), PIN_HOLD), hold_cb, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), PIN_COUPLE), couple_cb, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), PIN_HX_SCK), hx_sck_cb, NULL);
  avr_cycle_timer_register_usec(avr, 12500, hx_convert, NULL);

  /* Idle inputs: e-stop healthy (NC closed = LOW), key off, button released, no HX711 data. */
  set_pin('D', PIN_ESTOP, 0);
  set_pin('D', PIN_KEY, 1);
  set_pin('D', PIN_FIRE, 1);
  set_pin('D', PIN_HX_DOUT, 1);

  fprintf(ctl, "PTY %s\n", slave_name);
  fflush(ctl);

  wall_start_ns = mono_ns();
  cycle_start = avr->cycle;
  const avr_cycle_count_t slice = FREQ / 4000; /* 250 us of simulated time */
  for (;;) {
    if (!paused) {
      reassert_inputs();
      feed_uart();
      avr_cycle_count_t target = avr->cycle + slice;
      while (avr->cycle < target) {
        int st = avr_run(avr);
        if (st == cpu_Done || st == cpu_Crashed) {
          fprintf(ctl, "HALT state=%d sim_us=%llu\n", st, (unsigned long long)sim_us());
          fflush(ctl);
          return 3;
        }
      }
    }
    /* Wait until wall time catches up with simulated time, serving I/O meanwhile. */
    int64_t ahead_us = 0;
    if (!paused && speed > 0) ahead_us = (int64_t)((double)sim_us() / speed) - (int64_t)wall_us();
    if (paused) ahead_us = 5000;
    struct pollfd pfd[2] = {{master_fd, POLLIN, 0}, {STDIN_FILENO, POLLIN, 0}};
    struct timespec ts = {0, ahead_us > 0 ? (long)ahead_us * 1000L : 0};
    if (ahead_us > 900000) ts.tv_nsec = 900000000L;
    int n = ppoll(pfd, 2, &ts, NULL);
    if (n > 0) {
      if (pfd[0].revents & POLLIN) read_host();
      if (pfd[1].revents & (POLLIN | POLLHUP)) read_control();
    }
  }
}
