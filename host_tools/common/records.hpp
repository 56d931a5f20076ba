// Output records as the host tools write and read them: the CSV of rlg-run,
// rlg-paper, rlg-canlog and rlg-gyrod. Every refusal names the file and the
// line.
//
// A records file is the header lines "# key: value" (RecordsMeta: what made
// the records, from what, at which rates), comment lines, the column line,
// then one line per record:
//
//   # rlg-lockin records
//   # source: rlg-run
//   # input: replaying capture.bin
//   # sample_rate_hz: 2000000
//   # output_rate_hz: 1
//   # ...
//   #   x_counts = ... (column descriptions: indented, not fields)
//   sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings
//   0,2.000000000,...
#pragma once

#include <cstdint>
#include <filesystem>
#include <istream>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "output_file.hpp"

namespace rlg::host {

class RecordsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Record {
  std::uint32_t sequence;
  double t_end_s;
  double x_counts;
  double y_samples;
  double z_samples;
  double g_counts;   ///< G = X - a Y - b Z as the firmware made it (= X without a calibration)
  std::uint32_t status;
  std::uint32_t crossings;
};

/// The structured header of a records file. Fields without a value are not
/// written; a reader gets what the file has (unknown keys in `extra`).
struct RecordsMeta {
  std::string source;                        ///< the program that made the records (rlg-run, rlg-canlog, ...)
  std::string input;                         ///< what it ran on: a capture, a simulation, a CAN interface
  std::optional<double> sample_rate_hz;      ///< ADC sample rate, Hz
  std::optional<int> adc_bits;
  std::optional<double> dither_frequency_hz; ///< nominal dither frequency, Hz
  std::optional<double> output_rate_hz;      ///< records per second
  std::string sync;                          ///< dither removal: turnaround, midway
  std::optional<bool> interpolation;         ///< sub-count phase interpolation on/off
  std::string calibration;                   ///< the calibration file the firmware compensated with, or "none"
  std::vector<std::pair<std::string, std::string>> extra;  ///< further "key: value" fields, in file order
};

/// The header lines of `meta` (each ending in a newline), the column
/// descriptions and the column line: what RecordsWriter writes first.
std::string records_header_text(const RecordsMeta& meta);

struct RecordsFile {
  std::vector<Record> records;
  RecordsMeta meta;
  std::optional<double> sample_rate_hz;  ///< meta.sample_rate_hz
  std::optional<double> output_rate_hz;  ///< meta.output_rate_hz
  std::size_t missing_records = 0;  ///< Gaps::Allow: records absent in sequence jumps (a CAN log with losses)
  std::size_t gaps = 0;             ///< Gaps::Allow: number of jumps
  std::size_t restarts = 0;         ///< Gaps::Allow: sequence restarted at 0 (the gyro was reset)
};

/// Whether read_records accepts a sequence with jumps (records lost on the
/// way, or a reset of the gyro). The Allan analysis needs an unbroken
/// series; a calibration does not.
enum class Gaps : std::uint8_t { Refuse, Allow };

/// The scale factor (arcsec of rotation per count, 1/4 fringe) a capture
/// sidecar states in its "derived" section; throws RecordsError if absent.
double arcsec_per_count_from_capture(const std::filesystem::path& sidecar);

/// The CSV column line and one record's line (no newline), as RecordsWriter writes them.
extern const char* const kRecordsHeader;
std::string record_line(const Record& r);

/// Writes a records file whole (OutputFile: a temporary file renamed into
/// place by commit(); not committed, nothing appears). Throws OutputError.
class RecordsWriter {
 public:
  RecordsWriter(const std::filesystem::path& file, const RecordsMeta& meta, Placement placement = Placement::Atomic);
  void add(const Record& r);
  /// Push what is written so far to the temporary file.
  void flush() { out_.flush(); }
  void commit() { out_.commit(); }
  std::uint64_t count() const { return count_; }
  const std::filesystem::path& file() const { return out_.target(); }

 private:
  OutputFile out_;
  std::uint64_t count_ = 0;
};

/// The names of a record's status bits ("adc_clip, sample_gap"), "none" for
/// 0, unknown bits in hex: the firmware's status word plus the bus-only
/// can_saturated bit (firmware/can-protocol.md).
std::string status_names(std::uint32_t status);

/// Read a records CSV. Refuses, each with "file:line: reason": a wrong
/// header; a short or long line; a record line without its newline (the file
/// was cut short: a last field cut from 718 to 7 still parses, so a missing
/// newline is refused whatever the line holds); a field that is not a finite
/// number; a sequence, status or crossings that is not a whole number in
/// [0, 2^32 - 1] (1e20, 30.5, -1); (Gaps::Refuse) a sequence that does not
/// go up by one, or (Gaps::Allow) one that goes backwards other than to 0
/// (a reset of the gyro); a t_end_s that does not increase (except right
/// after such a restart).
RecordsFile read_records(const std::filesystem::path& file, Gaps gaps = Gaps::Refuse);
/// The same from a stream; `name` names it in the messages.
RecordsFile read_records(std::istream& in, const std::string& name, Gaps gaps = Gaps::Refuse);

}  // namespace rlg::host
