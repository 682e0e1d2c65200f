// The whole core: parser -> PID -> mixer, watchdog, config frames, lines to the Pi.
#include "test_framework.h"
#include "test_util.h"

using namespace lptest;

namespace {

struct Rig {
  lp::Controller c;
  Capture cap;
  unsigned seq = 0;
  explicit Rig(lp::Protocol p = lp::PROTO_FRAMED, uint32_t now = 0) { c.begin(p, now, &Capture::write, &cap); }
  void value(unsigned v, uint32_t now) {
    if (c.protocol() == lp::PROTO_FRAMED) {
      send(c, value_frame(seq++, v), now);
    } else {
      send(c, paper_frame(v), now);
    }
  }
  void config(char key, const std::string& v, uint32_t now) { send(c, config_frame(seq++, key, v), now); }
  // P-only control, so a PWM difference is exactly 2 * kp * (50 - v).
  void p_only(const std::string& kp) {
    config('I', "0", 0);
    config('D', "0", 0);
    config('P', kp, 0);
  }
};

}  // namespace

TEST(ctrl_ready_line_after_reset) {
  Rig r;
  CHECK_EQ(r.cap.lines.size(), 1u);
  CHECK_EQ(r.cap.last(), std::string("LP READY " LP_FW_VERSION " framed\n"));
  Rig p(lp::PROTO_PAPER);
  CHECK_EQ(p.cap.last(), std::string("LP READY " LP_FW_VERSION " paper\n"));
  CHECK(!r.c.motors().enabled);
  CHECK(r.c.watchdog_tripped(0));  // nothing received yet
}

TEST(ctrl_50_drives_straight_at_base) {
  Rig r;
  r.value(50, 10);
  const lp::MotorOutput m = r.c.motors();
  CHECK(m.enabled);
  CHECK_EQ(m.left, LP_BASE_PWM);
  CHECK_EQ(m.right, LP_BASE_PWM);
}

TEST(ctrl_turn_direction_and_magnitude) {
  Rig r;
  r.p_only("1");
  r.value(40, 0);  // lane left of centre: turn left
  lp::MotorOutput m = r.c.motors();
  CHECK(m.left < m.right);
  CHECK_EQ(m.left, LP_BASE_PWM - 10);
  CHECK_EQ(m.right, LP_BASE_PWM + 10);
  r.value(60, 20);  // right of centre: turn right
  m = r.c.motors();
  CHECK(m.left > m.right);
  r.value(80, 40);  // larger offset, larger difference
  const lp::MotorOutput big = r.c.motors();
  CHECK(big.left - big.right > m.left - m.right);
}

TEST(ctrl_stop_on_00_and_resume) {
  Rig r;
  r.value(50, 0);
  CHECK(r.c.motors().enabled);
  r.value(0, 10);
  CHECK(!r.c.motors().enabled);
  CHECK_EQ(r.c.motors().left, 0);
  CHECK_EQ(r.c.motors().right, 0);
  r.c.tick(30);
  CHECK(!r.c.motors().enabled);  // stays stopped on ticks
  r.value(50, 40);
  CHECK(r.c.motors().enabled);
}

TEST(ctrl_watchdog_expiry_and_recovery) {
  Rig r;
  r.value(50, 1000);
  for (uint32_t t = 1000; t < 1000 + LP_WATCHDOG_MS; t += 5) {
    r.c.tick(t);
    CHECK(r.c.motors().enabled);
  }
  CHECK(!r.c.watchdog_tripped(1000 + LP_WATCHDOG_MS - 1));
  r.c.tick(1000 + LP_WATCHDOG_MS);
  CHECK(!r.c.motors().enabled);
  CHECK_EQ(r.c.motors().left, 0);
  CHECK_EQ(r.c.watchdog_trips(), 1u);
  CHECK(r.c.watchdog_tripped(1000 + LP_WATCHDOG_MS));
  r.value(50, 2000);  // the next valid frame resumes
  CHECK(r.c.motors().enabled);
  CHECK(!r.c.watchdog_tripped(2000));
}

TEST(ctrl_keepalive_keeps_driving) {
  Rig r;
  uint32_t t = 0;
  for (int i = 0; i < 50; ++i) {
    r.value(50, t);
    for (int k = 0; k < 100; k += 10) r.c.tick(t + k);
    t += 100;
    CHECK(r.c.motors().enabled);
  }
}

TEST(ctrl_garbage_and_bad_crc_move_nothing) {
  Rig r;
  std::string bad = value_frame(0, 30);
  bad[5] = bad[5] == '0' ? '1' : '0';
  send(r.c, "garbage 12\n" + bad + "$12\n", 0);
  CHECK(!r.c.motors().enabled);
  CHECK_EQ(r.c.stats().crc_errors, 1u);
  // While driving, garbage neither changes the PWM nor feeds the watchdog.
  r.value(50, 0);
  const lp::MotorOutput before = r.c.motors();
  send(r.c, bad + "zz" + bad, 100);
  r.c.tick(100);
  CHECK_EQ(r.c.motors().left, before.left);
  CHECK_EQ(r.c.motors().right, before.right);
  r.c.tick(LP_WATCHDOG_MS);
  CHECK(!r.c.motors().enabled);
}

TEST(ctrl_config_frames_set_gains_and_pwm) {
  Rig r;
  r.cap.clear();
  r.config('P', "1.25", 0);
  CHECK_EQ(r.cap.last(), std::string("LP CFG P 1.25\n"));
  CHECK_NEAR(r.c.pid().kp(), 1.25, 1e-6);
  r.config('I', "0.75", 0);
  CHECK_NEAR(r.c.pid().ki(), 0.75, 1e-6);
  r.config('D', "0", 0);
  CHECK_NEAR(r.c.pid().kd(), 0.0, 0);
  r.config('T', "40", 0);
  CHECK_EQ(r.c.pid().sample_ms(), 40u);
  r.config('B', "120", 0);
  CHECK_EQ(r.c.settings().base_pwm, 120);
  r.value(50, 0);
  CHECK_EQ(r.c.motors().left, 120);
  r.config('M', "110", 0);  // applies at once, clamps the running output
  CHECK_EQ(r.c.motors().left, 110);
  CHECK_EQ(r.c.motors().right, 110);
  CHECK_NEAR(r.c.pid().out_max(), 110.0, 0);
  CHECK_EQ(r.cap.last(), std::string("LP CFG M 110\n"));
}

TEST(ctrl_config_rejections) {
  Rig r;
  r.cap.clear();
  r.config('P', "-1", 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR range\n"));
  r.config('B', "256", 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR range\n"));
  r.config('B', "10.5", 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR range\n"));
  r.config('M', "0", 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR range\n"));
  r.config('T', "0", 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR range\n"));
  r.config('Q', "1", 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR key\n"));
  r.config('P', "1.", 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR syntax\n"));
  std::string f = config_frame(r.seq++, 'P', "3");
  f[f.size() - 2] = f[f.size() - 2] == '0' ? '1' : '0';
  send(r.c, f, 0);
  CHECK_EQ(r.cap.last(), std::string("LP ERR crc\n"));
  CHECK_EQ(r.c.config_rejects(), 8u);
  CHECK_NEAR(r.c.pid().kp(), LP_PID_KP, 0);  // unchanged
  CHECK_EQ(r.c.settings().base_pwm, LP_BASE_PWM);
  CHECK(!r.c.motors().enabled);  // config frames never drive
}

TEST(ctrl_telemetry_framed_only) {
  Rig r;
  r.cap.clear();
  r.value(50, 0);
  for (uint32_t t = 0; t <= 1000; t += 10) {
    if (t % 100 == 0) r.value(50, t);
    r.c.tick(t);
  }
  unsigned stats = 0;
  for (const auto& l : r.cap.lines) {
    if (l.compare(0, 8, "LP STAT ") == 0) ++stats;
  }
  CHECK(stats >= 9 && stats <= 11);  // about 10 Hz
  CHECK_EQ(r.cap.last(), std::string("LP STAT l=100 r=100 v=50 crc=0 bad=0 lost=0 wd=0\n"));
  r.c.tick(1000 + LP_WATCHDOG_MS + 100);
  CHECK_EQ(r.cap.last(), std::string("LP STAT l=0 r=0 v=50 crc=0 bad=0 lost=0 wd=1\n"));

  Rig p(lp::PROTO_PAPER);
  p.cap.clear();
  for (uint32_t t = 0; t <= 1000; t += 10) {
    if (t % 100 == 0) p.value(50, t);
    p.c.tick(t);
  }
  CHECK(p.cap.lines.empty());  // paper mode sends nothing but the ready line
}

TEST(ctrl_paper_mode_drives_and_ignores_config) {
  Rig r(lp::PROTO_PAPER);
  r.value(30, 0);
  CHECK(r.c.motors().enabled);
  CHECK(r.c.motors().left < r.c.motors().right);
  r.cap.clear();
  send(r.c, config_frame(1, 'B', "10"), 5);
  CHECK(r.cap.lines.empty());
  CHECK_EQ(r.c.settings().base_pwm, LP_BASE_PWM);
  r.value(0, 10);
  CHECK(!r.c.motors().enabled);
}

TEST(ctrl_pid_runs_at_sample_time_with_latest_value) {
  Rig r;
  r.config('P', "0", 0);
  r.config('D', "0", 0);
  r.config('I', "10", 0);  // integral only: output grows by 10 * 0.02 * error per sample
  r.value(40, 0);
  const int d0 = r.c.motors().right - r.c.motors().left;
  r.c.tick(10);
  CHECK_EQ(r.c.motors().right - r.c.motors().left, d0);  // inside the sample period
  for (uint32_t t = 20; t <= 200; t += 20) {
    r.value(40, t);
    r.c.tick(t);
  }
  CHECK(r.c.motors().right - r.c.motors().left > d0 + 30);
}

TEST(ctrl_bumpless_after_watchdog) {
  Rig r;
  r.config('P', "0", 0);
  r.config('D', "0", 0);
  r.config('I', "20", 0);
  uint32_t t = 0;
  for (; t < 2000; t += 20) {
    r.value(10, t);
    r.c.tick(t);
  }
  CHECK_EQ(r.c.motors().left, 0);  // integral saturated, left wheel at 0
  r.c.tick(t + LP_WATCHDOG_MS);
  CHECK(!r.c.motors().enabled);
  r.value(50, t + 5000);  // resume centred: no stale integral pulling the car left
  CHECK_EQ(r.c.motors().left, LP_BASE_PWM);
  CHECK_EQ(r.c.motors().right, LP_BASE_PWM);
}
