/*
 * The firmware's logic in one object: protocol parser -> PID -> mixer, plus the watchdog, the config
 * frames and the lines sent back to the Pi. The Arduino sketch only moves bytes and pins in and out of it;
 * host tests and the simulator drive it on their own clocks (every call takes now_ms).
 */
#ifndef LP_CONTROLLER_H
#define LP_CONTROLLER_H

#include <stdint.h>

#include "lp_config.h"
#include "lp_mixer.h"
#include "lp_pid.h"
#include "lp_protocol.h"

namespace lp {

/* Receives each complete line for the Pi, '\n' included, NUL-terminated. */
typedef void (*WriteFn)(const char* line, void* ctx);

struct MotorOutput {
  int16_t left;   /* PWM duty, 0..pwm_max; negative (reverse) only with allow_reverse */
  int16_t right;
  bool enabled;   /* false: stopped (00, watchdog, or nothing received since reset) */
};

struct Settings {
  int16_t base_pwm;
  int16_t pwm_max;
  bool allow_reverse;
  uint32_t watchdog_ms;
  uint32_t stat_period_ms; /* 0 = no telemetry; never sent in paper mode */
};

Settings default_settings();

class Controller {
 public:
  Controller();

  /* Power-on: choose the format, reset everything, send "LP READY <version> <format>\n". */
  void begin(Protocol proto, uint32_t now_ms, WriteFn write, void* ctx, const Settings& s = default_settings());

  /* One received byte. A valid value frame restarts the watchdog and updates the motors at once. */
  void on_byte(uint8_t b, uint32_t now_ms);

  /* Call often (every loop): watchdog, PID at its sample time, telemetry. */
  void tick(uint32_t now_ms);

  MotorOutput motors() const { return out_; }
  const ParserStats& stats() const { return parser_.stats(); }
  const Settings& settings() const { return settings_; }
  const Pid& pid() const { return pid_; }
  Protocol protocol() const { return parser_.protocol(); }
  uint8_t last_value() const { return last_value_; }
  /* True when no valid frame has arrived for the watchdog time (or none since reset). */
  bool watchdog_tripped(uint32_t now_ms) const;
  uint32_t watchdog_trips() const { return wd_trips_; }
  uint32_t config_rejects() const { return cfg_rejects_; }

 private:
  void halt();
  void update_motors();
  void apply_config(const Event& e);
  void send_stat(uint32_t now_ms);
  void emit(const char* line);

  Parser parser_;
  Pid pid_;
  Settings settings_;
  MotorOutput out_;
  WriteFn write_;
  void* ctx_;
  uint8_t last_value_;
  bool driving_;
  bool ever_rx_;
  uint32_t last_rx_ms_;
  uint32_t last_stat_ms_;
  uint32_t wd_trips_;
  uint32_t cfg_rejects_;
};

}  // namespace lp

#endif /* LP_CONTROLLER_H */
