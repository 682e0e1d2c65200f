// Seeded fuzzing of parser + controller + mixer in both formats (deterministic, so failures reproduce).
// At least 1,000,000 random bytes per format, plus random valid frames mixed with garbage.
#include <cstdint>
#include <cstdlib>

#include "test_framework.h"
#include "test_util.h"

using namespace lptest;

namespace {

// xorshift64*: small, fast and identical on every platform.
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed ? seed : 1) {}
  uint32_t next() {
    s ^= s >> 12;
    s ^= s << 25;
    s ^= s >> 27;
    return static_cast<uint32_t>((s * 2685821657736338717ULL) >> 32);
  }
  uint32_t below(uint32_t n) { return next() % n; }
};

const char kAlphabet[] = "$!0123456789ABCDEF\n-.PIDBMTabc \r";

uint8_t random_byte(Rng& rng) {
  // Half uniform bytes, half from the protocol's own alphabet (far more likely to look like a frame).
  if (rng.below(2)) return static_cast<uint8_t>(rng.below(256));
  return static_cast<uint8_t>(kAlphabet[rng.below(sizeof(kAlphabet) - 1)]);
}

size_t iterations() {
  const char* env = std::getenv("LP_FUZZ_BYTES");
  const long n = env ? std::atol(env) : 0;
  return n > 0 ? static_cast<size_t>(n) : 1000000u;
}

bool bounded(const lp::Controller& c) {
  const lp::MotorOutput m = c.motors();
  const int16_t hi = c.settings().pwm_max;
  return m.left >= 0 && m.right >= 0 && m.left <= hi && m.right <= hi && hi <= 255 &&
         (m.enabled || (m.left == 0 && m.right == 0));
}

void fuzz_random_bytes(lp::Protocol proto, uint64_t seed) {
  lp::Controller c;
  Capture cap;
  c.begin(proto, 0, &Capture::write, &cap);
  Rng rng(seed);
  uint32_t now = 0;
  size_t out_of_bounds = 0;
  const size_t n = iterations();
  for (size_t i = 0; i < n; ++i) {
    c.on_byte(random_byte(rng), now);
    if (!bounded(c)) ++out_of_bounds;
    if (rng.below(8) == 0) {
      now += rng.below(40);
      c.tick(now);
      if (!bounded(c)) ++out_of_bounds;
    }
    if (cap.lines.size() > 64) cap.clear();
  }
  CHECK_EQ(out_of_bounds, 0u);
  if (proto == lp::PROTO_FRAMED) {
    // Random garbage must never pass as a frame.
    CHECK_EQ(c.stats().values, 0u);
    CHECK_EQ(c.stats().configs, 0u);
    CHECK(c.stats().discards > 1000u);  // it did look like frames often enough to exercise the parser
  }
}

// Valid frames (values and configs with random, partly out-of-range, numbers) between garbage runs.
void fuzz_valid_frames(lp::Protocol proto, uint64_t seed) {
  lp::Controller c;
  Capture cap;
  c.begin(proto, 0, &Capture::write, &cap);
  Rng rng(seed);
  uint32_t now = 0;
  unsigned seq = 0;
  size_t sent_values = 0, out_of_bounds = 0, bytes = 0;
  const char keys[] = "PIDBMTX";
  while (bytes < iterations()) {
    std::string chunk;
    const uint32_t kind = rng.below(10);
    if (kind < 6) {
      chunk = proto == lp::PROTO_FRAMED ? value_frame(seq++, rng.below(100)) : paper_frame(rng.below(100));
      ++sent_values;
    } else if (kind < 8 && proto == lp::PROTO_FRAMED) {
      char num[16];
      std::snprintf(num, sizeof num, "%d", static_cast<int>(rng.below(600)) - 100);
      chunk = config_frame(seq++, keys[rng.below(sizeof(keys) - 1)], num);
    } else {
      const uint32_t len = rng.below(24);
      for (uint32_t k = 0; k < len; ++k) {
        uint8_t b = random_byte(rng);
        if (proto == lp::PROTO_FRAMED && b == '!') b = '?';  // keep configs out of the garbage count
        chunk.push_back(static_cast<char>(b));
      }
    }
    for (unsigned char b : chunk) {
      c.on_byte(b, now);
      if (!bounded(c)) ++out_of_bounds;
    }
    bytes += chunk.size();
    now += rng.below(60);
    c.tick(now);
    if (!bounded(c)) ++out_of_bounds;
    if (cap.lines.size() > 64) cap.clear();
  }
  CHECK_EQ(out_of_bounds, 0u);
  if (proto == lp::PROTO_FRAMED) {
    // Garbage only ever precedes a '$', which restarts the frame: every valid frame is accepted.
    CHECK_EQ(c.stats().values, sent_values);
  } else {
    CHECK(c.stats().values > sent_values / 4);
  }
}

}  // namespace

TEST(fuzz_framed_random_bytes) { fuzz_random_bytes(lp::PROTO_FRAMED, 0x1a2b3c4d5e6fULL); }
TEST(fuzz_paper_random_bytes) { fuzz_random_bytes(lp::PROTO_PAPER, 0x5eed5eedULL); }
TEST(fuzz_framed_valid_frames_in_garbage) { fuzz_valid_frames(lp::PROTO_FRAMED, 42); }
TEST(fuzz_paper_valid_frames_in_garbage) { fuzz_valid_frames(lp::PROTO_PAPER, 43); }

TEST(fuzz_reverse_mode_bounded) {
  // With reverse allowed the PWM may go negative, but never beyond +-pwm_max.
  lp::Settings s = lp::default_settings();
  s.allow_reverse = true;
  lp::Controller c;
  Capture cap;
  c.begin(lp::PROTO_FRAMED, 0, &Capture::write, &cap, s);
  Rng rng(7);
  uint32_t now = 0;
  size_t bad = 0;
  for (unsigned i = 0; i < 20000; ++i) {
    send(c, value_frame(i, rng.below(100)), now);
    now += 20;
    c.tick(now);
    const lp::MotorOutput m = c.motors();
    if (m.left < -s.pwm_max || m.left > s.pwm_max || m.right < -s.pwm_max || m.right > s.pwm_max) ++bad;
  }
  CHECK_EQ(bad, 0u);
}
