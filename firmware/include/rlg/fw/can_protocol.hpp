// The CAN protocol of the gyro (firmware/can-protocol.md, firmware/rlg-lockin.dbc):
// how an output record travels as frames, the node status, and the
// configuration commands with their acknowledge/refusal. Portable: used by
// the Linux daemon, the QEMU image and the STM32H7 port alike; no heap, no
// exceptions, no I/O.
//
// Every frame ends with a counter byte and a CRC-8/AUTOSAR byte (poly 0x2F,
// init 0xFF, xor-out 0xFF, not reflected; check value 0xDF for "123456789"),
// computed over the 11-bit identifier as two bytes (low byte first) and then
// every data byte before the CRC. Multi-byte fields are little-endian
// (DBC byte order "Intel", @1).
//
// Protocol version 2 (kProtocolVersion): the 32-bit record status word, the
// full 32-bit sequence and the version itself in every record (classic:
// RLG_RECORD_SEQUENCE; FD: byte 48 of the 64-byte frame). Version 1, before
// the field existed, had 6 classic frames and a 48-byte FD frame with a
// 16-bit status; a receiver refuses records of a version it does not know.
#pragma once

#include <cstddef>
#include <cstdint>

#include "rlg/fw/output_record.hpp"

namespace rlg::fw::can {

// ---- identifiers (11-bit) ----
inline constexpr std::uint32_t kIdG = 0x110;           ///< G = X - aY - bZ, counts Q.24 (int48)
inline constexpr std::uint32_t kIdX = 0x111;           ///< X, counts Q.24 (int48)
inline constexpr std::uint32_t kIdY = 0x112;           ///< Y, sample units Q.16 (int48)
inline constexpr std::uint32_t kIdZ = 0x113;           ///< Z, sample units Q.16 (int48)
inline constexpr std::uint32_t kIdRecordInfo = 0x114;  ///< status word (u32), crossings (u16)
inline constexpr std::uint32_t kIdRecordTime = 0x115;  ///< end sample index (u48)
inline constexpr std::uint32_t kIdRecordSequence = 0x116;  ///< sequence bits 8..31 (u24), protocol version (u8)
inline constexpr std::uint32_t kIdNodeStatus = 0x118;  ///< drops, lost ADC blocks, flags
inline constexpr std::uint32_t kIdParamA = 0x119;      ///< a in force, Q.40 (int48)
inline constexpr std::uint32_t kIdParamB = 0x11A;      ///< b in force, Q.40 (int48)
inline constexpr std::uint32_t kIdRecordFd = 0x120;    ///< the whole record in one 48-byte CAN FD frame
inline constexpr std::uint32_t kIdCommand = 0x140;     ///< host -> gyro
inline constexpr std::uint32_t kIdAck = 0x141;         ///< gyro -> host
inline constexpr std::uint32_t kIdCommandRangeFirst = 0x140;  ///< ids 0x140..0x14F are the gyro's: others there are refused
inline constexpr std::uint32_t kIdCommandRangeLast = 0x14F;

inline constexpr std::uint8_t kFlagFd = 1U << 0;   ///< CAN FD frame
inline constexpr std::uint8_t kFlagBrs = 1U << 1;  ///< CAN FD bit-rate switch
inline constexpr std::uint8_t kFlagEff = 1U << 2;  ///< 29-bit identifier
inline constexpr std::uint8_t kFlagRtr = 1U << 3;  ///< remote request
inline constexpr std::uint8_t kFlagEsi = 1U << 4;  ///< CAN FD error state indicator (received frames)

struct Frame {
  std::uint32_t id = 0;
  std::uint8_t len = 0;    ///< data bytes: 0..8 classic, 0..64 FD
  std::uint8_t flags = 0;  ///< kFlag*
  std::uint8_t data[64] = {};
};

enum class FrameFormat : std::uint8_t { Classic, Fd };

/// The protocol's version, in every record (RLG_RECORD_SEQUENCE, the FD
/// frame): records of another version are refused (FeedResult::UnknownVersion).
inline constexpr std::uint8_t kProtocolVersion = 2;

inline constexpr std::uint32_t kRecordFramesClassic = 7;
inline constexpr std::uint32_t kMaxFramesPerRecord = 7;
inline constexpr std::uint8_t kRecordFdLength = 64;

/// Record status bit added on the bus only: a field did not fit its frame
/// (classic int48 fields) and was saturated.
inline constexpr std::uint32_t kStatusCanSaturated = 1U << 15;

// ---- CRC-8/AUTOSAR ----
std::uint8_t crc8_autosar(const std::uint8_t* bytes, std::size_t n, std::uint8_t crc = 0xFF);
/// The frame's CRC as defined above (over id and data[0 .. len-2]).
std::uint8_t frame_crc(const Frame& f);
/// Put counter at data[len-2] and the CRC at data[len-1].
void seal(Frame& f, std::uint8_t counter);
bool crc_ok(const Frame& f);

// ---- records ----
/// Frames for one record, in the order they go on the bus; returns the count
/// (7 classic: G, X, Y, Z, info, time, sequence; or 1 FD). `out` holds kMaxFramesPerRecord.
std::uint32_t pack_record(const OutputRecord& r, FrameFormat format, Frame* out);

/// Reassembles records from frames (any order within a record, records in
/// sequence). Completed records come out of feed(); problems are counted.
struct RecordAssembler {
  OutputRecord partial{};
  std::uint8_t partial_version = 0;  ///< the protocol version RLG_RECORD_SEQUENCE gave for `counter`
  std::uint32_t have = 0;         ///< bit per classic frame received for `counter`
  std::uint8_t counter = 0;
  bool started = false;
  std::uint64_t crc_errors = 0;
  std::uint64_t incomplete = 0;   ///< records abandoned with frames missing
  std::uint64_t unknown_version = 0;  ///< whole records refused: their protocol version is not kProtocolVersion
  std::uint8_t last_unknown_version = 0;
};
enum class FeedResult : std::uint8_t { NotRecord, Pending, Complete, BadCrc, BadLength, UnknownVersion };
/// Feed one frame; on Complete `out` holds the record (status with
/// kStatusCanSaturated if it was set on the bus). A record of another
/// protocol version is not decoded: UnknownVersion, counted, `out` untouched.
FeedResult feed(RecordAssembler& a, const Frame& f, OutputRecord& out);

// ---- node status ----
namespace node_flags {
inline constexpr std::uint8_t kCompensationOn = 1U << 0;
inline constexpr std::uint8_t kCalibrating = 1U << 1;     ///< on-device estimation running
inline constexpr std::uint8_t kEstimateValid = 1U << 2;
inline constexpr std::uint8_t kBusRecovered = 1U << 3;    ///< bus-off / interface down happened since start
inline constexpr std::uint8_t kFdFrames = 1U << 4;
inline constexpr std::uint8_t kFramesDropped = 1U << 5;   ///< an answer frame found no room, or the binding gave a frame up, since start
}  // namespace node_flags

struct NodeStatus {
  std::uint16_t records_dropped = 0;  ///< whole records dropped by the transmit queue since start (saturating)
  std::uint16_t adc_lost_blocks = 0;  ///< ADC blocks lost or corrupt (saturating)
  std::uint8_t flags = 0;             ///< node_flags
  std::uint8_t last_refusal = 0;      ///< Refusal of the last refused command, 0 none
};
Frame pack_node_status(const NodeStatus& s, std::uint8_t counter);
bool unpack_node_status(const Frame& f, NodeStatus& s);
Frame pack_param(std::uint32_t id, std::int64_t q40, std::uint8_t counter);
std::int64_t unpack_int48(const std::uint8_t* p);

// ---- commands ----
enum class Opcode : std::uint8_t {
  SetA = 0x01,              ///< stage a (int40 Q.40 in bytes 1-5)
  SetB = 0x02,              ///< stage b
  ApplyAb = 0x03,           ///< byte 1: 1 = put the staged a, b in force and compensate; 0 = compensation off (G = X)
  StartCalibration = 0x04,  ///< bytes 1-2 records per sub-window (0: 75), byte 3 sub-windows (0: 8, max 16)
  StopCalibration = 0x05,   ///< stop on-device estimation; the last estimate stays in force
  Reset = 0x06,             ///< byte 1 must be 0xA5: restart the pipeline from the boot configuration
  QueryStatus = 0x07,       ///< answered by NODE_STATUS, PARAM_A, PARAM_B, then the ACK
};

enum class Refusal : std::uint8_t {
  None = 0,
  BadCrc = 1,          ///< CRC-8 does not match
  BadLength = 2,       ///< DLC is not 8
  UnknownOpcode = 3,
  ValueOutOfRange = 4, ///< detail: which field (1 = a, 2 = b, 3 = records, 4 = sub-windows, 5 = apply flag, 6 = reset key)
  NotStaged = 5,       ///< ApplyAb 1 before both SetA and SetB
  UnknownId = 6,       ///< an id in 0x142..0x14F
  BadFormat = 7,       ///< FD or remote frame on a command id, or reserved bytes not zero (extended frames are not ours)
  Busy = 8,            ///< ApplyAb while on-device calibration runs (stop it first)
};
const char* refusal_text(Refusal r);

struct Command {
  Opcode opcode{};
  std::uint8_t counter = 0;        ///< the host's command counter (echoed in the ACK)
  std::int64_t value_q40 = 0;      ///< SetA / SetB
  std::uint8_t flag = 0;           ///< ApplyAb
  std::uint16_t sub_records = 0;   ///< StartCalibration (resolved defaults)
  std::uint8_t sub_windows = 0;
};

struct ParseResult {
  Refusal refusal = Refusal::None;
  std::uint32_t detail = 0;
  bool for_us = false;  ///< the id is in the gyro's command range
  Command command{};
};

/// Parse one received frame. Frames outside 0x140..0x14F are not ours
/// (for_us false). |a|, |b| must stay within +-2e-3 (the firmware's limit).
ParseResult parse_command(const Frame& f);

/// Host side: build a command frame.
Frame make_command(const Command& c);
/// The ACK/refusal frame for a command (opcode may be anything the host sent).
Frame make_ack(std::uint8_t opcode, Refusal r, std::uint32_t detail, std::uint8_t counter);
struct Ack {
  std::uint8_t opcode = 0;
  Refusal result = Refusal::None;
  std::uint32_t detail = 0;
  std::uint8_t counter = 0;
};
bool unpack_ack(const Frame& f, Ack& a);

// ---- candump -L log lines ----
/// "(seconds.micro) iface ID#DATA" (classic), "ID##<flags>DATA" (FD; flags
/// nibble 1 BRS, 2 ESI) or "ID#R<len>" (remote, len when not 0), as can-utils writes;
/// returns the length written without the NUL, or 0 if `cap` is too small.
std::size_t format_candump_line(const Frame& f, std::uint64_t time_us, const char* iface, char* buf, std::size_t cap);

}  // namespace rlg::fw::can
