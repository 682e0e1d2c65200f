/*
 * lanepilot wire protocol receiver (Pi -> Arduino), both formats of firmware/PROTOCOL.md.
 *
 * Plain C++ (no Arduino headers, no heap, no STL) so the same code runs on the Uno and in host tests.
 * The parser is fed one byte at a time and reports at most one event per byte; it never acts on a half
 * frame: a value or config event is produced only when the terminator arrives and every rule held.
 */
#ifndef LP_PROTOCOL_H
#define LP_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "lp_config.h"

/* The frame terminator, shared with stages/serial/protocol.py (TERMINATOR). */
#define LP_TERMINATOR '\n'

namespace lp {

enum Protocol : uint8_t { PROTO_PAPER = LP_PROTO_PAPER, PROTO_FRAMED = LP_PROTO_FRAMED };

/* "paper" or "framed", as used in the ready line. */
const char* protocol_name(Protocol p);

/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final XOR. */
uint16_t crc16_ccitt_false(const uint8_t* data, size_t n, uint16_t crc = 0xFFFFu);

enum EventKind : uint8_t {
  EV_NONE = 0,        /* nothing complete yet */
  EV_VALUE,           /* a valid value frame: value 0 (stop) or 1..99 */
  EV_CONFIG,          /* a valid config frame (framed only): key, number, text */
  EV_CONFIG_SYNTAX,   /* config frame with a good CRC but a malformed number */
  EV_BAD_CRC,         /* a well-formed frame whose CRC did not match (counted) */
  EV_DISCARD          /* a partial frame was dropped (counted); the receiver resynchronises */
};

struct Event {
  EventKind kind;
  uint8_t value;     /* EV_VALUE */
  uint8_t seq;       /* EV_VALUE, EV_CONFIG*: the frame's sequence number (framed); 0 in paper */
  bool config;       /* EV_BAD_CRC: the bad frame was a config frame ('!') */
  char key;          /* EV_CONFIG*: the letter K */
  float number;      /* EV_CONFIG: the parsed value */
  const char* text;  /* EV_CONFIG*: the value's characters as received (not NUL-terminated) */
  uint8_t text_len;
};

struct ParserStats {
  uint32_t values;        /* value frames accepted (including 00) */
  uint32_t configs;       /* config frames with a good CRC (syntax errors included) */
  uint32_t crc_errors;    /* well-formed frames rejected for their CRC */
  uint32_t discards;      /* partial frames dropped by a resync */
  uint32_t skipped;       /* bytes outside any frame, ignored while waiting for a start */
  uint32_t lost;          /* framed: frames missing according to the sequence numbers */
};

class Parser {
 public:
  explicit Parser(Protocol p = PROTO_FRAMED);

  /* Back to the power-on state for format p; counters are cleared. */
  void reset(Protocol p);

  /* Feed one received byte; returns what, if anything, it completed. */
  Event feed(uint8_t b);

  Protocol protocol() const { return proto_; }
  const ParserStats& stats() const { return stats_; }

  /* Value frame: '$' S1 S0 D1 D0 C3 C2 C1 C0 '\n' (10 bytes); config frame at most 3 + 1 + 10 + 4 + 1. */
  static const uint8_t kValueFrameLen = 10;
  static const uint8_t kMaxConfigValue = 10;

 private:
  enum State : uint8_t { WAIT_START, IN_VALUE, IN_CONFIG, PAPER_DIGITS, PAPER_RESYNC };
  static const uint8_t kBufLen = 20;

  Event feed_paper(uint8_t b);
  Event feed_framed(uint8_t b);
  Event finish_value();
  Event finish_config();
  Event discard();
  void note_seq(uint8_t seq);

  Protocol proto_;
  State state_;
  uint8_t len_;       /* bytes in buf_ (framed: including the start byte; paper: digits) */
  uint8_t buf_[kBufLen];
  bool have_seq_;
  uint8_t last_seq_;
  ParserStats stats_;
};

/* Parse "-?[0-9]+(\.[0-9]+)?" of exactly n chars; false when it does not match. */
bool parse_number(const char* s, uint8_t n, float* out);

}  // namespace lp

#endif /* LP_PROTOCOL_H */
