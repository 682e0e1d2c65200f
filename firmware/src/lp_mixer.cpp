#include "lp_mixer.h"

namespace lp {

namespace {

/* Round half away from zero and clamp, without ever converting an out-of-range float to int (UB). */
int16_t round_clamp(float v, int16_t lo, int16_t hi) {
  if (v != v) return lo > 0 ? lo : (hi < 0 ? hi : 0);
  if (v >= (float)hi) return hi;
  if (v <= (float)lo) return lo;
  const float r = v >= 0 ? v + 0.5f : v - 0.5f;
  int16_t i = (int16_t)r;
  if (i > hi) i = hi;
  if (i < lo) i = lo;
  return i;
}

}  // namespace

MotorCmd mix(float u, int16_t base, int16_t pwm_max, bool allow_reverse) {
  if (pwm_max < 0) pwm_max = 0;
  const int16_t lo = allow_reverse ? (int16_t)-pwm_max : (int16_t)0;
  MotorCmd m;
  m.left = round_clamp((float)base - u, lo, pwm_max);
  m.right = round_clamp((float)base + u, lo, pwm_max);
  return m;
}

}  // namespace lp
