/*
 * PID controller with the features of Brett Beauregard's Arduino PID library (PID_v1):
 *  - derivative on measurement: a setpoint change gives no derivative kick;
 *  - the integral term is clamped to the output limits (anti-windup);
 *  - a fixed sample time: compute() only acts once per sample period, and the gains are rescaled when
 *    the period changes so the controller's behaviour stays the same;
 *  - bumpless start: start() seeds the integral with the current output and the derivative with the
 *    current input, so resuming after a stop does not jump;
 *  - gains settable at run time.
 *
 * Time is an argument (now_ms, wrapping uint32 milliseconds): nothing here reads a clock.
 */
#ifndef LP_PID_H
#define LP_PID_H

#include <stdint.h>

namespace lp {

class Pid {
 public:
  Pid(float kp, float ki, float kd, uint16_t sample_ms, float out_min, float out_max);

  /* Gains in "per second" units (ki in 1/s, kd in s). Negative gains are rejected (returns false). */
  bool set_tunings(float kp, float ki, float kd);
  /* Rescales ki and kd so the controller is unchanged in continuous time. 0 is rejected. */
  bool set_sample_time(uint16_t ms);
  /* Clamps the current output and integral at once. Rejected when lo >= hi. */
  bool set_output_limits(float lo, float hi);

  /* Switch to automatic, bumplessly, from the given input and current output; the next compute() acts
   * at once. */
  void start(float input, float output, uint32_t now_ms);
  /* Switch to manual: compute() does nothing until start(). */
  void stop();
  bool running() const { return running_; }

  /* When running and a sample period has passed since the last computation, compute a new output and
   * return true; otherwise leave the output unchanged and return false. */
  bool compute(float setpoint, float input, uint32_t now_ms);

  float output() const { return output_; }
  float integral() const { return integral_; }
  float kp() const { return kp_; }
  float ki() const { return ki_; }
  float kd() const { return kd_; }
  uint16_t sample_ms() const { return sample_ms_; }
  float out_min() const { return out_min_; }
  float out_max() const { return out_max_; }

 private:
  float clamp(float v) const;

  float kp_, ki_, kd_;          /* as set, per-second units */
  float kp_s_, ki_s_, kd_s_;    /* per-sample: ki * T, kd / T */
  uint16_t sample_ms_;
  float out_min_, out_max_;
  float integral_;
  float last_input_;
  float output_;
  uint32_t last_ms_;
  bool running_;
};

}  // namespace lp

#endif /* LP_PID_H */
