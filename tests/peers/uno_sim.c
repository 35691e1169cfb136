/*
 * An Arduino Uno in simavr for the Firmata backend's tests: an ATmega328P at 16 MHz runs
 * a firmware image (Intel HEX), its UART0 on a pseudo-terminal, in step with the wall
 * clock. Every pulse on a digital pin (D2..D13) is timed in CPU cycles and printed.
 *
 * Usage: uno_sim FIRMWARE.hex
 * Prints, one line each, flushed:
 *   port PATH              the pty the host opens, as it would /dev/ttyACM0
 *   pulse PIN WIDTH_US T_S a high pulse on pin PIN of WIDTH_US, rising at T_S
 *                          (both from the simulated CPU's cycle count)
 * SIGSTOP freezes the board (its port stays open and silent); SIGCONT resumes it, and
 * the pacing lets the lost wall time go instead of running to catch up.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "avr_ioport.h"
#include "sim_avr.h"
#include "sim_hex.h"
#include "uart_pty.h"

#define FIRST_PIN 2
#define LAST_PIN 13
/* Simulated time between checks against the wall clock, and the most the simulation
 * may fall behind before it stops trying to catch up (a frozen or starved process). */
#define PACE_CYCLES 16000
#define MAX_BEHIND_NS 50000000LL

static avr_t *avr;
static uart_pty_t uart;
static avr_cycle_count_t rose[LAST_PIN + 1];
static int high[LAST_PIN + 1];

static int64_t wall_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void pin_changed(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    int pin = (int)(intptr_t)param;
    if (value && !high[pin]) {
        rose[pin] = avr->cycle;
    } else if (!value && high[pin] && rose[pin]) {
        double width_us = (double)(avr->cycle - rose[pin]) * 1e6 / avr->frequency;
        double t_s = (double)rose[pin] / avr->frequency;
        printf("pulse %d %.2f %.6f\n", pin, width_us, t_s);
    }
    high[pin] = value != 0;
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s FIRMWARE.hex\n", argv[0]);
        return 2;
    }
    setvbuf(stdout, NULL, _IOLBF, 0);
    uint32_t size = 0, start = 0;
    uint8_t *code = read_ihex_file(argv[1], &size, &start);
    if (!code) {
        fprintf(stderr, "cannot read the firmware image %s\n", argv[1]);
        return 1;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "simavr has no atmega328p\n");
        return 1;
    }
    avr_init(avr);
    avr->frequency = 16000000;
    avr_loadcode(avr, code, size, 0);
    avr->pc = 0; /* the reset vector: the image has no bootloader */
    free(code);

    uart_pty_init(avr, &uart);
    uart_pty_connect(&uart, '0');
    printf("port %s\n", uart.pty.slavename);

    /* Uno pins: D0..D7 are port D, D8..D13 port B bits 0..5 */
    for (int pin = FIRST_PIN; pin <= LAST_PIN; pin++) {
        char port = pin < 8 ? 'D' : 'B';
        int bit = pin < 8 ? pin : pin - 8;
        avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit);
        avr_irq_register_notify(irq, pin_changed, (void *)(intptr_t)pin);
    }

    int64_t wall0 = wall_ns();
    avr_cycle_count_t cycle0 = avr->cycle, next_pace = PACE_CYCLES;
    for (;;) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "the simulated board stopped (state %d)\n", state);
            break;
        }
        if (avr->cycle < next_pace) continue;
        next_pace = avr->cycle + PACE_CYCLES;
        int64_t sim_ns = (int64_t)((avr->cycle - cycle0) * 1000000000ULL / avr->frequency);
        int64_t ahead = sim_ns - (wall_ns() - wall0);
        if (ahead > 0) {
            struct timespec pause = {ahead / 1000000000LL, ahead % 1000000000LL};
            nanosleep(&pause, NULL);
        } else if (ahead < -MAX_BEHIND_NS) { /* frozen or starved: go on from now */
            wall0 = wall_ns();
            cycle0 = avr->cycle;
        }
    }
    uart_pty_stop(&uart);
    return 1;
}
