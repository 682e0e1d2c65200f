// PID (Arduino PID_v1 feature set) and mixer (sign convention, clamping) tests.
#include "lp_mixer.h"
#include "lp_pid.h"
#include "test_framework.h"

TEST(pid_p_only_step_response) {
  lp::Pid pid(2.0f, 0.0f, 0.0f, 20, -100, 100);
  pid.start(50, 0, 0);
  CHECK(pid.compute(50, 40, 0));  // first compute acts at once after start()
  CHECK_NEAR(pid.output(), 20.0, 1e-5);  // error = 50 - 40 = 10, kp = 2
  CHECK(!pid.compute(50, 40, 19));  // inside the sample period: nothing
  CHECK_NEAR(pid.output(), 20.0, 1e-5);
  CHECK(pid.compute(50, 40, 20));
  CHECK_NEAR(pid.output(), 20.0, 1e-5);
  CHECK(pid.compute(50, 60, 40));
  CHECK_NEAR(pid.output(), -20.0, 1e-5);
}

TEST(pid_integral_accumulates_per_sample) {
  lp::Pid pid(0.0f, 1.0f, 0.0f, 20, -100, 100);  // ki = 1/s, T = 20 ms: +0.02 * error per sample
  pid.start(50, 0, 0);
  for (uint32_t t = 0; t <= 180; t += 20) CHECK(pid.compute(50, 40, t));  // 10 samples
  CHECK_NEAR(pid.output(), 10 * 0.02 * 10, 1e-4);
}

TEST(pid_derivative_on_measurement_no_setpoint_kick) {
  lp::Pid pid(0.0f, 0.0f, 1.0f, 20, -1000, 1000);
  pid.start(50, 0, 0);
  CHECK(pid.compute(50, 50, 0));
  CHECK_NEAR(pid.output(), 0.0, 1e-6);
  CHECK(pid.compute(80, 50, 20));  // setpoint jumps, measurement constant: no kick
  CHECK_NEAR(pid.output(), 0.0, 1e-6);
  CHECK(pid.compute(80, 55, 40));  // measurement moves 5 in 20 ms: -kd * 5 / 0.02 = -250
  CHECK_NEAR(pid.output(), -250.0, 1e-3);
}

TEST(pid_windup_clamped_to_output_limits) {
  lp::Pid pid(1.0f, 10.0f, 0.0f, 20, -50, 50);
  pid.start(50, 0, 0);
  uint32_t t = 0;
  for (int i = 0; i < 500; ++i, t += 20) pid.compute(50, 10, t);  // error 40, saturated for 10 s
  CHECK_NEAR(pid.output(), 50.0, 1e-5);
  CHECK_NEAR(pid.integral(), 50.0, 1e-5);  // not thousands: anti-windup
  // Error reverses: the output leaves saturation within a few samples, not after unwinding 10 s.
  int samples = 0;
  while (pid.output() > 0 && samples < 100) {
    pid.compute(50, 90, t);
    t += 20;
    ++samples;
  }
  CHECK(samples <= 7);
}

TEST(pid_sample_time_change_rescales_gains) {
  lp::Pid pid(0.0f, 1.0f, 0.0f, 20, -100, 100);
  pid.start(50, 0, 0);
  pid.compute(50, 40, 0);
  const float after_one = pid.output();
  CHECK_NEAR(after_one, 0.2, 1e-5);  // 1/s * 0.02 s * 10
  CHECK(pid.set_sample_time(40));
  CHECK_EQ(pid.sample_ms(), 40u);
  CHECK(!pid.compute(50, 40, 39));  // new period applies
  CHECK(pid.compute(50, 40, 40));
  CHECK_NEAR(pid.output() - after_one, 0.4, 1e-5);  // integral per sample doubles with T
  CHECK(!pid.set_sample_time(0));
  // Derivative per sample halves: kd / T.
  lp::Pid d(0.0f, 0.0f, 1.0f, 20, -1000, 1000);
  d.start(50, 0, 0);
  d.compute(50, 50, 0);
  d.set_sample_time(40);
  d.compute(50, 54, 40);
  CHECK_NEAR(d.output(), -100.0, 1e-3);  // -1 * 4 / 0.04
}

TEST(pid_set_tunings_at_run_time) {
  lp::Pid pid(1.0f, 0.0f, 0.0f, 20, -100, 100);
  pid.start(50, 0, 0);
  pid.compute(50, 40, 0);
  CHECK_NEAR(pid.output(), 10.0, 1e-5);
  CHECK(pid.set_tunings(3.0f, 0.0f, 0.0f));
  pid.compute(50, 40, 20);
  CHECK_NEAR(pid.output(), 30.0, 1e-5);
  CHECK(!pid.set_tunings(-1.0f, 0.0f, 0.0f));  // negative gains rejected, old ones kept
  CHECK_NEAR(pid.kp(), 3.0, 0);
  CHECK(pid.set_tunings(3.0f, 2.0f, 0.5f));
  CHECK_NEAR(pid.ki(), 2.0, 0);
  CHECK_NEAR(pid.kd(), 0.5, 0);
}

TEST(pid_bumpless_start_after_stop) {
  lp::Pid pid(1.0f, 5.0f, 1.0f, 20, -100, 100);
  pid.start(50, 0, 0);
  uint32_t t = 0;
  for (int i = 0; i < 50; ++i, t += 20) pid.compute(50, 20, t);  // wind the integral up
  CHECK(pid.integral() > 50);
  pid.stop();
  CHECK(!pid.running());
  CHECK(!pid.compute(50, 20, t + 1000));  // manual: no computation
  // Restart far from where it stopped: no stale integral, no derivative kick from the old input.
  pid.start(60, 0, t + 5000);
  CHECK_NEAR(pid.integral(), 0.0, 0);
  CHECK(pid.compute(50, 60, t + 5000));
  CHECK_NEAR(pid.output(), 1.0 * -10 + 5.0 * 0.02 * -10, 1e-4);  // P + one sample of I, D = 0
}

TEST(pid_output_limits_change_clamps) {
  lp::Pid pid(10.0f, 0.0f, 0.0f, 20, -100, 100);
  pid.start(50, 0, 0);
  pid.compute(50, 10, 0);
  CHECK_NEAR(pid.output(), 100.0, 0);
  CHECK(pid.set_output_limits(-30, 30));
  CHECK_NEAR(pid.output(), 30.0, 0);
  CHECK(!pid.set_output_limits(5, 5));
}

TEST(pid_millis_wraparound) {
  lp::Pid pid(1.0f, 0.0f, 0.0f, 20, -100, 100);
  const uint32_t t0 = 0xFFFFFFF0u;
  pid.start(50, 0, t0);
  CHECK(pid.compute(50, 45, t0));
  CHECK(!pid.compute(50, 45, t0 + 10u));
  CHECK(pid.compute(50, 45, t0 + 20u));  // wrapped past 0
}

TEST(mixer_sign_convention) {
  // u > 0 (error > 0: value below 50, lane to the left) slows the left wheel: turn left.
  lp::MotorCmd m = lp::mix(20.0f, 100, 200, false);
  CHECK_EQ(m.left, 80);
  CHECK_EQ(m.right, 120);
  m = lp::mix(-20.0f, 100, 200, false);
  CHECK_EQ(m.left, 120);
  CHECK_EQ(m.right, 80);
  m = lp::mix(0.0f, 100, 200, false);
  CHECK_EQ(m.left, 100);
  CHECK_EQ(m.right, 100);
}

TEST(mixer_clamps_and_never_reverses) {
  lp::MotorCmd m = lp::mix(150.0f, 100, 200, false);
  CHECK_EQ(m.left, 0);
  CHECK_EQ(m.right, 200);
  m = lp::mix(-1e9f, 100, 200, false);
  CHECK_EQ(m.left, 200);
  CHECK_EQ(m.right, 0);
  m = lp::mix(0.0f, 250, 200, false);  // base above the maximum
  CHECK_EQ(m.left, 200);
  CHECK_EQ(m.right, 200);
  const float nan = __builtin_nanf("");
  m = lp::mix(nan, 100, 200, false);
  CHECK(m.left >= 0 && m.left <= 200 && m.right >= 0 && m.right <= 200);
}

TEST(mixer_reverse_only_when_configured) {
  lp::MotorCmd m = lp::mix(150.0f, 100, 200, true);
  CHECK_EQ(m.left, -50);
  CHECK_EQ(m.right, 200);
  m = lp::mix(1000.0f, 100, 200, true);
  CHECK_EQ(m.left, -200);
}

TEST(mixer_rounding) {
  lp::MotorCmd m = lp::mix(0.4f, 100, 200, false);
  CHECK_EQ(m.left, 100);
  CHECK_EQ(m.right, 100);
  m = lp::mix(0.6f, 100, 200, false);
  CHECK_EQ(m.left, 99);
  CHECK_EQ(m.right, 101);
}
