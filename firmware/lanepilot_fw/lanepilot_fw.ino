/*
 * lanepilot firmware for the Arduino Uno: Pi steering value over UART -> PID -> two VNH2SP30 drivers.
 *
 * This sketch is only the thin layer over pins, timers and Serial. All logic (protocol parser, PID,
 * mixer, watchdog, config frames, telemetry) is the plain C++ core in src/, unit-tested on the host;
 * see firmware/PROTOCOL.md for the bytes on the wire. Pins, gains and defaults: src/lp_config.h.
 *
 * Build: `make avr` in firmware/ (or `lanepilot firmware build`), or open this folder in the Arduino IDE
 * (src/ is a link to ../src; on a checkout without symlinks copy firmware/src here instead).
 */
#include "src/lp_config.h"
#include "src/lp_controller.h"

static lp::Controller g_ctrl;
static lp::MotorOutput g_applied;
static bool g_applied_valid = false;

static void write_line(const char* line, void* ctx) {
  (void)ctx;
  Serial.write(line);
}

static void motor_setup(uint8_t ina, uint8_t inb, uint8_t pwm, uint8_t en) {
  digitalWrite(ina, LOW);
  digitalWrite(inb, LOW);
  pinMode(ina, OUTPUT);
  pinMode(inb, OUTPUT);
  pinMode(pwm, OUTPUT);
  analogWrite(pwm, 0);
#if LP_DRIVE_EN_PINS
  digitalWrite(en, LOW);
  pinMode(en, OUTPUT);
#else
  pinMode(en, INPUT);
#endif
}

/* duty: 0..255, negative = reverse (only when the core allows it). Stopped: PWM 0, INA = INB = LOW
 * (brake to GND) and, with driven EN pins, the bridge disabled. */
static void motor_drive(uint8_t ina, uint8_t inb, uint8_t pwm, uint8_t en, bool invert, int16_t duty,
                        bool enabled) {
  if (!enabled) {
    analogWrite(pwm, 0);
    digitalWrite(ina, LOW);
    digitalWrite(inb, LOW);
#if LP_DRIVE_EN_PINS
    digitalWrite(en, LOW);
#endif
    return;
  }
  bool forward = duty >= 0;
  if (invert) forward = !forward;
  const int16_t mag = duty >= 0 ? duty : (int16_t)-duty;
  digitalWrite(ina, forward ? HIGH : LOW);
  digitalWrite(inb, forward ? LOW : HIGH);
#if LP_DRIVE_EN_PINS
  digitalWrite(en, HIGH);
#else
  (void)en;
#endif
  analogWrite(pwm, mag > 255 ? 255 : mag);
}

static void apply_motors(const lp::MotorOutput& m) {
  if (g_applied_valid && m.left == g_applied.left && m.right == g_applied.right &&
      m.enabled == g_applied.enabled) {
    return;
  }
  motor_drive(LP_PIN_LEFT_INA, LP_PIN_LEFT_INB, LP_PIN_LEFT_PWM, LP_PIN_LEFT_EN, LP_LEFT_INVERT != 0, m.left,
              m.enabled);
  motor_drive(LP_PIN_RIGHT_INA, LP_PIN_RIGHT_INB, LP_PIN_RIGHT_PWM, LP_PIN_RIGHT_EN, LP_RIGHT_INVERT != 0,
              m.right, m.enabled);
  g_applied = m;
  g_applied_valid = true;
}

static lp::Protocol read_protocol() {
#if LP_PIN_PROTO_JUMPER >= 0
  pinMode(LP_PIN_PROTO_JUMPER, INPUT_PULLUP);
  delayMicroseconds(100);
  if (digitalRead(LP_PIN_PROTO_JUMPER) == LOW) return lp::PROTO_PAPER;
#endif
  return (lp::Protocol)LP_PROTOCOL_DEFAULT;
}

void setup() {
  /* Motors off before anything else. */
  motor_setup(LP_PIN_LEFT_INA, LP_PIN_LEFT_INB, LP_PIN_LEFT_PWM, LP_PIN_LEFT_EN);
  motor_setup(LP_PIN_RIGHT_INA, LP_PIN_RIGHT_INB, LP_PIN_RIGHT_PWM, LP_PIN_RIGHT_EN);
  const lp::Protocol proto = read_protocol();
  Serial.begin(LP_BAUD);
  g_ctrl.begin(proto, millis(), write_line, 0);
  apply_motors(g_ctrl.motors());
}

void loop() {
  while (Serial.available() > 0) {
    g_ctrl.on_byte((uint8_t)Serial.read(), millis());
  }
  g_ctrl.tick(millis());
  apply_motors(g_ctrl.motors());
}
