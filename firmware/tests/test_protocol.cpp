// Parser tests for both wire formats, byte by byte (firmware/PROTOCOL.md).
#include "test_framework.h"
#include "test_util.h"

using namespace lptest;

namespace {

// Feeds a frame and checks nothing happens before its last byte, then returns the last byte's event.
lp::Event feed_frame_strictly(lp::Parser& p, const std::string& frame) {
  for (size_t i = 0; i + 1 < frame.size(); ++i) {
    const lp::Event e = p.feed(static_cast<uint8_t>(frame[i]));
    CHECK_EQ(e.kind, lp::EV_NONE);  // never acts on a half frame
  }
  return p.feed(static_cast<uint8_t>(frame.back()));
}

}  // namespace

TEST(crc_check_value) {
  CHECK_EQ(crc_of("123456789"), 0x29B1u);
  CHECK_EQ(crc_of("0750"), 0x242Fu);  // PROTOCOL.md's worked example
  CHECK_EQ(value_frame(7, 50), std::string("$0750242F\n"));
}

TEST(framed_every_value_0_to_99) {
  lp::Parser p(lp::PROTO_FRAMED);
  for (unsigned v = 0; v <= 99; ++v) {
    const lp::Event e = feed_frame_strictly(p, value_frame(v, v));
    CHECK_EQ(e.kind, lp::EV_VALUE);
    CHECK_EQ(e.value, v);
    CHECK_EQ(e.seq, v);
  }
  CHECK_EQ(p.stats().values, 100u);
  CHECK_EQ(p.stats().crc_errors, 0u);
  CHECK_EQ(p.stats().discards, 0u);
  CHECK_EQ(p.stats().lost, 0u);
}

TEST(framed_boundaries_00_01_99) {
  lp::Parser p(lp::PROTO_FRAMED);
  CHECK_EQ(feed_frame_strictly(p, value_frame(0, 0)).value, 0u);
  CHECK_EQ(feed_frame_strictly(p, value_frame(1, 1)).value, 1u);
  CHECK_EQ(feed_frame_strictly(p, value_frame(2, 99)).value, 99u);
  CHECK_EQ(p.stats().values, 3u);
}

TEST(framed_three_digit_value_rejected) {
  lp::Parser p(lp::PROTO_FRAMED);
  // "100" in the value field: the frame is one byte too long, so offset 9 is not the terminator.
  const std::string body = "07100";
  const std::string frame = "$" + body + hex4(crc_of(body)) + "\n";
  auto ev = feed_all(p, frame);
  CHECK_EQ(p.stats().values, 0u);
  CHECK_EQ(p.stats().discards, 1u);
  // ...and the receiver recovers on the next '$'.
  ev = feed_all(p, value_frame(8, 42));
  CHECK_EQ(ev.size(), 1u);
  CHECK_EQ(ev[0].kind, lp::EV_VALUE);
  CHECK_EQ(ev[0].value, 42u);
}

TEST(framed_non_decimal_value_rejected) {
  lp::Parser p(lp::PROTO_FRAMED);
  const std::string body = "07A0";  // hex digit where a decimal digit must be
  feed_all(p, "$" + body + hex4(crc_of(body)) + "\n");
  CHECK_EQ(p.stats().values, 0u);
  CHECK_EQ(p.stats().discards, 1u);
}

TEST(framed_lower_case_hex_rejected) {
  lp::Parser p(lp::PROTO_FRAMED);
  std::string f = value_frame(0xAB, 50);
  for (char& c : f) {
    if (c >= 'A' && c <= 'F') c = static_cast<char>(c - 'A' + 'a');
  }
  feed_all(p, f);
  CHECK_EQ(p.stats().values, 0u);
}

TEST(framed_bad_crc_counted_not_acted_on) {
  lp::Parser p(lp::PROTO_FRAMED);
  std::string f = value_frame(3, 30);
  f[6] = f[6] == '0' ? '1' : '0';  // corrupt one CRC digit
  const lp::Event e = feed_frame_strictly(p, f);
  CHECK_EQ(e.kind, lp::EV_BAD_CRC);
  CHECK(!e.config);
  f = value_frame(3, 30);
  f[4] = f[4] == '0' ? '1' : '0';  // corrupt the value instead
  CHECK_EQ(feed_frame_strictly(p, f).kind, lp::EV_BAD_CRC);
  CHECK_EQ(p.stats().crc_errors, 2u);
  CHECK_EQ(p.stats().values, 0u);
  CHECK_EQ(feed_frame_strictly(p, value_frame(4, 30)).kind, lp::EV_VALUE);
}

TEST(framed_half_frame_then_new_start) {
  lp::Parser p(lp::PROTO_FRAMED);
  const std::string whole = value_frame(5, 60);
  const std::string half = whole.substr(0, 5);
  auto ev = feed_all(p, half);
  CHECK(ev.empty());  // nothing acted on
  ev = feed_all(p, whole);  // its '$' discards the half frame
  CHECK_EQ(ev.size(), 2u);
  CHECK_EQ(ev[0].kind, lp::EV_DISCARD);
  CHECK_EQ(ev[1].kind, lp::EV_VALUE);
  CHECK_EQ(ev[1].value, 60u);
  CHECK_EQ(p.stats().discards, 1u);
}

TEST(framed_half_frame_then_terminator) {
  lp::Parser p(lp::PROTO_FRAMED);
  auto ev = feed_all(p, value_frame(5, 60).substr(0, 7) + "\n");
  CHECK_EQ(ev.size(), 1u);
  CHECK_EQ(ev[0].kind, lp::EV_DISCARD);
  CHECK_EQ(p.stats().values, 0u);
}

TEST(framed_split_and_merged_frames) {
  lp::Parser p(lp::PROTO_FRAMED);
  // Several frames in one burst, with no gap.
  const std::string burst = value_frame(1, 10) + value_frame(2, 20) + value_frame(3, 30);
  auto ev = feed_all(p, burst);
  CHECK_EQ(ev.size(), 3u);
  for (size_t i = 0; i < ev.size(); ++i) CHECK_EQ(ev[i].value, 10u * (i + 1));
  // A frame split over separate reads is just bytes over time: same result.
  const std::string f = value_frame(4, 44);
  CHECK(feed_all(p, f.substr(0, 3)).empty());
  CHECK(feed_all(p, f.substr(3, 4)).empty());
  ev = feed_all(p, f.substr(7));
  CHECK_EQ(ev.size(), 1u);
  CHECK_EQ(ev[0].value, 44u);
}

TEST(framed_garbage_between_frames) {
  lp::Parser p(lp::PROTO_FRAMED);
  const std::string junk = std::string("hello\x00\xff\r\n 1234 \x7f", 17);
  auto ev = feed_all(p, junk + value_frame(1, 11) + junk + "\n\n" + value_frame(2, 22) + junk);
  unsigned values = 0;
  for (const auto& e : ev) {
    if (e.kind == lp::EV_VALUE) ++values;
  }
  CHECK_EQ(values, 2u);
  CHECK(p.stats().skipped > 0u);
}

TEST(framed_garbage_inside_frame_resyncs_on_dollar_only) {
  lp::Parser p(lp::PROTO_FRAMED);
  // A bad byte mid-frame drops the frame; the rest of it (digits) must not be taken as a new frame.
  const std::string f = value_frame(9, 77);
  auto ev = feed_all(p, f.substr(0, 3) + "x" + f.substr(3));
  CHECK_EQ(p.stats().values, 0u);
  CHECK_EQ(p.stats().discards, 1u);
  ev = feed_all(p, f);
  CHECK_EQ(p.stats().values, 1u);
}

TEST(framed_terminator_alone) {
  lp::Parser p(lp::PROTO_FRAMED);
  CHECK(feed_all(p, "\n\n\n").empty());
  CHECK_EQ(p.stats().values, 0u);
  CHECK_EQ(p.stats().discards, 0u);
  CHECK_EQ(feed_all(p, "$\n").size(), 1u);  // start then terminator: a discarded half frame
  CHECK_EQ(p.stats().discards, 1u);
}

TEST(framed_sequence_gaps_counted) {
  lp::Parser p(lp::PROTO_FRAMED);
  feed_all(p, value_frame(1, 50) + value_frame(2, 50) + value_frame(5, 50));
  CHECK_EQ(p.stats().lost, 2u);
  feed_all(p, value_frame(5, 50) + value_frame(4, 50));  // repeat and step back: applied, not "lost"
  CHECK_EQ(p.stats().lost, 2u);
  CHECK_EQ(p.stats().values, 5u);
  feed_all(p, value_frame(0x7F, 50) + value_frame(0xFF, 50));  // forward jumps of 122 and 127
  CHECK_EQ(p.stats().lost, 2u + 122u + 127u);
  feed_all(p, value_frame(0x00, 50));  // the wrap 255 -> 0 is not a gap
  CHECK_EQ(p.stats().lost, 251u);
  feed_all(p, value_frame(0x90, 50));  // a jump of 128 or more reads as reordering: not counted
  CHECK_EQ(p.stats().lost, 251u);
}

TEST(framed_config_frames) {
  lp::Parser p(lp::PROTO_FRAMED);
  lp::Event e = feed_frame_strictly(p, config_frame(8, 'P', "1.25"));
  CHECK_EQ(config_frame(8, 'P', "1.25"), std::string("!08P1.255D24\n"));
  CHECK_EQ(e.kind, lp::EV_CONFIG);
  CHECK_EQ(e.key, 'P');
  CHECK_NEAR(e.number, 1.25, 1e-6);
  CHECK_EQ(std::string(e.text, e.text_len), std::string("1.25"));
  e = feed_frame_strictly(p, config_frame(9, 'I', "-0.5"));
  CHECK_EQ(e.kind, lp::EV_CONFIG);
  CHECK_NEAR(e.number, -0.5, 1e-6);
  e = feed_frame_strictly(p, config_frame(10, 'B', "100"));
  CHECK_NEAR(e.number, 100.0, 1e-6);
  e = feed_frame_strictly(p, config_frame(11, 'T', "1234567890"));  // 10 chars: the maximum
  CHECK_EQ(e.kind, lp::EV_CONFIG);
  CHECK_EQ(p.stats().configs, 4u);
  CHECK_EQ(p.stats().values, 0u);
}

TEST(framed_config_syntax_and_length) {
  lp::Parser p(lp::PROTO_FRAMED);
  const char* bad[] = {"1.", ".5", "-", "1-2", "1..2", "--1", "1.2.3", "A"};
  for (const char* b : bad) {
    const lp::Event e = feed_frame_strictly(p, config_frame(1, 'P', b));
    CHECK_EQ(e.kind, lp::EV_CONFIG_SYNTAX);
  }
  // 11 value characters: too long, dropped byte-wise before any CRC check.
  feed_all(p, config_frame(1, 'P', "12345678901"));
  CHECK_EQ(p.stats().discards, 1u);
  // No value at all: "!01P" + CRC
  feed_all(p, config_frame(1, 'P', ""));
  CHECK_EQ(p.stats().discards, 2u);
  // Lower-case key is not a key.
  feed_all(p, config_frame(1, 'p', "1"));
  CHECK_EQ(p.stats().discards, 3u);
}

TEST(framed_config_bad_crc) {
  lp::Parser p(lp::PROTO_FRAMED);
  std::string f = config_frame(2, 'D', "0.1");
  f[f.size() - 2] = f[f.size() - 2] == '0' ? '1' : '0';
  const lp::Event e = feed_frame_strictly(p, f);
  CHECK_EQ(e.kind, lp::EV_BAD_CRC);
  CHECK(e.config);
  CHECK_EQ(p.stats().crc_errors, 1u);
  CHECK_EQ(p.stats().configs, 0u);
}

TEST(framed_value_then_config_merged) {
  lp::Parser p(lp::PROTO_FRAMED);
  auto ev = feed_all(p, value_frame(1, 50) + config_frame(2, 'M', "180") + value_frame(3, 40));
  CHECK_EQ(ev.size(), 3u);
  CHECK_EQ(ev[0].kind, lp::EV_VALUE);
  CHECK_EQ(ev[1].kind, lp::EV_CONFIG);
  CHECK_EQ(ev[2].kind, lp::EV_VALUE);
  CHECK_EQ(p.stats().lost, 0u);  // one sequence counter for both frame kinds
}

TEST(paper_every_value_0_to_99) {
  lp::Parser p(lp::PROTO_PAPER);
  for (unsigned v = 0; v <= 99; ++v) {
    const lp::Event e = feed_frame_strictly(p, paper_frame(v));
    CHECK_EQ(e.kind, lp::EV_VALUE);
    CHECK_EQ(e.value, v);
  }
  CHECK_EQ(p.stats().values, 100u);
}

TEST(paper_boundaries_and_rejects) {
  lp::Parser p(lp::PROTO_PAPER);
  CHECK_EQ(feed_frame_strictly(p, "00\n").value, 0u);
  CHECK_EQ(feed_frame_strictly(p, "01\n").value, 1u);
  CHECK_EQ(feed_frame_strictly(p, "99\n").value, 99u);
  // One digit: rejected, and already at a boundary, so the next frame is accepted.
  auto ev = feed_all(p, "5\n");
  CHECK_EQ(ev.size(), 1u);
  CHECK_EQ(ev[0].kind, lp::EV_DISCARD);
  CHECK_EQ(feed_frame_strictly(p, "55\n").value, 55u);
  // Three digits ("100"): the third digit drops the value and waits for the terminator.
  ev = feed_all(p, "100\n");
  CHECK_EQ(ev.size(), 1u);
  CHECK_EQ(ev[0].kind, lp::EV_DISCARD);
  CHECK_EQ(feed_frame_strictly(p, "42\n").value, 42u);
  CHECK_EQ(p.stats().values, 5u);
}

TEST(paper_resync_waits_for_terminator) {
  lp::Parser p(lp::PROTO_PAPER);
  // After a stray byte the digits before the next terminator are not trusted.
  auto ev = feed_all(p, "x42\n");
  CHECK_EQ(p.stats().values, 0u);
  ev = feed_all(p, "42\n");
  CHECK_EQ(ev.size(), 1u);
  CHECK_EQ(ev[0].value, 42u);
  // A stray byte mid-value.
  feed_all(p, "4x2\n17\n");
  CHECK_EQ(p.stats().values, 2u);
  // CR LF is not the paper terminator: "50\r\n" is rejected, the next frame is fine.
  feed_all(p, "50\r\n33\n");
  CHECK_EQ(p.stats().values, 3u);
}

TEST(paper_terminator_alone_and_framed_bytes) {
  lp::Parser p(lp::PROTO_PAPER);
  CHECK(feed_all(p, "\n\n").empty());
  // A framed frame on a paper receiver: never a value.
  feed_all(p, value_frame(7, 50) + config_frame(8, 'P', "1"));
  CHECK_EQ(p.stats().values, 0u);
  CHECK_EQ(p.stats().configs, 0u);
}

TEST(paper_split_and_merged) {
  lp::Parser p(lp::PROTO_PAPER);
  auto ev = feed_all(p, "10\n20\n30\n");
  CHECK_EQ(ev.size(), 3u);
  CHECK(feed_all(p, "6").empty());
  ev = feed_all(p, "6\n");
  CHECK_EQ(ev.size(), 1u);
  CHECK_EQ(ev[0].value, 66u);
}

TEST(parse_number_grammar) {
  float v = 0;
  CHECK(lp::parse_number("0", 1, &v));
  CHECK_NEAR(v, 0.0, 0);
  CHECK(lp::parse_number("-12.5", 5, &v));
  CHECK_NEAR(v, -12.5, 1e-6);
  CHECK(lp::parse_number("007", 3, &v));
  CHECK_NEAR(v, 7.0, 0);
  CHECK(!lp::parse_number("", 0, &v));
  CHECK(!lp::parse_number("1e3", 3, &v));
}
