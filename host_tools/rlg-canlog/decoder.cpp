#include "decoder.hpp"

#include <algorithm>

#include "records.hpp"

#include <fmt/format.h>

#include "rlg/fw/status.hpp"

namespace rlg::canlog {

namespace can = fw::can;

namespace {
/// What protocol version 1 sent: classic frames 0x110..0x115 (the
/// assembler's bits 0..5), or one 48-byte FD frame.
constexpr std::uint32_t kVersion1Frames = 0x3FU;
constexpr std::uint8_t kVersion1FdLength = 48;

/// A classic record frame the assembler takes (a standard data frame on the
/// record ids, RLG_RECORD_SEQUENCE included, 8 bytes, good CRC).
bool classic_record_frame(const can::Frame& f) {
  return f.id >= can::kIdG && f.id < can::kIdG + can::kRecordFramesClassic &&
         (f.flags & (can::kFlagEff | can::kFlagRtr | can::kFlagFd)) == 0 && f.len == 8 && can::crc_ok(f);
}

}  // namespace

void Decoder::on_frame(const can::Frame& f, std::uint64_t time_us, bool error_frame, std::uint64_t line) {
  if (s_.frames == 0) s_.first_time_us = time_us;
  ++s_.frames;
  s_.last_time_us = time_us;
  const std::uint64_t where = line != 0 ? line : s_.frames;
  if (error_frame) {
    ++s_.error_frames;
    return;
  }
  const bool classic = classic_record_frame(f);
  if (classic) note_record_frame(f, where);
  fw::OutputRecord r{};
  const std::uint32_t had = asm_.have;
  const std::uint64_t incomplete = asm_.incomplete;
  const can::FeedResult res = can::feed(asm_, f, r);
  // Version 1's classic records: G, X, Y, Z, info, time, and no RLG_RECORD_SEQUENCE on the bus at all.
  if (f.id == can::kIdRecordSequence && res != can::FeedResult::NotRecord && res != can::FeedResult::BadCrc) {
    sequence_frames_seen_ = true;
  }
  if (asm_.incomplete > incomplete && had == kVersion1Frames && !sequence_frames_seen_) ++s_.version1_records;
  s_.crc_errors_records = asm_.crc_errors;
  s_.incomplete = asm_.incomplete;
  s_.unknown_version_records = asm_.unknown_version;
  s_.unknown_version = asm_.last_unknown_version;
  switch (res) {
    case can::FeedResult::Complete:
      ++s_.record_frames;
      if (classic) {
        slots_counter_.reset();  // the assembler starts afresh after a record
        if (assembling_conflict_) {
          Conflict c = *assembling_conflict_;
          assembling_conflict_.reset();
          c.sequence = r.sequence;
          add_conflict(c);
          return;
        }
      }
      on_record(r, time_us, where);
      return;
    case can::FeedResult::Pending:
    case can::FeedResult::UnknownVersion: ++s_.record_frames; return;
    case can::FeedResult::BadCrc: return;  // counted by the assembler
    case can::FeedResult::BadLength:
      ++s_.bad_length;
      if (f.id == can::kIdRecordFd && f.len == kVersion1FdLength) ++s_.version1_records;
      return;
    case can::FeedResult::NotRecord: break;
  }
  const bool plain = (f.flags & (can::kFlagEff | can::kFlagRtr | can::kFlagFd)) == 0;
  if (!plain || (f.id != can::kIdNodeStatus && f.id != can::kIdParamA && f.id != can::kIdParamB &&
                 (f.id < can::kIdCommandRangeFirst || f.id > can::kIdCommandRangeLast))) {
    ++s_.other_frames;
    return;
  }
  if (f.id >= can::kIdCommandRangeFirst && f.id <= can::kIdCommandRangeLast && f.id != can::kIdAck) {
    ++s_.commands_seen;  // ours (written to the log as sent) or another host's
    return;
  }
  if (f.len != 8) {
    ++s_.bad_length;
    return;
  }
  if (!can::crc_ok(f)) {
    ++s_.crc_errors_other;
    return;
  }
  if (f.id == can::kIdNodeStatus) {
    can::NodeStatus st;
    if (can::unpack_node_status(f, st)) on_status(st);
  } else if (f.id == can::kIdParamA) {
    s_.param_a_q40 = can::unpack_int48(f.data);
  } else if (f.id == can::kIdParamB) {
    s_.param_b_q40 = can::unpack_int48(f.data);
  } else {
    can::Ack a;
    if (can::unpack_ack(f, a)) {
      ++s_.acks;
      if (a.result != can::Refusal::None) ++s_.refused;
      if (s_.ack_list.size() < kMaxListed) s_.ack_list.push_back({time_us, a});
    }
  }
}

void Decoder::note_record_frame(const can::Frame& f, std::uint64_t where) {
  const std::uint8_t counter = f.data[f.len - 2];
  if (!slots_counter_ || *slots_counter_ != counter) {
    // Another record begins, as the assembler sees it; one left unfinished
    // with a conflict in it is counted incomplete there, and reported here.
    if (assembling_conflict_) add_conflict(*assembling_conflict_);
    assembling_conflict_.reset();
    slots_ = {};
    slots_counter_ = counter;
  }
  Slot& slot = slots_[f.id - can::kIdG];
  std::array<std::uint8_t, 8> data{};
  std::copy(f.data, f.data + 8, data.begin());
  if (slot.have && slot.data != data && !assembling_conflict_) {
    assembling_conflict_ = Conflict{std::nullopt, f.id, slot.where, where, false};
  }
  if (!slot.have) slot = Slot{true, data, where};
}

void Decoder::add_conflict(const Conflict& c) {
  ++s_.conflicts;
  if (s_.conflict_list.size() < kMaxListed) s_.conflict_list.push_back(c);
}

void Decoder::on_record(const fw::OutputRecord& r, std::uint64_t time_us, std::uint64_t where) {
  ++s_.records;
  s_.status_bits_seen |= r.status;
  if (!s_.first_sequence) s_.first_sequence = r.sequence;
  const std::uint32_t seq = r.sequence;
  if (highest_ && seq <= *highest_) {
    const std::uint32_t hi = *highest_;
    if (hi - seq > kReorderWindow && seq <= kReorderWindow) {
      // Back near 0, far behind anything seen: the node restarted (RESET) and counts again.
      release_all();
      restart_pending_ = true;
      highest_.reset();
    } else if (held_.count(seq) != 0 || (released_ && seq == *released_)) {
      const auto held = held_.find(seq);
      const Held& first = held != held_.end() ? held->second : *released_record_;
      if (first.record == r) {  // every field, the 32-bit status included
        ++s_.duplicates;
        --s_.records;
        return;
      }
      // Two different records under one sequence number: neither is trusted
      // (the first stays only if it was handed on already).
      add_conflict({seq, 0, first.where, where, held == held_.end()});
      if (held != held_.end()) {
        held_.erase(held);
        --s_.records;
      }
      --s_.records;
      return;
    } else if (released_ && seq < *released_ && !restart_pending_) {
      // Later than the window: its place was written already.
      ++s_.late_dropped;
      --s_.records;
      return;
    } else {
      ++s_.out_of_order;
      if (s_.out_of_order_list.size() < kMaxListed) s_.out_of_order_list.push_back({seq, hi, time_us});
    }
  }
  if (!highest_ || seq > *highest_) highest_ = seq;
  held_.emplace(seq, Held{r, time_us, where});
  while (held_.size() > kReorderWindow) {
    const auto first = held_.begin();
    const Held h = first->second;
    held_.erase(first);
    release(h);
  }
}

void Decoder::release(const Held& h) {
  const fw::OutputRecord& r = h.record;
  if (released_) {
    const std::uint32_t last = *released_;
    if (restart_pending_) {
      ++s_.restarts;
      if (s_.restart_list.size() < kMaxListed) s_.restart_list.push_back({last, r.sequence, h.time_us});
    } else if (r.sequence > last + 1) {
      const bool node_dropped = (r.status & fw::status_bits::kCanRecordsDropped) != 0;
      ++s_.gaps;
      s_.missing_records += r.sequence - last - 1;
      if (node_dropped) s_.missing_node_dropped += r.sequence - last - 1;
      if (s_.gap_list.size() < kMaxListed) s_.gap_list.push_back({last + 1, r.sequence - 1, h.time_us, node_dropped});
    }
  }
  restart_pending_ = false;
  released_ = r.sequence;
  released_record_ = h;
  s_.last_sequence = r.sequence;
  if (on_record_) on_record_(r);
}

void Decoder::release_all() {
  for (const auto& [seq, h] : held_) release(h);
  held_.clear();
}

void Decoder::on_malformed_line(std::uint64_t line, std::string reason) {
  ++s_.malformed_lines;
  if (s_.malformed_list.size() < kMaxListed) s_.malformed_list.push_back({line, std::move(reason)});
}

void Decoder::on_status(const can::NodeStatus& st) {
  ++s_.node_status_frames;
  s_.node_flags_seen |= st.flags;
  if (!s_.first_status) s_.first_status = st;
  if (s_.last_status) {
    // Cumulative, saturating 16-bit counters: count what they grew by while
    // we listened; a decrease means the node's counters restarted.
    const can::NodeStatus& prev = *s_.last_status;
    s_.records_dropped +=
        st.records_dropped >= prev.records_dropped ? st.records_dropped - prev.records_dropped : st.records_dropped;
    s_.adc_lost_blocks +=
        st.adc_lost_blocks >= prev.adc_lost_blocks ? st.adc_lost_blocks - prev.adc_lost_blocks : st.adc_lost_blocks;
  }
  s_.last_status = st;
}

void Decoder::finish() {
  if (finished_) return;
  finished_ = true;
  if (asm_.started && asm_.have != 0) {
    ++asm_.incomplete;
    if (asm_.have == kVersion1Frames && !sequence_frames_seen_) ++s_.version1_records;
  }
  asm_.have = 0;
  asm_.started = false;
  if (assembling_conflict_) add_conflict(*assembling_conflict_);
  assembling_conflict_.reset();
  release_all();
  s_.crc_errors_records = asm_.crc_errors;
  s_.incomplete = asm_.incomplete;
}

std::string version_refusal_text(const Summary& s) {
  std::string out;
  if (s.unknown_version_records > 0) {
    out = fmt::format("{} records of protocol version {} refused", s.unknown_version_records, s.unknown_version);
  }
  if (s.version1_records > 0) {
    out += fmt::format("{}{} records of protocol version 1 (no RLG_RECORD_SEQUENCE frame, or a 48-byte FD frame) refused",
                       out.empty() ? "" : "; ", s.version1_records);
  }
  if (out.empty()) return out;
  return fmt::format("{}: this rlg-canlog reads protocol version {} only (firmware/can-protocol.md); they are not in "
                     "the records",
                     out, can::kProtocolVersion);
}

std::string opcode_name(std::uint8_t opcode) {
  switch (static_cast<can::Opcode>(opcode)) {
    case can::Opcode::SetA: return "SET_A";
    case can::Opcode::SetB: return "SET_B";
    case can::Opcode::ApplyAb: return "APPLY_AB";
    case can::Opcode::StartCalibration: return "START_CALIBRATION";
    case can::Opcode::StopCalibration: return "STOP_CALIBRATION";
    case can::Opcode::Reset: return "RESET";
    case can::Opcode::QueryStatus: return "QUERY_STATUS";
  }
  return fmt::format("opcode 0x{:02X}", opcode);
}

std::string node_flag_names(std::uint8_t flags) {
  namespace nf = can::node_flags;
  const std::pair<std::uint8_t, const char*> names[] = {{nf::kCompensationOn, "compensation_on"},
                                                        {nf::kCalibrating, "calibrating"},
                                                        {nf::kEstimateValid, "estimate_valid"},
                                                        {nf::kBusRecovered, "bus_recovered"},
                                                        {nf::kFdFrames, "fd_frames"},
                                                        {nf::kFramesDropped, "frames_dropped"}};
  std::string out;
  for (const auto& [bit, name] : names) {
    if (flags & bit) out += (out.empty() ? "" : ", ") + std::string(name);
  }
  if (flags & 0xC0U) out += fmt::format("{}unknown 0x{:02X}", out.empty() ? "" : ", ", flags & 0xC0U);
  return out.empty() ? "none" : out;
}

std::string refusal_explained(can::Refusal r, std::uint32_t detail) {
  std::string text = can::refusal_text(r);
  switch (r) {
    case can::Refusal::BadLength: return fmt::format("{} (it had {})", text, detail);
    case can::Refusal::UnknownOpcode: return fmt::format("{} (0x{:02X})", text, detail);
    case can::Refusal::UnknownId: return fmt::format("{} (0x{:03X})", text, detail);
    case can::Refusal::ValueOutOfRange: {
      static const char* const fields[] = {"?", "a", "b", "records per sub-window", "sub-windows", "apply flag",
                                           "reset key"};
      return fmt::format("{} (field {})", text, detail < 7 ? fields[detail] : "?");
    }
    case can::Refusal::NotStaged:
      return fmt::format("{} ({} missing)", text, detail == 3 ? "a and b" : detail == 1 ? "a" : detail == 2 ? "b" : "?");
    default: return text;
  }
}

std::string summary_text(const Summary& s) {
  std::string out;
  auto line = [&](const std::string& l) { out += l + "\n"; };
  const double span_s = s.frames > 1 ? static_cast<double>(s.last_time_us - s.first_time_us) / 1e6 : 0.0;
  line(fmt::format("  frames: {} over {:.3f} s ({} record frames, {} node status, {} ACK, {} commands, {} error "
                   "frames, {} not the gyro's)",
                   s.frames, span_s, s.record_frames, s.node_status_frames, s.acks, s.commands_seen, s.error_frames,
                   s.other_frames));
  if (s.first_sequence) {
    line(fmt::format("  records: {} (sequence {} .. {}), record flags seen: {}", s.records, *s.first_sequence,
                     *s.last_sequence, host::status_names(s.status_bits_seen)));
  } else {
    line("  records: 0");
  }
  std::string gaps = fmt::format("  sequence gaps: {} ({} records missing, {} of them dropped by the gyro's queue and "
                                 "flagged)",
                                 s.gaps, s.missing_records, s.missing_node_dropped);
  for (std::size_t i = 0; i < s.gap_list.size() && i < 20; ++i) {
    gaps += fmt::format("{} {}..{}{}", i == 0 ? ":" : ",", s.gap_list[i].first, s.gap_list[i].last,
                        s.gap_list[i].node_dropped ? " (gyro queue)" : "");
  }
  if (s.gap_list.size() > 20) gaps += ", ...";
  line(gaps);
  if (s.out_of_order > 0 || s.late_dropped > 0 || s.duplicates > 0) {
    std::string oo = fmt::format("  out of order: {} records arrived after a later one and were put back in their place",
                                 s.out_of_order);
    for (std::size_t i = 0; i < s.out_of_order_list.size() && i < 20; ++i) {
      oo += fmt::format("{} {} after {}", i == 0 ? ":" : ",", s.out_of_order_list[i].sequence, s.out_of_order_list[i].after);
    }
    if (s.out_of_order_list.size() > 20) oo += ", ...";
    if (s.late_dropped > 0) {
      oo += fmt::format("; {} came more than {} records late and were left out", s.late_dropped, kReorderWindow);
    }
    if (s.duplicates > 0) oo += fmt::format("; {} duplicates left out", s.duplicates);
    line(oo);
  }
  if (s.conflicts > 0) {
    std::string c = fmt::format("  ERRORS: {} conflicting duplicates (one record arrived twice with different data; "
                                "left out of the records)", s.conflicts);
    for (std::size_t i = 0; i < s.conflict_list.size() && i < 20; ++i) {
      const Conflict& k = s.conflict_list[i];
      c += fmt::format("\n    {}{}: {}s {} and {}{}", k.sequence ? fmt::format("record {}", *k.sequence) : "a record",
                       k.frame_id != 0 ? fmt::format(", frame 0x{:03X}", k.frame_id) : std::string(), s.position,
                       k.first, k.second,
                       k.kept_first ? " (the first copy had been written already: it stays in the records)" : "");
    }
    if (s.conflicts > 20) c += fmt::format("\n    ... ({} more in --summary)", s.conflicts - 20);
    line(c);
  }
  if (s.restarts > 0) {
    std::string rs = fmt::format("  sequence restarts (node reset): {}", s.restarts);
    for (std::size_t i = 0; i < s.restart_list.size() && i < 10; ++i) {
      rs += fmt::format("{} {} -> {}", i == 0 ? ":" : ",", s.restart_list[i].from, s.restart_list[i].to);
    }
    line(rs);
  }
  line(fmt::format("  CRC errors: {} in record frames, {} in other frames; incomplete records: {}; wrong lengths: {}",
                   s.crc_errors_records, s.crc_errors_other, s.incomplete, s.bad_length));
  if (const std::string v = version_refusal_text(s); !v.empty()) line("  " + v);
  if (s.malformed_lines > 0) {
    std::string ml = fmt::format("  malformed lines skipped: {}", s.malformed_lines);
    for (std::size_t i = 0; i < s.malformed_list.size() && i < 20; ++i) {
      ml += fmt::format("\n    line {}: {}", s.malformed_list[i].line, s.malformed_list[i].reason);
    }
    if (s.malformed_lines > 20) ml += fmt::format("\n    ... ({} more; all line numbers in --summary, up to {})",
                                                  s.malformed_lines - 20, kMaxListed);
    line(ml);
  }
  if (s.last_status) {
    const auto& st = *s.last_status;
    line(fmt::format("  node status: records dropped by the transmit queue {} and lost ADC blocks {} while listening "
                     "(counters now {}, {}); flags now: {}; last refusal: {}",
                     s.records_dropped, s.adc_lost_blocks, st.records_dropped, st.adc_lost_blocks, node_flag_names(st.flags),
                     st.last_refusal == 0 ? std::string("none")
                                          : can::refusal_text(static_cast<can::Refusal>(st.last_refusal))));
    if ((s.node_flags_seen & ~st.flags) != 0) {
      line(fmt::format("  node flags seen at some time: {}", node_flag_names(s.node_flags_seen)));
    }
  } else {
    line("  node status: none received");
  }
  if (s.param_a_q40 || s.param_b_q40) {
    line(fmt::format("  a, b in force (last PARAM_A, PARAM_B): a = {}, b = {} counts per sample unit",
                     s.param_a_q40 ? fmt::format("{:.9e}", static_cast<double>(*s.param_a_q40) / 1099511627776.0) : "?",
                     s.param_b_q40 ? fmt::format("{:.9e}", static_cast<double>(*s.param_b_q40) / 1099511627776.0) : "?"));
  }
  if (s.acks > 0) {
    std::string acks = fmt::format("  ACKs: {} ({} refused)", s.acks, s.refused);
    for (std::size_t i = 0; i < s.ack_list.size() && i < 20; ++i) {
      const auto& a = s.ack_list[i].ack;
      acks += fmt::format("{} {} #{} {}", i == 0 ? ":" : ",", opcode_name(a.opcode), a.counter,
                          a.result == can::Refusal::None ? "accepted" : "refused: " + refusal_explained(a.result, a.detail));
    }
    line(acks);
  }
  return out;
}

namespace {
double seconds(std::uint64_t us) { return static_cast<double>(us) / 1e6; }
}  // namespace

nlohmann::json summary_json(const Summary& s, double fs) {
  using nlohmann::json;
  json gaps = json::array();
  for (const auto& g : s.gap_list) {
    gaps.push_back({{"first", g.first}, {"last", g.last}, {"time_s", seconds(g.time_us)}, {"node_dropped", g.node_dropped}});
  }
  json restarts = json::array();
  for (const auto& r : s.restart_list) restarts.push_back({{"from", r.from}, {"to", r.to}, {"time_s", seconds(r.time_us)}});
  json out_of_order = json::array();
  for (const auto& o : s.out_of_order_list) {
    out_of_order.push_back({{"sequence", o.sequence}, {"after", o.after}, {"time_s", seconds(o.time_us)}});
  }
  json conflicts = json::array();
  for (const auto& k : s.conflict_list) {
    conflicts.push_back({{"sequence", k.sequence ? json(*k.sequence) : json(nullptr)},
                         {"frame_id", k.frame_id != 0 ? json(fmt::format("0x{:03X}", k.frame_id)) : json(nullptr)},
                         {s.position + std::string("s"), {k.first, k.second}},
                         {"first_copy_in_records", k.kept_first}});
  }
  json malformed = json::array();
  for (const auto& m : s.malformed_list) malformed.push_back({{"line", m.line}, {"reason", m.reason}});
  json acks = json::array();
  for (const auto& a : s.ack_list) {
    acks.push_back({{"time_s", seconds(a.time_us)},
                    {"opcode", opcode_name(a.ack.opcode)},
                    {"counter", a.ack.counter},
                    {"result", static_cast<int>(a.ack.result)},
                    {"result_text", refusal_explained(a.ack.result, a.ack.detail)},
                    {"detail", a.ack.detail}});
  }
  auto status_json = [](const std::optional<can::NodeStatus>& st) -> json {
    if (!st) return nullptr;
    return {{"records_dropped", st->records_dropped},
            {"adc_lost_blocks", st->adc_lost_blocks},
            {"flags", st->flags},
            {"flags_text", node_flag_names(st->flags)},
            {"last_refusal", st->last_refusal}};
  };
  json j = {
      {"sample_rate_hz", fs},
      {"frames", s.frames},
      {"first_time_s", seconds(s.first_time_us)},
      {"last_time_s", seconds(s.last_time_us)},
      {"record_frames", s.record_frames},
      {"records", s.records},
      {"first_sequence", s.first_sequence ? json(*s.first_sequence) : json(nullptr)},
      {"last_sequence", s.last_sequence ? json(*s.last_sequence) : json(nullptr)},
      {"sequence_gaps", s.gaps},
      {"missing_records", s.missing_records},
      {"missing_records_node_dropped", s.missing_node_dropped},
      {"gaps", gaps},
      {"gaps_listed_complete", s.gap_list.size() == s.gaps},
      {"sequence_restarts", s.restarts},
      {"restarts", restarts},
      {"out_of_order_records", s.out_of_order},
      {"out_of_order", out_of_order},
      {"late_records_left_out", s.late_dropped},
      {"duplicate_records_left_out", s.duplicates},
      {"conflicting_duplicates", s.conflicts},
      {"conflicts", conflicts},
      {"malformed_lines", s.malformed_lines},
      {"malformed", malformed},
      {"malformed_listed_complete", s.malformed_list.size() == s.malformed_lines},
      {"crc_errors_record_frames", s.crc_errors_records},
      {"crc_errors_other_frames", s.crc_errors_other},
      {"incomplete_records", s.incomplete},
      {"protocol_version", can::kProtocolVersion},
      {"unknown_version_records", s.unknown_version_records},
      {"unknown_version", s.unknown_version_records > 0 ? json(s.unknown_version) : json(nullptr)},
      {"version1_records", s.version1_records},
      {"wrong_length_frames", s.bad_length},
      {"record_status_bits_seen", s.status_bits_seen},
      {"record_status_seen_text", host::status_names(s.status_bits_seen)},
      {"node_status_frames", s.node_status_frames},
      {"node_records_dropped_while_listening", s.records_dropped},
      {"node_adc_lost_blocks_while_listening", s.adc_lost_blocks},
      {"node_flags_seen", s.node_flags_seen},
      {"node_status_first", status_json(s.first_status)},
      {"node_status_last", status_json(s.last_status)},
      {"param_a_q40", s.param_a_q40 ? json(*s.param_a_q40) : json(nullptr)},
      {"param_b_q40", s.param_b_q40 ? json(*s.param_b_q40) : json(nullptr)},
      {"acks", s.acks},
      {"refused", s.refused},
      {"ack_list", acks},
      {"commands_seen", s.commands_seen},
      {"error_frames", s.error_frames},
      {"other_frames", s.other_frames},
  };
  return j;
}

}  // namespace rlg::canlog
