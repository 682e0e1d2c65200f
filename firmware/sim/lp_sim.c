/*
 * lp_sim: run the real lanepilot firmware ELF in simavr (atmega328p, 16 MHz) and watch its motor pins.
 *
 * - The firmware's UART0 is bridged to a pty (printed as "PTY <path>", optionally also linked at
 *   --link PATH), so the Pi's serial stage, or a test, talks to it exactly as to a board.
 * - Every line the firmware sends is also printed as "TX <line>".
 * - The motor outputs are sampled every --sample-us of simulated time, from the timer compare
 *   registers (PWM duty as analogWrite() set it) and the port registers (INA, INB, EN); each change is
 *   printed as "MOT t_us=<simulated us> l=<duty> la=<0|1> lb=<0|1> le=<0|1|z> r=... ra=... rb=... re=...".
 * - Each terminator byte handed to the UART is printed as "RX t_us=<simulated us>", for byte-to-PWM
 *   latency.
 * - --speed S throttles the simulated clock to S times wall-clock time (default 1: real time; 0: as
 *   fast as possible). Without throttling, a 100 ms keepalive from the Pi would arrive every few hundred
 *   ms of simulated time and trip the firmware's watchdog.
 *
 * Pins come from src/lp_config.h, the same header the sketch is built with.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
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

#include "lp_config.h"

#define FREQ 16000000UL

/* atmega328p data-space addresses */
enum {
  A_DDRB = 0x24, A_PORTB = 0x25, A_DDRC = 0x27, A_PORTC = 0x28, A_DDRD = 0x2A, A_PORTD = 0x2B,
  A_TCCR0A = 0x44, A_OCR0A = 0x47, A_OCR0B = 0x48,
  A_TCCR1A = 0x80, A_OCR1AL = 0x88, A_OCR1BL = 0x8A,
  A_TCCR2A = 0xB0, A_OCR2A = 0xB3, A_OCR2B = 0xB4
};

static volatile sig_atomic_t g_stop = 0;
static avr_t* g_avr = NULL;
static int g_master = -1;
static int g_xon = 1;
static char g_txline[256];
static size_t g_txlen = 0;

#define PENDING_CAP 8192
static uint8_t g_pending[PENDING_CAP];
static size_t g_pend_head = 0, g_pend_len = 0;

static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

static uint64_t sim_us(void) { return (uint64_t)(g_avr->cycle / (FREQ / 1000000UL)); }

/* Arduino Uno digital pin -> (data address of PORTx, DDRx, bit, port letter). */
static int pin_port(int pin, uint16_t* port, uint16_t* ddr, uint8_t* bit, char* letter) {
  if (pin >= 0 && pin <= 7) {
    *port = A_PORTD; *ddr = A_DDRD; *bit = (uint8_t)pin; *letter = 'D';
  } else if (pin >= 8 && pin <= 13) {
    *port = A_PORTB; *ddr = A_DDRB; *bit = (uint8_t)(pin - 8); *letter = 'B';
  } else if (pin >= 14 && pin <= 19) {
    *port = A_PORTC; *ddr = A_DDRC; *bit = (uint8_t)(pin - 14); *letter = 'C';
  } else {
    return -1;
  }
  return 0;
}

/* Output level: '0', '1', or 'z' for an input. */
static char pin_level(int pin) {
  uint16_t port, ddr;
  uint8_t bit;
  char letter;
  if (pin_port(pin, &port, &ddr, &bit, &letter) != 0) return '?';
  if (!(g_avr->data[ddr] & (1u << bit))) return 'z';
  return (g_avr->data[port] & (1u << bit)) ? '1' : '0';
}

/* PWM duty 0..255 as analogWrite() left it: the compare register while the timer drives the pin,
 * otherwise the pin's digital level (analogWrite(0) and (255) use digitalWrite). */
static int pwm_duty(int pin) {
  uint16_t tccr = 0, ocr = 0;
  uint8_t com_shift = 0;
  switch (pin) {
    case 3: tccr = A_TCCR2A; ocr = A_OCR2B; com_shift = 4; break;
    case 5: tccr = A_TCCR0A; ocr = A_OCR0B; com_shift = 4; break;
    case 6: tccr = A_TCCR0A; ocr = A_OCR0A; com_shift = 6; break;
    case 9: tccr = A_TCCR1A; ocr = A_OCR1AL; com_shift = 6; break;
    case 10: tccr = A_TCCR1A; ocr = A_OCR1BL; com_shift = 4; break;
    case 11: tccr = A_TCCR2A; ocr = A_OCR2A; com_shift = 6; break;
    default: return -1;
  }
  const char lvl = pin_level(pin);
  if (lvl == 'z') return 0;
  if ((g_avr->data[tccr] >> com_shift) & 3u) return g_avr->data[ocr];
  return lvl == '1' ? 255 : 0;
}

static void uart_out_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq;
  (void)param;
  const uint8_t b = (uint8_t)value;
  if (g_master >= 0) {
    ssize_t w = write(g_master, &b, 1); /* drops when nobody reads and the pty is full, like a real link */
    (void)w;
  }
  if (b == '\n') {
    g_txline[g_txlen] = 0;
    printf("TX %s\n", g_txline);
    g_txlen = 0;
  } else if (b != '\r' && g_txlen + 1 < sizeof(g_txline)) {
    g_txline[g_txlen++] = (char)((b >= 32 && b < 127) ? b : '?');
  }
}

static void xon_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq; (void)value; (void)param;
  g_xon = 1;
}

static void xoff_hook(struct avr_irq_t* irq, uint32_t value, void* param) {
  (void)irq; (void)value; (void)param;
  g_xon = 0;
}

static void pump_uart(avr_irq_t* input) {
  /* pty -> pending */
  while (g_master >= 0 && g_pend_len < PENDING_CAP) {
    uint8_t buf[256];
    size_t room = PENDING_CAP - g_pend_len;
    ssize_t n = read(g_master, buf, room < sizeof buf ? room : sizeof buf);
    if (n <= 0) break;
    for (ssize_t i = 0; i < n; ++i) {
      g_pending[(g_pend_head + g_pend_len) % PENDING_CAP] = buf[i];
      ++g_pend_len;
    }
  }
  /* pending -> UART fifo, while it has room (XOFF comes synchronously when it fills) */
  while (g_xon && g_pend_len) {
    const uint8_t b = g_pending[g_pend_head];
    g_pend_head = (g_pend_head + 1) % PENDING_CAP;
    --g_pend_len;
    avr_raise_irq(input, b);
    if (b == '\n') /* LP_TERMINATOR */ printf("RX t_us=%llu\n", (unsigned long long)sim_us());
  }
}

struct motor_state {
  int l, r;
  char la, lb, le, ra, rb, re;
};

static void sample(struct motor_state* s) {
  s->l = pwm_duty(LP_PIN_LEFT_PWM);
  s->r = pwm_duty(LP_PIN_RIGHT_PWM);
  s->la = pin_level(LP_PIN_LEFT_INA);
  s->lb = pin_level(LP_PIN_LEFT_INB);
  s->le = pin_level(LP_PIN_LEFT_EN);
  s->ra = pin_level(LP_PIN_RIGHT_INA);
  s->rb = pin_level(LP_PIN_RIGHT_INB);
  s->re = pin_level(LP_PIN_RIGHT_EN);
}

static uint64_t wall_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000ULL + (uint64_t)ts.tv_nsec / 1000ULL;
}

static void usage(const char* argv0) {
  fprintf(stderr,
          "usage: %s [--speed S] [--paper-jumper] [--link PATH] [--duration-ms N] [--sample-us N] FIRMWARE.elf\n",
          argv0);
}

int main(int argc, char** argv) {
  double speed = 1.0;
  int paper_jumper = 0;
  const char* link_path = NULL;
  const char* elf = NULL;
  uint64_t duration_us = 0;
  uint64_t sample_us = 50;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--speed") && i + 1 < argc) {
      speed = atof(argv[++i]);
    } else if (!strcmp(argv[i], "--paper-jumper")) {
      paper_jumper = 1;
    } else if (!strcmp(argv[i], "--link") && i + 1 < argc) {
      link_path = argv[++i];
    } else if (!strcmp(argv[i], "--duration-ms") && i + 1 < argc) {
      duration_us = (uint64_t)strtoull(argv[++i], NULL, 10) * 1000ULL;
    } else if (!strcmp(argv[i], "--sample-us") && i + 1 < argc) {
      sample_us = (uint64_t)strtoull(argv[++i], NULL, 10);
      if (sample_us == 0) sample_us = 1;
    } else if (argv[i][0] == '-') {
      usage(argv[0]);
      return 2;
    } else {
      elf = argv[i];
    }
  }
  if (!elf) {
    usage(argv[0]);
    return 2;
  }
  setvbuf(stdout, NULL, _IOLBF, 0);

  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(elf, &fw) != 0) {
    fprintf(stderr, "lp_sim: cannot read ELF %s\n", elf);
    return 1;
  }
  strcpy(fw.mmcu, "atmega328p");
  fw.frequency = FREQ;
  g_avr = avr_make_mcu_by_name(fw.mmcu);
  if (!g_avr) {
    fprintf(stderr, "lp_sim: simavr has no atmega328p\n");
    return 1;
  }
  avr_init(g_avr);
  g_avr->log = LOG_ERROR;
  avr_load_firmware(g_avr, &fw);
  g_avr->frequency = FREQ;

  /* UART0 <-> pty; stop simavr printing the UART itself. */
  uint32_t flags = 0;
  avr_ioctl(g_avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~(uint32_t)AVR_UART_FLAG_STDIO;
  avr_ioctl(g_avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  avr_irq_t* uart_in = avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), xon_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(g_avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), xoff_hook, NULL);

  int slave = -1;
  char slave_name[256];
  if (openpty(&g_master, &slave, slave_name, NULL, NULL) != 0) {
    fprintf(stderr, "lp_sim: openpty failed: %s\n", strerror(errno));
    return 1;
  }
  struct termios tio;
  if (tcgetattr(slave, &tio) == 0) {
    cfmakeraw(&tio);
    cfsetispeed(&tio, B115200);
    cfsetospeed(&tio, B115200);
    tcsetattr(slave, TCSANOW, &tio);
  }
  /* Keep our slave fd open so the master never sees EIO while a client reconnects. */
  fcntl(g_master, F_SETFL, fcntl(g_master, F_GETFL) | O_NONBLOCK);
  if (link_path) {
    unlink(link_path);
    if (symlink(slave_name, link_path) != 0) {
      fprintf(stderr, "lp_sim: cannot link %s: %s\n", link_path, strerror(errno));
      return 1;
    }
  }

  /* The protocol jumper: open (pulled up, HIGH) unless --paper-jumper closes it to GND. simavr recomputes
   * an input pin when the firmware writes its PORT bit (enabling the pull-up), so the level is
   * re-asserted at every sample rather than once. */
  avr_irq_t* jumper_irq = NULL;
  uint16_t jumper_pin_addr = 0;
  uint8_t jumper_bit = 0;
  const int jumper_level = paper_jumper ? 0 : 1;
#if LP_PIN_PROTO_JUMPER >= 0
  {
    uint16_t port, ddr;
    char letter;
    if (pin_port(LP_PIN_PROTO_JUMPER, &port, &ddr, &jumper_bit, &letter) == 0) {
      jumper_irq = avr_io_getirq(g_avr, AVR_IOCTL_IOPORT_GETIRQ(letter), jumper_bit);
      jumper_pin_addr = (uint16_t)(ddr - 1); /* PINx sits just below DDRx */
      avr_raise_irq(jumper_irq, (uint32_t)jumper_level);
    }
  }
#endif

  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);
  printf("PTY %s\n", slave_name);

  const avr_cycle_count_t sample_cycles = (avr_cycle_count_t)sample_us * (FREQ / 1000000UL);
  avr_cycle_count_t next_sample = 0;
  struct motor_state last, now;
  memset(&last, 0, sizeof last);
  int have_last = 0;
  const uint64_t wall0 = wall_us();
  int state = cpu_Running;
  const char* reason = "signal";
  while (!g_stop) {
    state = avr_run(g_avr);
    if (state == cpu_Done || state == cpu_Crashed) {
      reason = state == cpu_Done ? "done" : "crashed";
      break;
    }
    if (g_avr->cycle < next_sample) continue;
    next_sample = g_avr->cycle + sample_cycles;
    pump_uart(uart_in);
    if (jumper_irq && (int)((g_avr->data[jumper_pin_addr] >> jumper_bit) & 1u) != jumper_level) {
      avr_raise_irq(jumper_irq, (uint32_t)jumper_level);
    }
    sample(&now);
    if (!have_last || memcmp(&now, &last, sizeof now) != 0) {
      printf("MOT t_us=%llu l=%d la=%c lb=%c le=%c r=%d ra=%c rb=%c re=%c\n", (unsigned long long)sim_us(),
             now.l, now.la, now.lb, now.le, now.r, now.ra, now.rb, now.re);
      last = now;
      have_last = 1;
    }
    const uint64_t t = sim_us();
    if (duration_us && t >= duration_us) {
      reason = "duration";
      break;
    }
    if (speed > 0) {
      const uint64_t target_wall = wall0 + (uint64_t)((double)t / speed);
      const uint64_t w = wall_us();
      if (target_wall > w + 1000) usleep((useconds_t)(target_wall - w));
    }
  }
  printf("EXIT %s t_us=%llu\n", reason, (unsigned long long)sim_us());
  if (link_path) unlink(link_path);
  close(slave);
  close(g_master);
  avr_terminate(g_avr);
  return state == cpu_Crashed ? 1 : 0;
}
