// libFuzzer target: the CAN command parser and the frame decoders of
// firmware/src/can_protocol.cpp on arbitrary frames (fuzz_frames.hpp).
// Besides no crash and no sanitizer report, it checks:
//  - a frame that is not the gyro's is never refused;
//  - an accepted command is a sealed 8-byte classic frame on 0x140, and
//    make_command() of what was parsed parses back to the same command
//    (byte for byte, but for StartCalibration's 0 = default fields);
//  - ACK, NODE_STATUS and record frames are only accepted with a good CRC;
//  - a frame's candump line reads back to the same frame.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "candump.hpp"
#include "fuzz_frames.hpp"
#include "rlg/fw/can_protocol.hpp"

namespace can = rlg::fw::can;

namespace {

bool same_command(const can::Command& a, const can::Command& b) {
  return a.opcode == b.opcode && a.counter == b.counter && a.value_q40 == b.value_q40 && a.flag == b.flag &&
         a.sub_records == b.sub_records && a.sub_windows == b.sub_windows;
}

void check_frame(const can::Frame& f, can::RecordAssembler& assembler) {
  const can::ParseResult p = can::parse_command(f);
  const char* text = can::refusal_text(p.refusal);
  RLG_FUZZ_CHECK(text != nullptr && text[0] != '\0');
  if (!p.for_us) RLG_FUZZ_CHECK(p.refusal == can::Refusal::None);
  if (p.for_us && p.refusal == can::Refusal::None) {
    RLG_FUZZ_CHECK(f.id == can::kIdCommand && f.len == 8 && can::crc_ok(f) &&
                   (f.flags & (can::kFlagFd | can::kFlagRtr | can::kFlagEff | can::kFlagBrs | can::kFlagEsi)) == 0);
    const can::Frame g = can::make_command(p.command);
    const can::ParseResult q = can::parse_command(g);
    RLG_FUZZ_CHECK(q.for_us && q.refusal == can::Refusal::None);
    RLG_FUZZ_CHECK(same_command(p.command, q.command));
    // StartCalibration's 0 fields come back as the defaults they stand for.
    const bool substituted = p.command.opcode == can::Opcode::StartCalibration &&
                             ((f.data[1] | f.data[2]) == 0 || f.data[3] == 0);
    if (!substituted) RLG_FUZZ_CHECK(std::memcmp(g.data, f.data, 8) == 0);
    // Its answer round-trips.
    const can::Frame ack = can::make_ack(static_cast<std::uint8_t>(p.command.opcode), p.refusal, p.detail, p.command.counter);
    can::Ack a;
    RLG_FUZZ_CHECK(can::unpack_ack(ack, a) && a.counter == p.command.counter && a.result == p.refusal);
  }
  can::Ack a;
  if (can::unpack_ack(f, a)) RLG_FUZZ_CHECK(f.id == can::kIdAck && can::crc_ok(f));
  can::NodeStatus st;
  if (can::unpack_node_status(f, st)) RLG_FUZZ_CHECK(f.id == can::kIdNodeStatus && can::crc_ok(f));
  rlg::fw::OutputRecord r{};
  const std::uint64_t crc_before = assembler.crc_errors;
  const can::FeedResult fr = can::feed(assembler, f, r);
  if (fr == can::FeedResult::Complete || fr == can::FeedResult::Pending) RLG_FUZZ_CHECK(can::crc_ok(f));
  if (fr == can::FeedResult::BadCrc) RLG_FUZZ_CHECK(assembler.crc_errors == crc_before + 1);
  if (fr == can::FeedResult::UnknownVersion) RLG_FUZZ_CHECK(can::crc_ok(f) && assembler.last_unknown_version != can::kProtocolVersion);
  if (fr == can::FeedResult::Complete && f.id != can::kIdRecordFd) {
    // A classic record re-packs to frames that reassemble to the same record.
    can::Frame frames[can::kMaxFramesPerRecord];
    rlg::fw::OutputRecord again{};
    can::RecordAssembler fresh;
    const std::uint32_t n = can::pack_record(r, can::FrameFormat::Classic, frames);
    can::FeedResult last = can::FeedResult::NotRecord;
    for (std::uint32_t i = 0; i < n; ++i) last = can::feed(fresh, frames[i], again);
    RLG_FUZZ_CHECK(last == can::FeedResult::Complete);
    RLG_FUZZ_CHECK(again.x_q24 == r.x_q24 && again.g_q24 == r.g_q24 && again.y_q16 == r.y_q16 &&
                   again.z_q16 == r.z_q16 && again.end_sample == r.end_sample && again.sequence == r.sequence &&
                   again.status == r.status && again.crossings == r.crossings);
  }
  // The candump line of any frame a bus can carry reads back to it.
  const bool fd = (f.flags & can::kFlagFd) != 0, rtr = (f.flags & can::kFlagRtr) != 0;
  const bool representable = fd ? (!rtr && rlg::host::is_fd_length(f.len)) : f.len <= 8;
  if (representable && (fd || (f.flags & (can::kFlagBrs | can::kFlagEsi)) == 0)) {
    const std::string line = rlg::host::candump_line(f, 1234567, "can0");
    rlg::host::CandumpEntry e;
    std::string why;
    RLG_FUZZ_CHECK(rlg::host::parse_candump_line(line, e, why));
    RLG_FUZZ_CHECK(e.frame.id == f.id && e.frame.len == f.len && e.frame.flags == f.flags &&
                   std::memcmp(e.frame.data, f.data, rtr ? 0 : f.len) == 0 && e.time_us == 1234567);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  rlg::fuzz::FrameReader in{data, size};
  can::RecordAssembler assembler;
  can::Frame f;
  while (in.next(f)) check_frame(f, assembler);
  // Sealing makes any frame's CRC good, and then only the CRC changes.
  if (size >= 6) {
    rlg::fuzz::FrameReader again{data, size};
    again.next(f);
    if (f.len >= 2) {
      can::Frame s = f;
      can::seal(s, f.data[f.len - 2]);
      RLG_FUZZ_CHECK(can::crc_ok(s) && std::memcmp(s.data, f.data, f.len - 1U) == 0);
      check_frame(s, assembler);
    }
  }
  return 0;
}
