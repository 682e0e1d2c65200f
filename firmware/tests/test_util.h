// Test-side encoders for the two wire formats (the Pi's real encoder is stages/serial/protocol.py) and
// helpers to feed byte strings through the parser or the controller.
#ifndef LP_TEST_UTIL_H
#define LP_TEST_UTIL_H

#include <cstdio>
#include <string>
#include <vector>

#include "lp_controller.h"
#include "lp_protocol.h"

namespace lptest {

inline std::string hex2(unsigned v) {
  char b[3];
  std::snprintf(b, sizeof b, "%02X", v & 0xFFu);
  return b;
}

inline std::string hex4(unsigned v) {
  char b[5];
  std::snprintf(b, sizeof b, "%04X", v & 0xFFFFu);
  return b;
}

inline unsigned crc_of(const std::string& s) {
  return lp::crc16_ccitt_false(reinterpret_cast<const uint8_t*>(s.data()), s.size());
}

inline std::string dec2(unsigned v) {
  char b[3];
  std::snprintf(b, sizeof b, "%02u", v % 100u);
  return b;
}

// '$' S1 S0 D1 D0 C3..C0 '\n'
inline std::string value_frame(unsigned seq, unsigned v) {
  const std::string body = hex2(seq) + dec2(v);
  return "$" + body + hex4(crc_of(body)) + "\n";
}

// '!' S1 S0 K <value> C3..C0 '\n'
inline std::string config_frame(unsigned seq, char key, const std::string& value) {
  const std::string body = hex2(seq) + std::string(1, key) + value;
  return "!" + body + hex4(crc_of(body)) + "\n";
}

inline std::string paper_frame(unsigned v) { return dec2(v) + "\n"; }

// Feeds all bytes; returns the events that were not EV_NONE.
inline std::vector<lp::Event> feed_all(lp::Parser& p, const std::string& bytes) {
  std::vector<lp::Event> out;
  for (unsigned char c : bytes) {
    const lp::Event e = p.feed(c);
    if (e.kind != lp::EV_NONE) out.push_back(e);
  }
  return out;
}

// Captures the controller's output lines.
struct Capture {
  std::vector<std::string> lines;
  static void write(const char* line, void* ctx) { static_cast<Capture*>(ctx)->lines.push_back(line); }
  std::string last() const { return lines.empty() ? std::string() : lines.back(); }
  void clear() { lines.clear(); }
};

inline void send(lp::Controller& c, const std::string& bytes, uint32_t now_ms) {
  for (unsigned char b : bytes) c.on_byte(b, now_ms);
}

}  // namespace lptest

#endif  // LP_TEST_UTIL_H
