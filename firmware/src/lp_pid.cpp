#include "lp_pid.h"

namespace lp {

Pid::Pid(float kp, float ki, float kd, uint16_t sample_ms, float out_min, float out_max)
    : kp_(0), ki_(0), kd_(0), kp_s_(0), ki_s_(0), kd_s_(0), sample_ms_(sample_ms ? sample_ms : 1),
      out_min_(out_min), out_max_(out_max), integral_(0), last_input_(0), output_(0), last_ms_(0),
      running_(false) {
  if (!(out_min_ < out_max_)) {
    out_min_ = 0;
    out_max_ = 0;
  }
  set_tunings(kp, ki, kd);
}

float Pid::clamp(float v) const {
  if (v != v) return 0.0f; /* NaN never reaches the motors */
  if (v > out_max_) return out_max_;
  if (v < out_min_) return out_min_;
  return v;
}

bool Pid::set_tunings(float kp, float ki, float kd) {
  if (!(kp >= 0) || !(ki >= 0) || !(kd >= 0)) return false; /* also rejects NaN */
  kp_ = kp;
  ki_ = ki;
  kd_ = kd;
  const float t = (float)sample_ms_ / 1000.0f;
  kp_s_ = kp;
  ki_s_ = ki * t;
  kd_s_ = kd / t;
  return true;
}

bool Pid::set_sample_time(uint16_t ms) {
  if (ms == 0) return false;
  const float ratio = (float)ms / (float)sample_ms_;
  ki_s_ *= ratio;
  kd_s_ /= ratio;
  sample_ms_ = ms;
  return true;
}

bool Pid::set_output_limits(float lo, float hi) {
  if (!(lo < hi)) return false;
  out_min_ = lo;
  out_max_ = hi;
  output_ = clamp(output_);
  integral_ = clamp(integral_);
  return true;
}

void Pid::start(float input, float output, uint32_t now_ms) {
  output_ = clamp(output);
  integral_ = output_;
  last_input_ = input;
  last_ms_ = now_ms - sample_ms_;
  running_ = true;
}

void Pid::stop() { running_ = false; }

bool Pid::compute(float setpoint, float input, uint32_t now_ms) {
  if (!running_) return false;
  if ((uint32_t)(now_ms - last_ms_) < sample_ms_) return false;
  const float error = setpoint - input;
  const float d_input = input - last_input_;
  integral_ = clamp(integral_ + ki_s_ * error);
  output_ = clamp(kp_s_ * error + integral_ - kd_s_ * d_input);
  last_input_ = input;
  last_ms_ = now_ms;
  return true;
}

}  // namespace lp
