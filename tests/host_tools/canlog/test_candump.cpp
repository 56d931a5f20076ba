// The candump -L reader: every form can-utils and python-can write is read
// exactly, every malformed line is refused with the reason and where, and
// what format_candump_line writes reads back bit for bit.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "candump.hpp"

using rlg::host::CandumpEntry;
using rlg::host::CandumpError;
using rlg::host::CandumpReader;
using rlg::host::parse_candump_line;
namespace can = rlg::fw::can;

namespace {

CandumpEntry parse_ok(const std::string& line) {
  CandumpEntry e;
  std::string why;
  EXPECT_TRUE(parse_candump_line(line, e, why)) << line << ": " << why;
  return e;
}

std::string parse_error(const std::string& line) {
  CandumpEntry e;
  std::string why;
  EXPECT_FALSE(parse_candump_line(line, e, why)) << line << " was accepted";
  return why;
}

std::string data_hex(const can::Frame& f) {
  static const char* hex = "0123456789ABCDEF";
  std::string s;
  for (int i = 0; i < f.len; ++i) {
    s += hex[f.data[i] >> 4];
    s += hex[f.data[i] & 0xF];
  }
  return s;
}

}  // namespace

TEST(CandumpLine, ClassicStandardFrame) {
  const CandumpEntry e = parse_ok("(1436509053.650713) vcan0 110#0011223344556677");
  EXPECT_EQ(e.time_us, 1'436'509'053'650'713ULL);
  EXPECT_EQ(e.iface, "vcan0");
  EXPECT_EQ(e.frame.id, 0x110u);
  EXPECT_EQ(e.frame.len, 8);
  EXPECT_EQ(e.frame.flags, 0);
  EXPECT_EQ(data_hex(e.frame), "0011223344556677");
  EXPECT_FALSE(e.error_frame);
  EXPECT_EQ(e.direction, 0);
}

TEST(CandumpLine, EveryFormCanUtilsAndPythonCanWrite) {
  // candump pads seconds to 10 digits; python-can writes "%f".
  EXPECT_EQ(parse_ok("(0000000012.000034) can0 7FF#").time_us, 12'000'034u);
  EXPECT_EQ(parse_ok("(0000000012.000034) can0 7FF#").frame.len, 0);
  EXPECT_EQ(parse_ok("(1.5) c 123#AA").time_us, 1'500'000u) << "fewer than 6 fraction digits";
  EXPECT_EQ(parse_ok("(1.123456789) c 123#AA").time_us, 1'123'456u) << "nanoseconds truncated to microseconds";
  // Extended id: 8 digits.
  CandumpEntry e = parse_ok("(0.000000) can0 1ABCDEF0#01");
  EXPECT_EQ(e.frame.id, 0x1ABCDEF0u);
  EXPECT_EQ(e.frame.flags, can::kFlagEff);
  e = parse_ok("(0.000000) can0 00000110#01");
  EXPECT_EQ(e.frame.id, 0x110u) << "a small id with 8 digits is an extended frame";
  EXPECT_EQ(e.frame.flags, can::kFlagEff);
  // Remote requests, with and without a length.
  e = parse_ok("(0.000000) can0 123#R");
  EXPECT_EQ(e.frame.flags, can::kFlagRtr);
  EXPECT_EQ(e.frame.len, 0);
  e = parse_ok("(0.000000) can0 123#r5");
  EXPECT_EQ(e.frame.len, 5);
  e = parse_ok("(0.000000) can0 12345678#R8");
  EXPECT_EQ(e.frame.flags, can::kFlagRtr | can::kFlagEff);
  EXPECT_EQ(e.frame.len, 8);
  // CAN FD with flags: 1 BRS, 2 ESI, 0 none.
  e = parse_ok("(0.000000) can0 120##1" + std::string(96, 'A'));
  EXPECT_EQ(e.frame.len, 48);
  EXPECT_EQ(e.frame.flags, can::kFlagFd | can::kFlagBrs);
  EXPECT_EQ(e.fd_flags, 1);
  e = parse_ok("(0.000000) can0 120##2");
  EXPECT_EQ(e.frame.len, 0);
  EXPECT_EQ(e.frame.flags, can::kFlagFd | can::kFlagEsi);
  EXPECT_EQ(e.fd_flags, 2);
  e = parse_ok("(0.000000) can0 1FFFFFFF##0" + std::string(128, 'f'));
  EXPECT_EQ(e.frame.len, 64);
  EXPECT_EQ(e.frame.data[63], 0xFF);
  EXPECT_EQ(e.frame.flags, can::kFlagFd | can::kFlagEff);
  // Separators, lower-case hex, len8_dlc, direction marker, CRLF, tabs.
  e = parse_ok("(0.000000) can0 123#11.22.33.aa");
  EXPECT_EQ(data_hex(e.frame), "112233AA");
  e = parse_ok("(0.000000) can0 123#1122334455667788_C");
  EXPECT_EQ(e.frame.len, 8);
  e = parse_ok("(0.000000) can0 123#11 R");
  EXPECT_EQ(e.direction, 'R');
  e = parse_ok("(0.000000) can0 123#11 T\r");
  EXPECT_EQ(e.direction, 'T');
  e = parse_ok("  (0.000001)\tcan0\t123#11  ");
  EXPECT_EQ(e.time_us, 1u);
  // Error frames: CAN_ERR_FLAG in an 8-digit id.
  e = parse_ok("(0.000000) can0 20000080#0000000000000000");
  EXPECT_TRUE(e.error_frame);
  EXPECT_EQ(e.frame.id, 0x20000080u);
  EXPECT_EQ(e.frame.len, 8);
}

TEST(CandumpLine, MalformedLinesNameTheReasonAndColumn) {
  struct Case {
    const char* line;
    const char* says;
  };
  const Case cases[] = {
      {"", "expected the timestamp \"(seconds.microseconds)\" at column 1, found the end of the line"},
      {"vcan0 110#00", "expected the timestamp \"(seconds.microseconds)\" at column 1, found 'v'"},
      {"(x) can0 110#00", "no seconds in the timestamp at column 2"},
      {"(12) can0 110#00", "expected '.' in the timestamp at column 4, found ')'"},
      {"(12.) can0 110#00", "no fraction digits in the timestamp at column 5"},
      {"(12.0000000001) can0 110#00", "more than 9 fraction digits"},
      {"(12.5 can0 110#00", "expected ')' closing the timestamp at column 6"},
      {"(99999999999999999999.0) can0 110#00", "timestamp seconds at column 15 are too large"},
      {"(1.0)can0 110#00", "expected a space and the interface name"},
      {"(1.0) can0", "no frame after the interface name"},
      {"(1.0) can0 ", "no frame after the interface name"},
      {"(1.0) can0 11000", "no '#' in the frame \"11000\" at column 12"},
      {"(1.0) can0 1100#00", "identifier \"1100\" at column 12 has 4 digits; candump writes 3 hex digits (11-bit) or 8"},
      {"(1.0) can0 #00", "identifier \"\" at column 12 has 0 digits"},
      {"(1.0) can0 1G0#00", "'G' at column 13 is not a hex digit of the identifier"},
      {"(1.0) can0 800#00", "standard identifier \"800\" at column 12 is beyond 11 bits"},
      {"(1.0) can0 40000000#00", "extended identifier \"40000000\" at column 12 is beyond 29 bits"},
      {"(1.0) can0 60000000#00", "error frame identifier \"60000000\" at column 12 has the EFF or RTR flag bits set"},
      {"(1.0) can0 110#0", "odd number of hex digits in the data (a byte is two digits) at column 16"},
      {"(1.0) can0 110#0X", "'X' at column 17 is not a hex digit of the data"},
      {"(1.0) can0 110#X0", "'X' at column 16 is not a hex digit of the data"},
      {"(1.0) can0 110#001122334455667788", "more than 8 data bytes: classic CAN carries at most 8"},
      {"(1.0) can0 110#.00", "misplaced '.' separator in the data at column 16"},
      {"(1.0) can0 110#00..11", "misplaced '.' separator"},
      {"(1.0) can0 110#00.", "misplaced '.' separator"},
      {"(1.0) can0 110#R9", "remote request length \"9\" at column 17 is not one digit 0..8"},
      {"(1.0) can0 110#R12", "remote request length \"12\""},
      {"(1.0) can0 110##", "a CAN FD frame needs a flags digit after \"##\""},
      {"(1.0) can0 110##G00", "CAN FD flags 'G' at column 17 is not a hex digit"},
      {"(1.0) can0 110##1001122334455667788", "9 data bytes is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)"},
      {"(1.0) can0 110##1R0", "'R' at column 18 is not a hex digit of the data"},
      {"(1.0) can0 20000080#R", "an error frame cannot be a remote request"},
      {"(1.0) can0 20000080##100", "an error frame cannot be a CAN FD frame"},
      {"(1.0) can0 110#00112233_9", "raw DLC \"9\" at column 24 is not one hex digit 9..F after 8 data bytes"},
      {"(1.0) can0 110#0011223344556677_5", "raw DLC \"5\""},
      {"(1.0) can0 110#00 extra", "unexpected text \"extra\" after the frame at column 19"},
      {"(1.0) can0 110#00 R T", "unexpected text \"T\" after the frame at column 21"},
      {"(1.0) ca\x01n0 110#00", "character \\x01 at column 9 in the interface name"},
  };
  for (const Case& c : cases) {
    const std::string why = parse_error(c.line);
    EXPECT_NE(why.find(c.says), std::string::npos) << "line: " << c.line << "\n  said: " << why << "\n  want: " << c.says;
  }
  EXPECT_NE(parse_error("(1.0) can0 110#" + std::string(600, '0')).find("characters long; no candump line is longer than 512"),
            std::string::npos);
}

TEST(CandumpLine, WhatFormatCandumpLineWritesReadsBackBitExact) {
  std::mt19937_64 rng(17);
  const std::uint8_t fd_lengths[] = {0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64};
  for (int i = 0; i < 20000; ++i) {
    can::Frame f;
    const int kind = static_cast<int>(rng() % 4);
    const bool eff = (rng() & 1) != 0;
    f.flags = eff ? can::kFlagEff : 0;
    f.id = static_cast<std::uint32_t>(rng()) & (eff ? 0x1FFFFFFFU : 0x7FFU);
    if (kind == 0 || kind == 1) {
      f.len = static_cast<std::uint8_t>(rng() % 9);
    } else if (kind == 2) {
      f.flags |= can::kFlagFd | ((rng() & 1) != 0 ? can::kFlagBrs : 0) | ((rng() & 1) != 0 ? can::kFlagEsi : 0);
      f.len = fd_lengths[rng() % std::size(fd_lengths)];
    } else {
      f.flags |= can::kFlagRtr;
      f.len = static_cast<std::uint8_t>(rng() % 9);  // "R" and the length digit when not 0
    }
    if ((f.flags & can::kFlagRtr) == 0) {
      for (int k = 0; k < f.len; ++k) f.data[k] = static_cast<std::uint8_t>(rng());
    }
    const std::uint64_t t = rng() % 4'000'000'000'000'000ULL;
    const std::string line = rlg::host::candump_line(f, t, "can" + std::to_string(i % 3));
    CandumpEntry e;
    std::string why;
    ASSERT_TRUE(parse_candump_line(line, e, why)) << line << ": " << why;
    ASSERT_EQ(e.time_us, t) << line;
    ASSERT_EQ(e.frame.id, f.id) << line;
    ASSERT_EQ(e.frame.len, f.len) << line;
    ASSERT_EQ(e.frame.flags, f.flags) << line;
    for (int k = 0; k < f.len; ++k) ASSERT_EQ(e.frame.data[k], f.data[k]) << line;
    ASSERT_EQ(rlg::host::candump_line(e.frame, e.time_us, e.iface), line) << "the line is canonical";
  }
}

TEST(CandumpReader, NamesTheFileAndLineOfAMalformedLine) {
  std::istringstream in(
      "(1.000000) can0 110#00\n"
      "\n"
      "(1.000100) can0 111#01\r\n"
      "(1.000200) can0 112#0G\n"
      "(1.000300) can0 113#03\n");
  CandumpReader r(in, "bus.log");
  CandumpEntry e;
  ASSERT_TRUE(r.next(e));
  EXPECT_EQ(e.frame.id, 0x110u);
  ASSERT_TRUE(r.next(e)) << "the empty line is skipped";
  EXPECT_EQ(e.frame.id, 0x111u);
  EXPECT_EQ(r.line(), 3u);
  try {
    r.next(e);
    FAIL() << "line 4 was accepted";
  } catch (const CandumpError& err) {
    EXPECT_STREQ(err.what(), "bus.log:4: 'G' at column 22 is not a hex digit of the data");
  }
  ASSERT_TRUE(r.next(e)) << "reading can go on after an error";
  EXPECT_EQ(e.frame.id, 0x113u);
  EXPECT_FALSE(r.next(e));
  EXPECT_FALSE(r.next(e));
}

TEST(CandumpReader, LastLineWithoutNewlineAndEmptyInput) {
  std::istringstream in("(1.000000) can0 110#00\n(2.000000) can0 110#01");
  CandumpReader r(in, "x");
  CandumpEntry e;
  ASSERT_TRUE(r.next(e));
  ASSERT_TRUE(r.next(e));
  EXPECT_EQ(e.time_us, 2'000'000u);
  EXPECT_FALSE(r.next(e));
  std::istringstream empty("");
  CandumpReader r2(empty, "y");
  EXPECT_FALSE(r2.next(e));
}

TEST(CandumpReader, BinaryGarbageAndEndlessLinesAreRefusedNotRead) {
  std::string garbage(1 << 20, '\0');  // a megabyte without a newline
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>((i * 7919) & 0xFF ? (i * 7919) & 0xFF : 1);
  for (char& c : garbage) {
    if (c == '\n') c = 'x';
  }
  std::istringstream in(garbage + "\n(1.000000) can0 110#00\n");
  CandumpReader r(in, "capture.bin");
  CandumpEntry e;
  try {
    r.next(e);
    FAIL() << "accepted";
  } catch (const CandumpError& err) {
    EXPECT_STREQ(err.what(), "capture.bin:1: line is longer than 512 characters (not a candump log?)");
  }
  ASSERT_TRUE(r.next(e)) << "the next line is read after the long one";
  EXPECT_EQ(r.line(), 2u);
  std::istringstream nul(std::string("(1.0) can0 110#00\0\n", 20));
  CandumpReader r3(nul, "nul.log");
  EXPECT_THROW(r3.next(e), CandumpError);
}

TEST(CandumpReader, MissingFile) {
  try {
    CandumpReader r(std::filesystem::path("/nonexistent/bus.log"));
    FAIL();
  } catch (const CandumpError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/bus.log: cannot open the candump log: No such file or directory");
    EXPECT_EQ(e.line(), 0u) << "not a line's fault";
  }
  try {
    CandumpReader r(std::filesystem::temp_directory_path());
    FAIL() << "a folder was opened as a log";
  } catch (const CandumpError& e) {
    EXPECT_NE(std::string(e.what()).find(": is a folder, not a candump log"), std::string::npos) << e.what();
  }
}

// The file reader (read(2), what rlg-canlog --log uses) gives what the stream
// reader gives: the same entries, the same refusals with line() and reason(),
// a 1 MB line refused at 512 characters and skipped, a last line without a
// newline read, and reading going on after every refusal.
TEST(CandumpReader, TheFileReaderSkipsWhatTheStreamReaderSkips) {
  std::string text = "(1.000000) can0 110#00\n\n(1.000100) can0 111#01\r\n(1.000200) can0 112#0G\n";
  text += std::string(1 << 20, '9') + "\n";                      // line 5: a megabyte
  text += std::string("(1.0003\0) can0 113#03\n", 22);           // line 6: a NUL
  text += "(1.000400) can0 114#04\n(1.000500) can0 115#05";      // lines 7, 8 (no newline)
  const auto path = std::filesystem::temp_directory_path() / "rlg_candump_fd.log";
  {
    std::ofstream(path, std::ios::binary) << text;
  }
  std::istringstream in(text);
  CandumpReader from_stream(in, path.string());
  CandumpReader from_file(path);
  for (CandumpReader* r : {&from_stream, &from_file}) {
    std::vector<std::uint32_t> ids;
    std::vector<std::pair<std::uint64_t, std::string>> bad;
    CandumpEntry e;
    for (int guard = 0; guard < 100; ++guard) {
      try {
        if (!r->next(e)) break;
        ids.push_back(e.frame.id);
      } catch (const CandumpError& err) {
        bad.emplace_back(err.line(), err.reason());
        EXPECT_EQ(std::string(err.what()), path.string() + ":" + std::to_string(err.line()) + ": " + err.reason());
      }
    }
    EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x110, 0x111, 0x114, 0x115}));
    ASSERT_EQ(bad.size(), 3u);
    EXPECT_EQ(bad[0].first, 4u);
    EXPECT_EQ(bad[0].second, "'G' at column 22 is not a hex digit of the data");
    EXPECT_EQ(bad[1].first, 5u);
    EXPECT_EQ(bad[1].second, "line is longer than 512 characters (not a candump log?)");
    EXPECT_EQ(bad[2].first, 6u);
    EXPECT_NE(bad[2].second.find("\\x00"), std::string::npos) << bad[2].second;
    EXPECT_EQ(r->line(), 8u);
    EXPECT_FALSE(r->interrupted());
  }
}
