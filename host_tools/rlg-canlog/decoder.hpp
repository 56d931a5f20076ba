// rlg-canlog's receive side: every frame the gyro sends (firmware/can-protocol.md)
// goes through Decoder::on_frame, which reassembles records
// (rlg::fw::can::feed), checks the sequence, and keeps the counts of what
// went wrong and what the node said (status, ACKs, parameters).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rlg/fw/can_protocol.hpp"
#include "rlg/fw/output_record.hpp"

namespace rlg::canlog {

/// Records that never arrived: sequence numbers first..last (inclusive).
struct Gap {
  std::uint32_t first = 0, last = 0;
  std::uint64_t time_us = 0;  ///< when the record after the gap arrived
  bool node_dropped = false;  ///< the record after it carries can_records_dropped: the gyro's queue dropped them
};

/// The sequence went backwards (the node was reset, or records came out of order).
struct Restart {
  std::uint32_t from = 0, to = 0;
  std::uint64_t time_us = 0;
};

/// A record that arrived after one with a higher sequence number (two
/// swapped records: "3" after "4"): put back in its place, not a gap.
struct OutOfOrder {
  std::uint32_t sequence = 0;
  std::uint32_t after = 0;    ///< the highest sequence seen when it arrived
  std::uint64_t time_us = 0;
};

/// A line of the candump log that is not a candump line (skipped).
struct MalformedLine {
  std::uint64_t line = 0;
  std::string reason;
};

/// Two copies of one record that differ (two nodes sending on the gyro's
/// identifiers, a corrupted frame with a good CRC): nothing tells which is
/// right, so the record is left out of the CSV (kept_first: the first copy
/// had been written already, 16 records before).
struct Conflict {
  std::optional<std::uint32_t> sequence;  ///< unknown when the record never completed
  std::uint32_t frame_id = 0;             ///< the classic frame sent twice; 0 for two whole records
  std::uint64_t first = 0, second = 0;    ///< where each copy arrived: log line (or frame number, live)
  bool kept_first = false;
};

struct AckSeen {
  std::uint64_t time_us = 0;
  fw::can::Ack ack{};
};

struct Summary {
  std::uint64_t frames = 0;           ///< every frame seen
  std::uint64_t record_frames = 0;    ///< frames on the record ids with a good CRC and length
  std::uint64_t records = 0;          ///< complete records
  std::optional<std::uint32_t> first_sequence, last_sequence;
  std::uint64_t gaps = 0;             ///< runs of missing sequence numbers
  std::uint64_t missing_records = 0;  ///< sequence numbers in those runs
  std::uint64_t missing_node_dropped = 0;  ///< of them, in gaps the gyro flagged as its queue's drops
  std::vector<Gap> gap_list;          ///< the first kMaxListed of them
  std::uint64_t restarts = 0;
  std::vector<Restart> restart_list;
  std::uint64_t out_of_order = 0;       ///< records that came late and were put back in sequence order
  std::vector<OutOfOrder> out_of_order_list;
  std::uint64_t late_dropped = 0;       ///< came later than the reorder window: left out of the records (and their gap stays)
  std::uint64_t duplicates = 0;         ///< a record that came again, the same in every field: left out
  std::uint64_t conflicts = 0;          ///< a record that came again with other data (an error): left out
  std::vector<Conflict> conflict_list;  ///< the first kMaxListed
  const char* position = "line";        ///< what Conflict::first, second count: "line" (a log) or "frame" (live)
  std::uint64_t malformed_lines = 0;    ///< log lines that are not candump lines (skipped)
  std::vector<MalformedLine> malformed_list;
  std::uint64_t crc_errors_records = 0;  ///< record frames with a bad CRC-8 (the assembler's count)
  std::uint64_t crc_errors_other = 0;    ///< node status, parameter and ACK frames with a bad CRC-8
  std::uint64_t bad_length = 0;          ///< gyro frames with the wrong data length
  std::uint64_t incomplete = 0;          ///< records abandoned with frames missing
  /// Records refused for their protocol version (not decoded, not handed
  /// on): another version's RLG_RECORD_SEQUENCE / FD byte 48 (the last one
  /// seen in unknown_version), or version 1's frames (6 classic frames
  /// without RLG_RECORD_SEQUENCE, or a 48-byte FD frame).
  std::uint64_t unknown_version_records = 0;
  std::uint8_t unknown_version = 0;
  std::uint64_t version1_records = 0;
  std::uint32_t status_bits_seen = 0;    ///< OR of every record's status word

  std::uint64_t node_status_frames = 0;
  std::optional<fw::can::NodeStatus> first_status, last_status;
  std::uint64_t records_dropped = 0;  ///< records the gyro's queue dropped while we listened (RecordsDropped increase)
  std::uint64_t adc_lost_blocks = 0;  ///< ADC blocks the gyro lost while we listened (AdcLostBlocks increase)
  std::uint8_t node_flags_seen = 0;   ///< OR of the node status flags
  std::optional<std::int64_t> param_a_q40, param_b_q40;  ///< the last PARAM_A, PARAM_B

  std::uint64_t acks = 0;             ///< ACK frames (accepted and refused)
  std::uint64_t refused = 0;          ///< ACKs with a refusal
  std::vector<AckSeen> ack_list;      ///< the first kMaxListed
  std::uint64_t commands_seen = 0;    ///< command frames (0x140..0x14F but 0x141) on the bus
  std::uint64_t error_frames = 0;     ///< SocketCAN error frames (bus errors, bus-off)
  std::uint64_t other_frames = 0;     ///< ids that are not the gyro's
  std::uint64_t first_time_us = 0, last_time_us = 0;
};

inline constexpr std::size_t kMaxListed = 1000;

/// Records are handed on in sequence order: a complete record waits until
/// kReorderWindow later ones have arrived (or the input ends), so one that
/// arrives up to that many records late is put back in its place (counted as
/// out of order, not as missing). One that comes later still is left out and
/// counted (late_dropped); a sequence that drops back further than the
/// window to a number within the window's length of 0 is a restart of the
/// node (RESET counts from 0 again; a reset within a log's first 16 records
/// shows as duplicates).
inline constexpr std::size_t kReorderWindow = 16;

class Decoder {
 public:
  using RecordSink = std::function<void(const fw::OutputRecord&)>;
  /// `from_log`: frames come with their log line numbers (else they are
  /// numbered as they arrive), which the summary names.
  explicit Decoder(RecordSink on_record, bool from_log = true) : on_record_(std::move(on_record)) {
    s_.position = from_log ? "line" : "frame";
  }

  /// One received frame with its receive time and, from a log, its line (0:
  /// number it as the frames come). Error frames (SocketCAN's CAN_ERR_FLAG)
  /// are only counted.
  void on_frame(const fw::can::Frame& f, std::uint64_t time_us, bool error_frame = false, std::uint64_t line = 0);
  /// A log line that was not a candump line (skipped): counted, the first kMaxListed listed.
  void on_malformed_line(std::uint64_t line, std::string reason);
  /// The end of the input: a record still being assembled counts as
  /// incomplete; the records waiting in the reorder window are handed on.
  void finish();

  const Summary& summary() const { return s_; }

 private:
  struct Held {
    fw::OutputRecord record;
    std::uint64_t time_us;
    std::uint64_t where;  ///< the line (or frame number) that completed it
  };
  /// The classic frames of the record being assembled: what each slot got, and where.
  struct Slot {
    bool have = false;
    std::array<std::uint8_t, 8> data{};
    std::uint64_t where = 0;
  };
  /// A classic record frame, before the assembler takes it: one whose slot
  /// of the record being assembled already holds other data makes that
  /// record a conflict (left out when it completes).
  void note_record_frame(const fw::can::Frame& f, std::uint64_t where);
  void on_record(const fw::OutputRecord& r, std::uint64_t time_us, std::uint64_t where);
  void add_conflict(const Conflict& c);
  void release(const Held& h);
  void release_all();
  void on_status(const fw::can::NodeStatus& st);

  RecordSink on_record_;
  fw::can::RecordAssembler asm_{};
  Summary s_;
  std::map<std::uint32_t, Held> held_;            ///< complete records waiting for their turn, by sequence
  std::optional<std::uint32_t> highest_;          ///< the highest sequence arrived since the last restart
  std::optional<std::uint32_t> released_;         ///< the last sequence handed on
  std::optional<Held> released_record_;           ///< and its record, to tell a repeat of it from a conflict
  std::array<Slot, fw::can::kRecordFramesClassic> slots_{};
  std::optional<std::uint8_t> slots_counter_;     ///< the record counter the slots belong to
  std::optional<Conflict> assembling_conflict_;   ///< the record being assembled had a frame twice, differently
  bool restart_pending_ = false;                  ///< the next release follows a restart
  bool finished_ = false;
  bool sequence_frames_seen_ = false;             ///< an RLG_RECORD_SEQUENCE frame came (the log is not version 1's)
};

/// Names of the commands' opcodes ("SET_A", ...) and of node flags.
std::string opcode_name(std::uint8_t opcode);
std::string node_flag_names(std::uint8_t flags);
/// "a command value is out of range (field b)": the refusal with its detail explained.
std::string refusal_explained(fw::can::Refusal r, std::uint32_t detail);

/// Records refused for their protocol version, said for a user; "" when none.
std::string version_refusal_text(const Summary& s);

/// The summary as the text rlg-canlog prints and as the --summary JSON.
std::string summary_text(const Summary& s);
nlohmann::json summary_json(const Summary& s, double sample_rate_hz);

}  // namespace rlg::canlog
