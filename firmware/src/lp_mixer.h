/*
 * Differential drive mixer.
 *
 * Sign convention (also in firmware/PROTOCOL.md): the setpoint is 50 and error = 50 - v. A value below
 * 50 means the lane centre lies left of the image centre, so the car must turn left. With positive gains
 * error > 0 gives u > 0, and
 *     left PWM  = base - u
 *     right PWM = base + u
 * so the left wheel slows and the car turns left. Both are rounded and clamped to [0, pwm_max], or to
 * [-pwm_max, pwm_max] when reverse is allowed (negative = reverse).
 */
#ifndef LP_MIXER_H
#define LP_MIXER_H

#include <stdint.h>

namespace lp {

struct MotorCmd {
  int16_t left;   /* PWM, 0..pwm_max (negative only when reverse is allowed) */
  int16_t right;
};

MotorCmd mix(float u, int16_t base, int16_t pwm_max, bool allow_reverse);

}  // namespace lp

#endif /* LP_MIXER_H */
