#include "rlg/fw/can_protocol.hpp"

namespace rlg::fw::can {

namespace {

constexpr std::int64_t kInt48Max = (std::int64_t{1} << 47) - 1;
constexpr std::int64_t kInt48Min = -(std::int64_t{1} << 47);
constexpr std::int64_t kInt40Max = (std::int64_t{1} << 39) - 1;
constexpr std::int64_t kInt40Min = -(std::int64_t{1} << 39);
constexpr std::int64_t kMaxCoefQ40 = 2'199'023'255LL;  // 2e-3 * 2^40, as config.cpp

// Table-free bitwise CRC: 8 steps per byte, fine for 8- and 48-byte frames.
std::uint8_t crc8_step(std::uint8_t crc, std::uint8_t byte) {
  crc = static_cast<std::uint8_t>(crc ^ byte);
  for (int i = 0; i < 8; ++i) {
    crc = (crc & 0x80U) != 0 ? static_cast<std::uint8_t>((crc << 1) ^ 0x2FU) : static_cast<std::uint8_t>(crc << 1);
  }
  return crc;
}

void put_le(std::uint8_t* p, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint64_t get_le(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}
std::int64_t get_signed(const std::uint8_t* p, int bytes) {
  const std::uint64_t v = get_le(p, bytes);
  const int shift = 64 - 8 * bytes;
  return static_cast<std::int64_t>(v << shift) >> shift;  // sign-extend (arithmetic shift, C++20)
}

/// Saturate to int48; `sat` is set when it had to.
std::int64_t to_int48(std::int64_t v, bool& sat) {
  if (v > kInt48Max) { sat = true; return kInt48Max; }
  if (v < kInt48Min) { sat = true; return kInt48Min; }
  return v;
}

Frame classic(std::uint32_t id) {
  Frame f;
  f.id = id;
  f.len = 8;
  return f;
}

}  // namespace

std::uint8_t crc8_autosar(const std::uint8_t* bytes, std::size_t n, std::uint8_t crc) {
  // The caller passes the running value without the final xor; crc8 with
  // init 0xFF: start from 0xFF, xor-out 0xFF at the end.
  for (std::size_t i = 0; i < n; ++i) crc = crc8_step(crc, bytes[i]);
  return static_cast<std::uint8_t>(crc ^ 0xFFU);
}

std::uint8_t frame_crc(const Frame& f) {
  std::uint8_t crc = 0xFF;
  crc = crc8_step(crc, static_cast<std::uint8_t>(f.id & 0xFFU));
  crc = crc8_step(crc, static_cast<std::uint8_t>((f.id >> 8) & 0x07U));
  const std::size_t n = f.len > 0 ? static_cast<std::size_t>(f.len - 1) : 0;
  for (std::size_t i = 0; i < n; ++i) crc = crc8_step(crc, f.data[i]);
  return static_cast<std::uint8_t>(crc ^ 0xFFU);
}

void seal(Frame& f, std::uint8_t counter) {
  if (f.len < 2) return;
  f.data[f.len - 2] = counter;
  f.data[f.len - 1] = frame_crc(f);
}

bool crc_ok(const Frame& f) { return f.len >= 2 && f.data[f.len - 1] == frame_crc(f); }

std::int64_t unpack_int48(const std::uint8_t* p) { return get_signed(p, 6); }

std::uint32_t pack_record(const OutputRecord& r, FrameFormat format, Frame* out) {
  const auto counter = static_cast<std::uint8_t>(r.sequence & 0xFFU);
  bool sat = false;
  std::uint64_t end = r.end_sample;
  if (end > 0xFFFF'FFFF'FFFFULL) {
    end = 0xFFFF'FFFF'FFFFULL;
    sat = true;
  }
  const std::uint32_t crossings = r.crossings > 0xFFFFU ? 0xFFFFU : r.crossings;
  if (format == FrameFormat::Fd) {
    Frame f;
    f.id = kIdRecordFd;
    f.len = kRecordFdLength;
    f.flags = kFlagFd | kFlagBrs;
    put_le(f.data + 0, static_cast<std::uint64_t>(r.g_q24), 8);
    put_le(f.data + 8, static_cast<std::uint64_t>(r.x_q24), 8);
    put_le(f.data + 16, static_cast<std::uint64_t>(r.y_q16), 8);
    put_le(f.data + 24, static_cast<std::uint64_t>(r.z_q16), 8);
    put_le(f.data + 32, end, 6);
    put_le(f.data + 38, r.sequence, 4);
    put_le(f.data + 42, (r.status & ~kStatusCanSaturated) | (sat ? kStatusCanSaturated : 0U), 4);
    put_le(f.data + 46, crossings, 2);
    f.data[48] = kProtocolVersion;
    seal(f, counter);
    out[0] = f;
    return 1;
  }
  const std::int64_t values[4] = {r.g_q24, r.x_q24, r.y_q16, r.z_q16};
  const std::uint32_t ids[4] = {kIdG, kIdX, kIdY, kIdZ};
  for (int i = 0; i < 4; ++i) {
    Frame f = classic(ids[i]);
    put_le(f.data, static_cast<std::uint64_t>(to_int48(values[i], sat)), 6);
    out[i] = f;
  }
  Frame info = classic(kIdRecordInfo);
  put_le(info.data + 0, (r.status & ~kStatusCanSaturated) | (sat ? kStatusCanSaturated : 0U), 4);
  put_le(info.data + 4, crossings, 2);
  out[4] = info;
  Frame time = classic(kIdRecordTime);
  put_le(time.data, end, 6);
  out[5] = time;
  Frame sequence = classic(kIdRecordSequence);
  put_le(sequence.data, r.sequence >> 8, 3);
  sequence.data[3] = kProtocolVersion;
  out[6] = sequence;
  for (std::uint32_t i = 0; i < kRecordFramesClassic; ++i) seal(out[i], counter);
  return kRecordFramesClassic;
}

FeedResult feed(RecordAssembler& a, const Frame& f, OutputRecord& out) {
  // Record frames are standard data frames: classic ones without, the FD one with the FD flag.
  const bool classic_record =
      f.id >= kIdG && f.id <= kIdRecordSequence && (f.flags & (kFlagEff | kFlagRtr | kFlagFd)) == 0;
  const bool fd_record = f.id == kIdRecordFd && (f.flags & (kFlagEff | kFlagRtr)) == 0 && (f.flags & kFlagFd) != 0;
  if (!classic_record && !fd_record) return FeedResult::NotRecord;
  if ((classic_record && f.len != 8) || (fd_record && f.len != kRecordFdLength)) return FeedResult::BadLength;
  if (!crc_ok(f)) {
    ++a.crc_errors;
    return FeedResult::BadCrc;
  }
  // A record of another version is refused whole, before any field is read as this version's.
  auto refuse_version = [&](std::uint8_t version) {
    ++a.unknown_version;
    a.last_unknown_version = version;
    return FeedResult::UnknownVersion;
  };
  const std::uint8_t counter = f.data[f.len - 2];
  if (fd_record) {
    if (f.data[48] != kProtocolVersion) return refuse_version(f.data[48]);
    out = OutputRecord{};
    out.g_q24 = get_signed(f.data + 0, 8);
    out.x_q24 = get_signed(f.data + 8, 8);
    out.y_q16 = get_signed(f.data + 16, 8);
    out.z_q16 = get_signed(f.data + 24, 8);
    out.end_sample = get_le(f.data + 32, 6);
    out.sequence = static_cast<std::uint32_t>(get_le(f.data + 38, 4));
    out.status = static_cast<std::uint32_t>(get_le(f.data + 42, 4));
    out.crossings = static_cast<std::uint32_t>(get_le(f.data + 46, 2));
    return FeedResult::Complete;
  }
  if (!a.started || counter != a.counter) {
    if (a.started && a.have != 0) ++a.incomplete;
    a.partial = OutputRecord{};
    a.have = 0;
    a.counter = counter;
    a.started = true;
  }
  const std::uint32_t slot = f.id - kIdG;
  a.have |= 1U << slot;
  switch (f.id) {
    case kIdG: a.partial.g_q24 = get_signed(f.data, 6); break;
    case kIdX: a.partial.x_q24 = get_signed(f.data, 6); break;
    case kIdY: a.partial.y_q16 = get_signed(f.data, 6); break;
    case kIdZ: a.partial.z_q16 = get_signed(f.data, 6); break;
    case kIdRecordInfo:
      a.partial.status = static_cast<std::uint32_t>(get_le(f.data, 4));
      a.partial.crossings = static_cast<std::uint32_t>(get_le(f.data + 4, 2));
      break;
    case kIdRecordTime: a.partial.end_sample = get_le(f.data, 6); break;
    case kIdRecordSequence:
      a.partial.sequence = (static_cast<std::uint32_t>(get_le(f.data, 3)) << 8) | counter;
      a.partial_version = f.data[3];
      break;
    default: break;
  }
  if (a.have != (1U << kRecordFramesClassic) - 1U) return FeedResult::Pending;
  a.have = 0;
  a.started = false;
  if (a.partial_version != kProtocolVersion) return refuse_version(a.partial_version);
  out = a.partial;
  return FeedResult::Complete;
}

Frame pack_node_status(const NodeStatus& s, std::uint8_t counter) {
  Frame f = classic(kIdNodeStatus);
  put_le(f.data + 0, s.records_dropped, 2);
  put_le(f.data + 2, s.adc_lost_blocks, 2);
  f.data[4] = s.flags;
  f.data[5] = s.last_refusal;
  seal(f, counter);
  return f;
}

bool unpack_node_status(const Frame& f, NodeStatus& s) {
  if (f.id != kIdNodeStatus || f.len != 8 || !crc_ok(f)) return false;
  s.records_dropped = static_cast<std::uint16_t>(get_le(f.data, 2));
  s.adc_lost_blocks = static_cast<std::uint16_t>(get_le(f.data + 2, 2));
  s.flags = f.data[4];
  s.last_refusal = f.data[5];
  return true;
}

Frame pack_param(std::uint32_t id, std::int64_t q40, std::uint8_t counter) {
  Frame f = classic(id);
  bool sat = false;
  put_le(f.data, static_cast<std::uint64_t>(to_int48(q40, sat)), 6);
  seal(f, counter);
  return f;
}

const char* refusal_text(Refusal r) {
  switch (r) {
    case Refusal::None: return "accepted";
    case Refusal::BadCrc: return "CRC-8 of the command frame does not match";
    case Refusal::BadLength: return "command frame is not 8 bytes long";
    case Refusal::UnknownOpcode: return "unknown command opcode";
    case Refusal::ValueOutOfRange: return "a command value is out of range";
    case Refusal::NotStaged: return "apply a/b before both a and b were set";
    case Refusal::UnknownId: return "unknown identifier in the gyro's command range";
    case Refusal::BadFormat: return "command sent as an FD, remote or extended frame, or reserved bytes not zero";
    case Refusal::Busy: return "on-device calibration is running (stop it first)";
  }
  return "unknown refusal";
}

ParseResult parse_command(const Frame& f) {
  ParseResult r;
  if ((f.flags & kFlagEff) != 0 || f.id < kIdCommandRangeFirst || f.id > kIdCommandRangeLast) return r;
  if (f.id == kIdAck) return r;  // another gyro's answer, not a command
  r.for_us = true;
  r.command.opcode = f.len > 0 ? static_cast<Opcode>(f.data[0]) : Opcode{};
  r.command.counter = f.len >= 2 ? f.data[f.len - 2] : 0;
  auto refuse = [&](Refusal why, std::uint32_t detail) {
    r.refusal = why;
    r.detail = detail;
    return r;
  };
  if (f.id != kIdCommand) return refuse(Refusal::UnknownId, f.id);
  if ((f.flags & (kFlagFd | kFlagRtr | kFlagBrs | kFlagEsi)) != 0) return refuse(Refusal::BadFormat, 0);
  if (f.len != 8) return refuse(Refusal::BadLength, f.len);
  if (!crc_ok(f)) return refuse(Refusal::BadCrc, f.data[7]);
  const std::uint8_t* d = f.data;
  auto reserved_zero = [&](int from) {
    for (int i = from; i < 6; ++i) {
      if (d[i] != 0) return false;
    }
    return true;
  };
  switch (static_cast<Opcode>(d[0])) {
    case Opcode::SetA:
    case Opcode::SetB: {
      const std::int64_t v = get_signed(d + 1, 5);
      if (v > kMaxCoefQ40 || v < -kMaxCoefQ40) {
        return refuse(Refusal::ValueOutOfRange, static_cast<Opcode>(d[0]) == Opcode::SetA ? 1U : 2U);
      }
      r.command.value_q40 = v;
      break;
    }
    case Opcode::ApplyAb:
      if (d[1] > 1) return refuse(Refusal::ValueOutOfRange, 5);
      if (!reserved_zero(2)) return refuse(Refusal::BadFormat, 2);
      r.command.flag = d[1];
      break;
    case Opcode::StartCalibration: {
      std::uint16_t records = static_cast<std::uint16_t>(get_le(d + 1, 2));
      std::uint8_t subs = d[3];
      if (records == 0) records = 75;
      if (subs == 0) subs = 8;
      if (records < 2) return refuse(Refusal::ValueOutOfRange, 3);
      if (subs > 16) return refuse(Refusal::ValueOutOfRange, 4);
      if (!reserved_zero(4)) return refuse(Refusal::BadFormat, 4);
      r.command.sub_records = records;
      r.command.sub_windows = subs;
      break;
    }
    case Opcode::StopCalibration:
    case Opcode::QueryStatus:
      if (!reserved_zero(1)) return refuse(Refusal::BadFormat, 1);
      break;
    case Opcode::Reset:
      if (d[1] != 0xA5) return refuse(Refusal::ValueOutOfRange, 6);
      if (!reserved_zero(2)) return refuse(Refusal::BadFormat, 2);
      break;
    default: return refuse(Refusal::UnknownOpcode, d[0]);
  }
  return r;
}

Frame make_command(const Command& c) {
  Frame f = classic(kIdCommand);
  f.data[0] = static_cast<std::uint8_t>(c.opcode);
  switch (c.opcode) {
    case Opcode::SetA:
    case Opcode::SetB: {
      std::int64_t v = c.value_q40;
      if (v > kInt40Max) v = kInt40Max;
      if (v < kInt40Min) v = kInt40Min;
      put_le(f.data + 1, static_cast<std::uint64_t>(v), 5);
      break;
    }
    case Opcode::ApplyAb: f.data[1] = c.flag; break;
    case Opcode::StartCalibration:
      put_le(f.data + 1, c.sub_records, 2);
      f.data[3] = c.sub_windows;
      break;
    case Opcode::Reset: f.data[1] = 0xA5; break;
    default: break;
  }
  seal(f, c.counter);
  return f;
}

Frame make_ack(std::uint8_t opcode, Refusal r, std::uint32_t detail, std::uint8_t counter) {
  Frame f = classic(kIdAck);
  f.data[0] = opcode;
  f.data[1] = static_cast<std::uint8_t>(r);
  put_le(f.data + 2, detail, 4);
  seal(f, counter);
  return f;
}

bool unpack_ack(const Frame& f, Ack& a) {
  if (f.id != kIdAck || f.len != 8 || !crc_ok(f)) return false;
  a.opcode = f.data[0];
  a.result = static_cast<Refusal>(f.data[1]);
  a.detail = static_cast<std::uint32_t>(get_le(f.data + 2, 4));
  a.counter = f.data[6];
  return true;
}

std::size_t format_candump_line(const Frame& f, std::uint64_t time_us, const char* iface, char* buf, std::size_t cap) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::size_t n = 0;
  auto put = [&](char c) {
    if (n + 1 < cap) buf[n] = c;
    ++n;
  };
  auto put_dec = [&](std::uint64_t v, int min_digits) {
    char tmp[24];
    int k = 0;
    do {
      tmp[k++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0 || k < min_digits);
    while (k > 0) put(tmp[--k]);
  };
  put('(');
  put_dec(time_us / 1'000'000U, 1);
  put('.');
  put_dec(time_us % 1'000'000U, 6);
  put(')');
  put(' ');
  for (const char* p = iface; *p != '\0'; ++p) put(*p);
  put(' ');
  const bool eff = (f.flags & kFlagEff) != 0;
  const int id_digits = eff ? 8 : 3;
  for (int i = id_digits - 1; i >= 0; --i) put(kHex[(f.id >> (4 * i)) & 0xFU]);
  put('#');
  if ((f.flags & kFlagFd) != 0) {
    put('#');
    put(kHex[((f.flags & kFlagBrs) != 0 ? 1 : 0) | ((f.flags & kFlagEsi) != 0 ? 2 : 0)]);
  } else if ((f.flags & kFlagRtr) != 0) {
    put('R');
    if (f.len > 0 && f.len <= 8) put(static_cast<char>('0' + f.len));
  }
  const std::uint8_t len = f.len > 64 ? 64 : f.len;
  if ((f.flags & kFlagRtr) == 0) {
    for (std::uint8_t i = 0; i < len; ++i) {
      put(kHex[f.data[i] >> 4]);
      put(kHex[f.data[i] & 0xFU]);
    }
  }
  if (n + 1 > cap) {
    if (cap > 0) buf[0] = '\0';
    return 0;
  }
  buf[n] = '\0';
  return n;
}

}  // namespace rlg::fw::can
