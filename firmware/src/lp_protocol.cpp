#include "lp_protocol.h"

#include <string.h>

namespace lp {

namespace {

Event make_event(EventKind k) {
  Event e;
  memset(&e, 0, sizeof(e));
  e.kind = k;
  return e;
}

bool is_digit(uint8_t c) { return c >= '0' && c <= '9'; }

/* Upper-case hex only, as PROTOCOL.md specifies; returns -1 for anything else. */
int hex_val(uint8_t c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool is_hex(uint8_t c) { return hex_val(c) >= 0; }

/* A config value/CRC character: the number alphabet plus upper-case hex. */
bool is_config_tail(uint8_t c) { return is_hex(c) || c == '-' || c == '.'; }

uint16_t hex4(const uint8_t* p) {
  return (uint16_t)((hex_val(p[0]) << 12) | (hex_val(p[1]) << 8) | (hex_val(p[2]) << 4) | hex_val(p[3]));
}

}  // namespace

const char* protocol_name(Protocol p) { return p == PROTO_PAPER ? "paper" : "framed"; }

uint16_t crc16_ccitt_false(const uint8_t* data, size_t n, uint16_t crc) {
  for (size_t i = 0; i < n; ++i) {
    crc ^= (uint16_t)((uint16_t)data[i] << 8);
    for (uint8_t bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
  }
  return crc;
}

bool parse_number(const char* s, uint8_t n, float* out) {
  uint8_t i = 0;
  bool neg = false;
  if (i < n && s[i] == '-') {
    neg = true;
    ++i;
  }
  uint8_t int_digits = 0;
  float v = 0.0f;
  while (i < n && is_digit((uint8_t)s[i])) {
    v = v * 10.0f + (float)(s[i] - '0');
    ++i;
    ++int_digits;
  }
  if (int_digits == 0) return false;
  if (i < n && s[i] == '.') {
    ++i;
    uint8_t frac_digits = 0;
    float scale = 0.1f;
    while (i < n && is_digit((uint8_t)s[i])) {
      v += scale * (float)(s[i] - '0');
      scale *= 0.1f;
      ++i;
      ++frac_digits;
    }
    if (frac_digits == 0) return false;
  }
  if (i != n) return false;
  *out = neg ? -v : v;
  return true;
}

Parser::Parser(Protocol p) { reset(p); }

void Parser::reset(Protocol p) {
  proto_ = p;
  /* Paper starts synchronised: a receiver that joins mid-stream sees at most one digit before the next
   * terminator (frames are 3 bytes), and one digit is rejected, so no wrong value can be accepted. */
  state_ = (p == PROTO_PAPER) ? PAPER_DIGITS : WAIT_START;
  len_ = 0;
  have_seq_ = false;
  last_seq_ = 0;
  memset(buf_, 0, sizeof(buf_));
  memset(&stats_, 0, sizeof(stats_));
}

Event Parser::feed(uint8_t b) { return proto_ == PROTO_PAPER ? feed_paper(b) : feed_framed(b); }

Event Parser::discard() {
  ++stats_.discards;
  len_ = 0;
  state_ = (proto_ == PROTO_PAPER) ? PAPER_RESYNC : WAIT_START;
  return make_event(EV_DISCARD);
}

/* paper: D1 D0 '\n'. Exactly two digits then the terminator; anything else drops the partial value and
 * waits for the next terminator before accepting digits again. */
Event Parser::feed_paper(uint8_t b) {
  if (state_ == PAPER_RESYNC) {
    if (b == LP_TERMINATOR) {
      state_ = PAPER_DIGITS;
      len_ = 0;
    } else {
      ++stats_.skipped;
    }
    return make_event(EV_NONE);
  }
  if (is_digit(b)) {
    if (len_ >= 2) return discard(); /* a third digit: "100"-style input */
    buf_[len_++] = b;
    return make_event(EV_NONE);
  }
  if (b == LP_TERMINATOR) {
    if (len_ == 0) return make_event(EV_NONE); /* the terminator alone: nothing to act on */
    if (len_ != 2) {
      /* One digit then the terminator: reject. We are already at a frame boundary, so no resync wait. */
      ++stats_.discards;
      len_ = 0;
      return make_event(EV_DISCARD);
    }
    Event e = make_event(EV_VALUE);
    e.value = (uint8_t)((buf_[0] - '0') * 10 + (buf_[1] - '0'));
    len_ = 0;
    ++stats_.values;
    return e;
  }
  /* Any other byte, even between frames, means the next digits cannot be trusted: resync. */
  return discard();
}

Event Parser::feed_framed(uint8_t b) {
  /* A start byte always begins a new frame, discarding any partial one. */
  if (b == '$' || b == '!') {
    Event e = make_event(EV_NONE);
    if (state_ != WAIT_START) e = discard();
    state_ = (b == '$') ? IN_VALUE : IN_CONFIG;
    buf_[0] = b;
    len_ = 1;
    return e;
  }
  switch (state_) {
    case IN_VALUE: {
      const uint8_t off = len_;
      if (off == kValueFrameLen - 1) {
        if (b != LP_TERMINATOR) return discard();
        return finish_value();
      }
      bool ok;
      if (off == 1 || off == 2) {
        ok = is_hex(b);
      } else if (off == 3 || off == 4) {
        ok = is_digit(b);
      } else {
        ok = is_hex(b); /* 5..8: CRC */
      }
      if (!ok) return discard();
      buf_[len_++] = b;
      return make_event(EV_NONE);
    }
    case IN_CONFIG: {
      const uint8_t off = len_;
      if (b == LP_TERMINATOR) {
        /* Need S1 S0 K, at least one value char and four CRC chars. */
        if (off < 4 + 1 + 4) return discard();
        return finish_config();
      }
      bool ok;
      if (off == 1 || off == 2) {
        ok = is_hex(b);
      } else if (off == 3) {
        ok = (b >= 'A' && b <= 'Z');
      } else {
        ok = (off < 4 + kMaxConfigValue + 4) && is_config_tail(b);
      }
      if (!ok) return discard();
      buf_[len_++] = b;
      return make_event(EV_NONE);
    }
    default:
      if (b != LP_TERMINATOR) ++stats_.skipped;
      return make_event(EV_NONE);
  }
}

void Parser::note_seq(uint8_t seq) {
  if (have_seq_) {
    const uint8_t gap = (uint8_t)(seq - last_seq_ - 1u);
    /* Forward jumps are losses; a repeat or a step back (gap >= 128) is reordering, not counted. */
    if (gap != 0 && gap < 128) stats_.lost += gap;
  }
  have_seq_ = true;
  last_seq_ = seq;
}

Event Parser::finish_value() {
  state_ = WAIT_START;
  len_ = 0;
  const uint16_t want = hex4(&buf_[5]);
  const uint16_t got = crc16_ccitt_false(&buf_[1], 4);
  if (want != got) {
    ++stats_.crc_errors;
    return make_event(EV_BAD_CRC);
  }
  Event e = make_event(EV_VALUE);
  e.seq = (uint8_t)((hex_val(buf_[1]) << 4) | hex_val(buf_[2]));
  e.value = (uint8_t)((buf_[3] - '0') * 10 + (buf_[4] - '0'));
  note_seq(e.seq);
  ++stats_.values;
  return e;
}

Event Parser::finish_config() {
  const uint8_t n = len_;
  state_ = WAIT_START;
  len_ = 0;
  const uint8_t crc_at = (uint8_t)(n - 4);
  for (uint8_t i = crc_at; i < n; ++i) {
    if (!is_hex(buf_[i])) {
      ++stats_.discards;
      return make_event(EV_DISCARD);
    }
  }
  const uint16_t want = hex4(&buf_[crc_at]);
  const uint16_t got = crc16_ccitt_false(&buf_[1], (size_t)(crc_at - 1));
  if (want != got) {
    ++stats_.crc_errors;
    Event e = make_event(EV_BAD_CRC);
    e.config = true;
    return e;
  }
  ++stats_.configs;
  const uint8_t seq = (uint8_t)((hex_val(buf_[1]) << 4) | hex_val(buf_[2]));
  note_seq(seq);
  Event e = make_event(EV_CONFIG);
  e.seq = seq;
  e.key = (char)buf_[3];
  e.text = (const char*)&buf_[4];
  e.text_len = (uint8_t)(crc_at - 4);
  if (e.text_len > kMaxConfigValue || !parse_number(e.text, e.text_len, &e.number)) {
    e.kind = EV_CONFIG_SYNTAX;
  }
  return e;
}

}  // namespace lp
