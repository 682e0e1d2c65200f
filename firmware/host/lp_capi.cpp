#include "lp_capi.h"

#include <string>

#include "lp_controller.h"

struct lp_core {
  lp::Controller ctrl;
  std::string out;
};

namespace {
void capture(const char* line, void* ctx) { static_cast<lp_core*>(ctx)->out += line; }
}  // namespace

extern "C" {

lp_core* lp_core_new(int protocol, uint32_t now_ms) {
  lp_core* c = new lp_core;
  c->ctrl.begin(protocol == 0 ? lp::PROTO_PAPER : lp::PROTO_FRAMED, now_ms, &capture, c);
  return c;
}

void lp_core_free(lp_core* c) { delete c; }

void lp_core_feed(lp_core* c, const uint8_t* data, size_t n, uint32_t now_ms) {
  for (size_t i = 0; i < n; ++i) c->ctrl.on_byte(data[i], now_ms);
}

void lp_core_tick(lp_core* c, uint32_t now_ms) { c->ctrl.tick(now_ms); }

void lp_core_motors(const lp_core* c, int16_t* left, int16_t* right, int* enabled) {
  const lp::MotorOutput m = c->ctrl.motors();
  if (left) *left = m.left;
  if (right) *right = m.right;
  if (enabled) *enabled = m.enabled ? 1 : 0;
}

size_t lp_core_read_output(lp_core* c, char* buf, size_t cap) {
  if (!buf || cap == 0) return 0;
  const size_t n = c->out.size() < cap - 1 ? c->out.size() : cap - 1;
  c->out.copy(buf, n);
  buf[n] = 0;
  c->out.erase(0, n);
  return n;
}

void lp_core_counters(const lp_core* c, uint32_t* values, uint32_t* crc_errors, uint32_t* discards,
                      uint32_t* watchdog_trips) {
  const lp::ParserStats& s = c->ctrl.stats();
  if (values) *values = s.values;
  if (crc_errors) *crc_errors = s.crc_errors;
  if (discards) *discards = s.discards;
  if (watchdog_trips) *watchdog_trips = c->ctrl.watchdog_trips();
}

}  // extern "C"
