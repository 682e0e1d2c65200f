#include "lp_controller.h"

namespace lp {

namespace {

/* Tiny formatting helpers: no printf, so the AVR build stays small and float-free in its output. */
class Line {
 public:
  Line() : n_(0) { buf_[0] = 0; }
  Line& str(const char* s) {
    while (*s && n_ < kCap) buf_[n_++] = *s++;
    buf_[n_] = 0;
    return *this;
  }
  Line& chars(const char* s, uint8_t len) {
    for (uint8_t i = 0; i < len && n_ < kCap; ++i) buf_[n_++] = s[i];
    buf_[n_] = 0;
    return *this;
  }
  Line& ch(char c) {
    if (n_ < kCap) buf_[n_++] = c;
    buf_[n_] = 0;
    return *this;
  }
  Line& u32(uint32_t v) {
    char tmp[10];
    uint8_t k = 0;
    do {
      tmp[k++] = (char)('0' + v % 10u);
      v /= 10u;
    } while (v && k < sizeof(tmp));
    while (k) ch(tmp[--k]);
    return *this;
  }
  Line& i32(int32_t v) {
    if (v < 0) {
      ch('-');
      return u32((uint32_t)(-(v + 1)) + 1u);
    }
    return u32((uint32_t)v);
  }
  const char* c_str() const { return buf_; }

 private:
  static const uint8_t kCap = 79;
  char buf_[kCap + 1];
  uint8_t n_;
};

bool is_integer(float v) { return v == (float)(int32_t)v; }

}  // namespace

Settings default_settings() {
  Settings s;
  s.base_pwm = LP_BASE_PWM;
  s.pwm_max = LP_PWM_MAX;
  s.allow_reverse = LP_ALLOW_REVERSE != 0;
  s.watchdog_ms = LP_WATCHDOG_MS;
  s.stat_period_ms = LP_STAT_PERIOD_MS;
  return s;
}

Controller::Controller()
    : parser_(PROTO_FRAMED),
      pid_(LP_PID_KP, LP_PID_KI, LP_PID_KD, LP_PID_SAMPLE_MS, -(float)LP_PWM_MAX, (float)LP_PWM_MAX),
      settings_(default_settings()), write_(0), ctx_(0), last_value_(0), driving_(false), ever_rx_(false),
      last_rx_ms_(0), last_stat_ms_(0), wd_trips_(0), cfg_rejects_(0) {
  out_.left = 0;
  out_.right = 0;
  out_.enabled = false;
}

void Controller::begin(Protocol proto, uint32_t now_ms, WriteFn write, void* ctx, const Settings& s) {
  parser_.reset(proto);
  settings_ = s;
  if (settings_.pwm_max < 1) settings_.pwm_max = 1;
  if (settings_.pwm_max > 255) settings_.pwm_max = 255;
  pid_ = Pid(LP_PID_KP, LP_PID_KI, LP_PID_KD, LP_PID_SAMPLE_MS, -(float)settings_.pwm_max,
             (float)settings_.pwm_max);
  write_ = write;
  ctx_ = ctx;
  last_value_ = 0;
  ever_rx_ = false;
  last_rx_ms_ = now_ms;
  last_stat_ms_ = now_ms;
  wd_trips_ = 0;
  cfg_rejects_ = 0;
  halt();
  Line l;
  l.str("LP READY ").str(LP_FW_VERSION).ch(' ').str(protocol_name(proto)).ch('\n');
  emit(l.c_str());
}

void Controller::emit(const char* line) {
  if (write_) write_(line, ctx_);
}

bool Controller::watchdog_tripped(uint32_t now_ms) const {
  return !ever_rx_ || (uint32_t)(now_ms - last_rx_ms_) >= settings_.watchdog_ms;
}

void Controller::halt() {
  driving_ = false;
  pid_.stop();
  out_.left = 0;
  out_.right = 0;
  out_.enabled = false;
}

void Controller::update_motors() {
  const MotorCmd m = mix(pid_.output(), settings_.base_pwm, settings_.pwm_max, settings_.allow_reverse);
  out_.left = m.left;
  out_.right = m.right;
  out_.enabled = true;
}

void Controller::on_byte(uint8_t b, uint32_t now_ms) {
  const Event e = parser_.feed(b);
  switch (e.kind) {
    case EV_VALUE:
      ever_rx_ = true;
      last_rx_ms_ = now_ms;
      last_value_ = e.value;
      if (e.value == 0) {
        halt();
        break;
      }
      if (!driving_) {
        /* Bumpless start: integral from a zero output, derivative from this input. */
        pid_.start((float)e.value, 0.0f, now_ms);
        driving_ = true;
      }
      if (pid_.compute((float)LP_SETPOINT, (float)e.value, now_ms)) update_motors();
      break;
    case EV_CONFIG:
      apply_config(e);
      break;
    case EV_CONFIG_SYNTAX:
      ++cfg_rejects_;
      emit("LP ERR syntax\n");
      break;
    case EV_BAD_CRC:
      if (e.config) {
        ++cfg_rejects_;
        emit("LP ERR crc\n");
      }
      break;
    default:
      break;
  }
}

void Controller::apply_config(const Event& e) {
  const float v = e.number;
  bool ok = true;
  const char* reason = "range";
  switch (e.key) {
    case 'P':
    case 'I':
    case 'D': {
      if (!(v >= 0.0f && v <= 1000.0f)) {
        ok = false;
        break;
      }
      float kp = pid_.kp(), ki = pid_.ki(), kd = pid_.kd();
      if (e.key == 'P') kp = v;
      if (e.key == 'I') ki = v;
      if (e.key == 'D') kd = v;
      ok = pid_.set_tunings(kp, ki, kd);
      break;
    }
    case 'B':
      ok = is_integer(v) && v >= 0.0f && v <= 255.0f;
      if (ok) settings_.base_pwm = (int16_t)v;
      break;
    case 'M':
      ok = is_integer(v) && v >= 1.0f && v <= 255.0f;
      if (ok) {
        settings_.pwm_max = (int16_t)v;
        pid_.set_output_limits(-v, v);
      }
      break;
    case 'T':
      ok = is_integer(v) && v >= 1.0f && v <= 10000.0f;
      if (ok) pid_.set_sample_time((uint16_t)v);
      break;
    default:
      ok = false;
      reason = "key";
      break;
  }
  if (!ok) {
    ++cfg_rejects_;
    Line l;
    l.str("LP ERR ").str(reason).ch('\n');
    emit(l.c_str());
    return;
  }
  if (driving_) update_motors(); /* new base/max apply at once */
  Line l;
  l.str("LP CFG ").ch(e.key).ch(' ').chars(e.text, e.text_len).ch('\n');
  emit(l.c_str());
}

void Controller::send_stat(uint32_t now_ms) {
  const ParserStats& s = parser_.stats();
  Line l;
  l.str("LP STAT l=").i32(out_.left).str(" r=").i32(out_.right).str(" v=").u32(last_value_);
  l.str(" crc=").u32(s.crc_errors).str(" bad=").u32(s.discards).str(" lost=").u32(s.lost);
  l.str(" wd=").u32(watchdog_tripped(now_ms) ? 1u : 0u).ch('\n');
  emit(l.c_str());
}

void Controller::tick(uint32_t now_ms) {
  if (driving_ && (uint32_t)(now_ms - last_rx_ms_) >= settings_.watchdog_ms) {
    ++wd_trips_;
    halt();
  }
  if (driving_ && pid_.compute((float)LP_SETPOINT, (float)last_value_, now_ms)) update_motors();
  if (settings_.stat_period_ms && parser_.protocol() == PROTO_FRAMED &&
      (uint32_t)(now_ms - last_stat_ms_) >= settings_.stat_period_ms) {
    last_stat_ms_ = now_ms;
    send_stat(now_ms);
  }
}

}  // namespace lp
