/*
 * C API over the firmware core for host programs (the simulator drives the simulated car with the
 * firmware's own parser, PID and mixer through this, e.g. from Python with ctypes).
 * Host only: it allocates, so it is not part of the AVR build. Build: `make host-lib`.
 */
#ifndef LP_CAPI_H
#define LP_CAPI_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct lp_core lp_core;

/* protocol: 0 = paper, 1 = framed. Resets the core at now_ms; the ready line is queued as output. */
lp_core* lp_core_new(int protocol, uint32_t now_ms);
void lp_core_free(lp_core* c);
/* Bytes received from the Pi at now_ms. */
void lp_core_feed(lp_core* c, const uint8_t* data, size_t n, uint32_t now_ms);
/* The sketch's loop(): watchdog, PID at its sample time, telemetry. */
void lp_core_tick(lp_core* c, uint32_t now_ms);
/* Current motor command: PWM left/right (0..pwm_max) and whether the motors are enabled. */
void lp_core_motors(const lp_core* c, int16_t* left, int16_t* right, int* enabled);
/* Moves up to cap-1 bytes of queued output lines (what the firmware would send) into buf, NUL-terminated;
 * returns the number of bytes moved. */
size_t lp_core_read_output(lp_core* c, char* buf, size_t cap);
/* Counters: values accepted, CRC errors, discarded partial frames, watchdog trips. */
void lp_core_counters(const lp_core* c, uint32_t* values, uint32_t* crc_errors, uint32_t* discards,
                      uint32_t* watchdog_trips);

#ifdef __cplusplus
}
#endif

#endif /* LP_CAPI_H */
