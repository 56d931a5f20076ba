#include "candump.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <utility>

#include "interrupt.hpp"

namespace rlg::host {

namespace {

constexpr std::uint32_t kCanErrFlag = 0x2000'0000U;  // <linux/can.h> CAN_ERR_FLAG
constexpr std::uint32_t kEffMask = 0x1FFF'FFFFU;     // CAN_EFF_MASK
constexpr std::uint32_t kSffMask = 0x7FFU;           // CAN_SFF_MASK
constexpr std::size_t kMaxIfaceName = 64;            // generous: IFNAMSIZ is 16, python-can writes any channel

bool is_space(char c) { return c == ' ' || c == '\t'; }

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

/// A character as an error message shows it: 'x', or \xNN when not printable.
std::string shown(char c) {
  const auto u = static_cast<unsigned char>(c);
  if (u >= 0x20 && u < 0x7F) return std::string("'") + c + "'";
  char buf[8];
  std::snprintf(buf, sizeof buf, "\\x%02X", u);
  return buf;
}

/// At most `max` characters of `s`, non-printable ones escaped, in quotes.
std::string quoted(std::string_view s, std::size_t max = 40) {
  std::string out = "\"";
  for (std::size_t i = 0; i < s.size() && i < max; ++i) {
    const auto u = static_cast<unsigned char>(s[i]);
    if (u >= 0x20 && u < 0x7F && s[i] != '"' && s[i] != '\\') {
      out += s[i];
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", u);
      out += buf;
    }
  }
  if (s.size() > max) out += "...";
  return out + "\"";
}

std::string col(std::size_t pos) { return "column " + std::to_string(pos + 1); }

bool fail(std::string& why, std::string msg) {
  why = std::move(msg);
  return false;
}

/// Data bytes "0011AABB" (optionally "00.11.AA") from `s`, at most `max`;
/// `base` is the column of s[0] in the line, for messages.
bool parse_data(std::string_view s, std::size_t base, std::uint32_t max, const char* what, fw::can::Frame& f,
                std::string& why) {
  std::uint32_t n = 0;
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] == '.') {
      if (n == 0 || i + 1 >= s.size() || s[i + 1] == '.') {
        return fail(why, "misplaced '.' separator in the data at " + col(base + i));
      }
      ++i;
      continue;
    }
    const int hi = hex_value(s[i]);
    if (hi < 0) return fail(why, shown(s[i]) + " at " + col(base + i) + " is not a hex digit of the data");
    if (i + 1 >= s.size() || s[i + 1] == '.') {
      return fail(why, "odd number of hex digits in the data (a byte is two digits) at " + col(base + i));
    }
    const int lo = hex_value(s[i + 1]);
    if (lo < 0) return fail(why, shown(s[i + 1]) + " at " + col(base + i + 1) + " is not a hex digit of the data");
    if (n >= max) {
      return fail(why, "more than " + std::to_string(max) + " data bytes: " + what);
    }
    f.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    i += 2;
  }
  f.len = static_cast<std::uint8_t>(n);
  return true;
}

/// The "ID#DATA" token; `base` is its column in the line.
bool parse_frame(std::string_view tok, std::size_t base, CandumpEntry& e, std::string& why) {
  fw::can::Frame& f = e.frame;
  const std::size_t hash = tok.find('#');
  if (hash == std::string_view::npos) {
    return fail(why, "no '#' in the frame " + quoted(tok) + " at " + col(base) + " (expected ID#DATA)");
  }
  const std::string_view id = tok.substr(0, hash);
  if (id.size() != 3 && id.size() != 8) {
    return fail(why, "identifier " + quoted(id) + " at " + col(base) + " has " + std::to_string(id.size()) +
                         " digits; candump writes 3 hex digits (11-bit) or 8 (29-bit)");
  }
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < id.size(); ++i) {
    const int h = hex_value(id[i]);
    if (h < 0) return fail(why, shown(id[i]) + " at " + col(base + i) + " is not a hex digit of the identifier");
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  f.id = v;
  if (id.size() == 3) {
    if (v > kSffMask) return fail(why, "standard identifier " + quoted(id) + " at " + col(base) + " is beyond 11 bits (7FF)");
  } else if ((v & kCanErrFlag) != 0) {
    if ((v & ~(kCanErrFlag | kEffMask)) != 0) {
      return fail(why, "error frame identifier " + quoted(id) + " at " + col(base) + " has the EFF or RTR flag bits set");
    }
    e.error_frame = true;
    f.flags |= fw::can::kFlagEff;  // written back with 8 digits, CAN_ERR_FLAG kept in the id
  } else {
    if (v > kEffMask) return fail(why, "extended identifier " + quoted(id) + " at " + col(base) + " is beyond 29 bits");
    f.flags |= fw::can::kFlagEff;
  }
  std::string_view rest = tok.substr(hash + 1);
  std::size_t at = base + hash + 1;
  if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
    if (e.error_frame) return fail(why, "an error frame cannot be a remote request (" + col(at) + ")");
    f.flags |= fw::can::kFlagRtr;
    f.len = 0;
    if (rest.size() == 1) return true;
    if (rest.size() == 2 && rest[1] >= '0' && rest[1] <= '8') {
      f.len = static_cast<std::uint8_t>(rest[1] - '0');
      return true;
    }
    return fail(why, "remote request length " + quoted(rest.substr(1)) + " at " + col(at + 1) + " is not one digit 0..8");
  }
  if (!rest.empty() && rest[0] == '#') {
    if (e.error_frame) return fail(why, "an error frame cannot be a CAN FD frame (" + col(at) + ")");
    if (rest.size() < 2) return fail(why, "a CAN FD frame needs a flags digit after \"##\" (" + col(at + 1) + ")");
    const int flags = hex_value(rest[1]);
    if (flags < 0) return fail(why, "CAN FD flags " + shown(rest[1]) + " at " + col(at + 1) + " is not a hex digit");
    e.fd_flags = static_cast<std::uint8_t>(flags);
    f.flags |= fw::can::kFlagFd;
    if ((flags & 0x1) != 0) f.flags |= fw::can::kFlagBrs;
    if ((flags & 0x2) != 0) f.flags |= fw::can::kFlagEsi;
    if (!parse_data(rest.substr(2), at + 2, 64, "CAN FD carries at most 64", f, why)) return false;
    if (!is_fd_length(f.len)) {
      return fail(why, std::to_string(f.len) + " data bytes is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)");
    }
    return true;
  }
  // Classic data, perhaps "_<dlc>" (len8_dlc: a raw DLC 9..F on an 8-byte frame).
  const std::size_t underscore = rest.find('_');
  std::string_view data = rest.substr(0, underscore);
  if (!parse_data(data, at, 8, "classic CAN carries at most 8 (CAN FD is written ID##<flags>DATA)", f, why)) return false;
  if (underscore != std::string_view::npos) {
    const std::string_view dlc = rest.substr(underscore + 1);
    const int d = dlc.size() == 1 ? hex_value(dlc[0]) : -1;
    if (f.len != 8 || d < 9) {
      return fail(why, "raw DLC " + quoted(dlc) + " at " + col(at + underscore) +
                           " is not one hex digit 9..F after 8 data bytes");
    }
  }
  return true;
}

}  // namespace

bool is_fd_length(std::uint32_t len) {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}

bool parse_candump_line(std::string_view line, CandumpEntry& e, std::string& why) {
  e = CandumpEntry{};
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.size() > kMaxCandumpLine) {
    return fail(why, "line is " + std::to_string(line.size()) + " characters long; no candump line is longer than " +
                         std::to_string(kMaxCandumpLine));
  }
  std::size_t p = 0;
  const std::size_t n = line.size();
  while (p < n && is_space(line[p])) ++p;
  if (p >= n || line[p] != '(') {
    return fail(why, "expected the timestamp \"(seconds.microseconds)\" at " + col(p) + ", found " +
                         (p >= n ? std::string("the end of the line") : shown(line[p])));
  }
  ++p;
  // Seconds, then 1..9 fraction digits (candump writes 6).
  std::uint64_t secs = 0;
  std::size_t digits = 0;
  constexpr std::uint64_t kMaxSecs = std::numeric_limits<std::uint64_t>::max() / 1'000'000U - 1;
  while (p < n && line[p] >= '0' && line[p] <= '9') {
    secs = secs * 10 + static_cast<std::uint64_t>(line[p] - '0');
    if (secs > kMaxSecs) return fail(why, "timestamp seconds at " + col(p) + " are too large");
    ++p;
    ++digits;
  }
  if (digits == 0) return fail(why, "no seconds in the timestamp at " + col(p));
  if (p >= n || line[p] != '.') {
    return fail(why, "expected '.' in the timestamp at " + col(p) + ", found " +
                         (p >= n ? std::string("the end of the line") : shown(line[p])));
  }
  ++p;
  std::uint64_t micros = 0;
  std::size_t frac = 0;
  while (p < n && line[p] >= '0' && line[p] <= '9') {
    if (frac >= 9) return fail(why, "more than 9 fraction digits in the timestamp at " + col(p));
    if (frac < 6) micros = micros * 10 + static_cast<std::uint64_t>(line[p] - '0');
    ++p;
    ++frac;
  }
  if (frac == 0) return fail(why, "no fraction digits in the timestamp at " + col(p));
  for (std::size_t k = frac; k < 6; ++k) micros *= 10;
  if (p >= n || line[p] != ')') {
    return fail(why, "expected ')' closing the timestamp at " + col(p) + ", found " +
                         (p >= n ? std::string("the end of the line") : shown(line[p])));
  }
  ++p;
  e.time_us = secs * 1'000'000U + micros;
  // Interface.
  if (p >= n || !is_space(line[p])) return fail(why, "expected a space and the interface name after the timestamp (" + col(p) + ")");
  while (p < n && is_space(line[p])) ++p;
  const std::size_t iface_start = p;
  while (p < n && !is_space(line[p])) {
    const auto u = static_cast<unsigned char>(line[p]);
    if (u <= 0x20 || u >= 0x7F) return fail(why, "character " + shown(line[p]) + " at " + col(p) + " in the interface name");
    ++p;
  }
  if (p == iface_start) return fail(why, "no interface name at " + col(p));
  if (p - iface_start > kMaxIfaceName) {
    return fail(why, "interface name at " + col(iface_start) + " is longer than " + std::to_string(kMaxIfaceName) + " characters");
  }
  e.iface.assign(line.substr(iface_start, p - iface_start));
  // Frame.
  if (p >= n) return fail(why, "no frame after the interface name (" + col(p) + ")");
  while (p < n && is_space(line[p])) ++p;
  const std::size_t frame_start = p;
  while (p < n && !is_space(line[p])) ++p;
  if (p == frame_start) return fail(why, "no frame after the interface name (" + col(p) + ")");
  if (!parse_frame(line.substr(frame_start, p - frame_start), frame_start, e, why)) return false;
  // candump -x's direction marker, then nothing.
  while (p < n && is_space(line[p])) ++p;
  if (p < n && (p + 1 == n || is_space(line[p + 1]))) {
    const char d = line[p];
    if (d == 'R' || d == 'r' || d == 'T' || d == 't') {
      e.direction = (d == 'R' || d == 'r') ? 'R' : 'T';
      ++p;
      while (p < n && is_space(line[p])) ++p;
    }
  }
  if (p < n) return fail(why, "unexpected text " + quoted(line.substr(p)) + " after the frame at " + col(p));
  return true;
}

std::string candump_line(const fw::can::Frame& f, std::uint64_t time_us, const std::string& iface) {
  std::string buf(200 + iface.size(), '\0');
  const std::size_t n = fw::can::format_candump_line(f, time_us, iface.c_str(), buf.data(), buf.size());
  buf.resize(n);
  return buf;
}

CandumpReader::CandumpReader(const std::filesystem::path& file) : name_(file.string()) {
  fd_ = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) {
    const int e = errno;
    throw CandumpError(name_ + ": cannot open the candump log: " + std::strerror(e));
  }
  struct stat st {};
  if (::fstat(fd_, &st) == 0 && S_ISDIR(st.st_mode)) {
    ::close(fd_);
    fd_ = -1;
    throw CandumpError(name_ + ": is a folder, not a candump log");
  }
}

CandumpReader::CandumpReader(std::istream& in, std::string name) : in_(&in), name_(std::move(name)) {}

CandumpReader::~CandumpReader() {
  if (fd_ >= 0) ::close(fd_);
}

CandumpReader::Got CandumpReader::next_line(std::string_view& line) {
  return fd_ >= 0 ? next_line_fd(line) : next_line_stream(line);
}

CandumpReader::Got CandumpReader::next_line_stream(std::string_view& line) {
  // Bounded lines: a file that is not text (no newline for megabytes) is
  // refused at the first kMaxCandumpLine + 2 characters, not read whole.
  line_buf_.resize(kMaxCandumpLine + 2);
  if (!in_->good()) return Got::End;
  in_->getline(line_buf_.data(), static_cast<std::streamsize>(line_buf_.size()));
  const auto got = static_cast<std::size_t>(in_->gcount());
  if (in_->bad()) throw CandumpError(name_ + ":" + std::to_string(line_ + 1) + ": read error");
  if (in_->fail()) {
    if (got == 0 && in_->eof()) return Got::End;
    in_->clear();
    in_->ignore(std::numeric_limits<std::streamsize>::max(), '\n');
    return Got::TooLong;
  }
  // gcount counts the newline when it was extracted (not at the end of the file).
  const std::size_t len = in_->eof() ? got : (got > 0 ? got - 1 : 0);
  line = std::string_view(line_buf_.data(), len);
  return Got::Line;
}

CandumpReader::Got CandumpReader::next_line_fd(std::string_view& line) {
  bool skipping = false;  // inside a line that is too long: drop up to its newline
  for (;;) {
    const std::size_t nl = buf_.find('\n', pos_);
    if (nl != std::string::npos) {
      const std::size_t start = pos_;
      pos_ = nl + 1;
      if (skipping || nl - start > kMaxCandumpLine + 1) return Got::TooLong;
      line_buf_.assign(buf_, start, nl - start);
      line = line_buf_;
      return Got::Line;
    }
    if (buf_.size() - pos_ > kMaxCandumpLine + 1) {
      // No newline in reach: the line is too long; forget what we have of it.
      skipping = true;
      buf_.clear();
      pos_ = 0;
    }
    if (eof_) {
      if (pos_ >= buf_.size()) {
        if (skipping) {
          return Got::TooLong;
        }
        return Got::End;
      }
      // The last line, without a newline.
      line_buf_.assign(buf_, pos_, std::string::npos);
      pos_ = buf_.size();
      if (skipping) return Got::TooLong;
      line = line_buf_;
      return Got::Line;
    }
    if (pos_ > 0) {
      buf_.erase(0, pos_);
      pos_ = 0;
    }
    char chunk[65536];
    const ssize_t n = ::read(fd_, chunk, sizeof chunk);
    if (n > 0) {
      buf_.append(chunk, static_cast<std::size_t>(n));
    } else if (n == 0) {
      eof_ = true;
    } else if (errno == EINTR) {
      if (host::interrupted()) {
        interrupted_ = true;
        return Got::End;
      }
    } else {
      const int e = errno;
      throw CandumpError(name_ + ":" + std::to_string(line_ + 1) + ": read error: " + std::strerror(e));
    }
  }
}

bool CandumpReader::next(CandumpEntry& out) {
  for (;;) {
    std::string_view line;
    const Got got = next_line(line);
    if (got == Got::End) return false;
    ++line_;
    if (got == Got::TooLong) {
      const std::string why = "line is longer than " + std::to_string(kMaxCandumpLine) + " characters (not a candump log?)";
      throw CandumpError(name_ + ":" + std::to_string(line_) + ": " + why, line_, why);
    }
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    bool blank = true;
    for (char c : line) blank = blank && is_space(c);
    if (blank) continue;
    std::string why;
    if (!parse_candump_line(line, out, why)) {
      throw CandumpError(name_ + ":" + std::to_string(line_) + ": " + why, line_, why);
    }
    return true;
  }
}

}  // namespace rlg::host
