/*
 * lanepilot firmware: build-time configuration (pins, defaults, PID gains).
 *
 * Plain C preprocessor only, so the host core, the Arduino sketch and the simavr harness all read the
 * same file: change a pin here and the harness reports the new pin too.
 *
 * Every value can be overridden on the compiler command line (-DNAME=value), e.g. from the Makefile.
 */
#ifndef LP_CONFIG_H
#define LP_CONFIG_H

#define LP_FW_VERSION "0.1.0"

/* ---- Wire protocol (firmware/PROTOCOL.md) ------------------------------------------------------ */
#define LP_PROTO_PAPER 0
#define LP_PROTO_FRAMED 1

/* Format used when the jumper is open (or there is no jumper pin). */
#ifndef LP_PROTOCOL_DEFAULT
#define LP_PROTOCOL_DEFAULT LP_PROTO_FRAMED
#endif

/* Protocol jumper: INPUT_PULLUP; a jumper to GND selects `paper`, open selects LP_PROTOCOL_DEFAULT.
 * Read once at reset. Set to -1 for no jumper (build-time choice only). Arduino pin 12 = PB4. */
#ifndef LP_PIN_PROTO_JUMPER
#define LP_PIN_PROTO_JUMPER 12
#endif

#define LP_BAUD 115200UL

/* ---- VNH2SP30 motor drivers (defaults: SparkFun Monster Moto shield wiring) -------------------- */
/* Arduino pin numbers; A0 = 14, A1 = 15. PWM pins must be analogWrite()-capable (3, 5, 6, 9, 10, 11). */
#ifndef LP_PIN_LEFT_INA
#define LP_PIN_LEFT_INA 7
#endif
#ifndef LP_PIN_LEFT_INB
#define LP_PIN_LEFT_INB 8
#endif
#ifndef LP_PIN_LEFT_PWM
#define LP_PIN_LEFT_PWM 5
#endif
#ifndef LP_PIN_LEFT_EN
#define LP_PIN_LEFT_EN 14
#endif
#ifndef LP_PIN_RIGHT_INA
#define LP_PIN_RIGHT_INA 4
#endif
#ifndef LP_PIN_RIGHT_INB
#define LP_PIN_RIGHT_INB 9
#endif
#ifndef LP_PIN_RIGHT_PWM
#define LP_PIN_RIGHT_PWM 6
#endif
#ifndef LP_PIN_RIGHT_EN
#define LP_PIN_RIGHT_EN 15
#endif

/* EN/DIAG pins: 1 = driven HIGH while driving and LOW when stopped (bridge off, motor coasts);
 * 0 = left as inputs, so the shield's own pull-ups enable the bridge. */
#ifndef LP_DRIVE_EN_PINS
#define LP_DRIVE_EN_PINS 1
#endif

/* Swap a motor's forward direction (INA/INB) when it is mounted mirrored. */
#ifndef LP_LEFT_INVERT
#define LP_LEFT_INVERT 0
#endif
#ifndef LP_RIGHT_INVERT
#define LP_RIGHT_INVERT 0
#endif

/* ---- Drive --------------------------------------------------------------------------------------- */
#define LP_SETPOINT 50 /* the value for "lane centre straight ahead" */
#ifndef LP_BASE_PWM
#define LP_BASE_PWM 100 /* the paper's base PWM */
#endif
#ifndef LP_PWM_MAX
#define LP_PWM_MAX 200 /* the paper's "predefined maximum"; the hardware limit is 255 */
#endif
#ifndef LP_ALLOW_REVERSE
#define LP_ALLOW_REVERSE 0 /* 0: a motor's PWM never goes below 0 (no reverse) */
#endif

/* ---- Safety ---------------------------------------------------------------------------------------- */
#ifndef LP_WATCHDOG_MS
#define LP_WATCHDOG_MS 500UL /* > the Pi's 100 ms keepalive; motors stop after this much silence */
#endif

/* ---- PID: gains tuned in the closed-loop simulator (sim/README.md, "Gains"), not yet on a car. ------- */
/* Units: output in PWM counts per unit of error (error = 50 - v, v in 1..99); Ki per second; Kd in s. */
#ifndef LP_PID_KP
#define LP_PID_KP 0.3f
#endif
#ifndef LP_PID_KI
#define LP_PID_KI 0.0f
#endif
#ifndef LP_PID_KD
#define LP_PID_KD 0.1f
#endif
#ifndef LP_PID_SAMPLE_MS
#define LP_PID_SAMPLE_MS 20U
#endif

/* ---- Telemetry (framed only; never sent in paper mode) ------------------------------------------- */
#ifndef LP_STAT_PERIOD_MS
#define LP_STAT_PERIOD_MS 100UL /* about 10 Hz; 0 turns it off */
#endif

#endif /* LP_CONFIG_H */
